// Tests of the potential functions against closed forms evaluated independently in long
// double. Every tolerance is twice an a-priori bound on the rounding error of the formula in
// double (u = 2^-53) unless a comment says otherwise; the long double references are accurate
// to a few 2^-64, far below that.

#include <blobtree/fields/kernels.h>

#include <catch2/catch.hpp>
#include <cfloat>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "support/fp_traps.h"
#include "support/random.h"

using namespace blobtree;
using LD = long double;

namespace {

constexpr double kU = kMachineEpsilon;  // unit roundoff of double

/// A kernel configuration under test: spec plus the strength and threshold it is resolved
/// with.
struct Config {
    std::string name;
    KernelSpec spec;
    double strength = 1;
    double threshold = 1e-6;

    Kernel kernel() const { return Kernel::resolve(spec, strength, threshold); }
    bool cut() const { return !spec.compact(); }
    LD absStrength() const { return std::fabs((LD)strength); }
};

std::vector<Config> allConfigs() {
    std::vector<Config> c;
    c.push_back({"wyvill", KernelSpec::wyvill()});
    for (int k : {1, 2, 3, 4, 5, 6, 16})
        c.push_back({"poly" + std::to_string(k), KernelSpec::poly(k)});
    c.push_back({"metaball", KernelSpec::metaball()});
    c.push_back({"cubic_spline", KernelSpec::cubicSpline()});
    // Cut kernels with several strengths and thresholds; (1.2, 1) puts Blinn's slope peak
    // 1/sqrt(2b) outside the support for b = 3 and 10, (1.5, 1) for b = 0.5.
    struct ST {
        double s, t;
    };
    for (double b : {0.5, 3.0, 10.0}) {
        for (ST st : {ST{1, 1e-6}, ST{2.5, 0.01}, ST{-1, 1e-3}, ST{1.2, 1}, ST{1.5, 1}}) {
            c.push_back({"blinn b=" + std::to_string(b) + " s=" + std::to_string(st.s) +
                             " tau=" + std::to_string(st.t),
                         KernelSpec::blinn(b), st.s, st.t});
        }
    }
    for (ST st : {ST{1, 1e-6}, ST{2.5, 0.01}, ST{-1, 1e-3}, ST{40, 1}}) {
        c.push_back({"inverse_square s=" + std::to_string(st.s) + " tau=" + std::to_string(st.t),
                     KernelSpec::inverseSquare(), st.s, st.t});
    }
    return c;
}

// ---- Long double references, written from the formulas of the contract ------------------

/// 1 - a^2 without cancellation: (1 - a)(1 + a); both factors are exact in long double for a
/// double a in [0, 2].
LD oneMinusSq(LD a) { return (1 - a) * (1 + a); }

/// The contract's Wyvill polynomial, expanded (used to validate the factored reference).
LD wyvillExpanded(LD a) {
    LD a2 = a * a;
    return 1 - 4.0L / 9 * a2 * a2 * a2 + 17.0L / 9 * a2 * a2 - 22.0L / 9 * a2;
}
/// The same polynomial factored: (1 - a^2)^2 (9 - 4 a^2) / 9 (accurate near a = 1).
LD wyvillFactored(LD a) {
    LD p = oneMinusSq(a);
    return p * p * (9 - 4 * a * a) / 9;
}

/// The ideal (uncut) kernel K(a), for 0 <= a (compact kernels vanish beyond 1).
LD refUncut(const KernelSpec& s, LD a) {
    switch (s.type) {
    case KernelType::Wyvill: return a < 1 ? wyvillFactored(a) : 0;
    case KernelType::Poly: return a < 1 ? std::pow(oneMinusSq(a), s.exponent) : 0;
    case KernelType::Metaball:
        if (a <= 1.0L / 3) return 1 - 3 * a * a;
        return a < 1 ? 1.5L * (1 - a) * (1 - a) : 0;
    case KernelType::Blinn: return std::exp(-(LD)s.blobbiness * a * a);
    case KernelType::InverseSquare: return a > 0 ? 1 / (a * a) : (LD)INFINITY;
    case KernelType::CubicSpline:
        // The contract's form; in long double its rounding is a few 2^-64 against K >= 1/4
        if (a <= 0.5L) return 6 * a * a * a - 6 * a * a + 1;
        return a < 1 ? 2 * (1 - a) * (1 - a) * (1 - a) : 0;
    }
    return 0;
}

/// The ideal kernel as a function of u = a^2 (1 - u is exact in long double for a double u).
LD refUncutSq(const KernelSpec& s, LD u) {
    switch (s.type) {
    case KernelType::Wyvill: return u < 1 ? (1 - u) * (1 - u) * (9 - 4 * u) / 9 : 0;
    case KernelType::Poly: return u < 1 ? std::pow(1 - u, s.exponent) : 0;
    case KernelType::Metaball:
    case KernelType::CubicSpline: return refUncut(s, std::sqrt(u));
    case KernelType::Blinn: return std::exp(-(LD)s.blobbiness * u);
    case KernelType::InverseSquare: return u > 0 ? 1 / u : (LD)INFINITY;
    }
    return 0;
}

/// |K'(a)| of the ideal kernel, differentiated by hand (checked against finite differences
/// below); at a = 1 for compact kernels the derivative from inside.
LD refSlope(const KernelSpec& s, LD a) {
    switch (s.type) {
    case KernelType::Wyvill:
        // K = 1 - 22/9 a^2 + 17/9 a^4 - 4/9 a^6: -K' = 44/9 a - 68/9 a^3 + 24/9 a^5
        return a <= 1 ? (44 * a - 68 * a * a * a + 24 * a * a * a * a * a) / 9 : 0;
    case KernelType::Poly:
        return a <= 1 ? 2 * s.exponent * a * std::pow(oneMinusSq(a), s.exponent - 1) : 0;
    case KernelType::Metaball:
        if (a <= 1.0L / 3) return 6 * a;
        return a <= 1 ? 3 * (1 - a) : 0;
    case KernelType::Blinn: return 2 * (LD)s.blobbiness * a * std::exp(-(LD)s.blobbiness * a * a);
    case KernelType::InverseSquare: return a > 0 ? 2 / (a * a * a) : (LD)INFINITY;
    case KernelType::CubicSpline:
        // K' = 18a^2 - 12a for a <= 1/2, -6 (1 - a)^2 for 1/2 < a < 1
        if (a <= 0.5L) return 12 * a - 18 * a * a;
        return a <= 1 ? 6 * (1 - a) * (1 - a) : 0;
    }
    return 0;
}

/// Reference cutoff a_c and shift tau / |s| of a configuration.
LD refACut(const Config& c) {
    if (!c.cut()) return 1;
    LD s = c.absStrength(), t = c.threshold;
    if (s <= t) return 0;
    if (c.spec.type == KernelType::Blinn) return std::sqrt(std::log(s / t) / (LD)c.spec.blobbiness);
    return std::sqrt(s / t);
}
LD refShift(const Config& c) { return c.cut() ? (LD)c.threshold / c.absStrength() : 0; }

/// Reference K_cut(a). The support test uses the kernel's own aCut, which is checked against
/// refACut separately; at the cut both sides are within rounding of 0.
LD refValue(const Config& c, const Kernel& k, LD a) {
    if (!(a < (LD)k.aCut)) return 0;
    return refUncut(c.spec, a) - refShift(c);
}

/// Twice the rounding-error bound of Kernel::value(a) (see kernels.h for the formulas).
double valueTolerance(const Config& c, const Kernel& k, double a) {
    LD K = refUncut(c.spec, a);
    switch (c.spec.type) {
    case KernelType::Wyvill: return 2 * 8 * kU * (double)K;  // 8 roundings, all positive
    case KernelType::Poly: return 2 * (c.spec.exponent + 3) * kU * (double)K;
    case KernelType::Metaball: return 2 * 5 * kU * (double)K;
    case KernelType::Blinn: {
        // exp(-b a^2): argument off by 2 u b a^2, exp itself 1 ulp; the subtraction of the
        // shift 1 ulp more
        double bu = c.spec.blobbiness * a * a;
        return 2 * ((2 * bu + 3) * kU * (double)K + kU * k.shift);
    }
    case KernelType::InverseSquare: return 2 * (3 * kU * (double)K + kU * k.shift);
    case KernelType::CubicSpline: return 2 * 7 * kU * (double)K;  // cubicSplinePieces
    }
    return 0;
}

/// Deterministic points of interest in a, plus random ones.
std::vector<double> samplePoints(const Kernel& k, std::mt19937_64& rng) {
    double third = 1.0 / 3;
    std::vector<double> pts = {0,
                               1e-8,
                               0.1,
                               0.25,
                               nextDown(third),
                               third,
                               nextUp(third),
                               0.5,
                               0.75,
                               0.9,
                               0.999,
                               1 - 1e-9,
                               nextDown(1.0),
                               1,
                               nextUp(1.0),
                               1.5,
                               2,
                               10};
    if (k.aCut > 0 && std::isfinite(k.aCut)) {
        for (double f : {0.5, 1 - 1e-6, 1 - 1e-9, 1.0, 1 + 1e-9, 2.0}) pts.push_back(k.aCut * f);
        pts.push_back(nextDown(k.aCut));
        pts.push_back(nextUp(k.aCut));
    }
    testing::Uniform u(0, 1.2 * std::max(1.0, k.aCut));
    for (int i = 0; i < 300; ++i) pts.push_back(u(rng));
    return pts;
}

/// Largest reference |K'| over n + 1 evenly spaced points of [a0, a1] (a0 <= a1 <= aCut).
LD sampledMaxSlope(const KernelSpec& s, double a0, double a1, int n) {
    LD m = 0;
    for (int i = 0; i <= n; ++i) {
        LD a = i == n ? (LD)a1 : a0 + ((LD)a1 - a0) * i / n;
        m = std::max(m, refSlope(s, a));
    }
    return m;
}

}  // namespace

