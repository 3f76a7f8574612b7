#pragma once
/// @file ray.h
/// Rays and the result of an exact ray–shape test.
///
/// Conventions of every ray test in this module:
/// - t is in units of the direction as given: the point is o + t d, and d need not be unit
///   length (it must be finite and non-zero to hit anything).
/// - A first-hit query reports the smallest root t with tMin < t < tMax (open interval).
/// - Interval (CSG) queries work on the closed interval [tMin, tMax].

#include <blobtree/fields/math.h>

namespace blobtree {

/// The ray o + t d.
struct Ray {
    Vec3 o = Vec3::Zero();
    Vec3 d = Vec3(0, 0, 1);

    Ray() = default;
    Ray(const Vec3& origin, const Vec3& direction) : o(origin), d(direction) {}

    Vec3 at(Real t) const { return o + t * d; }
};

/// A hit on an analytic surface.
struct ShapeHit {
    Real t = kInfinity;          ///< ray parameter, units of the direction as given
    Vec3 p = Vec3::Zero();       ///< hit point (re-projected onto the surface where cheap)
    Vec3 pError = Vec3::Zero();  ///< conservative per-component bound on the error of p
};

}  // namespace blobtree
