#include <blobtree/fields/kernels.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace blobtree {

bool KernelSpec::operator==(const KernelSpec& o) const {
    if (type != o.type) return false;
    switch (type) {
    case KernelType::Poly: return exponent == o.exponent;
    case KernelType::Blinn: return blobbiness == o.blobbiness;
    default: return true;
    }
}

const char* kernelName(KernelType t) {
    switch (t) {
    case KernelType::Wyvill: return "wyvill";
    case KernelType::Poly: return "poly";
    case KernelType::Metaball: return "metaball";
    case KernelType::Blinn: return "blinn";
    case KernelType::InverseSquare: return "inverse_square";
    case KernelType::CubicSpline: return "cubic_spline";
    }
    return "unknown";
}

Kernel Kernel::resolve(const KernelSpec& spec, Real strength, Real threshold) {
    Kernel k;
    k.type = spec.type;
    k.exponent = spec.exponent;
    k.blobbiness = spec.blobbiness;
    if (spec.compact()) {
        k.aCut = 1;
        k.shift = 0;
        return k;
    }
    // Cut where |s| K(aCut) = tau, i.e. K(aCut) = tau / |s|
    Real s = std::fabs(strength);
    k.shift = s > 0 ? threshold / s : kInfinity;
    if (!(s > threshold)) {
        k.aCut = 0;
        return k;
    }
    // ratio = |s| / tau > 1. Where it would overflow (|s| / max < tau fails), take the logarithm
    // or root of numerator and denominator apart instead of dividing.
    bool overflows = !(threshold > s / std::numeric_limits<Real>::max());
    Real ratio = overflows ? kInfinity : s / threshold;
    if (spec.type == KernelType::Blinn) {
        // exp(-b aCut^2) = tau / |s|  =>  aCut = sqrt(ln(|s| / tau) / b)
        Real ln = overflows ? std::log(s) - std::log(threshold) : std::log(ratio);
        k.aCut = std::sqrt(ln / spec.blobbiness);
    } else {
        // 1 / aCut^2 = tau / |s|  =>  aCut = sqrt(|s| / tau)
        k.aCut = overflows ? std::sqrt(s) / std::sqrt(threshold) : std::sqrt(ratio);
    }
    return k;
}

namespace {

/// Upper bound of |K'(a)| for 0 <= a <= aCut (at aCut the derivative from inside): the
/// closed-form slope rounded up by twice a bound on its rounding error.
Real slopeUpperBound(const Kernel& k, Real a) {
    Real s = 0, rel = 0;
    switch (k.type) {
    case KernelType::Wyvill:
        // |K'| = 4/9 a (1 - a^2)(11 - 6 a^2): 8 roundings
        s = 4 * a * ((1 - a) * (1 + a)) * (11 - 6 * (a * a)) / 9;
        rel = gamma(16);
        break;
    case KernelType::Poly:
        // |K'| = 2k a (1 - a^2)^(k-1): k + 3 roundings
        s = 2 * k.exponent * a * powInt((1 - a) * (1 + a), k.exponent - 1);
        rel = gamma(2 * (k.exponent + 3));
        break;
    case KernelType::Metaball:
        s = a <= Real(1) / 3 ? 6 * a : 3 * (1 - a);
        rel = gamma(4);
        break;
    case KernelType::Blinn: {
        // |K'| = 2 b a exp(-b a^2); the rounding of b a^2 is amplified by exp
        Real bu = k.blobbiness * (a * a);
        s = 2 * k.blobbiness * a * std::exp(-bu);
        rel = (12 + 4 * bu) * kMachineEpsilon;
        break;
    }
    case KernelType::InverseSquare:
        if (!(a >= Real(1e-93))) return kInfinity;  // 2 / a^3 would near overflow
        s = 2 * (((1 / a) / a) / a);
        rel = gamma(8);
        break;
    case KernelType::CubicSpline:
        if (a <= Real(0.5)) {
            // |K'| = 6a (2 - 3a): 3a rounds by 3a u <= 3u (2 - 3a) (as 2 - 3a >= 1/2), the
            // subtraction and the two products once each, 6 roundings' worth
            s = 6 * a * (2 - 3 * a);
            rel = gamma(12);
        } else {
            // |K'| = 6 (1 - a)^2, 1 - a exact (Sterbenz): 2 roundings
            Real q = 1 - a;
            s = 6 * (q * q);
            rel = gamma(4);
        }
        break;
    }
    return nextUp(s * (1 + rel));
}

/// Where |K'| peaks on [0, inf) for the unimodal slopes (+inf for inverse square, whose slope
/// decreases).
Real slopePeak(const Kernel& k) {
    switch (k.type) {
    case KernelType::Wyvill:
        // K''(a) = 0 <=> 30 a^4 - 51 a^2 + 11 = 0; the root in (0, 1) is
        // a^2 = (51 - sqrt(1281)) / 60 = 22 / (51 + sqrt(1281)) (cancellation-free form)
        return std::sqrt(22 / (51 + std::sqrt(Real(1281))));
    case KernelType::Poly: return 1 / std::sqrt(Real(2 * k.exponent - 1));
    case KernelType::Metaball: return Real(1) / 3;
    case KernelType::Blinn: return 1 / std::sqrt(2 * k.blobbiness);
    case KernelType::InverseSquare: return kInfinity;
    case KernelType::CubicSpline: return Real(1) / 3;
    }
    return kInfinity;
}

}  // namespace