TEST_CASE("kernel names and spec equality", "[kernels]") {
    CHECK(std::string(kernelName(KernelType::Wyvill)) == "wyvill");
    CHECK(std::string(kernelName(KernelType::Poly)) == "poly");
    CHECK(std::string(kernelName(KernelType::Metaball)) == "metaball");
    CHECK(std::string(kernelName(KernelType::Blinn)) == "blinn");
    CHECK(std::string(kernelName(KernelType::InverseSquare)) == "inverse_square");
    CHECK(std::string(kernelName(KernelType::CubicSpline)) == "cubic_spline");

    // Only the parameters the type uses take part
    KernelSpec w1 = KernelSpec::wyvill(), w2 = KernelSpec::wyvill();
    w2.exponent = 7;
    w2.blobbiness = 9;
    CHECK(w1 == w2);
    CHECK(KernelSpec::poly(2) == KernelSpec::poly(2));
    CHECK(KernelSpec::poly(2) != KernelSpec::poly(3));
    KernelSpec p2 = KernelSpec::poly(2);
    p2.blobbiness = 17;
    CHECK(p2 == KernelSpec::poly(2));
    CHECK(KernelSpec::blinn(3) == KernelSpec::blinn(3));
    CHECK(KernelSpec::blinn(3) != KernelSpec::blinn(3.5));
    KernelSpec b3 = KernelSpec::blinn(3);
    b3.exponent = 11;
    CHECK(b3 == KernelSpec::blinn(3));
    CHECK(KernelSpec::metaball() == KernelSpec::metaball());
    CHECK(KernelSpec::inverseSquare() == KernelSpec::inverseSquare());
    CHECK(KernelSpec::wyvill() != KernelSpec::metaball());
    CHECK(KernelSpec::poly(3) != KernelSpec::wyvill());  // same default exponent, other type
    CHECK(KernelSpec::blinn(3) != KernelSpec::inverseSquare());
    CHECK(KernelSpec::cubicSpline() == KernelSpec::cubicSpline());
    CHECK(KernelSpec::cubicSpline() != KernelSpec::metaball());
    KernelSpec cs = KernelSpec::cubicSpline();
    cs.exponent = 5;
    cs.blobbiness = 0.25;
    CHECK(cs == KernelSpec::cubicSpline());  // no parameters
    CHECK(KernelSpec::wyvill().compact());
    CHECK(KernelSpec::poly(4).compact());
    CHECK(KernelSpec::metaball().compact());
    CHECK(KernelSpec::cubicSpline().compact());
    CHECK_FALSE(KernelSpec::blinn(2).compact());
    CHECK_FALSE(KernelSpec::inverseSquare().compact());
}

