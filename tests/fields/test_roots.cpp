// The bracketed root refiner (refineRoot) and Horner's rule, against exact roots of closed-form
// functions: polynomials with known roots (factored, so that the sign of f is exact, and
// expanded, evaluated by Horner), near-tangent crossings, steep and slowly converging
// functions, roots at 0 and at scales 1e-6 and 1e6, and random brackets of a function with
// many roots.
//
// Tolerances and why:
// - where the sign of f is exact (f = (x - r) g(x), g > 0, and x - r exact near r), the
//   documented rule gives |x - r| <= max(tolerance, spacing of doubles at r);
// - for the expanded polynomials the computed sign is only reliable outside the rounding band
//   of Horner's rule, |p| <= gamma(2n) sum |c_i| |x|^i, which holds the returned root too:
//   |x - r| <= max(tolerance, 2 band / |p'(r)|) + the spacing of doubles at r (the factor 2
//   covers the band's growth across that window);
// - evaluations: the bracket halves at least once every kRootHalvingWindow + 1 evaluations,
//   so a refinement takes at most that many times log2(width / stop width) + 2, the stop width
//   being the tolerance or the spacing of doubles at the root; quadratic convergence takes far
//   fewer (checked on the simple roots).

#include <blobtree/fields/roots.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <vector>

#include "support/random.h"

using namespace blobtree;
using namespace blobtree::testing;

namespace {

/// Spacing of doubles at x.
Real spacing(Real x) { return nextUp(std::fabs(x)) - std::fabs(x); }

/// A function with its derivative, counting evaluations.
struct Counted {
    std::function<void(Real, Real&, Real&)> f;
    int evaluations = 0;
    void operator()(Real x, Real& fx, Real& dfx) {
        ++evaluations;
        f(x, fx, dfx);
    }
    Real value(Real x) const {
        Real v = 0, d = 0;
        f(x, v, d);
        return v;
    }
};

struct Refined {
    Real x;
    int evaluations;
};

/// refineRoot on [a, b] with the values of f at the ends computed here.
Refined refine(Counted& f, Real a, Real b, Real tolerance,
               Real start = std::numeric_limits<Real>::quiet_NaN()) {
    f.evaluations = 0;
    Real x = refineRoot(a, b, f.value(a), f.value(b), std::ref(f), tolerance, start);
    return {x, f.evaluations};
}

/// The evaluation bound of the documented halving rate.
int evaluationBound(Real width, Real stopWidth) {
    int halvings = int(std::ceil(std::log2(width) - std::log2(stopWidth))) + 2;
    return (kRootHalvingWindow + 1) * halvings;
}

/// f(x) = (x - r) (x^2 + 1): one simple root r, exact sign near it.
Counted factoredCubic(Real r) {
    return {[r](Real x, Real& v, Real& d) {
        Real e = x - r, q = x * x + 1;
        v = e * q;
        d = q + 2 * x * e;
    }};
}

}  // namespace

TEST_CASE("Horner's rule: values and derivatives of polynomials", "[roots]") {
    // p(x) = 2 - 3x + x^3 - 0.5 x^4 at small integers and halves: every operation is exact
    const Real c[] = {2, -3, 0, 1, -0.5};
    for (Real x : {-3.0, -1.5, -1.0, 0.0, 0.5, 1.0, 2.0, 4.0}) {
        Real p = 2 - 3 * x + x * x * x - 0.5 * x * x * x * x;
        Real dp = -3 + 3 * x * x - 2 * x * x * x;
        CHECK(evaluatePolynomial(c, 4, x) == p);
        Real v = 0, d = 0;
        evaluatePolynomialAndDerivative(c, 4, x, v, d);
        CHECK(v == p);
        CHECK(d == dp);
    }
    // Degree 0
    Real v = 0, d = 1;
    evaluatePolynomialAndDerivative(c, 0, 3.0, v, d);
    CHECK(v == 2);
    CHECK(d == 0);
}

