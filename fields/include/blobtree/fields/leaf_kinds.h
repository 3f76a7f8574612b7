#pragma once
/// @file leaf_kinds.h
/// The one list of the BlobTree's leaf kinds: the skeletons of skeletal primitives and the
/// analytic implicit shapes. Everything that has one entry per kind is generated from these
/// lists or checked against them at compile time: the SkeletonType and ShapeType enums, the
/// scene names, the Skeleton variant (skeletons.h), the per-kind tables of compiled primitive
/// groups and the dispatch over them (tree/), the scene reader's and writer's kind names
/// (scene/). The exact ray path's eligibility is an allow-list of its own (tree/ray_spans.h),
/// so a kind that is not on it takes the generic, bracketed path.
///
/// Adding a kind: a row here, the kind's struct (or ShapeType case) in its fields file with
/// its distance or F, bounds, ranges, parameters() and validate(), and its tests; see
/// docs/ARCHITECTURE.md, "How to add a leaf kind".

#include <cstddef>
#include <cstdint>
#include <string_view>

/// X(Enumerator, struct, "scene name") for every skeleton, in SkeletonType order.
#define BLOBTREE_SKELETON_KINDS(X)            \
    X(Point, PointSkeleton, "point")          \
    X(Segment, SegmentSkeleton, "segment")    \
    X(Triangle, TriangleSkeleton, "triangle") \
    X(Polygon, PolygonSkeleton, "polygon")    \
    X(Circle, CircleSkeleton, "circle")       \
    X(Box, BoxSkeleton, "box")

/// X(Enumerator, "scene name") for every implicit shape, in ShapeType order.
#define BLOBTREE_SHAPE_KINDS(X)          \
    X(Sphere, "sphere")                  \
    X(Cube, "cube")                      \
    X(Torus, "torus")                    \
    X(Cylinder, "cylinder")              \
    X(Paraboloid, "paraboloid")          \
    X(Hyperboloid, "hyperboloid")        \
    X(Quadric, "quadric")                \
    X(Superellipsoid, "superellipsoid")  \
    X(Supertoroid, "supertoroid")        \
    X(Ratioquadric, "ratioquadric")      \
    X(Polynomial, "polynomial")

namespace blobtree {

#define BLOBTREE_KIND_ENUMERATOR_(E, ...) E,
#define BLOBTREE_KIND_COUNT_(...) +1
#define BLOBTREE_SKELETON_NAME_(E, S, N) N,
#define BLOBTREE_SHAPE_NAME_(E, N) N,

enum class SkeletonType : std::uint8_t { BLOBTREE_SKELETON_KINDS(BLOBTREE_KIND_ENUMERATOR_) };
enum class ShapeType : std::uint8_t { BLOBTREE_SHAPE_KINDS(BLOBTREE_KIND_ENUMERATOR_) };

constexpr std::size_t kSkeletonTypeCount = 0 BLOBTREE_SKELETON_KINDS(BLOBTREE_KIND_COUNT_);
constexpr std::size_t kShapeTypeCount = 0 BLOBTREE_SHAPE_KINDS(BLOBTREE_KIND_COUNT_);

namespace detail {
constexpr const char* kSkeletonNames[] = {BLOBTREE_SKELETON_KINDS(BLOBTREE_SKELETON_NAME_)};
constexpr const char* kShapeNames[] = {BLOBTREE_SHAPE_KINDS(BLOBTREE_SHAPE_NAME_)};
static_assert(sizeof(kSkeletonNames) / sizeof(kSkeletonNames[0]) == kSkeletonTypeCount);
static_assert(sizeof(kShapeNames) / sizeof(kShapeNames[0]) == kShapeTypeCount);
}  // namespace detail

#undef BLOBTREE_KIND_COUNT_
#undef BLOBTREE_SKELETON_NAME_
#undef BLOBTREE_SHAPE_NAME_

/// Scene name of a skeleton type ("point", "segment", "triangle", "polygon", "circle", "box").
constexpr const char* skeletonName(SkeletonType t) {
    return static_cast<std::size_t>(t) < kSkeletonTypeCount
               ? detail::kSkeletonNames[static_cast<std::size_t>(t)]
               : "unknown";
}

/// Scene name of an implicit shape type ("sphere", "cube", ...).
constexpr const char* shapeName(ShapeType t) {
    return static_cast<std::size_t>(t) < kShapeTypeCount
               ? detail::kShapeNames[static_cast<std::size_t>(t)]
               : "unknown";
}

namespace detail {
/// The index of @p name in @p names[0..count); false if it is not there.
template <typename Kind>
bool kindFromName(std::string_view name, const char* const* names, std::size_t count, Kind& k) {
    for (std::size_t i = 0; i < count; ++i)
        if (name == names[i]) {
            k = static_cast<Kind>(i);
            return true;
        }
    return false;
}
}  // namespace detail

/// The skeleton type with scene name @p name; false if there is none.
inline bool skeletonTypeFromName(std::string_view name, SkeletonType& t) {
    return detail::kindFromName(name, detail::kSkeletonNames, kSkeletonTypeCount, t);
}

/// The implicit shape type with scene name @p name; false if there is none.
inline bool shapeTypeFromName(std::string_view name, ShapeType& t) {
    return detail::kindFromName(name, detail::kShapeNames, kShapeTypeCount, t);
}

/// A type as a value, for dispatch over kinds: f(KindTag<S>{}) is called with the kind's type.
template <typename T>
struct KindTag {
    using type = T;
};

}  // namespace blobtree