TEST_CASE("kernel resolve: cutoff radius and shift", "[kernels]") {
    for (const Config& c : allConfigs()) {
        INFO(c.name);
        Kernel k = c.kernel();
        CHECK(k.type == c.spec.type);
        CHECK(k.support() == k.aCut);
        if (!c.cut()) {
            CHECK(k.aCut == 1);
            CHECK(k.shift == 0);
            continue;
        }
        // sqrt(ln(x) / b) and sqrt(x): a handful of roundings, relative
        LD ref = refACut(c);
        CHECK(std::fabs(k.aCut - ref) <= 8 * kU * ref);
        CHECK(std::fabs(k.shift - refShift(c)) <= kU * refShift(c));
        // Defining property: |s| K(aCut) = tau. The argument aCut carries a relative error of a
        // few u, which K amplifies by |a K'(a) / K(a)| (2 b a^2 for Blinn, 2 for 1/a^2).
        LD sK = c.absStrength() * refUncut(c.spec, k.aCut);
        LD amplification = c.spec.type == KernelType::Blinn
                               ? 2 * c.spec.blobbiness * (LD)k.aCut * k.aCut
                               : 2.0L;
        CHECK(std::fabs(sK / c.threshold - 1) <= 16 * kU * (1 + amplification));
    }

    // Compact kernels ignore strength and threshold
    Kernel w = Kernel::resolve(KernelSpec::wyvill(), 1e-9, 1);
    CHECK(w.aCut == 1);
    CHECK(w.shift == 0);
    CHECK(w.value(0) == 1);

    // |s| <= tau: identically zero, for every argument
    for (KernelSpec spec : {KernelSpec::blinn(3), KernelSpec::inverseSquare()}) {
        for (double s : {0.5, -0.5, 1.0}) {
            INFO(kernelName(spec.type) << " s=" << s);
            Kernel z = Kernel::resolve(spec, s, 1);
            CHECK(z.aCut == 0);
            CHECK(z.shift == 1 / std::fabs(s));
            for (double a : {0.0, 1e-300, 0.1, 1.0, 10.0}) {
                CHECK(z.value(a) == 0);
                CHECK(z.valueSq(a * a) == 0);
                CHECK(z.derivative(a) == 0);
                CHECK(z.derivativeSq(a * a) == 0);
                double d = 7;
                CHECK(z.valueDerivativeSq(a * a, d) == 0);
                CHECK(d == 0);
            }
            CHECK(z.lipschitz() == 0);
            CHECK(z.lipschitz(0, 5) == 0);
            Interval r = z.range(0, 5);
            CHECK(r.lo == 0);
            CHECK(r.hi == 0);
        }
    }

    // Extreme but valid strengths and thresholds give finite, non-NaN cutoffs. They lie beyond
    // the range where the kernels raise no floating-point exception (1/a^2 overflows for
    // a < 1e-154): the traps are paused.
    testing::FpTrapsPaused paused;
    struct Extreme {
        double s, t;
    };
    for (KernelSpec spec : {KernelSpec::blinn(0.5), KernelSpec::blinn(10), KernelSpec::inverseSquare()}) {
        for (Extreme e : {Extreme{1e308, 1e-308}, Extreme{1e-300, 1e-310}, Extreme{nextUp(1.0), 1},
                          Extreme{1e300, 1e-20}, Extreme{1, 1e-300}}) {
            INFO(kernelName(spec.type) << " s=" << e.s << " tau=" << e.t);
            Kernel k = Kernel::resolve(spec, e.s, e.t);
            CHECK(std::isfinite(k.aCut));
            CHECK(k.aCut > 0);
            CHECK(std::isfinite(k.shift));
            for (double a : {0.0, 1e-200, 0.5 * k.aCut, nextDown(k.aCut), k.aCut}) {
                CHECK_FALSE(std::isnan(k.value(a)));
                CHECK_FALSE(std::isnan(k.derivative(a)));
                CHECK_FALSE(std::isnan(k.valueSq(a * a)));
                CHECK_FALSE(std::isnan(k.derivativeSq(a * a)));
                CHECK_FALSE(std::isnan(k.lipschitz(a, k.aCut)));
                Interval r = k.range(a, k.aCut);
                CHECK_FALSE(std::isnan(r.lo));
                CHECK_FALSE(std::isnan(r.hi));
            }
            CHECK_FALSE(std::isnan(k.lipschitz()));
        }
    }
}

