// Specialisation of compiled programs to a box: members out of reach dropped, constants
// folded, branches the interval bounds show dominated removed, dead clauses compacted.

#include "eval_common.h"

#include <algorithm>

namespace blobtree {

namespace detail {

/// Removes clauses whose results are not needed and renumbers registers with reuse. Which
/// operands are registers comes from the opcode table (kOps).
void compactTape(Tape& t) {
    std::size_t n = t.clauses.size();
    std::vector<char> live(n, 0);
    std::vector<char> needed(t.registers, 0);
    needed[t.result] = 1;
    // Every register is written once in a fresh tape, so liveness is a backward scan.
    for (std::size_t i = n; i-- > 0;) {
        const Clause& c = t.clauses[i];
        if (!needed[c.out]) continue;
        live[i] = 1;
        if (readsA(c.op)) needed[c.a] = 1;
        if (readsB(c.op)) needed[c.b] = 1;
    }
    // Last use of each register, then linear-scan allocation.
    std::vector<std::size_t> lastUse(t.registers, 0);
    for (std::size_t i = 0; i < n; ++i) {
        if (!live[i]) continue;
        const Clause& c = t.clauses[i];
        lastUse[c.out] = std::max(lastUse[c.out], i);
        if (readsA(c.op)) lastUse[c.a] = i;
        if (readsB(c.op)) lastUse[c.b] = i;
    }
    lastUse[t.result] = n;
    std::vector<std::uint32_t> map(t.registers, 0), freeRegs;
    std::uint32_t count = 0;
    std::vector<Clause> out;
    for (std::size_t i = 0; i < n; ++i) {
        if (!live[i]) continue;
        const Clause& old = t.clauses[i];
        Clause c = old;
        const bool ra = readsA(c.op), rb = readsB(c.op);
        if (ra) c.a = map[old.a];
        if (rb) c.b = map[old.b];
        // Operands whose last use is here free their registers before the result is placed
        // (once if a and b are the same register; a register b implies a register a).
        if (ra && lastUse[old.a] == i) freeRegs.push_back(c.a);
        if (rb && lastUse[old.b] == i && old.b != old.a) freeRegs.push_back(c.b);
        std::uint32_t r;
        if (!freeRegs.empty()) {
            r = freeRegs.back();
            freeRegs.pop_back();
        } else {
            r = count++;
        }
        map[old.out] = r;
        c.out = r;
        out.push_back(c);
    }
    t.result = map[t.result];
    t.clauses = std::move(out);
    t.registers = std::max<std::uint32_t>(count, 1);
}

namespace {

struct Val {
    bool isConst = true;
    Real c = 0;
    std::uint32_t reg = 0;
};

Tape specializeTape(const ProgramData& d, const Tape& t, const AABB& box, EvalScratch& s) {
    // The clauses' ranges over the box decide max, min and difference branches; a tape
    // without them needs none.
    std::vector<Interval> iv;
    bool branches = false;
    for (const Clause& c : t.clauses)
        branches = branches || c.op == Op::Max || c.op == Op::Min || c.op == Op::Diff;
    if (branches)
        boundTape(d, 0, box, s, 0, &iv);
    else
        iv.assign(t.clauses.size(), Interval::entire());
    Tape nt;
    nt.frames = t.frames;
    nt.implicits = t.implicits;
    nt.support = t.support.intersection(box);
    std::vector<Val> cur(t.registers);
    std::vector<Interval> curIv(t.registers);
    std::uint32_t fresh = 0;
    auto emit = [&](Op op, std::uint32_t a, std::uint32_t b) {
        nt.clauses.push_back(Clause{op, fresh, a, b});
        return fresh++;
    };
    auto materialise = [&](const Val& v) -> std::uint32_t {
        if (!v.isConst) return v.reg;
        nt.constants.push_back(v.c);
        return emit(Op::Const, std::uint32_t(nt.constants.size() - 1), 0);
    };
    auto reg = [](std::uint32_t r) {
        Val v;
        v.isConst = false;
        v.reg = r;
        return v;
    };
    auto constant = [](Real c) {
        Val v;
        v.c = c;
        return v;
    };
    const Real twoIso = 2 * d.params.iso;
    for (std::size_t i = 0; i < t.clauses.size(); ++i) {
        const Clause& c = t.clauses[i];
        Interval I = iv[i];
        Val result;
        switch (c.op) {
            case Op::Const: result = constant(t.constants[c.a]); break;
            case Op::Prims: {
                const PrimGroup& g = t.prims[c.a];
                AABB qbox = g.frame == 0 ? box : box.transformed(t.frames[g.frame].localFromTape);
                std::vector<std::uint32_t> keep;
                auto consider = [&](std::uint32_t m) {
                    if (!g.boxes[m].overlaps(qbox)) return;
                    bool reaches;
                    memberRange(g, m, qbox, reaches);
                    if (reaches) keep.push_back(m);
                };
                if (g.bvh.empty()) {
                    for (std::uint32_t m = 0; m < g.size(); ++m) consider(m);
                } else {
                    g.bvh.forEachOverlapping(qbox, consider);
                    std::sort(keep.begin(), keep.end());  // keep the runs' order
                }
                if (keep.empty()) {
                    result = constant(0);
                } else {
                    // A specialised program serves batches in its box: brute force over its members
                    // vectorises and beats a BVH walk per point up to a few thousand members.
                    nt.prims.push_back(g.subset(keep, 2048));
                    result = reg(emit(Op::Prims, std::uint32_t(nt.prims.size() - 1), 0));
                }
                break;
            }
            case Op::Instances: {
                const InstGroup& g = t.instGroups[c.a];
                const std::vector<Instance>& insts = *d.instances;
                InstGroup ng;
                ng.op = g.op;
                ng.totalMembers = g.totalMembers;
                for (std::uint32_t m = 0; m < g.instances.size(); ++m)
                    if (insts[g.instances[m]].box.overlaps(box)) {
                        ng.instances.push_back(g.instances[m]);
                        ng.boxes.push_back(g.boxes[m]);
                    }
                ng.includeZero = g.includeZero || ng.instances.size() < g.instances.size();
                if (ng.instances.empty()) {
                    result = constant(0);
                } else {
                    if (ng.instances.size() > 8) ng.bvh.build(ng.boxes, 4);
                    nt.instGroups.push_back(std::move(ng));
                    result = reg(emit(Op::Instances, std::uint32_t(nt.instGroups.size() - 1), 0));
                }
                break;
            }
            case Op::Call: result = reg(emit(Op::Call, c.a, 0)); break;
            case Op::Implicit: result = reg(emit(Op::Implicit, c.a, 0)); break;
            case Op::Particles: {
                // Kept, shared: its grid already visits only the cells near a point or box
                const std::shared_ptr<const ParticleGroup>& g = t.particles[c.a];
                AABB qbox = g->frame == 0 ? box : box.transformed(t.frames[g->frame].localFromTape);
                if (g->size() == 0 || !g->support.overlaps(qbox)) {
                    result = constant(0);
                } else {
                    nt.particles.push_back(g);
                    result = reg(emit(Op::Particles, std::uint32_t(nt.particles.size() - 1), 0));
                }
                break;
            }
            case Op::Add: {
                const Val &a = cur[c.a], &b = cur[c.b];
                if (a.isConst && b.isConst) result = constant(a.c + b.c);
                else if (a.isConst && a.c == 0) result = b;
                else if (b.isConst && b.c == 0) result = a;
                else result = reg(emit(Op::Add, materialise(a), materialise(b)));
                break;
            }
            case Op::Max:
            case Op::Min: {
                const Val &a = cur[c.a], &b = cur[c.b];
                const Interval &Ia = curIv[c.a], &Ib = curIv[c.b];
                bool isMax = c.op == Op::Max;
                if (a.isConst && b.isConst) {
                    result = constant(isMax ? (b.c > a.c ? b.c : a.c) : (b.c < a.c ? b.c : a.c));
                } else if (isMax ? Ia.lo >= Ib.hi : Ia.hi <= Ib.lo) {
                    result = a;  // a dominates (and wins ties)
                } else if (isMax ? Ib.lo > Ia.hi : Ib.hi < Ia.lo) {
                    result = b;
                } else {
                    result = reg(emit(c.op, materialise(a), materialise(b)));
                }
                break;
            }
            case Op::Diff: {
                const Val &a = cur[c.a], &b = cur[c.b];
                const Interval& Ia = curIv[c.a];
                Interval Ir = Interval(twoIso) - curIv[c.b];
                if (a.isConst && b.isConst) {
                    Real r = twoIso - b.c;
                    result = constant(r < a.c ? r : a.c);
                } else if (Ia.hi <= Ir.lo) {
                    result = a;
                } else if (Ir.hi < Ia.lo) {
                    result = b.isConst ? constant(twoIso - b.c) : reg(emit(Op::Reflect, b.reg, 0));
                } else {
                    result = reg(emit(Op::Diff, materialise(a), materialise(b)));
                }
                break;
            }
            case Op::Reflect: {
                const Val& a = cur[c.a];
                result = a.isConst ? constant(twoIso - a.c) : reg(emit(Op::Reflect, a.reg, 0));
                break;
            }
            case Op::Copy: result = cur[c.a]; break;
        }
        cur[c.out] = result;
        curIv[c.out] = I;
    }
    Val r = cur[t.result];
    nt.registers = fresh + 1;
    nt.result = materialise(r);
    nt.registers = fresh;
    compactTape(nt);
    return nt;
}

}  // namespace

}  // namespace detail

Program specialize(const Program& program, const AABB& box) {
    const detail::ProgramData& src = program.data();
    detail::EvalScratch scratch;
    auto data = std::make_shared<detail::ProgramData>();
    data->params = src.params;
    data->tapes = src.tapes;
    data->tapes[0] = std::make_shared<const detail::Tape>(
        detail::specializeTape(src, *src.tapes[0], box, scratch));
    data->instances = src.instances;
    data->bounds = src.bounds;
    data->support = src.support;
    data->extent = src.extent;
    data->scale = src.scale;
    data->lipschitz = src.lipschitz;
    return Program(data);
}

}  // namespace blobtree
