#include <blobtree/fields/aabb.h>
#include <blobtree/fields/interval.h>
#include <blobtree/fields/math.h>

#include <catch2/catch.hpp>
#include <cstring>
#include <limits>
#include <random>

#include "support/fp_traps.h"
#include "support/random.h"

using namespace blobtree;
using LD = long double;

TEST_CASE("solveQuadratic is accurate where the textbook formula cancels", "[math]") {
    std::mt19937_64 rng(1);
    testing::Uniform u(-1, 1);
    for (int trial = 0; trial < 100000; ++trial) {
        // Roots r0, r1 spread over many magnitudes.
        double r0 = u(rng) * std::pow(10.0, 8 * u(rng));
        double r1 = u(rng) * std::pow(10.0, 8 * u(rng));
        double a = 1 + std::fabs(u(rng));
        // Coefficients rounded to double; compare with the roots of the rounded polynomial,
        // solved in long double.
        double b = -a * (r0 + r1), c = a * r0 * r1;
        LD disc = (LD)b * b - 4 * (LD)a * c;
        if (disc < 0) continue;
        LD s = std::sqrt(disc);
        LD q = b < 0 ? -0.5L * (b - s) : -0.5L * (b + s);
        if (q == 0) continue;
        LD e0 = q / a, e1 = c / q;
        if (e0 > e1) std::swap(e0, e1);
        double t0 = 0, t1 = 0;
        REQUIRE(solveQuadratic(a, b, c, t0, t1) == 2);
        INFO("trial " << trial << " a=" << a << " b=" << b << " c=" << c);
        CHECK(std::fabs(t0 - e0) <= 8 * kMachineEpsilon * std::fabs(e0) + 1e-300);
        CHECK(std::fabs(t1 - e1) <= 8 * kMachineEpsilon * std::fabs(e1) + 1e-300);
    }
}

TEST_CASE("solveQuadratic degenerate cases", "[math]") {
    double t0, t1;
    CHECK(solveQuadratic(1, 0, 1, t0, t1) == 0);
    REQUIRE(solveQuadratic(0, 2, -4, t0, t1) == 1);
    CHECK(t0 == 2);
    CHECK(solveQuadratic(0, 0, 1, t0, t1) == 0);
    REQUIRE(solveQuadratic(1, 0, 0, t0, t1) == 2);
    CHECK(t0 == 0);
    CHECK(t1 == 0);
}

TEST_CASE("Interval operations contain every sampled result", "[math][interval]") {
    std::mt19937_64 rng(7);
    testing::Uniform u(-10, 10), w(0, 1);
    for (int trial = 0; trial < 20000; ++trial) {
        INFO("trial " << trial);
        Interval a = Interval::hull(u(rng), u(rng)), b = Interval::hull(u(rng), u(rng));
        for (int s = 0; s < 8; ++s) {
            // Endpoints a third of the time (adversarial), interior otherwise.
            double x = s % 3 == 0 ? a.lo : (s % 3 == 1 ? a.hi : a.lo + w(rng) * a.width());
            double y = s % 3 == 1 ? b.lo : (s % 3 == 2 ? b.hi : b.lo + w(rng) * b.width());
            LD X = x, Y = y;
            CHECK((a + b).contains((double)(X + Y)));
            CHECK((a - b).contains((double)(X - Y)));
            CHECK((a * b).contains((double)(X * Y)));
            if (!b.contains(0)) CHECK((a / b).contains((double)(X / Y)));
            CHECK(sqr(a).contains((double)(X * X)));
            CHECK(pow(a, 3).contains((double)(X * X * X)));
            CHECK(pow(a, 4).contains((double)(X * X * X * X)));
            CHECK(abs(a).contains(std::fabs(x)));
            CHECK(min(a, b).contains(std::min(x, y)));
            CHECK(max(a, b).contains(std::max(x, y)));
            if (x >= 0) CHECK(sqrt(a).contains((double)std::sqrt(X)));
            if (x < 5) CHECK(exp(a).contains((double)std::exp(X)));
        }
    }
}

