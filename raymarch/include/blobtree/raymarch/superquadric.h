#pragma once
/// @file superquadric.h
/// Ray tests for the superellipsoid (Barr, "Superquadrics and Angle-Preserving
/// Transformations", IEEE CG&A 1(1), 1981), the supertoroid (axis z) and the ratioquadric
/// (Blanc & Schlick, "Ratioquadrics: an Alternative Model for Superquadrics", The Visual
/// Computer 12(8), 1996), with the functions of implicit.h (F < 0 inside).
///
/// Method.
/// 1. Clip the ray to the shape's bounding box and move the origin to the box entry. F >= 0 on
///    the box's boundary, so where F is negative at the computed entry (exit) point, that
///    point was rounded into the solid: the ray crosses the surface there, within the
///    rounding, and the entry (exit) is a crossing.
/// 2. Split the chord at the symmetry planes x = 0, y = 0, z = 0 and, for the superellipsoid
///    and the supertoroid, x = y and x = -y (as POV-Ray does). On each piece every coordinate
///    keeps its sign, so |x|, |y|, |z| are linear and monotone along the ray, and every term of
///    F is a monotone function of them.
/// 3. Bracket by adaptive subdivision with proven bounds instead of a fixed sampling density:
///    on a cell [a, b], the ranges of |x|, |y|, |z| come from the two end points, and
///    monotonicity gives enclosures of F and of dF/dt (for the superellipsoid and the
///    supertoroid, dF/dt is written with the ratios |x| / N and |y| / N, N the superellipse
///    norm of (x, y), whose ranges also come from the end points: the ratio |y| / |x| is
///    monotone on a piece). A cell is discarded when F's enclosure excludes 0, when dF/dt's
///    enclosure excludes 0 and F(a), F(b) have the same sign, or when the mean-value form
///    F(m) + dF/dt [a - m, b - m] (m the midpoint) excludes 0; a sign change on a cell where F
///    is proven monotone is exactly one root. Otherwise the cell is halved. The mean-value form
///    is what keeps a near-tangency cheap: its width shrinks like the square of the cell near
///    a critical point of F, so each level keeps only a few cells around the critical point,
///    also where the ray grazes a nearly flat part of the surface and F changes slowly over a
///    long stretch. This is the local-extremum search, and it finds the interior of a ray that
///    enters the solid between two samples however close they are. Cells stop splitting at
///    width 16 u diag / |d| (diag the box diagonal): a ray that still cannot be decided passes
///    within about that distance of a tangency, below the grazing margin 2^8 u (|o| + scale)
///    of the tests. A budget of 4096 cells per chord bounds the work where F stays within
///    rounding of 0 along a long stretch (a ray running along a nearly flat face, within
///    rounding of it); past it cells are treated as narrow. Rays that stay outside the
///    grazing margin need far fewer cells (at most about 10^3 in the tests).
/// 4. Refine each bracket with safeguarded Newton–bisection (refineRoot) to float64
///    accuracy (until the bracket holds adjacent doubles or a Newton step vanishes).
///
/// The superellipsoid with e1, e2 <= 2 (the rounded boxes, ellipsoids and octahedra) has a
/// convex F (N = (|x|^a2 + |y|^a2)^(1/a2) is a norm for a2 = 2/e2 >= 1, and N^a1, |z|^a1 are
/// convex for a1 = 2/e1 >= 1), so along a ray the solid is one interval. Steps 2 and 3 are then
/// replaced by the tangents at the chord's ends: their meeting point either proves the ray
/// misses (the lower bound they give is positive beyond rounding) or is tried as a point inside;
/// otherwise it replaces one end and the tangents are drawn again (Kelley's cutting planes in
/// one dimension), down to the same grazing width. Each crossing is refined by Newton's method
/// from the end outside the solid, which for a convex F approaches the root monotonically.
/// Exponents that are multiples of 1/4 (those of e = 2, 1, 0.5, 0.4, 0.25, 1.6, 0.8, ...) are
/// evaluated by multiplications and square roots where that stays within 8 u, others up to 16
/// by exp2(e log2 x) (within about 3 u of 1 where x <= 1), larger ones by pow.
///
/// The superellipsoid with e1 >= e2 >= 2 (the stars) has an F that is concave wherever x, y, z
/// keep their signs (S = |x|^a2 + |y|^a2 is concave for a2 <= 1, S^beta for beta = e2 / e1
/// <= 1, |z|^a1 for a1 <= 1). The chord is then cut at x = 0, y = 0, z = 0 only, and on each
/// piece the tangents at its ends bound F from above (the convex path mirrored: one crossing
/// for a sign change, else either a proof the piece is inside or a point outside with one
/// crossing on each side), without the general engine's enclosures.