TEST_CASE("refineRoot: simple roots at every scale, to the tolerance or to the last double",
          "[roots]") {
    // Roots at 0, near 0 and at scales 1e-6 and 1e6, brackets a few times their scale wide
    struct Case {
        Real r, a, b;
    };
    const std::vector<Case> cases = {{0.0, -1.0, 2.0},
                                     {1e-6, 0.0, 3e-6},
                                     {-1e-6, -5e-6, 1e-6},
                                     {1e-6, -1.0, 1.0},
                                     {0.3, 0.0, 1.0},
                                     {-2.75, -10.0, 3.0},
                                     {1e6, 0.0, 3e6},
                                     {-1e6 + 0.5, -2e6, 0.0},
                                     {1.2345678e6, 1.2e6, 1.3e6},
                                     {3.0e-6 + 1e-12, 3e-6, 4e-6}};
    for (const Case& c : cases) {
        const Real scale = std::max(std::fabs(c.a), std::fabs(c.b));
        for (Real relTol : {0.0, 1e-14, 1e-10, 1e-4}) {
            const Real tol = relTol * scale;  // the caller's tolerance, relative to its scale
            INFO("root " << c.r << " in [" << c.a << ", " << c.b << "], tolerance " << tol);
            Counted f = factoredCubic(c.r);
            Refined got = refine(f, c.a, c.b, tol);
            CHECK(got.x >= c.a);
            CHECK(got.x <= c.b);
            CHECK(std::fabs(got.x - c.r) <= std::max(tol, spacing(c.r)));
            CHECK(got.evaluations <= evaluationBound(c.b - c.a, std::max(tol, spacing(c.r))));
            CHECK(got.evaluations <= 16);  // Newton's quadratic convergence (12 at most here)
            // The bracket in either order, and a start point
            Refined swapped = refine(f, c.b, c.a, tol);
            CHECK(std::fabs(swapped.x - c.r) <= std::max(tol, spacing(c.r)));
            Refined started = refine(f, c.a, c.b, tol, c.a + 0.9 * (c.b - c.a));
            CHECK(std::fabs(started.x - c.r) <= std::max(tol, spacing(c.r)));
        }
    }
}

TEST_CASE("refineRoot: a zero at an end is returned without evaluating f", "[roots]") {
    Counted f = factoredCubic(1.5);
    Refined lo = refine(f, 1.5, 4, 0);
    CHECK(lo.x == 1.5);
    CHECK(lo.evaluations == 0);
    Refined hi = refine(f, -2, 1.5, 0);
    CHECK(hi.x == 1.5);
    CHECK(hi.evaluations == 0);
    // A bracket already within the tolerance: its end with the smaller |f|, no evaluation
    Refined narrow = refine(f, 1.4, 1.55, 0.2);
    CHECK(narrow.x == 1.55);
    CHECK(narrow.evaluations == 0);
}

TEST_CASE("refineRoot: expanded polynomials with known roots, by Horner's rule", "[roots]") {
    // Wilkinson-like polynomials prod (x - k) for k = 1..n, with integer coefficients (exact
    // for n <= 12): each root bracketed between the half-integers around it
    for (int n : {2, 5, 8, 12}) {
        std::vector<Real> c(std::size_t(n) + 1, 0);
        c[0] = 1;
        for (int k = 1; k <= n; ++k) {
            // multiply by (x - k)
            for (int i = k; i >= 1; --i)
                c[std::size_t(i)] = c[std::size_t(i - 1)] - k * c[std::size_t(i)];
            c[0] = -k * c[0];
        }
        Counted p{[&](Real x, Real& v, Real& d) {
            evaluatePolynomialAndDerivative(c.data(), n, x, v, d);
        }};
        for (int k = 1; k <= n; ++k) {
            INFO("degree " << n << ", root " << k);
            // |p'(k)| = (k - 1)! (n - k)!
            Real slope = std::tgamma(Real(k)) * std::tgamma(Real(n - k + 1));
            Real mag = 0;  // sum |c_i| k^i
            for (int i = n; i >= 0; --i) mag = mag * k + std::fabs(c[std::size_t(i)]);
            Real band = gamma(2 * n) * mag / slope;
            for (Real tol : {0.0, 1e-8}) {
                Refined got = refine(p, k - 0.5, k + 0.5, tol);
                CHECK(std::fabs(got.x - k) <= std::max(tol, 2 * band) + spacing(k));
                CHECK(got.evaluations <= evaluationBound(1.0, std::max(tol, spacing(k))));
            }
        }
    }
}

