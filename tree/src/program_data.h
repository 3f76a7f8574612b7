#pragma once
// Internal layout of a compiled Program (not installed).

#include <blobtree/fields/bvh.h>
#include <blobtree/tree/program.h>

#include "opcodes.h"

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace blobtree::detail {

using blobtree::Bvh;
using blobtree::bvhWalk;

enum class GroupOp : std::uint8_t { Sum, Max, Min };

template <std::size_t... I>
std::tuple<std::vector<typename SkeletonOf<static_cast<SkeletonType>(I)>::type>...> skeletonTables(
    std::index_sequence<I...>);
/// A vector of each skeleton struct, in SkeletonType order.
using SkeletonTables = decltype(skeletonTables(std::make_index_sequence<kSkeletonTypeCount>{}));

/// Skeletal primitives of one sum/max/min node, in one frame, in structure-of-arrays form.
/// Members are sorted by (skeleton type, kernel), so runs share their inner loop.
struct PrimGroup {
    GroupOp op = GroupOp::Sum;
    std::uint32_t frame = 0;
    bool includeZero = false;  ///< max/min: a member outside this group's list contributes 0
    std::uint32_t totalMembers = 0;  ///< members before specialisation (for includeZero)

    // Per member.
    std::vector<SkeletonType> skel;
    std::vector<std::uint32_t> skelIndex;  ///< index into the table of its skeleton type
    std::vector<std::uint16_t> kernel;     ///< index into kernels
    std::vector<Real> strength, invR2, uCut, radius;
    std::vector<AABB> boxes;               ///< support boxes (frame coordinates)
    std::vector<Kernel> kernels;

    /// One table per skeleton type (generated from the list of kinds, leaf_kinds.h).
    SkeletonTables tables;
    template <typename S>
    const std::vector<S>& table() const {
        return std::get<std::vector<S>>(tables);
    }
    template <typename S>
    std::vector<S>& table() {
        return std::get<std::vector<S>>(tables);
    }
    /// Appends skeleton @p s as member @p m's skeleton (its skelIndex entry).
    template <typename S>
    void addSkeleton(const S& s) {
        std::vector<S>& t = table<S>();
        skelIndex.push_back(std::uint32_t(t.size()));
        t.push_back(s);
    }

    /// Runs [begin, end) of members with the same skeleton type and kernel.
    struct Run {
        std::uint32_t begin, end;
    };
    std::vector<Run> runs;

    Bvh bvh;  ///< over boxes; empty when the group is small (brute force is faster)
    AABB support;

    std::size_t size() const { return skel.size(); }
    /// Distance squared from frame point q to member m's skeleton, and the closest point.
    Real distanceSquared(std::uint32_t m, const Vec3& q, Vec3& closest) const;
    /// Conservative range of member m's skeleton distance over a frame box.
    Interval distanceRange(std::uint32_t m, const AABB& box) const;
    /// A group with the members @p keep of this one (in order); with a BVH only if
    /// @p bvhAbove members or more are kept (brute force over a small set is faster).
    PrimGroup subset(const std::vector<std::uint32_t>& keep, std::size_t bvhAbove) const;
};

/// A call of a shared sub-program through an affine map (tape input -> sub-program input).
struct Instance {
    std::uint32_t tape = 0;
    Affine localFromTape;
    Mat3 gradientMap;  ///< localFromTape.A^T: maps sub-program gradients back
    Real norm = 1;     ///< spectral norm of localFromTape.A (Lipschitz factor)
    AABB box;          ///< zero support in tape coordinates (entire if unbounded)
};

struct InstGroup {
    GroupOp op = GroupOp::Sum;
    bool includeZero = false;
    std::uint32_t totalMembers = 0;
    std::vector<std::uint32_t> instances;  ///< indices into ProgramData::instances
    std::vector<AABB> boxes;
    Bvh bvh;
};

struct Frame {
    Affine localFromTape;
    Mat3 gradientMap;  ///< A^T
    Real norm = 1;     ///< spectral norm of A
};

/// Cells of side `cell` over a point set, keyed x fastest ((iz dims[1] + iy) dims[0] + ix),
/// the points sorted by key: the cells a box overlaps are one contiguous range of points per
/// row of cells. Built in O(N) passes and a radix sort (particle_group.cpp).
struct ParticleGrid {
    Vec3 origin = Vec3::Zero();
    Real cell = 1, inv = 1;
    std::int64_t dims[3] = {1, 1, 1};
    std::vector<std::uint64_t> keys;   ///< occupied cells, ascending
    std::vector<std::uint32_t> start;  ///< keys.size() + 1 offsets into the sorted points

    /// Builds the grid over @p pos with cells of at least @p cellSize (larger where the
    /// bounds span more than 2^20 cells); returns the order: sorted slot -> index in @p pos.
    std::vector<std::uint32_t> build(const std::vector<Vec3>& pos, Real cellSize);
    /// Cell coordinate of x along @p axis, clamped to the grid (NaN and -inf give 0). Monotone
    /// in x, so a point inside a box has coordinates between the box corners'.
    std::int64_t coord(Real x, int axis) const {
        Real t = (x - origin[axis]) * inv;
        if (!(t >= 0)) return 0;
        Real top = Real(dims[axis] - 1);
        return t >= top ? dims[axis] - 1 : std::int64_t(t);
    }
    std::uint64_t key(std::int64_t ix, std::int64_t iy, std::int64_t iz) const {
        return (std::uint64_t(iz) * std::uint64_t(dims[1]) + std::uint64_t(iy)) *
                   std::uint64_t(dims[0]) +
               std::uint64_t(ix);
    }
    /// Calls f(begin, end) for ranges of sorted slots that together hold every point of the
    /// cells overlapping @p box (a superset of the points inside it), in ascending order.
    template <typename F>
    void forEachRange(const AABB& box, F&& f) const {
        forEachRangeWhile(box, [&](std::uint32_t b, std::uint32_t e) {
            f(b, e);
            return true;
        });
    }
    /// The same, stopping when f returns false.
    template <typename F>
    void forEachRangeWhile(const AABB& box, F&& f) const;
};

/// A particle set compiled: the particles in the grid's order, with their support radius R_j
/// and strength s_j (one value for all when the arrays are empty), one kernel.
struct ParticleGroup {
    std::uint32_t frame = 0;
    Kernel kernel;
    Real uCut = 1;                 ///< kernel.aCut^2
    std::vector<Vec3> pos;
    std::vector<Real> strength, radius;
    Real uniformStrength = 1, uniformRadius = 1, uniformInvR2 = 1;
    /// Half-width of the largest support box, nextUp(R_j aCut (1 + gamma(2))): a particle
    /// contributes only inside [x_j - reach, x_j + reach].
    Real reach = 0;
    ParticleGrid grid;
    AABB support;       ///< union of the support boxes (frame coordinates)
    Interval total;     ///< range of the whole set's field anywhere
    Real lipTotal = 0;  ///< sum of |s_j| L(K) / R_j
    std::size_t size() const { return pos.size(); }
    Real s(std::size_t j) const { return strength.empty() ? uniformStrength : strength[j]; }
    Real R(std::size_t j) const { return radius.empty() ? uniformRadius : radius[j]; }
    /// Support box half-width of particle j (as a point primitive's, makePrimGroup).
    Real halfWidth(std::size_t j) const {
        return radius.empty() ? reach : nextUp(radius[j] * kernel.aCut * (1 + gamma(2)));
    }
};

template <typename F>
void ParticleGrid::forEachRangeWhile(const AABB& box, F&& f) const {
    if (keys.empty() || box.empty()) return;
    std::int64_t lo[3], hi[3];
    std::uint64_t rows = 1;
    for (int a = 0; a < 3; ++a) {
        lo[a] = coord(box.lo[a], a);
        hi[a] = coord(box.hi[a], a);
        if (a > 0) rows *= std::uint64_t(hi[a] - lo[a] + 1);
    }
    if (rows > keys.size()) {  // a large box: scan the occupied cells
        for (std::size_t c = 0; c < keys.size(); ++c) {
            std::uint64_t k = keys[c];
            std::int64_t ix = std::int64_t(k % std::uint64_t(dims[0]));
            std::uint64_t r = k / std::uint64_t(dims[0]);
            std::int64_t iy = std::int64_t(r % std::uint64_t(dims[1]));
            std::int64_t iz = std::int64_t(r / std::uint64_t(dims[1]));
            if (ix >= lo[0] && ix <= hi[0] && iy >= lo[1] && iy <= hi[1] && iz >= lo[2] &&
                iz <= hi[2] && !f(start[c], start[c + 1]))
                return;
        }
        return;
    }
    const std::uint64_t* kb = keys.data();
    const std::uint64_t* ke = kb + keys.size();
    for (std::int64_t iz = lo[2]; iz <= hi[2]; ++iz)
        for (std::int64_t iy = lo[1]; iy <= hi[1]; ++iy) {
            std::uint64_t k0 = key(lo[0], iy, iz), k1 = key(hi[0], iy, iz);
            const std::uint64_t* it = std::lower_bound(kb, ke, k0);
            const std::uint64_t* jt = it;
            while (jt != ke && *jt <= k1) ++jt;
            if (jt != it && !f(start[std::size_t(it - kb)], start[std::size_t(jt - kb)])) return;
        }
}

struct ImplicitLeaf {
    ImplicitShape shape;
    std::uint32_t frame = 0;
};

struct Tape {
    std::vector<Clause> clauses;
    std::vector<PrimGroup> prims;
    std::vector<InstGroup> instGroups;
    std::vector<ImplicitLeaf> implicits;
    /// Shared: specialised tapes that keep a particle set do not copy it.
    std::vector<std::shared_ptr<const ParticleGroup>> particles;
    std::vector<Frame> frames;     ///< frame 0 is the identity
    std::vector<Real> constants;
    std::uint32_t registers = 0;
    std::uint32_t result = 0;      ///< register holding the tape's value
    AABB support;                  ///< zero support in tape coordinates
};

struct ProgramData {
    FieldParams params;
    /// Tape 0 is the root. Sub-program tapes are shared (not copied) by specialised programs.
    std::vector<std::shared_ptr<const Tape>> tapes;
    std::shared_ptr<const std::vector<Instance>> instances;
    AABB bounds, support, extent;
    Real scale = 1;
    Real lipschitz = kInfinity;
    /// The compiled tree, kept where a ray path may trace it by exact CSG (the root is an
    /// implicit shape or a max, min, difference or transform over a tree holding one); empty
    /// otherwise and in specialised programs.
    Tree tree;
};

/// Compiles particle set @p set in frame @p frame (particle_group.cpp).
/// @p v with 17 significant digits (the builders' messages).
std::string formatReal17(Real v);

/// With @p order, also the grid's order (sorted slot -> particle index).
std::shared_ptr<const ParticleGroup> makeParticleGroup(const ParticleSet& set, std::uint32_t frame,
                                                       const FieldParams& params,
                                                       std::vector<std::uint32_t>* order = nullptr);
/// rho_j = sum_k K(|x_j - x_k| / R_k) for the particles of @p unit (strengths ignored), in
/// its order (the SPH weights' densities).
std::vector<Real> sphDensities(const ParticleSet& unit);

/// Builds the runs and, for groups of more than @p bvhAbove members, the BVH of a group whose
/// members are filled in.
void finishGroup(PrimGroup& g, int leafSize, std::size_t bvhAbove);

// ---------------------------------------------------------------------------------------------

}  // namespace blobtree::detail
