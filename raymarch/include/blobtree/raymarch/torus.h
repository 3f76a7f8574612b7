#pragma once
/// @file torus.h
/// Ray–torus test (axis z, major radius R, minor radius r): the quartic
/// (|p|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2) = F(p) ((R + rho)^2 + z^2 - r^2), rho = |p_xy|,
/// whose second factor is positive when R > r; for a spindle torus (r >= R) the roots with
/// |p|^2 + R^2 - r^2 < 0 belong to that factor and are discarded.
///
/// Conditioning (as POV-Ray's torus does): if the origin lies outside the bounding sphere of
/// radius (R + r)(1 + 2^-12), it is first moved along the ray to that sphere, and the direction
/// is normalised, so that the quartic is built from numbers of the torus's own size. The
/// quartic variable s is then a distance: t = tShift + s / |d|. Without the shift, 39% of
/// rays from distance 1e4 missed (/work/shared/research/reliability.md 1.5).
///
/// Every root of the quartic is then polished by two Newton steps on F itself and kept only
/// if F vanishes there within its own rounding or changes sign across it: the quartic's
/// rounding scale is (R + r)^4 where F's is (R + r)^2, so near-tangent double roots that the
/// quartic cannot tell apart from a tangency (near the axis of a spindle torus, or for thin
/// tori) are decided by F.

#include <blobtree/raymarch/ray.h>
#include <blobtree/raymarch/ray_intervals.h>

namespace blobtree {

/// Quartic solvers for the torus.
enum class QuarticMethod {
    ClosedForm,  ///< Ferrari + Newton polishing (solveQuartic)
    Sturm,       ///< Sturm isolation (long double) on the chord + Newton–bisection
    Laguerre     ///< Laguerre with deflation + polishing (realRootsLaguerre)
};

/// The default: the closed form. On 6e5 random and adversarial (tangent, thin, spindle) rays
/// against a __float128 reference it had no miss, false hit or wrong crossing count outside
/// the grazing margin, like Laguerre; Sturm (long double sequence) missed one crossing of a
/// thin torus just outside the margin. It is also the fastest (bench_raytests).
constexpr QuarticMethod kDefaultQuarticMethod = QuarticMethod::ClosedForm;

/// The quartic of a ray in the torus's frame after the origin shift.
struct TorusQuartic {
    Real c[5] = {0, 0, 0, 0, 0};  ///< Q(s) = sum c[i] s^i
    Vec3 o = Vec3::Zero();        ///< shifted origin
    Vec3 d = Vec3::Zero();        ///< unit direction
    Real tShift = 0;              ///< t of the shifted origin
    Real tScale = 1;              ///< 1 / |d|: t = tShift + s tScale
    Real sLo = 0, sHi = 0;        ///< chord of the bounding sphere, in s
};

/// Builds the quartic. @return false if the ray misses the bounding sphere, or its part in the
/// slab |z| <= minor stays inside the hole (rho < major - minor) or outside the outer
/// cylinder (rho > major + minor), with a relative margin of 1e-9 (no crossings then).
bool torusQuartic(const Ray& ray, Real major, Real minor, TorusQuartic& tq);

/// All crossings (unrestricted t, ascending; tangent double roots may appear twice).
/// @param t room for 4 values. @return the number of crossings.
int torusCrossings(const Ray& ray, Real major, Real minor, Real t[4],
                   QuarticMethod method = kDefaultQuarticMethod);

/// First hit with tMin < t < tMax.
bool intersectTorus(const Ray& ray, Real major, Real minor, Real tMin, Real tMax, ShapeHit& hit,
                    QuarticMethod method = kDefaultQuarticMethod);

/// Intervals of [tMin, tMax] inside the torus (F < 0).
void torusIntervals(const Ray& ray, Real major, Real minor, Real tMin, Real tMax, RayIntervals& out,
                    QuarticMethod method = kDefaultQuarticMethod);

}  // namespace blobtree
