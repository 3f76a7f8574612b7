#pragma once
/// @file roots.h
/// Horner's rule, and the one bracketed root refiner of the library: safeguarded
/// Newton-bisection, used wherever a sign change of a function (a polynomial, the field along a
/// ray or a grid edge) has been bracketed.

#include <blobtree/fields/math.h>

#include <cmath>
#include <limits>
#include <utility>

namespace blobtree {

/// p(x) = sum_i c[i] x^i (lowest degree first) by Horner's rule.
inline Real evaluatePolynomial(const Real* c, int n, Real x) {
    Real y = c[n];
    for (int i = n - 1; i >= 0; --i) y = x * y + c[i];
    return y;
}

/// p(x) and p'(x) by Horner's rule.
inline void evaluatePolynomialAndDerivative(const Real* c, int n, Real x, Real& p, Real& dp) {
    p = c[n];
    dp = 0;
    for (int i = n - 1; i >= 0; --i) {
        dp = x * dp + p;
        p = x * p + c[i];
    }
}

/// Evaluations of refineRoot after which a bracket that has not halved is bisected: enough for
/// the few steps of Newton's quadratic convergence from one side, which leaves the far end of
/// the bracket in place.
constexpr int kRootHalvingWindow = 6;

/// Upper bound on the evaluations of refineRoot. The bracket halves at least once every
/// kRootHalvingWindow + 1 evaluations (see refineRoot), and a bracket of doubles with a double
/// strictly inside cannot be halved more than 2099 times (from 2^1025 wide, the widest finite
/// bracket, to the 2^-1074 spacing of subnormals): the refiner stops by its own rule before
/// this guard, even if f returns NaN (which keeps shrinking the bracket).
constexpr int kMaxRootIterations = (kRootHalvingWindow + 1) * 2100;

/// A root of f in the bracket [a, b] (either order; finite), where fa = f(a) and fb = f(b)
/// have opposite signs or one of them is 0, by safeguarded Newton-bisection (the scheme of
/// pbrt-v4's NewtonBisection, with a bisection forced where the bracket stops halving).
///
/// @p f(x, fx, dfx) sets fx = f(x) and dfx = f'(x). Iteration: from @p start if it lies
/// strictly inside the bracket, else from the secant (regula falsi) point of the bracket, f is
/// evaluated and the bracket shrinks to the part whose ends keep opposite signs. The next point
/// is the Newton step from the last one, replaced by the bracket's midpoint when it leaves the
/// bracket (or f' is 0, infinite or NaN), and when the bracket has not halved within the last
/// kRootHalvingWindow evaluations (Newton converges only linearly at a multiple root and far
/// from a root of a high-degree polynomial). The bracket thus halves at least once every
/// kRootHalvingWindow + 1 evaluations.
///
/// Stopping rule (the only one): the refiner returns
/// - the end a or b itself if fa or fb is 0 (a first), without evaluating f;
/// - x if f(x) is exactly 0;
/// - x if the Newton step from x, f(x) / f'(x), does not change x (it is below half the spacing
///   of doubles at x): x is then the double nearest the Newton estimate of the root;
/// - else, once the bracket is at most @p tolerance wide (checked before the first evaluation
///   too) or holds no double strictly inside, the end of the bracket where |f| is smaller.
/// The returned root therefore always lies in the bracket, and the bracket that holds it is
/// within @p tolerance or at the resolution of doubles. @p tolerance is absolute in the units
/// of x: callers scale it to their problem (to the scene's size along a ray, to the grid edge,
/// to |x|); 0 refines to the resolution of doubles. The loop is bounded by kMaxRootIterations,
/// which the rule above never lets it reach.
///
/// If fa and fb have the same sign (a broken contract), the result is a point of the bracket,
/// not necessarily a root.
template <typename F>
Real refineRoot(Real a, Real b, Real fa, Real fb, F&& f, Real tolerance,
                Real start = std::numeric_limits<Real>::quiet_NaN()) {
    if (fa == 0) return a;
    if (fb == 0) return b;
    if (b < a) {
        std::swap(a, b);
        std::swap(fa, fb);
    }
    auto smallerEnd = [&] { return std::fabs(fa) <= std::fabs(fb) ? a : b; };
    if (b - a <= tolerance) return smallerEnd();
    const bool aNegative = fa < 0;
    Real x = start;
    if (std::isnan(x) || !(a < x && x < b)) x = a + (b - a) * (fa / (fa - fb));
    Real width = b - a;    // the bracket's width at its last halving
    int sinceHalving = 0;  // evaluations since the bracket last halved
    for (int it = 0; it < kMaxRootIterations; ++it) {
        if (std::isnan(x) || !(a < x && x < b) || sinceHalving >= kRootHalvingWindow)
            x = 0.5 * (a + b);
        Real fx = 0, dfx = 0;
        f(x, fx, dfx);
        if (fx == 0) return x;
        if ((fx < 0) == aNegative) {
            a = x;
            fa = fx;
        } else {
            b = x;
            fb = fx;
        }
        const Real mid = 0.5 * (a + b);
        if (b - a <= tolerance || !(a < mid && mid < b)) return smallerEnd();
        if (b - a <= 0.5 * width) {
            width = b - a;
            sinceHalving = 0;
        } else {
            ++sinceHalving;
        }
        // Newton step; f' = 0 gives none, and f' = NaN sends it out of the bracket: both bisect
        if (dfx == 0) {
            x = mid;
            continue;
        }
        const Real next = x - fx / dfx;
        if (next == x) {
            if (std::fabs(dfx) < kInfinity) return x;
            x = mid;  // f' infinite: no step
            continue;
        }
        x = next;
    }
    return smallerEnd();
}

}  // namespace blobtree