TEST_CASE("refineRoot: near-tangent, steep and slowly converging functions", "[roots]") {
    struct Case {
        const char* name;
        Counted f;
        Real a, b, root;
        Real rootError;  ///< how far from root the computed sign of f may change
    };
    const Real r = 0.3125;  // a double, so x - r is exact near it
    std::vector<Case> cases;
    // Triple root: Newton converges linearly (ratio 2/3), the forced bisection keeps the rate
    cases.push_back({"(x - r)^3",
                     {[r](Real x, Real& v, Real& d) {
                         Real e = x - r;
                         v = e * e * e;
                         d = 3 * e * e;
                     }},
                     -1,
                     2,
                     r,
                     0});
    // Nearly tangent: a simple root next to a near-double root of the derivative
    cases.push_back({"(x - r) ((x - r)^2 + 1e-16)",
                     {[r](Real x, Real& v, Real& d) {
                         Real e = x - r;
                         v = e * (e * e + 1e-16);
                         d = 3 * e * e + 1e-16;
                     }},
                     0,
                     1,
                     r,
                     0});
    // Steep: Newton from the flat tails leaves the bracket
    cases.push_back({"tanh(1e6 (x - r))",
                     {[r](Real x, Real& v, Real& d) {
                         Real t = std::tanh(1e6 * (x - r));
                         v = t;
                         d = 1e6 * (1 - t * t);
                     }},
                     -3,
                     5,
                     r,
                     0});
    cases.push_back({"atan(1e8 (x - r)) at scale 1e6",
                     {[](Real x, Real& v, Real& d) {
                         Real e = x - 1.5e6;
                         v = std::atan(1e8 * e);
                         d = 1e8 / (1 + 1e16 * e * e);
                     }},
                     1e6,
                     2e6,
                     1.5e6,
                     0});
    // A high power: Newton converges with ratio 20/21 from the right
    cases.push_back({"x^21 - 2^-21",
                     {[](Real x, Real& v, Real& d) {
                         Real x20 = std::pow(x, 20);
                         v = x20 * x - std::ldexp(1.0, -21);
                         d = 21 * x20;
                     }},
                     0,
                     2,
                     0.5,
                     8 * kMachineEpsilon});
    // tan(x) = 1 on [0, 1.5]: steep near the right end; root pi/4 (not a double)
    cases.push_back({"tan(x) - 1",
                     {[](Real x, Real& v, Real& d) {
                         Real t = std::tan(x);
                         v = t - 1;
                         d = 1 + t * t;
                     }},
                     0,
                     1.5,
                     Real(0.785398163397448309615660845819875721L),
                     4 * kMachineEpsilon});
    // A root at 1e-6 in a bracket of width 2 around 0, with Newton useless (f' = 0 reported)
    cases.push_back({"sign-only function, root 1e-6",
                     {[](Real x, Real& v, Real& d) {
                         v = x - 1e-6;
                         d = 0;
                     }},
                     -1,
                     1,
                     1e-6,
                     0});
    for (Case& c : cases) {
        for (Real tol : {0.0, 1e-12, 1e-7}) {
            INFO(c.name << ", tolerance " << tol);
            Refined got = refine(c.f, c.a, c.b, tol);
            const Real stop = std::max(tol, spacing(c.root));
            CHECK(got.x >= c.a);
            CHECK(got.x <= c.b);
            CHECK(std::fabs(got.x - c.root) <= std::max(tol, c.rootError) + spacing(c.root));
            CHECK(got.evaluations <= evaluationBound(c.b - c.a, stop));
        }
    }
}

TEST_CASE("refineRoot: a sign change is never lost", "[roots]") {
    // f(x) = sin(7 x) + 0.3 cos(23 x) + 0.05 has many roots on [-3, 3]; for random brackets
    // whose ends have opposite signs the returned point lies in the bracket, and f changes sign
    // within the tolerance of it (or is 0 there)
    Counted f{[](Real x, Real& v, Real& d) {
        v = std::sin(7 * x) + 0.3 * std::cos(23 * x) + 0.05;
        d = 7 * std::cos(7 * x) - 6.9 * std::sin(23 * x);
    }};
    Rng rng(2024);
    int brackets = 0;
    for (int trial = 0; trial < 20000; ++trial) {
        Real a = uniform(rng, -3, 3), b = uniform(rng, -3, 3);
        if (a == b) continue;
        Real fa = f.value(a), fb = f.value(b);
        if ((fa < 0) == (fb < 0) || fa == 0 || fb == 0) continue;
        ++brackets;
        const Real tol = trial % 3 == 0 ? 0.0 : (trial % 3 == 1 ? 1e-13 : 1e-6);
        f.evaluations = 0;
        Real x = refineRoot(a, b, fa, fb, std::ref(f), tol);
        INFO("trial " << trial << ": [" << a << ", " << b << "], tolerance " << tol
                      << ", x = " << x);
        const Real lo = std::min(a, b), hi = std::max(a, b);
        REQUIRE(x >= lo);
        REQUIRE(x <= hi);
        Real fx = f.value(x);
        if (fx != 0) {
            // The sign change within tol (plus the rounding band of f, 1e-15, over its slope)
            Real slope = std::max(std::fabs(7 * std::cos(7 * x) - 6.9 * std::sin(23 * x)), 1e-6);
            Real w = std::max(tol, 1e-14 / slope) + 2 * spacing(x);
            Real l = std::max(lo, x - w), h = std::min(hi, x + w);
            Real fl = f.value(l), fh = f.value(h);
            CHECK(((fl < 0) != (fh < 0) || fl == 0 || fh == 0));
        }
        CHECK(f.evaluations <= evaluationBound(hi - lo, std::max(tol, spacing(x))));
    }
    CHECK(brackets > 5000);
}
