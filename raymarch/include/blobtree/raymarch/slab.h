#pragma once
/// @file slab.h
/// Ray–box slab test (Kay & Kajiya 1986) in the robust form of Williams, Barrus, Morley &
/// Shirley, "An Efficient and Robust Ray-Box Intersection Algorithm", JGT 10(1), 2005:
/// the near and far planes of each slab are chosen by the sign bit of the precomputed inverse
/// direction, so -0 is handled like a negative direction.
///
/// Conventions (the box is closed):
/// - A direction component of +0 or -0, or one below 2^-1023 in magnitude (whose inverse
///   would overflow), makes the ray parallel to that slab's planes: the slab is then
///   (-inf, +inf) if the origin lies in the closed slab (a ray inside the plane of a face
///   counts as inside), empty otherwise. This is decided by comparing the origin with the
///   planes, not through (b - o) * inv, which would be 0 * inf = NaN on a plane.
/// - tFar is multiplied by 1 + 2 gamma(3) (Ize, "Robust BVH Ray Traversal", JCGT 2(2),
///   2013), or by 1 - 2 gamma(3) if it is negative, so that rounding can only enlarge the
///   reported interval.
/// - A ray with a NaN or infinite component in its origin or direction, a NaN box or NaN
///   tMin/tMax never hits. (An infinite direction component has inverse 0 and would give the
///   meaningless slab [0, 0] whether or not the origin is inside it.)
/// - Result: the overlap [t0, t1] of the ray's box interval with the closed [tMin, tMax]; an
///   overlap that would start beyond the largest double (t0 = +inf, or t1 = -inf) is a miss.
/// - An origin on the boundary is inside the (closed) box: moving inward it hits with
///   t0 = tMin; moving outward it gives the one-point overlap [tMin, tMin] when tMin = 0.

#include <blobtree/fields/aabb.h>
#include <blobtree/raymarch/ray.h>

#include <cmath>
#include <limits>

namespace blobtree {

/// Per-ray data for repeated slab tests: inverse direction and the sign bit of each
/// component.
struct RaySlabData {
    Vec3 invDir = Vec3::Zero();
    int dirIsNeg[3] = {0, 0, 0};
    unsigned parallel = 0;  ///< bit i: the ray runs parallel to slab i's planes (see above)
    bool valid = false;     ///< false if the ray has a NaN or infinite component

    RaySlabData() = default;
    explicit RaySlabData(const Ray& ray) {
        valid = allFinite(ray.o) && allFinite(ray.d);
        if (!valid) return;
        for (int i = 0; i < 3; ++i) {
            const bool par = std::fabs(ray.d[i]) < std::numeric_limits<Real>::min() / 2;
            invDir[i] = par ? std::copysign(kInfinity, ray.d[i]) : 1 / ray.d[i];
            dirIsNeg[i] = std::signbit(ray.d[i]) ? 1 : 0;
            parallel |= unsigned(par) << i;
        }
    }
};

/// Slab test with precomputed inverse direction. On a hit, [t0, t1] is the part of
/// [tMin, tMax] inside the closed box (t1 conservatively enlarged).
inline bool intersectAABB(const Ray& ray, const RaySlabData& pre, const AABB& box, Real tMin,
                          Real tMax, Real& t0, Real& t1) {
    if (!pre.valid || !(tMin <= tMax)) return false;
    Real lo = tMin, hi = tMax;
    for (int i = 0; i < 3; ++i) {
        if (pre.parallel != 0 && (pre.parallel >> i & 1u) != 0) {
            if (!(ray.o[i] >= box.lo[i] && ray.o[i] <= box.hi[i])) return false;
            continue;
        }
        // Compute the slab's near and far plane distances
        const bool neg = pre.dirIsNeg[i] != 0;
        Real tNear = ((neg ? box.hi[i] : box.lo[i]) - ray.o[i]) * pre.invDir[i];
        Real tFar = ((neg ? box.lo[i] : box.hi[i]) - ray.o[i]) * pre.invDir[i];
        // Make tFar conservative (Ize 2013); for negative tFar (tMin < 0) shrink its magnitude
        tFar *= tFar > 0 ? 1 + 2 * gamma(3) : 1 - 2 * gamma(3);
        // Intersect with the running interval (a NaN slab, from a NaN box, leaves it unchanged)
        lo = tNear > lo ? tNear : lo;
        hi = tFar < hi ? tFar : hi;
        if (lo > hi) return false;
    }
    // An overlap starting at +inf or ending at -inf (beyond the double range) is a miss
    if (!(lo < kInfinity) || !(hi > -kInfinity)) return false;
    // A NaN box coordinate gives NaN slabs, which are ignored above: reject it here
    for (int i = 0; i < 3; ++i)
        if (std::isnan(box.lo[i]) || std::isnan(box.hi[i])) return false;
    t0 = lo;
    t1 = hi;
    return true;
}

/// Slab test for a single box (computes the inverse direction itself).
/// @p b (a box holding a solid) widened by 1e-7 of its size and of its distance from the
/// origin, so that no crossing of the solid's surface lies on it (the slab test's rounding is
/// far below that): rays clipped to it start and end off the surface. Other boxes unchanged.
inline AABB widenedClip(const AABB& b) {
    if (!b.isFinite()) return b;
    Real m = 1e-7 * (b.diagonal() + b.lo.cwiseAbs().cwiseMax(b.hi.cwiseAbs()).maxCoeff()) +
             std::numeric_limits<Real>::min();
    return b.inflated(m);
}

inline bool intersectAABB(const Ray& ray, const AABB& box, Real tMin, Real tMax, Real& t0,
                          Real& t1) {
    return intersectAABB(ray, RaySlabData(ray), box, tMin, tMax, t0, t1);
}

}  // namespace blobtree
