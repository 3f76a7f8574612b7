// Slab test truth table (reliability.md S9): d in {+-0, +-denormal, +-1, +-inf}, origins on
// each plane and around them, NaN inputs. The expected answer is the closed-box definition
// {t in [tMin, tMax] : lo <= o + t d <= hi}, evaluated per axis in long double and rounded.

#include <blobtree/raymarch/slab.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "support/fp_traps.h"

using namespace blobtree;
using LD = long double;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr LD kLDInf = std::numeric_limits<LD>::infinity();

/// The t with lo <= o + t d <= hi on one axis (d = 0: all t or none). Documented convention:
/// a component whose reciprocal overflows (the smallest denormals) is treated as +-0, i.e.
/// the ray is parallel to that slab.
bool slabReference(double o, double d, LD lo, LD hi, LD& a, LD& b) {
    if (d == 0 || std::isinf(1 / d)) {
        a = -kLDInf;
        b = kLDInf;
        return lo <= o && o <= hi;
    }
    a = (lo - o) / d;
    b = (hi - o) / d;
    if (a > b) std::swap(a, b);
    return true;
}

/// The expected overlap, rounded to double; an overlap that starts beyond the double range
/// (t0 rounds to +inf) is a miss.
bool expectedOverlap(const Ray& r, const AABB& box, double tMin, double tMax, double& t0,
                     double& t1) {
    LD a = tMin, b = tMax;
    for (int i = 0; i < 3; ++i) {
        LD sa = 0, sb = 0;
        if (!slabReference(r.o[i], r.d[i], box.lo[i], box.hi[i], sa, sb)) return false;
        a = std::max(a, sa);
        b = std::min(b, sb);
    }
    if (!(a <= b)) return false;
    t0 = (double)a;
    t1 = (double)b;
    return t0 < kInfinity && t1 > -kInfinity;
}

}  // namespace

TEST_CASE("Slab test truth table on one axis", "[raymarch][slab]") {
    // Denormal directions, whose reciprocals overflow, on purpose
    testing::FpTrapsPaused paused;
    const AABB box(Vec3(1, -1, -1), Vec3(3, 1, 1));
    const double smallDenormal = std::numeric_limits<double>::denorm_min();
    const double largeDenormal = std::numeric_limits<double>::min() - smallDenormal;
    const double dirs[] = {+0.0,          -0.0,           smallDenormal, -smallDenormal,
                           largeDenormal, -largeDenormal, 1.0,           -1.0};
    // Origins: below, on lo, inside, on hi, above
    const double origins[] = {0.0, 1.0, 2.0, 3.0, 4.0};
    const double tMins[] = {0.0, -kInfinity};
    int cases = 0;
    for (int axis = 0; axis < 3; ++axis) {
        for (double dx : dirs) {
            for (double ox : origins) {
                for (double tMin : tMins) {
                    // The other two axes: origin at the slab centre, direction +-0 or 1
                    for (int other = 0; other < 3; ++other) {
                        Ray r;
                        r.o = box.center();
                        r.d = Vec3(other == 0 ? 0.0 : (other == 1 ? -0.0 : 0.25),
                                   other == 0 ? -0.0 : 0.125, 0.0);
                        // Put the tested component on `axis`
                        Vec3 o = r.o, d = r.d;
                        std::swap(d[0], d[axis]);
                        o[axis] = ox - 1 + box.lo[axis];
                        d[axis] = dx;
                        r.o = o;
                        r.d = d;
                        double e0 = 0, e1 = 0, t0 = 0, t1 = 0;
                        bool expected = expectedOverlap(r, box, tMin, kInfinity, e0, e1);
                        bool got = intersectAABB(r, box, tMin, kInfinity, t0, t1);
                        INFO("axis " << axis << " o=" << r.o.transpose() << " d=" << r.d.transpose()
                                     << " tMin=" << tMin);
                        ++cases;
                        REQUIRE(got == expected);
                        if (!got) continue;
                        // t0 exact up to the rounding of (b - o) * (1/d); t1 enlarged, not shrunk
                        if (std::isfinite(e0))
                            CHECK(std::fabs(t0 - e0) <= 4 * kMachineEpsilon * std::fabs(e0));
                        else
                            CHECK(t0 == e0);
                        if (std::isfinite(e1)) {
                            CHECK(t1 >= e1 - 4 * kMachineEpsilon * std::fabs(e1));
                            CHECK(t1 <= e1 + 4 * gamma(3) * std::fabs(e1));
                            CHECK(t1 >= e1);
                        } else {
                            CHECK(t1 == e1);
                        }
                    }
                }
            }
        }
    }
    CHECK(cases == 3 * 8 * 5 * 2 * 3);
}

TEST_CASE("Slab test: origins on edges and corners, rays inside face planes", "[raymarch][slab]") {
    const AABB box(Vec3(-1, -1, -1), Vec3(1, 1, 1));
    // Every combination of origin coordinate in {-2, -1, 0, 1, 2} and direction component in
    // {-1, -0, +0, +1}: 125 * 64 rays, compared with the closed-box definition
    const double coords[] = {-2, -1, 0, 1, 2};
    const double comps[] = {-1.0, -0.0, 0.0, 1.0};
    int hits = 0;
    for (double ox : coords)
        for (double oy : coords)
            for (double oz : coords)
                for (double dx : comps)
                    for (double dy : comps)
                        for (double dz : comps) {
                            Ray r(Vec3(ox, oy, oz), Vec3(dx, dy, dz));
                            double e0 = 0, e1 = 0, t0 = 0, t1 = 0;
                            bool expected = expectedOverlap(r, box, 0, kInfinity, e0, e1);
                            bool got = intersectAABB(r, box, 0, kInfinity, t0, t1);
                            INFO("o=" << r.o.transpose() << " d=" << r.d.transpose());
                            REQUIRE(got == expected);
                            if (got) {
                                ++hits;
                                CHECK(t0 == e0);
                                CHECK(t1 >= e1);
                            }
                        }
    CHECK(hits > 0);
}

