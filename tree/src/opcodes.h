#pragma once
// Clause opcodes of a compiled tape and the table of their facts (internal, not installed):
// for each opcode its name, what its operands a and b refer to, and how each evaluation mode
// treats it. The evaluation modes dispatch with one exhaustive switch each (no default, so
// -Wswitch names an opcode a mode forgets); code that needs an opcode's operands reads them
// from the table.

#include <cstddef>
#include <cstdint>

namespace blobtree::detail {

/// Clause opcodes; kOps below describes each.
enum class Op : std::uint8_t {
    Const,      ///< out = constant a (index into constants)
    Prims,      ///< out = group a (PrimGroup)
    Instances,  ///< out = group a (InstGroup)
    Call,       ///< out = instance a (unbounded support)
    Implicit,   ///< out = iso - F_a (in the leaf's frame)
    Particles,  ///< out = particle set a (ParticleGroup)
    Add,        ///< out = a + b
    Max,        ///< out = max(a, b) (a on ties)
    Min,        ///< out = min(a, b) (a on ties)
    Diff,       ///< out = min(a, 2 iso - b) (a on ties)
    Reflect,    ///< out = 2 iso - a
    Copy        ///< out = a
};

/// Number of opcodes (Copy must stay the last enumerator).
inline constexpr std::size_t kOpCount = std::size_t(Op::Copy) + 1;

/// One tape instruction: out = op(a, b); out is a register, a and b as kOps[op] says.
struct Clause {
    Op op;
    std::uint32_t out, a, b;
};

/// What a clause operand refers to.
enum class Operand : std::uint8_t {
    None,       ///< unused (0)
    Register,   ///< a register of the same tape, written by an earlier clause
    Constant,   ///< index into Tape::constants
    PrimGroup,  ///< index into Tape::prims
    InstGroup,  ///< index into Tape::instGroups
    Instance,   ///< index into ProgramData::instances (a sub-program call)
    Implicit,   ///< index into Tape::implicits (the leaf holds its frame)
    Particles,  ///< index into Tape::particles (the group holds its frame)
};

/// Facts about one opcode. The mode columns describe the code of that mode (the file named),
/// with f the clause's value, g its gradient, [x] the range of x over a box and L(x) the bound
/// of |grad x| over a box.
struct OpInfo {
    Op op;             ///< the row's opcode (kOps is indexed by it)
    const char* name;  ///< as in the Op enumeration
    Operand a, b;      ///< what the operands refer to; register operands come first
    /// RaySpans (ray_spans.cpp) handles the opcode: a root tape of only such clauses is the sum
    /// of its primitive groups' polynomial pieces along a ray (a Const is taken to be 0).
    bool raySum;
    const char* point;       ///< f and g at a point (eval_point.cpp)
    const char* batch;       ///< f at a chunk of points (eval_batch.cpp)
    const char* interval;    ///< [f] over a box (eval_interval.cpp)
    const char* lipschitz;   ///< L(f) over a box (eval_interval.cpp)
    const char* specialise;  ///< the clause in a tape specialised to a box (specialize.cpp)
};

// One field a line: the columns read down a row.
// clang-format off
inline constexpr OpInfo kOps[] = {
    {Op::Const, "Const", Operand::Constant, Operand::None, true,
     "f = constants[a], g = 0",
     "constants[a] for every point",
     "[constants[a], constants[a]]",
     "0",
     "folds to its constant"},
    {Op::Prims, "Prims", Operand::PrimGroup, Operand::None, true,
     "sum, max or min of the members whose support box holds the frame point (BVH walk); a "
     "member outside the list or not visited counts 0 in a max or min; g of the member giving "
     "f (the sum of them in a sum), mapped back by the frame's A^T",
     "a sum group without a BVH: member-outer loop over each run (point runs of wyvill and "
     "poly k <= 4 inlined and vectorised), 0 outside the supports; other groups: point "
     "evaluation per point",
     "the group's fold of the ranges of the members whose box overlaps the frame box and whose "
     "distance range reaches the kernel's cut; [0, 0] joins a max or min for the others",
     "sum (max for a max or min group) of |strength| L(K) / R over the members whose box "
     "overlaps the frame box, times the frame's norm, times 1 + gamma(4)",
     "keeps the members whose support reaches the box (no BVH below 2048 members); none: "
     "constant 0"},
    {Op::Instances, "Instances", Operand::InstGroup, Operand::None, false,
     "sum, max or min of the instances whose box holds the point (BVH walk): the sub-program "
     "at localFromTape(p), g mapped back by A^T; others count 0",
     "point evaluation per point",
     "fold of the sub-programs' ranges over the mapped box, for the instances whose box "
     "overlaps it",
     "sum (max for a max or min group) of norm(A) L(sub-program) over the instances whose box "
     "overlaps the box",
     "keeps the instances whose box overlaps the box (includeZero once any is dropped); none: "
     "constant 0"},
    {Op::Call, "Call", Operand::Instance, Operand::None, false,
     "the sub-program at localFromTape(p), g mapped back by A^T",
     "point evaluation per point",
     "the sub-program's range over the mapped box",
     "norm(A) L(sub-program over the mapped box); 0 if the box misses the instance's box",
     "kept"},
    {Op::Implicit, "Implicit", Operand::Implicit, Operand::None, false,
     "f = iso - F(frame point), g = -(A^T grad F)",
     "iso - F(frame point) per point",
     "iso - [F] over the frame box",
     "the shape's gradient bound over the frame box times the frame's norm",
     "kept"},
    {Op::Particles, "Particles", Operand::Particles, Operand::None, false,
     "sum of s_j K over the particles in the grid cells within reach of the frame point, g "
     "mapped back by the frame's A^T",
     "point evaluation per point",
     "sum of the ranges of the particles whose support reaches the frame box; the whole set's "
     "range when more than 512 particles lie in the box's cells",
     "sum of |s_j| L(K) / R_j over the particles whose box overlaps the frame box (the whole "
     "set's sum beyond 512), times the frame's norm, times 1 + gamma(4)",
     "kept, shared (its grid visits only the cells near a point or box); constant 0 where "
     "the set's support misses the box"},
    {Op::Add, "Add", Operand::Register, Operand::Register, true,
     "f = a + b, g = ga + gb",
     "a + b",
     "[a] + [b]",
     "(L(a) + L(b)) (1 + gamma(1))",
     "constants fold; sum(0, x) = sum(x, 0) = x"},
    {Op::Max, "Max", Operand::Register, Operand::Register, false,
     "f = b > a ? b : a, g of that operand",
     "b > a ? b : a",
     "max([a], [b])",
     "max(L(a), L(b))",
     "constants fold; a where [a].lo >= [b].hi, b where [b].lo > [a].hi (so the zero field "
     "drops out only where the bounds show x >= 0: max(x, 0) = x for [x].lo >= 0, max(0, x) = "
     "x for [x].lo > 0)"},
    {Op::Min, "Min", Operand::Register, Operand::Register, false,
     "f = b < a ? b : a, g of that operand",
     "b < a ? b : a",
     "min([a], [b])",
     "max(L(a), L(b))",
     "constants fold; a where [a].hi <= [b].lo, b where [b].hi < [a].lo"},
    {Op::Diff, "Diff", Operand::Register, Operand::Register, false,
     "r = 2 iso - b; f = r < a ? r : a, g = -gb or ga",
     "r = 2 iso - b; r < a ? r : a",
     "min([a], 2 iso - [b])",
     "max(L(a), L(b))",
     "constants fold; a where [a].hi <= (2 iso - [b]).lo, Reflect b (or its folded constant) "
     "where (2 iso - [b]).hi < [a].lo"},
    {Op::Reflect, "Reflect", Operand::Register, Operand::None, false,
     "f = 2 iso - a, g = -ga",
     "2 iso - a",
     "2 iso - [a]",
     "L(a)",
     "a constant folds to 2 iso - it; otherwise kept"},
    {Op::Copy, "Copy", Operand::Register, Operand::None, true,
     "f = a, g = ga",
     "a",
     "[a]",
     "L(a)",
     "forwards its operand (no clause)"},
};
// clang-format on

constexpr bool opTableIndexedByOp() {
    for (std::size_t i = 0; i < kOpCount; ++i)
        if (kOps[i].op != Op(i)) return false;
    return true;
}

constexpr bool opTableRegistersFirst() {
    for (const OpInfo& r : kOps)
        if (r.b == Operand::Register && r.a != Operand::Register) return false;
    return true;
}

static_assert(sizeof(kOps) / sizeof(kOps[0]) == kOpCount, "kOps needs one row per Op");
static_assert(opTableIndexedByOp(), "kOps rows must follow the order of Op");
static_assert(opTableRegistersFirst(), "a register operand b needs a register operand a");

constexpr const OpInfo& opInfo(Op op) { return kOps[std::size_t(op)]; }

/// The clause reads register a (b): the operand's role in kOps is Operand::Register.
constexpr bool readsA(Op op) { return opInfo(op).a == Operand::Register; }
constexpr bool readsB(Op op) { return opInfo(op).b == Operand::Register; }

}  // namespace blobtree::detail
