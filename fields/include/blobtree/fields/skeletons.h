#pragma once
/// @file skeletons.h
/// Skeletons of the skeletal primitives: distance, closest point, bounds and distance ranges.
/// Every skeleton provides
///   Real distanceSquared(const Vec3& p, Vec3& closest) const; // |p - q|^2, q the closest point
///   Real distance(const Vec3& p) const;
///   Vec3 closestPoint(const Vec3& p) const;
///   Vec3 distanceGradient(const Vec3& p) const;  // (p - q) / |p - q|, zero on the skeleton
///   AABB bounds() const;                         // of the skeleton itself
///   Interval distanceRange(const AABB& box) const; // [min, max] of the distance over the box,
///                                                  // conservative (contains the true range)

#include <blobtree/fields/aabb.h>
#include <blobtree/fields/interval.h>
#include <blobtree/fields/math.h>

#include <vector>

namespace blobtree {

enum class SkeletonType : std::uint8_t { Point, Segment, Triangle, Polygon, Circle, Box };

const char* skeletonName(SkeletonType t);

namespace detail {
/// Conservative distance range over a box for a 1-Lipschitz distance function @p dist:
/// [d(c) - h, d(c) + h] with c the box centre and h its half diagonal.
template <typename S>
Interval lipschitzDistanceRange(const S& s, const AABB& box) {
    Vec3 c = box.center();
    Real h = 0.5 * box.diagonal() * (1 + gamma(4));
    Real dc = s.distance(c);
    return Interval(std::max(Real(0), nextDown(dc - h)), nextUp(dc + h));
}
/// For convex skeletons: the distance is convex, so its maximum over a box is at a corner.
template <typename S>
Real maxDistanceAtCorners(const S& s, const AABB& box) {
    Real m = 0;
    for (int i = 0; i < 8; ++i) m = std::max(m, s.distance(box.corner(i)));
    return nextUp(m * (1 + gamma(8)));
}
}  // namespace detail

struct PointSkeleton {
    Vec3 center;

    Real distanceSquared(const Vec3& p, Vec3& closest) const {
        closest = center;
        return (p - center).squaredNorm();
    }
    Real distance(const Vec3& p) const { return (p - center).norm(); }
    Vec3 closestPoint(const Vec3&) const { return center; }
    Vec3 distanceGradient(const Vec3& p) const;
    AABB bounds() const { return AABB(center, center); }
    Interval distanceRange(const AABB& box) const;
};

struct SegmentSkeleton {
    Vec3 a, b;

    Real distanceSquared(const Vec3& p, Vec3& closest) const;
    Real distance(const Vec3& p) const;
    Vec3 closestPoint(const Vec3& p) const;
    Vec3 distanceGradient(const Vec3& p) const;
    AABB bounds() const;
    Interval distanceRange(const AABB& box) const;
};

struct TriangleSkeleton {
    Vec3 a, b, c;

    Real distanceSquared(const Vec3& p, Vec3& closest) const;
    Real distance(const Vec3& p) const;
    Vec3 closestPoint(const Vec3& p) const;
    Vec3 distanceGradient(const Vec3& p) const;
    AABB bounds() const;
    Interval distanceRange(const AABB& box) const;
};

/// A filled, simple, planar polygon (n >= 3 vertices, not necessarily convex).
struct PolygonSkeleton {
    std::vector<Vec3> vertices;
    Vec3 normal = Vec3::UnitZ();  ///< unit normal of the polygon's plane (set by make())
    Vec3 u = Vec3::UnitX(), v = Vec3::UnitY();  ///< orthonormal in-plane basis (set by make())
    bool convex = false;

    /// Builds the plane frame from the vertices (Newell's normal). The caller validates first.
    static PolygonSkeleton make(std::vector<Vec3> vertices);

    Real distanceSquared(const Vec3& p, Vec3& closest) const;
    Real distance(const Vec3& p) const;
    Vec3 closestPoint(const Vec3& p) const;
    Vec3 distanceGradient(const Vec3& p) const;
    AABB bounds() const;
    Interval distanceRange(const AABB& box) const;
};

/// The circle curve of radius @c radius about @c center in the plane normal to @c normal.
struct CircleSkeleton {
    Vec3 center;
    Vec3 normal = Vec3::UnitZ();  ///< unit
    Real radius = 1;

    Real distanceSquared(const Vec3& p, Vec3& closest) const;
    Real distance(const Vec3& p) const;
    Vec3 closestPoint(const Vec3& p) const;
    Vec3 distanceGradient(const Vec3& p) const;
    AABB bounds() const;
    Interval distanceRange(const AABB& box) const;
};

/// The solid box [lo, hi] (distance 0 inside).
struct BoxSkeleton {
    Vec3 lo, hi;

    Real distanceSquared(const Vec3& p, Vec3& closest) const {
        closest = p.cwiseMax(lo).cwiseMin(hi);
        return (p - closest).squaredNorm();
    }
    Real distance(const Vec3& p) const;
    Vec3 closestPoint(const Vec3& p) const { return p.cwiseMax(lo).cwiseMin(hi); }
    Vec3 distanceGradient(const Vec3& p) const;
    AABB bounds() const { return AABB(lo, hi); }
    Interval distanceRange(const AABB& box) const;
};

}  // namespace blobtree