TEST_CASE("Slab test: NaN and infinite inputs never hit", "[raymarch][slab]") {
    testing::FpTrapsPaused paused;  // NaN and infinite inputs, on purpose
    const AABB box(Vec3(-1, -1, -1), Vec3(1, 1, 1));
    double t0 = 0, t1 = 0;
    for (int i = 0; i < 3; ++i) {
        Ray r(Vec3(0, 0, 0), Vec3(0.3, 0.4, 0.5));
        r.o[i] = kNaN;
        CHECK_FALSE(intersectAABB(r, box, 0, kInfinity, t0, t1));
        r = Ray(Vec3(0, 0, 0), Vec3(0.3, 0.4, 0.5));
        r.d[i] = kNaN;
        CHECK_FALSE(intersectAABB(r, box, 0, kInfinity, t0, t1));
        // Infinite direction or origin components: the ray is rejected (documented)
        r = Ray(Vec3(0, 0, 0), Vec3(0.3, 0.4, 0.5));
        r.d[i] = kInfinity;
        CHECK_FALSE(intersectAABB(r, box, 0, kInfinity, t0, t1));
        r.d[i] = -kInfinity;
        CHECK_FALSE(intersectAABB(r, box, 0, kInfinity, t0, t1));
        r = Ray(Vec3(0, 0, 0), Vec3(0.3, 0.4, 0.5));
        r.o[i] = -kInfinity;
        CHECK_FALSE(intersectAABB(r, box, 0, kInfinity, t0, t1));
        // NaN box coordinates
        AABB bad = box;
        bad.lo[i] = kNaN;
        CHECK_FALSE(
            intersectAABB(Ray(Vec3(0, 0, 0), Vec3(0.3, 0.4, 0.5)), bad, 0, kInfinity, t0, t1));
        bad = box;
        bad.hi[i] = kNaN;
        CHECK_FALSE(
            intersectAABB(Ray(Vec3(0, 0, 0), Vec3(0.3, 0.4, 0.5)), bad, 0, kInfinity, t0, t1));
    }
    Ray r(Vec3(0, 0, 0), Vec3(0.3, 0.4, 0.5));
    CHECK_FALSE(intersectAABB(r, box, kNaN, kInfinity, t0, t1));
    CHECK_FALSE(intersectAABB(r, box, 0, kNaN, t0, t1));
    // The empty box never hits; the entire box always does
    CHECK_FALSE(intersectAABB(r, AABB(), -kInfinity, kInfinity, t0, t1));
    REQUIRE(intersectAABB(r, AABB::entire(), 0, kInfinity, t0, t1));
    CHECK(t0 == 0);
    CHECK(t1 == kInfinity);
    // A zero direction from inside: the whole range (the ray stays at the origin)
    REQUIRE(intersectAABB(Ray(Vec3(0, 0, 0), Vec3(0, 0, 0)), box, 0, 5, t0, t1));
    CHECK(t0 == 0);
    CHECK(t1 == 5);
}

TEST_CASE("Slab test: tFar inflation keeps grazing hits of random rays", "[raymarch][slab]") {
    // Rays aimed at points of the box surface from up to 1e4 box sizes away: wherever the
    // closed-box overlap (long double) is non-empty, the test must hit and its t1 must not
    // fall short of the exact exit (Ize 2013's guarantee for positive t)
    std::uint64_t state = 12345;
    auto next = [&]() {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        return (double)(state >> 11) * 0x1.0p-53;
    };
    int failures = 0, hits = 0;
    for (int trial = 0; trial < 100000; ++trial) {
        double s = std::pow(10.0, 6 * next() - 3);
        Vec3 c(next() - 0.5, next() - 0.5, next() - 0.5);
        c *= 100 * s;
        AABB box(c - Vec3::Constant(s), c + Vec3::Constant(s));
        Vec3 p = c + s * Vec3(2 * next() - 1, 2 * next() - 1, 2 * next() - 1);
        int face = trial % 3;
        p[face] = (trial / 3) % 2 ? box.hi[face] : box.lo[face];
        Vec3 o =
            p + s * std::pow(10.0, 4 * next()) * Vec3(next() - 0.5, next() - 0.5, next() - 0.5);
        Ray r(o, p - o);
        double e0 = 0, e1 = 0, t0 = 0, t1 = 0;
        bool expected = expectedOverlap(r, box, 0, kInfinity, e0, e1);
        bool got = intersectAABB(r, box, 0, kInfinity, t0, t1);
        if (!expected) continue;
        ++hits;
        if (!got || t1 < e1 || t0 > e0 + 4 * kMachineEpsilon * std::fabs(e0)) ++failures;
    }
    CHECK(hits > 10000);
    CHECK(failures == 0);
}
