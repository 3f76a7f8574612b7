#pragma once
/// @file polynomial_surface.h
/// Ray tests for algebraic surfaces F = sum c x^i y^j z^k of any degree. The ray is
/// substituted into F to give a univariate polynomial q(s), built exactly (up to the
/// rounding of each product) by expanding (o_x + s d_x)^i with binomial coefficients; its
/// real roots come from Laguerre's method or a Sturm sequence (polynomial.h).
///
/// Conditioning: the origin is first moved along the ray to its closest point to the
/// coordinate origin and the direction normalised, so the coefficients are built from the
/// smallest possible |o| (the monomials' rounding scale); t = tShift + s / |d|. Leading
/// coefficients below their own rounding estimate (the exact value is 0 when d lies in the
/// zero set of F's top-degree part) are dropped, so they do not create roots near infinity.

#include <blobtree/fields/implicit.h>
#include <blobtree/raymarch/ray.h>
#include <blobtree/raymarch/ray_intervals.h>

#include <vector>

namespace blobtree {

enum class PolynomialRootMethod {
    Laguerre,  ///< all roots by Laguerre (double), then filtered to the range
    Sturm      ///< Sturm isolation (__float128 sequence) restricted to the range
};

/// The default: Laguerre. Both had no miss or false hit in the tests; Laguerre was 3-4 times
/// faster (1.6 us a ray on the tanglecube, 3.2 us on a sextic, against 7 and 11 us).
constexpr PolynomialRootMethod kDefaultPolynomialRootMethod = PolynomialRootMethod::Laguerre;

/// q(s) = F(o' + s d') with d' = d / |d|; t = tShift + s tScale.
struct RayPolynomial {
    std::vector<Real> c;  ///< coefficients, lowest degree first
    Vec3 o = Vec3::Zero(), d = Vec3::Zero();
    Real tShift = 0, tScale = 1;
    int degree() const { return static_cast<int>(c.size()) - 1; }
};

/// Builds q; an empty coefficient list if the direction is zero or not finite.
RayPolynomial rayPolynomial(const Ray& ray, const std::vector<PolynomialTerm>& terms);

/// Crossings with tMin <= t <= tMax, ascending (Laguerre reports double roots twice).
std::vector<Real> polynomialCrossings(const Ray& ray, const std::vector<PolynomialTerm>& terms,
                                      Real tMin, Real tMax,
                                      PolynomialRootMethod method = kDefaultPolynomialRootMethod);

/// First hit with tMin < t < tMax.
bool intersectPolynomialSurface(const Ray& ray, const std::vector<PolynomialTerm>& terms, Real tMin,
                                Real tMax, ShapeHit& hit,
                                PolynomialRootMethod method = kDefaultPolynomialRootMethod);

/// Intervals of [tMin, tMax] where F < 0.
void polynomialIntervals(const Ray& ray, const std::vector<PolynomialTerm>& terms, Real tMin,
                         Real tMax, RayIntervals& out,
                         PolynomialRootMethod method = kDefaultPolynomialRootMethod);

}  // namespace blobtree
