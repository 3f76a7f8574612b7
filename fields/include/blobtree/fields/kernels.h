#pragma once
/// @file kernels.h
/// Potential functions K(a) of the normalised distance a = d / R (R: support radius).
/// Every kernel is decreasing in a. Compact kernels vanish for a >= 1; the non-compact ones
/// (Blinn, inverse square) are cut off at a_c, where the primitive's contribution |s| K falls
/// to the cutoff threshold tau, and shifted down by K(a_c) inside so the field stays continuous:
/// K_cut(a) = K(a) - K(a_c) for a < a_c, 0 beyond. The cut field differs from the ideal one by at
/// most tau per primitive.
///
/// Sources of the formulas: Wyvill, McPheeters and Wyvill 1986 ("soft objects"); Blinn 1982
/// ("blobby molecules"); Nishimura et al. 1985 ("metaballs"); (1 - a^2)^k is POV-Ray's blob for
/// k = 2 (Murakami and Ichihara 1987) and Blender's metaball for k = 3. The cubic spline is the
/// SPH kernel M4 (Monaghan and Lattanzio 1985; Monaghan 1992, "Smoothed particle
/// hydrodynamics") with smoothing length h = R / 2, scaled so that K(0) = 1: in 3D the
/// normalised SPH kernel is W(r) = 8 / (pi R^3) K(r / R), so the integral of K over space is
/// pi R^3 / 8.

#include <blobtree/fields/interval.h>
#include <blobtree/fields/math.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

namespace blobtree {

enum class KernelType : std::uint8_t { Wyvill, Poly, Metaball, Blinn, InverseSquare, CubicSpline };

/// A kernel as the user names it: type and parameters.
struct KernelSpec {
    /// Largest Poly exponent with polynomial coefficients (Kernel::polynomialCoefficients);
    /// the scene loader rejects larger exponents.
    static constexpr int kMaxPolyExponent = 16;

    KernelType type = KernelType::Wyvill;
    int exponent = 3;       ///< Poly only: k >= 1 in (1 - a^2)^k (k <= kMaxPolyExponent)
    Real blobbiness = 3;    ///< Blinn only: b > 0 in exp(-b a^2)

    static KernelSpec wyvill() { return {KernelType::Wyvill, 3, 3}; }
    static KernelSpec poly(int k) { return {KernelType::Poly, k, 3}; }
    static KernelSpec metaball() { return {KernelType::Metaball, 3, 3}; }
    static KernelSpec blinn(Real b) { return {KernelType::Blinn, 3, b}; }
    static KernelSpec inverseSquare() { return {KernelType::InverseSquare, 3, 3}; }
    static KernelSpec cubicSpline() { return {KernelType::CubicSpline, 3, 3}; }

    bool compact() const { return type != KernelType::Blinn && type != KernelType::InverseSquare; }
    /// Same type and the same values of the parameters that type uses.
    bool operator==(const KernelSpec& o) const;
    bool operator!=(const KernelSpec& o) const { return !(*this == o); }
};

/// Scene name of a kernel type ("wyvill", "poly", "metaball", "blinn", "inverse_square",
/// "cubic_spline").
const char* kernelName(KernelType t);


/// A kernel ready to evaluate, with its cutoff resolved.
///
/// Evaluation functions take a >= 0 (or u = a^2 >= 0); a NaN argument gives NaN. Beyond the
/// support (a >= aCut) value and derivatives are 0. The inverse square kernel is +inf at a = 0
/// and its derivatives are -inf there; so are they below a = 1e-140 (u = 1e-280; the slope
/// below a = 1e-93), where 1 / a^2 times a strength could overflow: they are returned without
/// raising FE_OVERFLOW.
struct Kernel {
    KernelType type = KernelType::Wyvill;
    int exponent = 3;
    Real blobbiness = 3;
    Real aCut = 1;   ///< support in units of R: K = 0 for a >= aCut (1 for compact kernels)
    /// K(aCut) of the uncut kernel, subtracted inside (0 for compact kernels). For the cut
    /// kernels this is tau / |strength|, also when the kernel is identically 0 (aCut = 0), so
    /// |strength| * shift is always the largest difference between the cut and the ideal field.
    Real shift = 0;

