#pragma once
// Internal interface of the evaluation modes (not installed): per-thread scratch, the folds of a
// group's members shared by point and interval evaluation, and the entry points of each mode's
// file: eval_point.cpp (values and gradients at points, instances), eval_batch.cpp (chunks of
// points, structure of arrays), eval_interval.cpp (interval and Lipschitz bounds over boxes) and
// specialize.cpp (tapes specialised to a box). Opcode facts are in opcodes.h.

#include "program_data.h"

#include <deque>

namespace blobtree::detail {

constexpr std::size_t kChunk = 64;  // points per batch chunk

struct Level {
    std::vector<Real> v;
    std::vector<Vec3> g;
    std::vector<Interval> iv;
    std::vector<Real> lip;
    std::vector<Real> bv;  // batch values: registers x kChunk
    std::vector<Real> bg;  // batch gradients: registers x 3 x kChunk
};

/// BVH leaves of the root tape's primitive groups (gatherLeaves): group i's are
/// leaves[first[i], first[i + 1]).
struct LeafLists {
    bool active = false;
    std::vector<std::uint32_t> leaves, first;
};

struct EvalScratch {
    std::deque<Level> levels;  // one per sub-program call depth (stable references)
    LeafLists leaves;
    Level& level(int i) {
        while (int(levels.size()) <= i) levels.emplace_back();
        return levels[std::size_t(i)];
    }
};

inline Vec3 toFrame(const Tape& t, std::uint32_t frame, const Vec3& p) {
    return frame == 0 ? p : t.frames[frame].localFromTape.apply(p);
}

inline bool better(GroupOp op, Real v, Real acc) { return op == GroupOp::Max ? v > acc : v < acc; }

/// The sum, max or min of a group's members at a point, with the gradient of the member that
/// gives it. Members not visited (out of reach) count as 0 in a max or min.
struct PointFold {
    GroupOp op;
    bool wantGradient;
    Real acc = 0;
    Vec3 ga = Vec3::Zero();
    std::uint32_t visited = 0;
    bool first = true;

    void add(Real v, const Vec3& g) {
        ++visited;
        if (op == GroupOp::Sum) {
            acc += v;
            if (wantGradient) ga += g;
        } else if (first || better(op, v, acc)) {
            acc = v;
            if (wantGradient) ga = g;
            first = false;
        }
    }
    /// The group's value, for @p members members, @p includeZero if a member outside the
    /// group's list contributes 0.
    void finish(std::size_t members, bool includeZero) {
        if (op == GroupOp::Sum) return;
        if (first || ((visited < members || includeZero) && better(op, 0, acc))) {
            acc = 0;
            ga.setZero();
        }
    }
};

/// The same over intervals: ranges of the members over a box.
struct IntervalFold {
    GroupOp op;
    Interval acc = Interval(0);
    std::uint32_t visited = 0;
    bool first = true;

    void add(const Interval& r) {
        ++visited;
        if (op == GroupOp::Sum) {
            acc = acc + r;
        } else {
            acc = first ? r : (op == GroupOp::Max ? max(acc, r) : min(acc, r));
            first = false;
        }
    }
    Interval finish(std::size_t members, bool includeZero) const {
        if (op == GroupOp::Sum) return acc;
        if (first) return Interval(0);
        if (visited < members || includeZero)
            return op == GroupOp::Max ? max(acc, Interval(0)) : min(acc, Interval(0));
        return acc;
    }
};

// Point evaluation (eval_point.cpp). depth is the sub-program call depth (scratch level).

/// Tape @p tape at tape point p, and its gradient if @p grad is not null.
Real evalTape(const ProgramData& d, std::uint32_t tape, const Vec3& p, Vec3* grad,
              EvalScratch& s, int depth);
/// Gathers into s.leaves, for each primitive group of the root tape, the BVH leaves that the
/// walks at any of the points @p pts reach (for a stencil of nearby points, such as central
/// differences: one walk for all of them). While s.leaves.active, evalTape at depth 0 visits
/// only those, with the same result at those points.
void gatherLeaves(const ProgramData& d, const Vec3* pts, std::size_t n, EvalScratch& s);
/// A primitive group at tape point p.
Real evalPrims(const Tape& t, const PrimGroup& g, const Vec3& p, Vec3* grad);
/// An instance's sub-program at tape point p (its gradient mapped back to the tape).
Real evalInstance(const ProgramData& d, const Instance& inst, const Vec3& p, Vec3* grad,
                  EvalScratch& s, int depth);
/// An instance group at tape point p.
Real evalInstGroup(const ProgramData& d, const InstGroup& g, const Vec3& p, Vec3* grad,
                   EvalScratch& s, int depth);

// Particle sets (particles.cpp).

/// A particle set at tape point p (the sum over the particles within reach), gradient mapped
/// back by the frame's A^T.
Real evalParticles(const Tape& t, const ParticleGroup& g, const Vec3& p, Vec3* grad);
/// Range of a particle set over a box: the sum of the ranges of the particles that reach it,
/// or the whole set's range when more than 512 particles lie in the box's cells.
Interval boundParticles(const Tape& t, const ParticleGroup& g, const AABB& box);
/// Bound of |grad| of a particle set over a box (likewise).
Real lipParticles(const Tape& t, const ParticleGroup& g, const AABB& box);

// Batches (eval_batch.cpp).

/// The root tape at @p n points, kChunk points per pass over the clauses.
void batchTape(const ProgramData& d, const Vec3* pts, std::size_t n, Real* out, EvalScratch& s);
/// The same with gradients, as evalTape computes them (same values and gradients).
void batchTapeGradients(const ProgramData& d, const Vec3* pts, std::size_t n, Real* out,
                        Vec3* grads, EvalScratch& s);

// Lattices (eval_lattice.cpp).

/// The root tape at the n^3 points origin + h (base + (i, j, k)), out[(i n + j) n + k].
void latticeTape(const ProgramData& d, const Vec3& origin, Real h, const std::int32_t base[3],
                 int n, Real* out, EvalScratch& s);

// Interval and Lipschitz bounds (eval_interval.cpp).

/// Range of tape @p tape over a box; with @p perClause, the range of every clause's result
/// (in clause order).
Interval boundTape(const ProgramData& d, std::uint32_t tape, const AABB& box, EvalScratch& s,
                   int depth, std::vector<Interval>* perClause = nullptr);
/// Range of one member's contribution over a frame box (exactly [0, 0] if out of reach).
Interval memberRange(const PrimGroup& g, std::uint32_t m, const AABB& qbox, bool& reaches);
/// Bound of |grad| of tape @p tape over a box.
Real lipTape(const ProgramData& d, std::uint32_t tape, const AABB& box, EvalScratch& s, int depth);

// Specialisation (specialize.cpp).

/// Removes clauses whose results are not needed and renumbers registers with reuse. Each
/// register must be written once (as in a freshly specialised tape).
void compactTape(Tape& t);

}  // namespace blobtree::detail
