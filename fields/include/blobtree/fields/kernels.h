#pragma once
/// @file kernels.h
/// Potential functions K(a) of the normalised distance a = d / R (R: support radius).
/// Every kernel is decreasing in a. Compact kernels vanish for a >= 1; the non-compact ones
/// (Blinn, inverse square) are cut off at a_c, where the primitive's contribution |s| K falls
/// to the cutoff threshold tau, and shifted down by K(a_c) inside so the field stays continuous:
/// K_cut(a) = K(a) - K(a_c) for a < a_c, 0 beyond. The cut field differs from the ideal one by at
/// most tau per primitive.

#include <blobtree/fields/interval.h>
#include <blobtree/fields/math.h>

#include <cstdint>
#include <string>

namespace blobtree {

enum class KernelType : std::uint8_t { Wyvill, Poly, Metaball, Blinn, InverseSquare };

/// A kernel as the user names it: type and parameters.
struct KernelSpec {
    KernelType type = KernelType::Wyvill;
    int exponent = 3;       ///< Poly only: k >= 1 in (1 - a^2)^k
    Real blobbiness = 3;    ///< Blinn only: b > 0 in exp(-b a^2)

    static KernelSpec wyvill() { return {KernelType::Wyvill, 3, 3}; }
    static KernelSpec poly(int k) { return {KernelType::Poly, k, 3}; }
    static KernelSpec metaball() { return {KernelType::Metaball, 3, 3}; }
    static KernelSpec blinn(Real b) { return {KernelType::Blinn, 3, b}; }
    static KernelSpec inverseSquare() { return {KernelType::InverseSquare, 3, 3}; }

    bool compact() const { return type != KernelType::Blinn && type != KernelType::InverseSquare; }
    bool operator==(const KernelSpec& o) const;
    bool operator!=(const KernelSpec& o) const { return !(*this == o); }
};

/// Scene name of a kernel type ("wyvill", "poly", "metaball", "blinn", "inverse_square").
const char* kernelName(KernelType t);

/// A kernel ready to evaluate, with its cutoff resolved.
struct Kernel {
    KernelType type = KernelType::Wyvill;
    int exponent = 3;
    Real blobbiness = 3;
    Real aCut = 1;   ///< support in units of R: K = 0 for a >= aCut (1 for compact kernels)
    Real shift = 0;  ///< K(aCut) of the uncut kernel, subtracted inside (0 for compact kernels)

    /// Resolve @p spec for a primitive of strength @p strength. @p threshold is tau > 0: a
    /// non-compact kernel is cut where |strength| K(a) = tau. If |strength| <= tau the
    /// kernel is identically 0 (aCut = 0).
    static Kernel resolve(const KernelSpec& spec, Real strength, Real threshold);

    /// K(a) for a >= 0.
    Real value(Real a) const;
    /// dK/da for a >= 0 (0 beyond the support; for inverse square, -inf at a = 0).
    Real derivative(Real a) const;
    /// K as a function of u = a^2 (no square root for all but the metaball kernel).
    Real valueSq(Real u) const;
    /// dK/du, u = a^2; the field's gradient is s dK/du * 2 (p - q) / R^2 (q: closest point).
    Real derivativeSq(Real u) const;
    /// value and dK/du together.
    Real valueDerivativeSq(Real u, Real& dKdu) const;

    /// Support radius in units of R.
    Real support() const { return aCut; }
    /// max |K'(a)| over [0, aCut] (closed form; +inf for inverse square).
    Real lipschitz() const;
    /// max |K'(a)| over [a0, a1] intersected with [0, aCut] (0 if they do not meet).
    Real lipschitz(Real a0, Real a1) const;
    /// Outward-rounded range of K over a in [a0, a1], 0 <= a0 <= a1.
    Interval range(Real a0, Real a1) const;

    /// True for Poly and Wyvill: K is a polynomial in u = a^2 on [0, 1).
    bool isPolynomial() const { return type == KernelType::Poly || type == KernelType::Wyvill; }
    /// Coefficients c[0..n) with K = sum c[i] u^i for u = a^2 < 1; @p c must hold 17 values.
    /// @return n (degree in u plus one), or 0 if the kernel is not polynomial.
    int polynomialCoefficients(Real* c) const;
};

}  // namespace blobtree