Real Kernel::lipschitz() const {
    if (!(aCut > 0)) return 0;
    switch (type) {
    case KernelType::Metaball: return 2;  // 6a at a = 1/3, exactly
    case KernelType::CubicSpline:
        // |K'| = 6a (2 - 3a) = 12a - 18a^2 for a <= 1/2 has (12a - 18a^2)' = 12 - 36a = 0 at
        // a = 1/3, where it is 6/3 (2 - 1) = 2; on (1/2, 1) |K'| = 6 (1 - a)^2 falls from
        // 3/2 to 0. So max |K'| = 2, exactly.
        return 2;
    case KernelType::Poly:
        if (exponent == 1) return 2;  // 2a at a = 1, exactly
        break;
    case KernelType::Blinn:
        // sqrt(2b) e^(-1/2) at a = 1/sqrt(2b) if that is inside the support, else the slope
        // at the cut
        if (slopePeak(*this) < aCut)
            return nextUp(std::sqrt(2 * blobbiness) * std::exp(Real(-0.5)) * (1 + gamma(6)));
        return slopeUpperBound(*this, aCut);
    case KernelType::InverseSquare: return kInfinity;
    default: break;
    }
    // The slope at the computed peak falls short of the true maximum by O(rounding^2) only
    // (the peak is a stationary point); the rounding-up margin covers that.
    return slopeUpperBound(*this, slopePeak(*this));
}

Real Kernel::lipschitz(Real a0, Real a1) const {
    // Intersect [a0, a1] with [0, aCut]
    Real lo = std::max(a0, Real(0)), hi = std::min(a1, aCut);
    if (!(aCut > 0) || !(lo <= hi)) return 0;
    if (type == KernelType::InverseSquare) return slopeUpperBound(*this, lo);
    // |K'| rises up to its peak, then falls: the peak if it is inside, else an end point
    Real peak = slopePeak(*this);
    Real global = lipschitz();
    if (lo <= peak && peak <= hi) return global;
    // (The end points' rounding-up margin may pass the global bound next to the peak.)
    return std::min(global, std::max(slopeUpperBound(*this, lo), slopeUpperBound(*this, hi)));
}

Interval Kernel::range(Real a0, Real a1) const {
    if (a0 > a1) std::swap(a0, a1);
    a0 = std::max(a0, Real(0));
    // K = 0 on [aCut, inf)
    if (!(a0 < aCut)) return Interval(0, 0);
    Real vHi = value(a0);
    Real vLo = a1 < aCut ? value(a1) : 0;
    // Bounds err(a) on the rounding error of value(a). Every kernel here has exact(a) + err(a)
    // and exact(a) - err(a) decreasing in a, so computed values over [a0, a1] lie in
    // [exact(a1) - err(a1), exact(a0) + err(a0)]. Widening the computed end values by twice
    // err gives an interval that holds the exact values as well as the computed ones.
    auto err = [&](Real a, Real v) -> Real {
        switch (type) {
        case KernelType::Wyvill:
        case KernelType::Metaball:
        case KernelType::CubicSpline: return gamma(8) * v;  // positive terms, 8 roundings
        case KernelType::Poly: return gamma(exponent + 3) * v;
        case KernelType::Blinn: {
            // exp(-b a^2) has relative error (2 b a^2 + 3) u (the argument's two roundings,
            // amplified, and exp's own); the subtraction of the shift one rounding more
            Real bu = blobbiness * (a * a);
            return (2 * bu + 4) * kMachineEpsilon * (v + shift) + kMachineEpsilon * shift;
        }
        case KernelType::InverseSquare:
            // 1 / a / a: two roundings, then the subtraction
            return 4 * kMachineEpsilon * (v + shift) + kMachineEpsilon * shift;
        }
        return 0;
    };
    Real errHi = std::isfinite(vHi) ? 2 * err(a0, vHi) : 0;
    // K >= 0 everywhere, so the lower end is clamped to 0 (and is 0 where K(a1) is +inf: the
    // inverse square kernel near its centre)
    const bool finiteLo = vLo > 0 && std::isfinite(vLo);
    Real errLo = finiteLo ? 2 * err(a1, vLo) : 0;
    Real lo = finiteLo ? std::max(Real(0), nextDown(vLo - errLo)) : 0;
    Real hi = nextUp(vHi + errHi);
    return Interval(lo, hi);
}

int Kernel::polynomialCoefficients(Real* c) const {
    switch (type) {
    case KernelType::Wyvill:
        c[0] = 1;
        c[1] = Real(-22) / 9;
        c[2] = Real(17) / 9;
        c[3] = Real(-4) / 9;
        return 4;
    case KernelType::Poly: {
        int k = exponent;
        if (k < 1 || k > KernelSpec::kMaxPolyExponent) return 0;
        // (1 - u)^k = sum_i C(k, i) (-u)^i; C(k, i) = C(k, i - 1) (k - i + 1) / i, exact integers
        long long binom = 1;
        for (int i = 0; i <= k; ++i) {
            c[i] = (i % 2 == 0 ? 1 : -1) * Real(binom);
            binom = binom * (k - i) / (i + 1);
        }
        return k + 1;
    }
    default: return 0;
    }
}

}  // namespace blobtree
