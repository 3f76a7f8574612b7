#pragma once
// Internal layout of a compiled Program (not installed).

#include <blobtree/fields/bvh.h>
#include <blobtree/tree/program.h>

#include "opcodes.h"

#include <cstdint>
#include <memory>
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

struct ImplicitLeaf {
    ImplicitShape shape;
    std::uint32_t frame = 0;
};

struct Tape {
    std::vector<Clause> clauses;
    std::vector<PrimGroup> prims;
    std::vector<InstGroup> instGroups;
    std::vector<ImplicitLeaf> implicits;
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

/// Builds the runs and, for groups of more than @p bvhAbove members, the BVH of a group whose
/// members are filled in.
void finishGroup(PrimGroup& g, int leafSize, std::size_t bvhAbove);

// ---------------------------------------------------------------------------------------------

}  // namespace blobtree::detail