TEST_CASE("kernel values match the closed forms", "[kernels]") {
    // The factored Wyvill reference equals the contract's expanded polynomial (long double,
    // terms of size <= 22/9: absolute rounding a few 2^-64).
    for (int i = 0; i <= 1000; ++i) {
        LD a = i / 1000.0L;
        INFO("a=" << (double)a);
        CHECK(std::fabs(wyvillExpanded(a) - wyvillFactored(a)) <= 64 * LDBL_EPSILON);
    }

    std::mt19937_64 rng(11);
    for (const Config& c : allConfigs()) {
        Kernel k = c.kernel();
        for (double a : samplePoints(k, rng)) {
            INFO(c.name << " a=" << a);
            LD ref = refValue(c, k, a);
            double v = k.value(a);
            REQUIRE_FALSE(std::isnan(v));
            if (ref > std::numeric_limits<double>::max()) {
                CHECK(std::isinf(v));
                continue;
            }
            CHECK(std::fabs(v - ref) <= valueTolerance(c, k, a));
            CHECK(v >= 0);
            if (!(a < k.aCut)) CHECK(v == 0);

            // valueSq at u = a^2 rounded to double: the reference is taken at that exact u.
            // Metaball's and the cubic spline's square root a = sqrt(u) is off by u/2 ulp, which
            // K amplifies by |K'| a.
            double uSq = a * a;
            LD aSq = std::sqrt((LD)uSq);
            double vSq = k.valueSq(uSq);
            LD refSq = (LD)uSq < (LD)k.aCut * k.aCut ? refUncutSq(c.spec, uSq) - refShift(c) : 0;
            if (refSq > std::numeric_limits<double>::max()) {
                CHECK(std::isinf(vSq));
                continue;
            }
            double tolSq = valueTolerance(c, k, (double)aSq);
            if (c.spec.type == KernelType::Metaball || c.spec.type == KernelType::CubicSpline)
                tolSq += 2 * kU * (double)(refSlope(c.spec, aSq) * aSq);
            // Cut kernels: the support test u < aCut^2 rounds aCut^2; within that rounding of
            // the cut both values are within |K'(aCut)| aCut u of 0.
            if (c.cut()) tolSq += 4 * kU * (double)(refSlope(c.spec, k.aCut) * k.aCut);
            CHECK(std::fabs(vSq - refSq) <= tolSq);

            // valueDerivativeSq returns the same two numbers (up to a rounding of each)
            double dKdu = 0;
            double vd = k.valueDerivativeSq(uSq, dKdu);
            CHECK(std::fabs(vd - vSq) <= 2 * kU * std::fabs(vSq));
            double dSq = k.derivativeSq(uSq);
            if (std::isinf(dSq))
                CHECK(dKdu == dSq);
            else
                CHECK(std::fabs(dKdu - dSq) <= 2 * kU * std::fabs(dSq));
        }
    }
}

TEST_CASE("kernel value and valueSq agree where a^2 is exact", "[kernels]") {
    // On a = j / 1024 the square is exact, so value(a) and valueSq(a^2) evaluate the same
    // number; they may differ by the rounding bounds of both.
    for (const Config& c : allConfigs()) {
        Kernel k = c.kernel();
        double top = 1.1 * std::max(1.0, std::min(k.aCut, 50.0));
        for (int j = 0; j / 1024.0 <= top; ++j) {
            double a = j / 1024.0;
            INFO(c.name << " a=" << a);
            double v = k.value(a), vs = k.valueSq(a * a);
            if (std::isinf(v)) {
                CHECK(std::isinf(vs));
                continue;
            }
            CHECK(std::fabs(v - vs) <= 2 * valueTolerance(c, k, a));
            // dK/da = 2 a dK/du: the same closed form evaluated two ways
            double d = k.derivative(a), ds = k.derivativeSq(a * a);
            double bu = c.spec.type == KernelType::Blinn ? c.spec.blobbiness * a * a : 0;
            double tol = (4 * (c.spec.exponent + 8) + 8 * bu) * kU * std::fabs(d);
            CHECK(std::fabs(d - 2 * a * ds) <= tol);
        }
    }
}

TEST_CASE("kernel derivative matches finite differences", "[kernels]") {
    // Fourth-order central differences (Richardson) of the long double reference, step h:
    // truncation h^4 |K^(5)| / 30 and rounding ~ 2^-64 |K| / h, both below 1e-11 relative for
    // these kernels and steps, well inside the tolerance of 1e-9 relative + 1e-12.
    std::mt19937_64 rng(5);
    for (const Config& c : allConfigs()) {
        Kernel k = c.kernel();
        double top = std::min(k.aCut, 50.0);
        testing::Uniform u(0, 1.05 * top);
        std::vector<double> pts;
        for (int i = 0; i < 400; ++i) pts.push_back(u(rng));
        for (double a : {0.0, 0.1, 0.2, 0.4, 0.5, 0.7, 0.95}) pts.push_back(a * top);
        for (double a : pts) {
            INFO(c.name << " a=" << a);
            double d = k.derivative(a);
            if (!(a < k.aCut)) {
                CHECK(d == 0);
                CHECK(k.derivativeSq(a * a) == 0);
                continue;
            }
            if (c.spec.type == KernelType::InverseSquare && a < 0.05) continue;
            LD h = c.spec.type == KernelType::InverseSquare ? 1e-4L * a : 1e-4L;
            // Keep the stencil off the kinks: 0 (K even in a: fine), 1/3 (metaball's K''
            // jumps), 1/2 (the cubic spline's K''' jumps from 36 to -12: the stencil's error
            // across it is of order 48 h^2, 5e-7), 1 and aCut (support end)
            auto near = [&](LD x) { return std::fabs(a - x) < 3 * h; };
            if (near(1.0L / 3) && c.spec.type == KernelType::Metaball) continue;
            if (near(0.5L) && c.spec.type == KernelType::CubicSpline) continue;
            if (near(1) || near(k.aCut)) continue;
            auto f = [&](LD x) { return refUncut(c.spec, std::fabs(x)); };
            LD fd = (8 * (f(a + h) - f(a - h)) - (f(a + 2 * h) - f(a - 2 * h))) / (12 * h);
            CHECK(std::fabs(d - fd) <= 1e-9 * std::fabs(fd) + 1e-12);
            // The hand-differentiated reference slope used below is right too
            CHECK(std::fabs(refSlope(c.spec, a) - std::fabs(fd)) <= 1e-9 * std::fabs(fd) + 1e-12);
            CHECK(d <= 0);  // decreasing
        }
    }
}

