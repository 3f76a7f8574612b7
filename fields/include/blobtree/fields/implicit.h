#pragma once
/// @file implicit.h
/// The analytic implicit surfaces of classic ray tracing, as functions F with F < 0 inside.
/// A leaf of the tree built from a shape has the field iso - F(p).

#include <blobtree/fields/aabb.h>
#include <blobtree/fields/interval.h>
#include <blobtree/fields/leaf_kinds.h>
#include <blobtree/fields/math.h>

#include <array>
#include <cstdint>
#include <vector>

namespace blobtree {


/// One term c x^i y^j z^k of a polynomial.
struct PolynomialTerm {
    Real c = 0;
    int i = 0, j = 0, k = 0;
};

/// An implicit shape. Which fields are used depends on @c type:
///   Sphere: center, radius                    F = |p - c|^2 - r^2
///   Cube: lo, hi                              F = max_i (|p_i - c_i| - h_i)
///   Torus: major, minor (axis z)              F = (major - sqrt(x^2 + y^2))^2 + z^2 - minor^2
///   Cylinder: radius (axis z)                 F = x^2 + y^2 - r^2
///   Paraboloid                                F = x^2 + y^2 - z
///   Hyperboloid (one sheet)                   F = x^2 + y^2 - z^2 - 1
///   Quadric: coefficients A..J                F = Ax^2+By^2+Cz^2+Dxy+Exz+Fyz+Gx+Hy+Iz+J
///   Superellipsoid: exponents[0..1] = e1, e2  F = (|x|^(2/e2)+|y|^(2/e2))^(e2/e1)+|z|^(2/e1)-1
///   Supertoroid: major, minor, exponents e1, e2
///                F = (|s - major|/minor)^(2/e1) + (|z|/minor)^(2/e1) - 1,
///                s = (|x|^(2/e2) + |y|^(2/e2))^(e2/2)
///   Ratioquadric: exponents[0..2] = p, q, r in (0, 1]
///                F = g_p(x^2) + g_q(y^2) + g_r(z^2) - 1, g_p(u) = u / (p + (1 - p) u)
///   Polynomial: terms                         F = sum c x^i y^j z^k
///
/// Parameters: radius, minor > 0 (minor is used by its magnitude), superquadric exponents
/// e1, e2 > 0 (Barr 1981), ratioquadric exponents in (0, 1] (Blanc & Schlick 1996), polynomial
/// exponents i, j, k >= 0 (negative ones count as 0). Superquadric powers are taken of |x|.
///
/// Gradients where F is not differentiable are finite and deterministic (never NaN):
///   - cube: the normal of the first active face (+ side on the centre plane): a subgradient;
///   - torus axis (rho = 0): (0, 0, 2z), the centre of the limiting gradients;
///   - superellipsoid and supertoroid, with n = (|x|^(2/e2) + |y|^(2/e2))^(e2/2): the x (y)
///     component is 0 where x = 0 (y = 0) and on the z axis, the x and y components are 0 on
///     the supertoroid's core circle n = major, the z component is 0 at z = 0. That is the
///     symmetric choice among the one-sided derivatives, and a subgradient where F is convex.
///     Near those sets the derivatives are unbounded for exponents above 2: components grow
///     large there and saturate at the largest finite Real.
/// Values are double evaluations of the formulas, with n computed as m (1 + (q/m)^(2/e2))^(e2/2),
/// m = max(|x|, |y|), q = min(|x|, |y|), which neither overflows nor underflows. Quadratic and
/// polynomial forms overflow to inf, or to NaN for forms of mixed sign, only where their terms
/// exceed the double range (|p| beyond about 1e154 for quadrics).
///
/// range() and gradientBound() hold for every point of the box, for the exact F and |grad F|
/// as well as for the values value() and valueAndGradient() compute there; boxes may have
/// infinite sides (the results then may have infinite ends). For an empty box range() is the
/// whole line and gradientBound() is +inf.
struct ImplicitShape {
    ShapeType type = ShapeType::Sphere;
    Vec3 center = Vec3::Zero();
    Real radius = 1;
    Vec3 lo = Vec3::Constant(-1), hi = Vec3::Constant(1);
    Real major = 1, minor = 0.25;
    std::array<Real, 10> coefficients{};
    Vec3 exponents = Vec3::Ones();
    std::vector<PolynomialTerm> terms;

    static ImplicitShape sphere(const Vec3& center, Real radius);
    static ImplicitShape cube(const Vec3& lo, const Vec3& hi);
    static ImplicitShape torus(Real major, Real minor);
    static ImplicitShape cylinder(Real radius);
    static ImplicitShape paraboloid();
    static ImplicitShape hyperboloid();
    static ImplicitShape quadric(const std::array<Real, 10>& coefficients);
    static ImplicitShape superellipsoid(Real e1, Real e2);
    static ImplicitShape supertoroid(Real major, Real minor, Real e1, Real e2);
    static ImplicitShape ratioquadric(Real p, Real q, Real r);
    static ImplicitShape polynomial(std::vector<PolynomialTerm> terms);

    /// Visits the parameters of @p s's type in the scene format's names and order, for the
    /// scene reader (Self non-const: v fills them) and writer (Self const: v writes them):
    /// v.point(name, p); v.number(name, x); v.numbers(name, first, count) (an array of count
    /// numbers, limited in magnitude like every number of a leaf); v.coefficients(name, first,
    /// count) (an array of count numbers that need only be finite); v.terms(name, terms). The list of shape types and their names is in
    /// leaf_kinds.h.
    template <typename Self, typename V>
    static void parameters(Self& s, V& v) {
        switch (s.type) {
            case ShapeType::Sphere:
                v.point("center", s.center);
                v.number("radius", s.radius);
                return;
            case ShapeType::Cube:
                v.point("min", s.lo);
                v.point("max", s.hi);
                return;
            case ShapeType::Torus:
                v.number("major", s.major);
                v.number("minor", s.minor);
                return;
            case ShapeType::Cylinder: v.number("radius", s.radius); return;
            case ShapeType::Paraboloid:
            case ShapeType::Hyperboloid: return;
            case ShapeType::Quadric: v.coefficients("coefficients", s.coefficients.data(), 10); return;
            case ShapeType::Superellipsoid: v.numbers("exponents", s.exponents.data(), 2); return;
            case ShapeType::Supertoroid:
                v.number("major", s.major);
                v.number("minor", s.minor);
                v.numbers("exponents", s.exponents.data(), 2);
                return;
            case ShapeType::Ratioquadric: v.numbers("exponents", s.exponents.data(), 3); return;
            case ShapeType::Polynomial: v.terms("terms", s.terms); return;
        }
    }
    /// Throws InvalidArgument naming the offending parameter: radius, major, minor > 0 and
    /// finite; cube min < max on every axis; quadric coefficients finite and not all constant;
    /// superquadric exponents in (0.01, 100]; ratioquadric exponents in (0, 1]; polynomial
    /// terms non-empty, finite, powers >= 0, total degree <= 64, not constant.
    void validate() const;

    /// F(p).
    Real value(const Vec3& p) const;
    /// F(p) and its gradient (analytic; where F is not differentiable, a one-sided gradient).
    Real valueAndGradient(const Vec3& p, Vec3& gradient) const;
    /// Box holding {F <= 0}; AABB::entire() where that set is unbounded.
    AABB bounds() const;
    /// Outward-rounded range of F over @p box (may be infinite for unbounded boxes).
    Interval range(const AABB& box) const;
    /// Upper bound of |grad F| over @p box (may be +inf).
    Real gradientBound(const AABB& box) const;
};

}  // namespace blobtree
