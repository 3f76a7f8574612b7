#pragma once
/// @file program.h
/// compile(tree) turns a Tree into a Program: a flat postfix tape of clauses per unique
/// (sub)tree, primitive parameters in structure-of-arrays tables, and a bounding volume hierarchy
/// over the primitives' supports. Shared subtrees become sub-programs that instances call
/// through their transforms (two levels, as ray tracers instance geometry), so instancing never
/// copies. Compiling and evaluating never recurse on the tree's depth.
///
/// A Program is immutable and cheap to copy (shared data); share it across threads. An
/// Evaluator holds the per-thread scratch: make one per thread.

#include <blobtree/fields/aabb.h>
#include <blobtree/fields/interval.h>
#include <blobtree/tree/tree.h>

#include <cstddef>
#include <memory>
#include <vector>

namespace blobtree {

namespace detail {
struct ProgramData;
struct EvalScratch;
}  // namespace detail

struct CompileOptions {
    /// A subtree with several parents becomes a shared sub-program when it holds at least this
    /// many primitives; smaller ones are inlined (a call costs more than it saves).
    std::size_t minInstancePrimitives = 2;
    /// Deepest nesting of sub-program calls; deeper shared subtrees are inlined.
    int maxInstanceDepth = 24;
    /// Primitives per BVH leaf.
    int bvhLeafSize = 4;
    /// Refuse trees whose expanded tape would exceed this many clauses (InvalidArgument).
    std::size_t maxClauses = std::size_t(1) << 26;
};

/// Sizes of a compiled program.
struct ProgramStats {
    std::size_t tapes = 0;          ///< root tape plus shared sub-programs
    std::size_t clauses = 0;        ///< over all tapes
    std::size_t primitives = 0;     ///< stored (each shared sub-program's counted once)
    std::size_t instances = 0;      ///< calls of sub-programs
    std::size_t groups = 0;         ///< sum/max/min groups of primitives with a BVH
    std::size_t bvhNodes = 0;
    std::size_t frames = 0;         ///< distinct inline transforms
    std::size_t bytes = 0;          ///< approximate memory held
};

class Program {
public:
    Program() = default;

    bool valid() const { return m_data != nullptr; }
    const FieldParams& params() const;
    /// Box outside which f <= iso (the solid's bounds); may be AABB::entire().
    const AABB& bounds() const;
    /// Box outside which f == 0 exactly; AABB::entire() if unknown.
    const AABB& support() const;
    /// Characteristic length of the scene (> 0): the diagonal of the box holding every skeleton
    /// inflated by its radius R and every bounded implicit shape (not the far cut-off of
    /// non-compact kernels), or 1 if there is none. Tolerances and finite-difference steps
    /// scale with it.
    Real scale() const;
    /// Box holding every skeleton inflated by its R and every bounded implicit shape: where the
    /// scene's modelled features are (scale() is its diagonal). Empty if there are none.
    const AABB& extent() const;
    /// Upper bound of |grad f| over all space where the field has compact support, else over
    /// bounds() (+inf if neither is bounded).
    Real lipschitz() const;
    ProgramStats stats() const;
    /// The tree this program was compiled from, where its root is an implicit shape or a max,
    /// min, difference or transform over a tree with an implicit shape (what exact ray CSG can
    /// trace); an invalid Tree otherwise, and for specialised programs.
    const Tree& tree() const;

    const detail::ProgramData& data() const { return *m_data; }
    explicit Program(std::shared_ptr<const detail::ProgramData> d) : m_data(std::move(d)) {}

private:
    std::shared_ptr<const detail::ProgramData> m_data;
};

/// Compile @p tree. Throws InvalidArgument if the tree is invalid or too large.
Program compile(const Tree& tree, const FieldParams& params = {},
                const CompileOptions& options = {});

/// The program restricted to @p box: primitives whose support misses the box are dropped,
/// constants folded and min/max branches that the interval bound shows dominated are pruned.
/// Inside @p box it computes the same field (values equal to rounding; gradients too).
Program specialize(const Program& program, const AABB& box);

/// Evaluates a Program. Holds per-thread scratch; not thread-safe itself.
class Evaluator {
public:
    explicit Evaluator(const Program& program);
    ~Evaluator();
    Evaluator(Evaluator&&) noexcept;
    Evaluator& operator=(Evaluator&&) noexcept;

    const Program& program() const { return m_program; }
    /// Evaluates @p program from now on, keeping the scratch (no reallocation).
    void setProgram(const Program& program);

    Real value(const Vec3& p);
    /// Value and analytic gradient.
    Real valueAndGradient(const Vec3& p, Vec3& gradient);
    /// Central-difference gradient with step h = cbrt(eps) * scale, made representable; with
    /// @p value, also f(p) (equal to value(p)), evaluated with the six other points.
    Vec3 centralGradient(const Vec3& p, Real* value = nullptr);

    /// Batches: @p n points in, values (and gradients) out.
    void values(const Vec3* points, std::size_t n, Real* values);
    void valuesAndGradients(const Vec3* points, std::size_t n, Real* values, Vec3* gradients);
    /// Batch of points all inside @p box: the program is specialised to the box first (the
    /// fastest path for grid samples).
    void valuesInBox(const AABB& box, const Vec3* points, std::size_t n, Real* values);

    /// Values at the n^3 lattice points p(i, j, k) = origin + h (base + (i, j, k)), each
    /// coordinate origin_a + h * (base_a + i_a) as polygonize's GridTransform computes it, into
    /// out[(i n + j) n + k]. A root that sums point members (point primitives, particle sets,
    /// constants) is splatted member by member onto the lattice points within each support
    /// (values equal to value()'s up to the order of the sums); other programs are evaluated
    /// in batches of 4^3 points (the same values as values() gives).
    void latticeValues(const Vec3& origin, Real h, const std::int32_t base[3], int n, Real* out);

    /// Outward-rounded bound of f over @p box.
    Interval bound(const AABB& box);
    /// Upper bound of |grad f| over @p box (+inf if unknown).
    Real lipschitz(const AABB& box);

    /// Field evaluations performed so far (points evaluated, each batch point counts once).
    std::size_t evaluations() const { return m_evaluations; }

private:
    Program m_program;
    std::unique_ptr<detail::EvalScratch> m_scratch;
    std::size_t m_evaluations = 0;
};

}  // namespace blobtree