    /// Resolve @p spec for a primitive of strength @p strength. @p threshold is tau > 0: a
    /// non-compact kernel is cut where |strength| K(a) = tau. If |strength| <= tau the
    /// kernel is identically 0 (aCut = 0).
    static Kernel resolve(const KernelSpec& spec, Real strength, Real threshold);

    /// K(a) for a >= 0.
    Real value(Real a) const;
    /// dK/da for a >= 0 (0 beyond the support; for inverse square, -inf at a = 0).
    Real derivative(Real a) const;
    /// K as a function of u = a^2 (no square root for all but the metaball and cubic spline
    /// kernels).
    Real valueSq(Real u) const;
    /// dK/du, u = a^2; the field's gradient is s dK/du * 2 (p - q) / R^2 (q: closest point).
    Real derivativeSq(Real u) const;
    /// value and dK/du together.
    Real valueDerivativeSq(Real u, Real& dKdu) const;

    /// Support radius in units of R.
    Real support() const { return aCut; }
    /// max |K'(a)| over [0, aCut] (closed form, rounded up; +inf for inverse square, 0 for an
    /// identically zero kernel).
    Real lipschitz() const;
    /// max |K'(a)| over [a0, a1] intersected with [0, aCut] (0 if they do not meet), rounded up.
    /// At a = aCut the one-sided derivative from inside counts. For inverse square: 2 / a0^3
    /// (+inf if a0 = 0).
    Real lipschitz(Real a0, Real a1) const;
    /// Outward-rounded range of K over a in [a0, a1], 0 <= a0 <= a1: it contains both the exact
    /// K(a) and value(a) as computed in floating point, for every a in [a0, a1].
    Interval range(Real a0, Real a1) const;