#include <blobtree/raymarch/ray.h>
#include <blobtree/raymarch/ray_intervals.h>
#include <blobtree/raymarch/shape_intervals.h>
#include <blobtree/raymarch/small_vector.h>

namespace blobtree {

/// Crossing parameters of a ray, ascending.
using RayCrossings = SmallVector<Real, 8>;

/// F = (|x|^(2/e2) + |y|^(2/e2))^(e2/e1) + |z|^(2/e1) - 1, box [-1, 1]^3.
bool intersectSuperellipsoid(const Ray& ray, Real e1, Real e2, Real tMin, Real tMax, ShapeHit& hit);
void superellipsoidCrossings(const Ray& ray, Real e1, Real e2, Real tMin, Real tMax,
                             RayCrossings& out);
void superellipsoidIntervals(const Ray& ray, Real e1, Real e2, Real tMin, Real tMax,
                             RayIntervals& out);
/// The first end of the intervals of superellipsoidIntervals(ray, e1, e2, tMin, tMax) that
/// @p windows accepts (shape_intervals.h), the same value, for a convex F (e1, e2 <= 2); where an
/// interval's start is accepted, its end is not refined. @return 1 with @p t and @p entering
/// (the end starts the interval), 0 if no end is accepted, -1 where F is not convex or its
/// values are not finite on the chord: superellipsoidIntervals answers then.
/// True if F is convex (e1, e2 <= 2), where superellipsoidFirstEnd applies.
bool superellipsoidIsConvex(Real e1, Real e2);
int superellipsoidFirstEnd(const Ray& ray, Real e1, Real e2, Real tMin, Real tMax,
                           const EndWindows& windows, Real& t, bool& entering);
/// F and grad F at @p p by the ray tests' own arithmetic (their exponents by multiplications
/// where possible; see above), a few times cheaper than ImplicitShape::valueAndGradient.
/// @return false where that is not a finite, nonzero gradient (on an axis with a2 or a1 < 1,
/// or where a power under- or overflows): ImplicitShape::valueAndGradient handles those.
bool superellipsoidValueAndGradient(const Vec3& p, Real e1, Real e2, Real& f, Vec3& g);

/// F = (|s - R| / r)^(2/e1) + (|z| / r)^(2/e1) - 1, s = (|x|^(2/e2) + |y|^(2/e2))^(e2/2),
/// box [-(R + r), R + r]^2 x [-r, r].
bool intersectSupertoroid(const Ray& ray, Real major, Real minor, Real e1, Real e2, Real tMin,
                          Real tMax, ShapeHit& hit);
void supertoroidCrossings(const Ray& ray, Real major, Real minor, Real e1, Real e2, Real tMin,
                          Real tMax, RayCrossings& out);
void supertoroidIntervals(const Ray& ray, Real major, Real minor, Real e1, Real e2, Real tMin,
                          Real tMax, RayIntervals& out);

/// F = g_p(x^2) + g_q(y^2) + g_r(z^2) - 1, g_p(u) = u / (p + (1 - p) u), p, q, r in (0, 1];
/// box [-1, 1]^3 (g_p(u) < 1 iff u < 1).
bool intersectRatioquadric(const Ray& ray, const Vec3& exponents, Real tMin, Real tMax,
                           ShapeHit& hit);
void ratioquadricCrossings(const Ray& ray, const Vec3& exponents, Real tMin, Real tMax,
                           RayCrossings& out);
void ratioquadricIntervals(const Ray& ray, const Vec3& exponents, Real tMin, Real tMax,
                           RayIntervals& out);

}  // namespace blobtree