TEST_CASE("kernel global Lipschitz bound is a tight upper bound", "[kernels]") {
    // Dense sampling with 1e5 intervals: near a smooth peak the sampled maximum falls short of
    // the true one by at most |f''| (aCut / 2e5)^2 / 2, below 1e-8 relative here.
    for (const Config& c : allConfigs()) {
        INFO(c.name);
        Kernel k = c.kernel();
        if (c.spec.type == KernelType::InverseSquare) {
            CHECK(std::isinf(k.lipschitz()));
            continue;
        }
        LD m = sampledMaxSlope(c.spec, 0, k.aCut, 100000);
        double L = k.lipschitz();
        CHECK(L >= m);
        // Metaball's slope has a corner at the peak: first-order sampling error 6 (1e-5 / 2)
        LD kink = c.spec.type == KernelType::Metaball ? 3e-5L : 0;
        CHECK(L <= m * (1 + 1e-6) + kink);
    }

    // Values from the research notes (4 decimals) and their closed forms
    CHECK(std::fabs(Kernel::resolve(KernelSpec::wyvill(), 1, 1).lipschitz() - 1.5834) <= 5e-5);
    double l2 = Kernel::resolve(KernelSpec::poly(2), 1, 1).lipschitz();
    CHECK(std::fabs(l2 - 1.5396) <= 5e-5);
    CHECK(std::fabs(l2 - 8 / (3 * std::sqrt(3.0))) <= 1e-14);
    double l3 = Kernel::resolve(KernelSpec::poly(3), 1, 1).lipschitz();
    CHECK(std::fabs(l3 - 1.7173) <= 5e-5);
    CHECK(std::fabs(l3 - 6 / std::sqrt(5.0) * 16 / 25) <= 1e-14);
    CHECK(Kernel::resolve(KernelSpec::metaball(), 1, 1).lipschitz() == 2);
    CHECK(Kernel::resolve(KernelSpec::poly(1), 1, 1).lipschitz() == 2);
    CHECK(Kernel::resolve(KernelSpec::cubicSpline(), 1, 1).lipschitz() == 2);  // |K'(1/3)|
    // Blinn with b = 4: sqrt(8) e^(-1/2) = 1.7155 (peak inside the support)
    double l4 = Kernel::resolve(KernelSpec::blinn(4), 1, 1e-6).lipschitz();
    CHECK(std::fabs(l4 - 1.7155) <= 5e-5);
    CHECK(l4 >= std::sqrt(8.0L) * std::exp(-0.5L));
}

TEST_CASE("kernel local Lipschitz bound over ranges", "[kernels]") {
    // 1e4 intervals per range: sampled maximum within 8 (w / 1e4)^2 relative of the true one
    // (|f''/f| <= 64 at the peak of these slopes), below 1e-6 for widths w <= 4.5.
    std::mt19937_64 rng(17);
    testing::Uniform u01(0, 1);
    for (const Config& c : allConfigs()) {
        Kernel k = c.kernel();
        double top = std::min(k.aCut, 50.0);
        for (int trial = 0; trial < 60; ++trial) {
            double a0, a1;
            switch (trial % 5) {
            case 0:  // anywhere, may stick out of the support
                a0 = 1.3 * top * u01(rng);
                a1 = 1.3 * top * u01(rng);
                break;
            case 1:  // narrow
                a0 = top * u01(rng);
                a1 = a0 + 1e-3 * u01(rng);
                break;
            case 2:  // a point
                a0 = a1 = top * u01(rng);
                break;
            case 3:  // beyond the support: 0
                a0 = top * (1 + u01(rng));
                a1 = a0 + u01(rng);
                break;
            default:  // from 0
                a0 = 0;
                a1 = top * u01(rng);
            }
            if (a0 > a1) std::swap(a0, a1);
            if (c.spec.type == KernelType::InverseSquare) a0 = std::max(a0, 0.05 * top);
            if (a1 < a0) a1 = a0;
            INFO(c.name << " trial " << trial << " [" << a0 << ", " << a1 << "]");
            double L = k.lipschitz(a0, a1);
            double lo = a0, hi = std::min(a1, k.aCut);
            if (lo > hi) {
                CHECK(L == 0);
                continue;
            }
            LD m = sampledMaxSlope(c.spec, lo, hi, 10000);
            CHECK(L >= m);
            // Metaball's |K'| has a corner at its peak 1/3 (6a, then 3 (1 - a)): there the
            // sampled maximum is only within 6 (spacing / 2) of the true one.
            LD kink = c.spec.type == KernelType::Metaball ? 3 * ((LD)hi - lo) / 10000 : 0;
            CHECK(L <= m * (1 + 1e-6) + kink);
            if (c.spec.type != KernelType::InverseSquare) CHECK(L <= k.lipschitz());
        }
        if (c.spec.type == KernelType::InverseSquare) CHECK(std::isinf(k.lipschitz(0, 1)));
        CHECK(k.lipschitz(0, k.aCut) == k.lipschitz());
    }
    // Next to metaball's peak the end-point bound does not pass the global bound 2, and is
    // still above the slope there
    Kernel m = Kernel::resolve(KernelSpec::metaball(), 1, 1);
    for (double a : {nextDown(1.0 / 3), nextUp(1.0 / 3), 1.0 / 3}) {
        INFO("a=" << a);
        double L = m.lipschitz(a, a);
        CHECK(L <= 2);
        CHECK(L >= refSlope(KernelSpec::metaball(), a));
    }
}

