#pragma once
/// @file interval.h
/// Closed intervals [lo, hi] with outward rounding: every operation widens its result by one
/// ulp on each side, so the true result of the exact operation on any members is contained.

#include <blobtree/fields/math.h>

#include <algorithm>
#include <cmath>

namespace blobtree {

struct Interval {
    Real lo = 0;
    Real hi = 0;

    constexpr Interval() = default;
    constexpr Interval(Real v) : lo(v), hi(v) {}  // NOLINT: implicit from a number
    constexpr Interval(Real l, Real h) : lo(l), hi(h) {}

    static Interval hull(Real a, Real b) { return a < b ? Interval(a, b) : Interval(b, a); }
    static Interval entire() { return Interval(-kInfinity, kInfinity); }

    bool contains(Real v) const { return lo <= v && v <= hi; }
    bool isPoint() const { return lo == hi; }
    Real width() const { return hi - lo; }
    Real mid() const { return 0.5 * (lo + hi); }
    /// Largest |x| over the interval.
    Real mag() const { return std::max(std::fabs(lo), std::fabs(hi)); }
    /// Smallest |x| over the interval.
    Real mig() const { return (lo <= 0 && hi >= 0) ? 0 : std::min(std::fabs(lo), std::fabs(hi)); }
};

inline Interval widen(Real lo, Real hi) { return Interval(nextDown(lo), nextUp(hi)); }

inline Interval operator+(const Interval& a, const Interval& b) {
    return widen(a.lo + b.lo, a.hi + b.hi);
}
inline Interval operator-(const Interval& a, const Interval& b) {
    return widen(a.lo - b.hi, a.hi - b.lo);
}
inline Interval operator-(const Interval& a) { return Interval(-a.hi, -a.lo); }
/// Endpoint product with 0 * inf = 0: an infinite endpoint stands for "unbounded", and the
/// product of 0 with any real number is 0.
inline Real endpointProduct(Real x, Real y) { return (x == 0 || y == 0) ? Real(0) : x * y; }

inline Interval operator*(const Interval& a, const Interval& b) {
    Real p0 = endpointProduct(a.lo, b.lo), p1 = endpointProduct(a.lo, b.hi),
         p2 = endpointProduct(a.hi, b.lo), p3 = endpointProduct(a.hi, b.hi);
    return widen(std::min({p0, p1, p2, p3}), std::max({p0, p1, p2, p3}));
}
/// Division; if @p b contains 0 the result is the whole real line.
inline Interval operator/(const Interval& a, const Interval& b) {
    if (b.lo <= 0 && b.hi >= 0) return Interval::entire();
    Real q0 = a.lo / b.lo, q1 = a.lo / b.hi, q2 = a.hi / b.lo, q3 = a.hi / b.hi;
    return widen(std::min({q0, q1, q2, q3}), std::max({q0, q1, q2, q3}));
}
inline Interval& operator+=(Interval& a, const Interval& b) { return a = a + b; }
inline Interval& operator-=(Interval& a, const Interval& b) { return a = a - b; }
inline Interval& operator*=(Interval& a, const Interval& b) { return a = a * b; }

inline Interval sqr(const Interval& a) {
    Real l = a.mig(), h = a.mag();
    return Interval(l == 0 ? 0 : nextDown(l * l), nextUp(h * h));
}
/// Square root of the non-negative part of @p a.
inline Interval sqrt(const Interval& a) {
    Real l = a.lo <= 0 ? 0 : std::max(Real(0), nextDown(std::sqrt(a.lo)));
    Real h = a.hi <= 0 ? 0 : nextUp(std::sqrt(a.hi));
    return Interval(l, h);
}
inline Interval abs(const Interval& a) { return Interval(a.mig(), a.mag()); }
inline Interval min(const Interval& a, const Interval& b) {
    return Interval(std::min(a.lo, b.lo), std::min(a.hi, b.hi));
}
inline Interval max(const Interval& a, const Interval& b) {
    return Interval(std::max(a.lo, b.lo), std::max(a.hi, b.hi));
}
/// Smallest interval holding both.
inline Interval hull(const Interval& a, const Interval& b) {
    return Interval(std::min(a.lo, b.lo), std::max(a.hi, b.hi));
}
/// x^n for an integer n >= 0 (even powers are non-negative). The result holds both the exact
/// powers and the powers powInt computes: each end carries the relative error gamma(n - 1)
/// of repeated multiplication plus at most n subnormal steps of absolute error (underflow
/// only happens for |x| < 1, where later factors do not grow it). Infinite ends stay
/// infinite; an overflowed lower end becomes the largest finite number.
inline Interval pow(const Interval& a, int n) {
    if (n == 0) return Interval(1);
    if (n == 1) return a;
    const Real rel = gamma(2 * n), abs = n * std::numeric_limits<Real>::denorm_min();
    const Real big = std::numeric_limits<Real>::max();
    auto down = [&](Real v) { return std::isinf(v) ? (v > 0 ? big : v) : v - std::fabs(v) * rel - abs; };
    auto up = [&](Real v) { return std::isinf(v) ? (v < 0 ? -big : v) : v + std::fabs(v) * rel + abs; };
    if (n % 2 == 0)
        return Interval(std::max(Real(0), down(powInt(a.mig(), n))), up(powInt(a.mag(), n)));
    return Interval(down(powInt(a.lo, n)), up(powInt(a.hi, n)));
}
/// e^x (monotone).
inline Interval exp(const Interval& a) {
    Real l = std::exp(a.lo), h = std::exp(a.hi);
    return Interval(std::max(Real(0), l * (1 - gamma(2))), h * (1 + gamma(2)));
}

}  // namespace blobtree