TEST_CASE("nextUp and nextDown agree with std::nextafter", "[math]") {
    testing::FpTrapsPaused paused;  // std::nextafter raises overflow at the largest double
    const double inf = std::numeric_limits<double>::infinity();
    const double specials[] = {0.0, -0.0, inf, -inf, std::numeric_limits<double>::max(),
                               -std::numeric_limits<double>::max(), std::numeric_limits<double>::min(),
                               -std::numeric_limits<double>::min(), std::numeric_limits<double>::denorm_min(),
                               -std::numeric_limits<double>::denorm_min(), 1.0, -1.0};
    auto same = [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0 || (a == 0 && b == 0); };
    for (double x : specials) {
        INFO("x = " << x);
        CHECK(same(nextUp(x), std::nextafter(x, inf)));
        CHECK(same(nextDown(x), std::nextafter(x, -inf)));
    }
    CHECK(std::isnan(nextUp(std::nan(""))));
    CHECK(std::isnan(nextDown(std::nan(""))));
    std::mt19937_64 rng(11);
    for (int trial = 0; trial < 200000; ++trial) {
        std::uint64_t bits = rng();
        double x;
        std::memcpy(&x, &bits, sizeof x);
        if (std::isnan(x)) continue;
        INFO("bits " << bits);
        REQUIRE(same(nextUp(x), std::nextafter(x, inf)));
        REQUIRE(same(nextDown(x), std::nextafter(x, -inf)));
    }
}

TEST_CASE("Interval powers hold exact and computed powers, subnormal results included", "[math][interval]") {
    testing::FpTrapsPaused paused;  // the magnitudes reach where x^n overflows, on purpose
    std::mt19937_64 rng(12);
    testing::Uniform u(-1, 1), e(-330, 330);
    for (int trial = 0; trial < 100000; ++trial) {
        int n = 2 + trial % 15;
        // Magnitudes down to where x^n is subnormal or underflows, up to where it overflows
        double x = u(rng) * std::pow(10.0, e(rng) / n);
        double y = x * (1 + 0.01 * u(rng));
        Interval a = Interval::hull(x, y);
        Interval r = pow(a, n);
        INFO("x = " << x << " n = " << n << " -> [" << r.lo << ", " << r.hi << "]");
        for (double v : {a.lo, a.hi, 0.5 * (a.lo + a.hi)}) {
            LD exact = 1;
            for (int i = 0; i < n; ++i) exact *= LD(v);
            double computed = powInt(v, n);
            // Compare in long double: the exact power may lie beyond double's range
            REQUIRE(LD(r.lo) <= exact);
            REQUIRE(exact <= LD(r.hi));
            REQUIRE(r.contains(computed));
        }
    }
}

TEST_CASE("AABB transformed bounds every transformed point", "[math][aabb]") {
    std::mt19937_64 rng(3);
    testing::Uniform u(-1, 1);
    for (int trial = 0; trial < 1000; ++trial) {
        Affine m;
        m.A = Mat3::Random() * 3;
        m.b = Vec3::Random() * 5;
        AABB box(Vec3(u(rng), u(rng), u(rng)), Vec3::Zero());
        box.hi = box.lo + Vec3(1 + u(rng), 1 + u(rng), 1 + u(rng));
        AABB t = box.transformed(m);
        for (int i = 0; i < 8; ++i) CHECK(t.contains(m.apply(box.corner(i))));
    }
}

TEST_CASE("spectralNorm bounds |A v| / |v|", "[math]") {
    std::mt19937_64 rng(4);
    for (int trial = 0; trial < 200; ++trial) {
        Mat3 A = Mat3::Random();
        Real n = spectralNorm(A);
        for (int s = 0; s < 50; ++s) {
            Vec3 v = Vec3::Random();
            CHECK((A * v).norm() <= n * v.norm() * (1 + 1e-12));
        }
        // The bound is tight: power iteration reaches it.
        Vec3 v = Vec3::Ones();
        for (int it = 0; it < 200; ++it) v = (A.transpose() * (A * v)).normalized();
        CHECK((A * v).norm() >= n * (1 - 1e-6));
    }
}

TEST_CASE("Interval products and powers with unbounded ends stay NaN-free", "[math][interval]") {
    Interval all = Interval::entire();
    Interval p = Interval(0, 1) * all;
    CHECK(p.lo == -kInfinity);
    CHECK(p.hi == kInfinity);
    Interval z = Interval(0) * all;
    CHECK(z.lo <= 0);
    CHECK(z.hi >= 0);
    CHECK(!std::isnan(z.lo));
    CHECK(!std::isnan(z.hi));
    testing::FpTrapsPaused paused;  // 1e200^3 overflows, on purpose
    Interval big = pow(Interval(-1e200, 1e200), 3);
    CHECK(big.lo == -kInfinity);
    CHECK(big.hi == kInfinity);
    Interval even = pow(Interval(1e200, 1e201), 2);
    CHECK(even.lo == std::numeric_limits<double>::max());
    CHECK(even.hi == kInfinity);
}