TEST_CASE("kernel range contains every value in the interval", "[kernels]") {
    std::mt19937_64 rng(23);
    testing::Uniform u01(0, 1);
    for (const Config& c : allConfigs()) {
        Kernel k = c.kernel();
        double top = std::min(k.aCut, 50.0);
        for (int trial = 0; trial < 60; ++trial) {
            double a0 = 1.2 * top * u01(rng), a1 = 1.2 * top * u01(rng);
            if (trial % 4 == 1) a1 = a0 + 1e-6 * u01(rng);
            if (trial % 4 == 2) a0 = 0;
            if (trial % 4 == 3) a1 = a0;
            if (a0 > a1) std::swap(a0, a1);
            INFO(c.name << " trial " << trial << " [" << a0 << ", " << a1 << "]");
            Interval r = k.range(a0, a1);
            REQUIRE(r.lo <= r.hi);
            CHECK(r.lo >= 0);
            for (int i = 0; i <= 1000; ++i) {
                double a = i == 1000 ? a1 : a0 + (a1 - a0) * (i / 1000.0);
                double v = k.value(a);
                LD ref = refValue(c, k, a);
                CHECK(r.contains(v));
                CHECK(((LD)r.lo <= ref && ref <= (LD)r.hi));
            }
            // Tight: the ends are the values at the ends, widened by a few rounding bounds
            double vHi = k.value(a0), vLo = k.value(std::min(a1, k.aCut));
            if (std::isfinite(vHi)) CHECK(r.hi <= vHi + 4 * valueTolerance(c, k, a0) + 1e-300);
            CHECK(r.lo >= vLo - 4 * valueTolerance(c, k, std::min(a1, k.aCut)) - 1e-300);
        }
    }
}

TEST_CASE("kernel polynomial coefficients", "[kernels]") {
    double coeff[17];
    // Wyvill
    Kernel w = Kernel::resolve(KernelSpec::wyvill(), 1, 1);
    REQUIRE(w.isPolynomial());
    REQUIRE(w.polynomialCoefficients(coeff) == 4);
    CHECK(coeff[0] == 1);
    CHECK(coeff[1] == -22.0 / 9);
    CHECK(coeff[2] == 17.0 / 9);
    CHECK(coeff[3] == -4.0 / 9);
    // Poly: signed binomial coefficients from Pascal's triangle, exact
    for (int kx = 1; kx <= 16; ++kx) {
        INFO("k=" << kx);
        Kernel p = Kernel::resolve(KernelSpec::poly(kx), 1, 1);
        REQUIRE(p.isPolynomial());
        REQUIRE(p.polynomialCoefficients(coeff) == kx + 1);
        std::vector<std::vector<double>> pascal(kx + 1);
        for (int n = 0; n <= kx; ++n) {
            pascal[n].assign(n + 1, 1);
            for (int i = 1; i < n; ++i) pascal[n][i] = pascal[n - 1][i - 1] + pascal[n - 1][i];
        }
        for (int i = 0; i <= kx; ++i) CHECK(coeff[i] == (i % 2 ? -1 : 1) * pascal[kx][i]);
    }
    // Not polynomial, or out of the supported exponents
    for (KernelSpec s : {KernelSpec::metaball(), KernelSpec::blinn(3), KernelSpec::inverseSquare(),
                         KernelSpec::cubicSpline()}) {
        Kernel k = Kernel::resolve(s, 1, 1e-3);
        CHECK_FALSE(k.isPolynomial());
        CHECK(k.polynomialCoefficients(coeff) == 0);
    }
    Kernel p17 = Kernel::resolve(KernelSpec::poly(17), 1, 1);
    CHECK(p17.polynomialCoefficients(coeff) == 0);
    CHECK_FALSE(p17.isPolynomial());  // true only with coefficients
    CHECK(p17.value(0.5) == std::pow(0.75, 17));  // still evaluates

    // The coefficients reproduce value(a) (long double sum: absolute error below
    // sum |c_i| u^i 2^-62; the double value has its own bound; the rounded Wyvill
    // coefficients add sum |c_i| u^i u).
    std::mt19937_64 rng(29);
    testing::Uniform u01(0, 1);
    for (const Config& c : allConfigs()) {
        Kernel k = c.kernel();
        int n = k.polynomialCoefficients(coeff);
        if (n == 0) continue;
        for (int trial = 0; trial < 500; ++trial) {
            double a = trial == 0 ? 0 : (trial == 1 ? nextDown(1.0) : u01(rng));
            INFO(c.name << " a=" << a);
            LD u = (LD)a * a, sum = 0, absSum = 0, ui = 1;
            for (int i = 0; i < n; ++i) {
                sum += coeff[i] * ui;
                absSum += std::fabs(coeff[i]) * ui;
                ui *= u;
            }
            double tol = valueTolerance(c, k, a) + (double)(absSum * (4 * LDBL_EPSILON + kU));
            CHECK(std::fabs(k.value(a) - sum) <= tol);
        }
    }
}

TEST_CASE("kernel known values", "[kernels]") {
    // Research notes, table of classic kernels: f(R/2) and the surface radius at T = 0.5
    Kernel w = Kernel::resolve(KernelSpec::wyvill(), 1, 1);
    CHECK(w.value(0.5) == 0.5);  // exact: 1 - 1/144 + 17/144 - 88/144 = 72/144
    CHECK(w.valueSq(0.25) == 0.5);
    CHECK(w.value(0) == 1);
    CHECK(w.value(1) == 0);
    CHECK(w.derivative(0) == 0);
    CHECK(std::fabs(Kernel::resolve(KernelSpec::metaball(), 1, 1).value(0.5) - 0.375) <= kU);
    CHECK(Kernel::resolve(KernelSpec::poly(2), 1, 1).value(0.5) == 0.5625);
    CHECK(Kernel::resolve(KernelSpec::poly(3), 1, 1).value(0.5) == 0.421875);
    // Metaball: C^1 at a = 1/3 (both pieces give K = 2/3, K' = -2)
    Kernel m = Kernel::resolve(KernelSpec::metaball(), 1, 1);
    double t = 1.0 / 3;
    CHECK(std::fabs(m.value(t) - 2.0 / 3) <= 4 * kU);
    CHECK(std::fabs(m.value(nextUp(t)) - 2.0 / 3) <= 4 * kU);
    CHECK(std::fabs(m.derivative(t) + 2) <= 4 * kU);
    CHECK(std::fabs(m.derivative(nextUp(t)) + 2) <= 4 * kU);
    // Inverse square at 0
    Kernel is = Kernel::resolve(KernelSpec::inverseSquare(), 1, 1e-6);
    CHECK(std::isinf(is.value(0)));
    CHECK(is.value(0) > 0);
    CHECK(std::isinf(is.valueSq(0)));
    CHECK(is.derivative(0) == -kInfinity);
    CHECK(is.derivativeSq(0) == -kInfinity);
    double d = 0;
    CHECK(std::isinf(is.valueDerivativeSq(0, d)));
    CHECK(d == -kInfinity);
    CHECK(std::isinf(is.range(0, 1).hi));
    CHECK(std::fabs(is.value(0.5) - (4 - 1e-6)) <= 8 * kU);
}