    /// True for Poly and Wyvill: K is a polynomial in u = a^2 on [0, 1), and
    /// polynomialCoefficients gives it. Poly exponents outside [1, KernelSpec::kMaxPolyExponent]
    /// (which the scene loader rejects) count as not polynomial, so that a true result always
    /// comes with coefficients. The metaball and cubic spline kernels are piecewise
    /// polynomials in a, not polynomials in u: false (rays through them take the generic,
    /// bracketed path).
    bool isPolynomial() const {
        return type == KernelType::Wyvill ||
               (type == KernelType::Poly && exponent >= 1 &&
                exponent <= KernelSpec::kMaxPolyExponent);
    }
    /// Coefficients c[0..n) with K = sum c[i] u^i for u = a^2 < 1; @p c must hold 17 values.
    /// Poly: the binomial expansion of (1 - u)^k (exact integers), supported for
    /// k <= KernelSpec::kMaxPolyExponent = 16; Wyvill: [1, -22/9, 17/9, -4/9].
    /// @return n (degree in u plus one), or 0 if the kernel is not polynomial or k is out of
    /// [1, 16].
    int polynomialCoefficients(Real* c) const;
};

// The evaluation functions run in the innermost loops of field evaluation: they are inline,
// with one switch on the type and a support test each. Factored forms keep the values
// accurate near the support boundary: Wyvill's polynomial is (1 - u)^2 (9 - 4u) / 9, and in
// terms of a, 1 - a^2 = (1 - a)(1 + a) has no cancellation.
//
// The cubic spline, K = 6a^3 - 6a^2 + 1 for a <= 1/2 and 2 (1 - a)^3 for 1/2 < a < 1: see
// cubicSplinePieces. Its derivatives K' = -6a (2 - 3a) inside and -6 (1 - a)^2 outside meet
// at -3/2, and K'' = 36a - 12 and 12 (1 - a) at 6: the spline is C^2. In terms of u, a =
// sqrt(u), and the derivative's pieces split at u = 1/4 (where the exact sqrt(u) is 1/2):
// dK/du = K' / (2a) is -3 (2 - 3a) inside (-6 at u = 0) and -3 (1 - a)^2 / a outside.

/// The cubic spline kernel at 0 <= a <= 1 (NaN for NaN), without a branch: both pieces are
/// evaluated and the smaller one taken. The outer polynomial minus the inner one is
/// (1 - 2a)^3, so the smaller is the right piece; where rounding picks the other one (within
/// 1.2e-6 of a = 1/2, where (1 - 2a)^3 is below a few ulps of 1/4) it is as accurate. Neither form
/// cancels: with c = 1/2 - a (exact for a >= 1/4) the inner piece is 1/4 + c (3/2 + 6 a c)
/// (= 1/4 + 3c/2 + 3c^2 - 6c^3, its Taylor series about 1/2), a sum of non-negative terms for
/// a <= 1/2; the outer one is (1 - a)(2 (1 - a)^2) with 1 - a exact for a >= 1/2 (Sterbenz).
/// Relative error at most gamma(7). The batch evaluation (tree/src/eval_batch.cpp) vectorises
/// this same function, which is why it selects with a minimum.
inline Real cubicSplinePieces(Real a) {
    Real c = Real(0.5) - a, q = 1 - a;
    Real inner = Real(0.25) + c * (Real(1.5) + 6 * a * c);
    Real outer = q * (2 * q * q);
    return std::min(inner, outer);
}

inline Real Kernel::valueSq(Real u) const {
    switch (type) {
    case KernelType::Wyvill: {
        if (u >= 1) return 0;
        Real p = 1 - u;
        return p * p * (9 - 4 * u) / 9;
    }
    case KernelType::Poly:
        if (u >= 1) return 0;
        return powInt(1 - u, exponent);
    case KernelType::Metaball: {
        if (u <= Real(1) / 9) return 1 - 3 * u;
        if (u >= 1) return 0;
        Real q = 1 - std::sqrt(u);
        return Real(1.5) * q * q;
    }
    case KernelType::Blinn:
        if (u >= aCut * aCut) return 0;
        return std::max(std::exp(-blobbiness * u) - shift, Real(0));
    case KernelType::InverseSquare:
        if (u >= aCut * aCut) return 0;
        // Below u = 1e-280, 1 / u (times a strength, summed) could overflow: +inf instead,
        // without raising FE_OVERFLOW
        return u >= Real(1e-280) ? std::max(1 / u - shift, Real(0)) : kInfinity;
    case KernelType::CubicSpline:
        if (u >= 1) return 0;
        return cubicSplinePieces(std::sqrt(u));
    }
    return 0;
}

inline Real Kernel::derivativeSq(Real u) const {
    switch (type) {
    case KernelType::Wyvill:
        // d/du (1 - u)^2 (9 - 4u) / 9 = -2 (1 - u)(11 - 6u) / 9
        if (u >= 1) return 0;
        return -2 * (1 - u) * (11 - 6 * u) / 9;
    case KernelType::Poly:
        if (u >= 1) return 0;
        return -exponent * powInt(1 - u, exponent - 1);
    case KernelType::Metaball:
        if (u <= Real(1) / 9) return -3;
        if (u >= 1) return 0;
        {
            Real a = std::sqrt(u);
            return Real(-1.5) * (1 - a) / a;
        }
    case KernelType::Blinn:
        if (u >= aCut * aCut) return 0;
        return -blobbiness * std::exp(-blobbiness * u);
    case KernelType::InverseSquare:
        if (u >= aCut * aCut) return 0;
        return u >= Real(1e-140) ? -(1 / u) / u : -kInfinity;  // no overflow: as valueSq
    case KernelType::CubicSpline: {
        if (u >= 1) return 0;
        Real a = std::sqrt(u);
        if (u <= Real(0.25)) return -3 * (2 - 3 * a);
        Real q = 1 - a;
        return -3 * (q * q) / a;
    }
    }
    return 0;
}

inline Real Kernel::valueDerivativeSq(Real u, Real& dKdu) const {
    switch (type) {
    case KernelType::Wyvill: {
        if (u >= 1) break;
        Real p = 1 - u;
        dKdu = -2 * p * (11 - 6 * u) / 9;
        return p * p * (9 - 4 * u) / 9;
    }
    case KernelType::Poly: {
        if (u >= 1) break;
        Real p = 1 - u;
        Real q = powInt(p, exponent - 1);
        dKdu = -exponent * q;
        return q * p;
    }
    case KernelType::Metaball: {
        if (u <= Real(1) / 9) {
            dKdu = -3;
            return 1 - 3 * u;
        }
        if (u >= 1) break;
        Real a = std::sqrt(u);
        Real q = 1 - a;
        dKdu = Real(-1.5) * q / a;
        return Real(1.5) * q * q;
    }
    case KernelType::Blinn: {
        if (u >= aCut * aCut) break;
        Real e = std::exp(-blobbiness * u);
        dKdu = -blobbiness * e;
        return std::max(e - shift, Real(0));
    }
    case KernelType::InverseSquare: {
        if (u >= aCut * aCut) break;
        // Where 1 / u or its square could overflow, the infinities without FE_OVERFLOW
        if (!(u >= Real(1e-140))) {
            dKdu = -kInfinity;
            return u >= Real(1e-280) ? std::max(1 / u - shift, Real(0)) : kInfinity;
        }
        Real inv = 1 / u;
        dKdu = -inv * inv;
        return std::max(inv - shift, Real(0));
    }
    case KernelType::CubicSpline: {
        if (u >= 1) break;
        Real a = std::sqrt(u);
        if (u <= Real(0.25)) {
            dKdu = -3 * (2 - 3 * a);
        } else {
            Real q = 1 - a;
            dKdu = -3 * (q * q) / a;
        }
        return cubicSplinePieces(a);
    }
    }
    dKdu = 0;
    return 0;
}

inline Real Kernel::value(Real a) const {
    switch (type) {
    case KernelType::Wyvill: {
        if (a >= 1) return 0;
        Real p = (1 - a) * (1 + a);
        return p * p * (9 - 4 * (a * a)) / 9;
    }
    case KernelType::Poly:
        if (a >= 1) return 0;
        return powInt((1 - a) * (1 + a), exponent);
    case KernelType::Metaball: {
        if (a <= Real(1) / 3) return 1 - 3 * (a * a);
        if (a >= 1) return 0;
        Real q = 1 - a;
        return Real(1.5) * q * q;
    }
    case KernelType::Blinn:
        if (a >= aCut) return 0;
        return std::max(std::exp(-blobbiness * (a * a)) - shift, Real(0));
    case KernelType::InverseSquare:
        if (a >= aCut) return 0;
        // Below a = 1e-140, 1 / a^2 (times a strength, summed) could overflow: +inf
        // instead, without raising FE_OVERFLOW
        return a >= Real(1e-140) ? std::max((1 / a) / a - shift, Real(0)) : kInfinity;
    case KernelType::CubicSpline:
        if (a >= 1) return 0;
        return cubicSplinePieces(a);
    }
    return 0;
}

inline Real Kernel::derivative(Real a) const {
    switch (type) {
    case KernelType::Wyvill:
        // dK/da = -4/9 a (1 - a^2)(11 - 6 a^2)
        if (a >= 1) return 0;
        return -4 * a * ((1 - a) * (1 + a)) * (11 - 6 * (a * a)) / 9;
    case KernelType::Poly:
        if (a >= 1) return 0;
        return -2 * exponent * a * powInt((1 - a) * (1 + a), exponent - 1);
    case KernelType::Metaball:
        if (a <= Real(1) / 3) return -6 * a;
        if (a >= 1) return 0;
        return -3 * (1 - a);
    case KernelType::Blinn:
        if (a >= aCut) return 0;
        return -2 * blobbiness * a * std::exp(-blobbiness * (a * a));
    case KernelType::InverseSquare:
        if (a >= aCut) return 0;
        return a >= Real(1e-93) ? -2 * (((1 / a) / a) / a) : -kInfinity;  // no overflow
    case KernelType::CubicSpline: {
        if (a >= 1) return 0;
        if (a <= Real(0.5)) return -6 * a * (2 - 3 * a);
        Real q = 1 - a;
        return -6 * (q * q);
    }
    }
    return 0;
}

}  // namespace blobtree
