#pragma once
/// @file sphere.h
/// Ray–sphere tests: the geometric test with early outs (Haines, "Essential Ray Tracing
/// Algorithms", in Glassner (ed.), An Introduction to Ray Tracing, 1989) and the algebraic
/// test with the stable quadratic and pbrt-v4's discriminant (Pharr, Jakob & Humphreys,
/// PBR 4th ed., 6.2; Haines et al., Ray Tracing Gems ch. 7, 2019).
///
/// Both compute f = o - c - (b / 2a) d, the vector from the centre to the ray's closest point,
/// and the discriminant as 4a (r + |f|)(r - |f|): forming b^2 - 4ac directly loses about
/// 7 digits at distance 1e7. The hit point is re-projected onto the sphere,
/// p = c + r (p - c) / |p - c|, and bounded by gamma(5) |p - c| per component (pbrt).

#include <blobtree/raymarch/ray.h>

namespace blobtree {

/// Both parameters where the line o + t d meets the sphere (unrestricted t), t0 <= t1.
/// Uses the algebraic form. @return false if the line misses the sphere.
bool sphereCrossings(const Ray& ray, const Vec3& center, Real radius, Real& t0, Real& t1);

/// Geometric test: early out if the origin is outside and the ray points away, or if the
/// closest approach lies beyond the radius; then t = tca -+ thc. The near root is the
/// difference tca - thc, which loses relative (not absolute) accuracy when the origin is
/// just outside the surface.
bool intersectSphereGeometric(const Ray& ray, const Vec3& center, Real radius, Real tMin, Real tMax,
                              ShapeHit& hit);

/// Algebraic test: a t^2 + b t + c with the stable roots q / a and c / q,
/// q = -(b + sgn(b) sqrt(disc)) / 2.
bool intersectSphereAlgebraic(const Ray& ray, const Vec3& center, Real radius, Real tMin, Real tMax,
                              ShapeHit& hit);

/// The default sphere test (algebraic).
inline bool intersectSphere(const Ray& ray, const Vec3& center, Real radius, Real tMin, Real tMax,
                            ShapeHit& hit) {
    return intersectSphereAlgebraic(ray, center, radius, tMin, tMax, hit);
}

}  // namespace blobtree