TEST_CASE("cut kernels are continuous at the cutoff", "[kernels]") {
    for (const Config& c : allConfigs()) {
        if (!c.cut()) continue;
        INFO(c.name);
        Kernel k = c.kernel();
        LD slope = refSlope(c.spec, k.aCut);
        CHECK(k.value(k.aCut) == 0);
        CHECK(k.value(nextUp(k.aCut)) == 0);
        CHECK(k.valueSq(k.aCut * k.aCut) == 0);
        // One ulp inside: K ~ |K'| ulp(aCut), plus the rounding of the difference K - shift
        double below = k.value(nextDown(k.aCut));
        CHECK(below >= 0);
        CHECK(below <= (double)(slope * 2 * kU * k.aCut) + valueTolerance(c, k, k.aCut));
        // A relative 1e-6 inside: first order in the step, K ~ |K'(aCut)| aCut 1e-6 to
        // relative O(1e-6) (second-order term |K''| aCut / (2 |K'|) 1e-6, below 2e-5 here)
        double a = k.aCut * (1 - 1e-6);
        double expect = (double)(slope * ((LD)k.aCut - a));
        CHECK(std::fabs(k.value(a) - expect) <= 2e-5 * expect);
    }
}

TEST_CASE("cubic spline: Monaghan's M4, its junction at a = 1/2 and the support end", "[kernels]") {
    Kernel k = Kernel::resolve(KernelSpec::cubicSpline(), 1, 1);
    // Values exact in binary: K(0) = 1, K(1/4) = 23/32, K(1/2) = 1/4, K(3/4) = 1/32, K(1) = 0
    const double at[] = {0, 0.25, 0.5, 0.75, 1}, want[] = {1, 0.71875, 0.25, 0.03125, 0};
    for (int i = 0; i < 5; ++i) {
        INFO("a=" << at[i]);
        CHECK(k.value(at[i]) == want[i]);
        CHECK(k.valueSq(at[i] * at[i]) == want[i]);
    }
    CHECK(k.derivative(0) == 0);
    CHECK(k.derivativeSq(0) == -6);  // dK/du = -3 (2 - 3a): finite at the centre
    CHECK(k.derivative(0.5) == -1.5);
    CHECK(k.derivativeSq(0.25) == -1.5);  // K'(1/2) / (2 a) = -1.5 / 1
    CHECK(std::fabs(k.derivative(1.0 / 3) + 2) <= 4 * kU);
    CHECK(k.support() == 1);
    CHECK_FALSE(k.isPolynomial());

    // Monaghan's M4 with smoothing length h, q = r / h: pi h^3 W = 1 - 3/2 q^2 + 3/4 q^3 for
    // q <= 1, (2 - q)^3 / 4 for 1 <= q <= 2, 0 beyond. With R = 2h, K(a) = pi h^3 W(2a).
    auto m4 = [](LD q) -> LD {
        if (q <= 1) return 1 - 1.5L * q * q + 0.75L * q * q * q;
        return q < 2 ? (2 - q) * (2 - q) * (2 - q) / 4 : 0;
    };
    std::mt19937_64 rng(31);
    testing::Uniform u01(0, 1.1);
    for (int i = 0; i < 2000; ++i) {
        double a = u01(rng);
        INFO("a=" << a);
        LD ref = m4(2 * (LD)a);
        CHECK(std::fabs(k.value(a) - ref) <= 2 * 7 * kU * (double)ref + 4 * LDBL_EPSILON);
    }

    // Around a = 1/2 both pieces are evaluated and the smaller taken, which rounding makes the
    // other piece within 1.2e-6 of 1/2: every a within 2^-18 (3.8e-6) of 1/2 on a grid of
    // 2^-34, and the ulps next to it, within the rounding bound of the long double closed form
    std::vector<double> nearHalf;
    for (int j = -16384; j <= 16384; ++j) nearHalf.push_back(0.5 + j * std::ldexp(1.0, -34));
    double x = 0.5, y = 0.5;
    for (int j = 0; j < 64; ++j) {
        nearHalf.push_back(x = nextUp(x));
        nearHalf.push_back(y = nextDown(y));
    }
    for (double a : nearHalf) {
        INFO("a=" << a);
        LD ref = refUncut(KernelSpec::cubicSpline(), a);
        double v = k.value(a);
        CHECK(std::fabs(v - ref) <= 2 * 7 * kU * (double)ref);
        // valueSq at the rounded square: the square root's half ulp times |K'| a on top
        double us = a * a;
        LD refSq = refUncutSq(KernelSpec::cubicSpline(), us);
        CHECK(std::fabs(k.valueSq(us) - refSq) <= 2 * 7 * kU * (double)refSq + 2 * kU * 1.5 * 0.5);
    }

    // C^2 at a = 1/2: the one-sided difference quotients of K' are means of K'' over the step,
    // 6 - 18h inside (K'' = 36a - 12) and 6 - 6h outside (K'' = 12 (1 - a)); K' itself is
    // rounded by a few ulps of 1.5, 1e-15 / h in the quotients
    for (int e = 10; e <= 20; e += 5) {
        double h = std::ldexp(1.0, -e);
        INFO("h=" << h);
        double left = (k.derivative(0.5) - k.derivative(0.5 - h)) / h;
        double right = (k.derivative(0.5 + h) - k.derivative(0.5)) / h;
        CHECK(std::fabs(left - (6 - 18 * h)) <= 1e-15 / h);
        CHECK(std::fabs(right - (6 - 6 * h)) <= 1e-15 / h);
        // and K is continuous with slope -3/2 across it: K(1/2 -+ h) = 1/4 +- 3/2 h + 3 h^2 -+ ...
        CHECK(std::fabs(k.value(0.5 - h) - (0.25 + 1.5 * h + 3 * h * h - 6 * h * h * h)) <= 4 * kU);
        CHECK(std::fabs(k.value(0.5 + h) - 2 * std::pow(0.5 - h, 3)) <= 4 * kU);
    }

    // The support end: K = 2 (1 - a)^3, K' = -6 (1 - a)^2, K'' = 12 (1 - a) all vanish at a = 1.
    // For a = 1 - 2^-e every operation is exact, in a and in u = a^2 (exact up to e = 26).
    for (int e : {4, 10, 20, 26}) {
        double h = std::ldexp(1.0, -e), a = 1 - h;
        INFO("1 - a = " << h);
        CHECK(k.value(a) == 2 * h * h * h);
        CHECK(k.valueSq(a * a) == 2 * h * h * h);
        CHECK(k.derivative(a) == -6 * h * h);
        CHECK(std::fabs(k.derivativeSq(a * a) - (-3 * h * h / a)) <= kU * 3 * h * h / a);
    }
    CHECK(k.value(nextDown(1.0)) <= 2 * std::pow(kU, 3));
    CHECK(k.value(nextDown(1.0)) > 0);
    CHECK(k.value(nextUp(1.0)) == 0);
    CHECK(k.valueSq(1) == 0);
    CHECK(k.derivativeSq(1) == 0);
}

TEST_CASE("cubic spline: SPH normalisation, the integral of K over space is pi R^3 / 8",
          "[kernels]") {
    // Closed form: the integral of K(|x| / R) over space is 4 pi R^3 times the integral of
    // K(a) a^2 over [0, 1], and
    //   int_0^1/2 (6a^5 - 6a^4 + a^2) da = 1/64 - 3/80 + 1/24 = 19/960,
    //   int_1/2^1 2 (1 - a)^3 a^2 da = 2 int_0^1/2 b^3 (1 - b)^2 db = 2 (1/64 - 1/80 + 1/384)
    //                                = 11/960,
    // together 30/960 = 1/32, so the integral is pi R^3 / 8: W = 8 / (pi R^3) K integrates to 1,
    // Monaghan's normalisation 1 / (pi h^3) of M4 with h = R / 2.
    Kernel k = Kernel::resolve(KernelSpec::cubicSpline(), 1, 1);
    auto f = [&](LD a) { return (LD)k.value((double)a) * a * a; };
    // Composite Simpson on each piece (polynomials of degree 5): error (1/2) h^4 / 180 max
    // |f''''| <= 0.5e-12 / 180 * 216 = 6e-13 for h = 1e-3, plus K's rounding 7 u K (relative)
    const int n = 500;  // intervals per piece, h = 1e-3
    LD sum = 0;
    for (LD a0 : {0.0L, 0.5L}) {
        LD h = 0.5L / n, s = f(a0) + f(a0 + 0.5L);
        for (int i = 1; i < n; ++i) s += (i % 2 ? 4 : 2) * f(a0 + i * h);
        sum += s * h / 3;
    }
    CHECK(std::fabs(sum - 1.0L / 32) <= 1e-12L);

    // The same in 3D, independent of the radial reduction: the midpoint rule on a grid of
    // cells of side c = R / 50 over [-R, R]^3, with valueSq. K(|x| / R) is C^2 everywhere; by
    // Taylor's theorem about a cell's centre (the linear term integrates to 0) the rule's error
    // on a cell is at most |H| / 2 times the integral of |x - x0|^2 over it, c^5 / 4, where |H|
    // bounds the Hessian's norm. Its eigenvalues are K''(a) / R^2 and K'(a) / (a R^2), at most
    // 12 / R^2 in magnitude (K'' = 36a - 12, K' / a = -6 (2 - 3a) inside). Only the cells that
    // meet the ball (within radius R + sqrt(3) c) count, so the error is at most
    // 12 / 8 (c / R)^2 * 4/3 pi (1 + sqrt(3) c / R)^3 R^3, 7e-3 of the integral.
    for (double R : {1.0, 0.3}) {
        INFO("R=" << R);
        const int m = 100;
        const double c = 2 * R / m, invR2 = 1 / (R * R);
        LD total = 0;
        for (int i = 0; i < m; ++i) {
            double x = -R + (i + 0.5) * c;
            for (int j = 0; j < m; ++j) {
                double y = -R + (j + 0.5) * c;
                for (int l = 0; l < m; ++l) {
                    double z = -R + (l + 0.5) * c;
                    total += k.valueSq((x * x + y * y + z * z) * invR2);
                }
            }
        }
        total *= (LD)c * c * c;
        LD exact = kPi * (LD)R * R * R / 8;
        LD rel = c / R;
        LD bound = 12.0L / 8 * rel * rel * 4.0L / 3 * kPi * std::pow(1 + std::sqrt(3.0L) * rel, 3) *
                   (LD)R * R * R;
        INFO("grid integral " << (double)total << " exact " << (double)exact);
        CHECK(std::fabs(total - exact) <= bound);
        // Normalised as the SPH kernel W = 8 / (pi R^3) K
        CHECK(std::fabs(total * 8 / (kPi * (LD)R * R * R) - 1) <= bound / exact);
    }
}
