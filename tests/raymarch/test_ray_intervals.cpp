// CSG on ray intervals: exact list operations on hand-made cases, and for random pairs of
// ImplicitShapes of every type, points sampled along the ray are inside the union /
// intersection / difference intervals iff min / max of the shapes' F (long double,
// evaluated here from the formulas of implicit.h) says so, away from the boundaries.

#include <blobtree/raymarch/ray_intervals.h>
#include <blobtree/raymarch/shape_intervals.h>

#include <catch2/catch.hpp>

#include "reference.h"

using namespace blobtree;
using namespace blobtree::test;
using LD = long double;

namespace {

RayIntervals make(std::initializer_list<std::pair<double, double>> list) {
    RayIntervals r;
    for (const auto& p : list) r.append(p.first, p.second);
    return r;
}

std::string show(const RayIntervals& r) {
    std::ostringstream s;
    for (const RayInterval& iv : r) s << "[" << iv.t0 << "," << iv.t1 << "]";
    return s.str();
}

bool same(const RayIntervals& a, std::initializer_list<std::pair<double, double>> b) {
    if (a.size() != b.size()) return false;
    std::size_t i = 0;
    for (const auto& p : b) {
        if (a[i].t0 != p.first || a[i].t1 != p.second) return false;
        ++i;
    }
    return true;
}

/// F of implicit.h in long double.
LD referenceF(const ImplicitShape& s, const Vec3& pd) {
    LD x = pd.x(), y = pd.y(), z = pd.z();
    switch (s.type) {
        case ShapeType::Sphere:
            return sqr(x - s.center.x()) + sqr(y - s.center.y()) + sqr(z - s.center.z()) -
                   (LD)s.radius * s.radius;
        case ShapeType::Cube: {
            LD m = -1e300L;
            for (int i = 0; i < 3; ++i) {
                LD c = 0.5L * ((LD)s.lo[i] + s.hi[i]), h = 0.5L * ((LD)s.hi[i] - s.lo[i]);
                m = std::max(m, fabsl((LD)pd[i] - c) - h);
            }
            return m;
        }
        case ShapeType::Torus:
            return sqr((LD)s.major - sqrtl(x * x + y * y)) + z * z - (LD)s.minor * s.minor;
        case ShapeType::Cylinder:
            return x * x + y * y - (LD)s.radius * s.radius;
        case ShapeType::Paraboloid:
            return x * x + y * y - z;
        case ShapeType::Hyperboloid:
            return x * x + y * y - z * z - 1;
        case ShapeType::Quadric: {
            const auto& q = s.coefficients;
            return q[0] * x * x + q[1] * y * y + q[2] * z * z + q[3] * x * y + q[4] * x * z +
                   q[5] * y * z + q[6] * x + q[7] * y + q[8] * z + q[9];
        }
        case ShapeType::Superellipsoid: {
            LD e1 = s.exponents[0], e2 = s.exponents[1];
            return powl(powl(fabsl(x), 2 / e2) + powl(fabsl(y), 2 / e2), e2 / e1) +
                   powl(fabsl(z), 2 / e1) - 1;
        }
        case ShapeType::Supertoroid: {
            LD e1 = s.exponents[0], e2 = s.exponents[1];
            LD sr = powl(powl(fabsl(x), 2 / e2) + powl(fabsl(y), 2 / e2), e2 / 2);
            return powl(fabsl(sr - s.major) / s.minor, 2 / e1) + powl(fabsl(z) / s.minor, 2 / e1) -
                   1;
        }
        case ShapeType::Ratioquadric: {
            auto g = [](LD u, LD p) { return u / (p + (1 - p) * u); };
            return g(x * x, s.exponents[0]) + g(y * y, s.exponents[1]) + g(z * z, s.exponents[2]) -
                   1;
        }
        case ShapeType::Polynomial: {
            LD f = 0;
            for (const PolynomialTerm& t : s.terms)
                f += t.c * powl(x, t.i) * powl(y, t.j) * powl(z, t.k);
            return f;
        }
    }
    return 0;
}

/// Distance estimate |F| / |grad F| (central differences in long double).
LD boundaryDistance(const ImplicitShape& s, const Vec3& p) {
    LD f = referenceF(s, p);
    LD g2 = 0;
    for (int i = 0; i < 3; ++i) {
        double h = 1e-6 * (1 + std::fabs(p[i]));
        Vec3 a = p, b = p;
        a[i] += h;
        b[i] -= h;
        LD d = (referenceF(s, a) - referenceF(s, b)) / (LD)(a[i] - b[i]);
        g2 += d * d;
    }
    return g2 > 0 ? fabsl(f) / sqrtl(g2) : 1e300L;
}

const char* shapeNameLocal(ShapeType t) {
    static const char* names[] = {"sphere",      "cube",         "torus",     "cylinder",
                                  "paraboloid",  "hyperboloid",  "quadric",   "superellipsoid",
                                  "supertoroid", "ratioquadric", "polynomial"};
    return names[static_cast<int>(t)];
}

ImplicitShape randomShape(Rng& g, int type) {
    ImplicitShape s;
    s.type = static_cast<ShapeType>(type);
    switch (s.type) {
        case ShapeType::Sphere:
            s.center = Vec3(g.uniform(-1, 1), g.uniform(-1, 1), g.uniform(-1, 1));
            s.radius = g.uniform(0.5, 2);
            break;
        case ShapeType::Cube:
            s.lo = Vec3(g.uniform(-2, 0), g.uniform(-2, 0), g.uniform(-2, 0));
            s.hi = s.lo + Vec3(g.uniform(0.5, 3), g.uniform(0.5, 3), g.uniform(0.5, 3));
            break;
        case ShapeType::Torus:
        case ShapeType::Supertoroid:
            s.major = g.uniform(0.8, 1.5);
            s.minor = s.major * g.uniform(0.1, 0.6);
            s.exponents = Vec3(g.uniform(0.3, 2), g.uniform(0.3, 2), 1);
            break;
        case ShapeType::Cylinder:
            s.radius = g.uniform(0.3, 1.5);
            break;
        case ShapeType::Quadric:
            // An ellipsoid with a linear part: (x/a)^2 + (y/b)^2 + (z/c)^2 + 0.1 x - 1
            s.coefficients = {1 / sqr(g.uniform(0.5, 2)),
                              1 / sqr(g.uniform(0.5, 2)),
                              1 / sqr(g.uniform(0.5, 2)),
                              0.2,
                              0,
                              0.1,
                              0.1,
                              0,
                              0,
                              -1};
            break;
        case ShapeType::Superellipsoid:
            s.exponents = Vec3(g.uniform(0.3, 2.5), g.uniform(0.3, 2.5), 1);
            break;
        case ShapeType::Ratioquadric:
            s.exponents = Vec3(g.uniform(0.1, 1), g.uniform(0.1, 1), g.uniform(0.1, 1));
            break;
        case ShapeType::Polynomial:
            // Tanglecube scaled by 1/2: x^4 - 5 x^2 ... in 2p
            s.terms = {{16, 4, 0, 0}, {-20, 2, 0, 0}, {16, 0, 4, 0},  {-20, 0, 2, 0},
                       {16, 0, 0, 4}, {-20, 0, 0, 2}, {11.8, 0, 0, 0}};
            break;
        default:
            break;
    }
    return s;
}

}  // namespace

TEST_CASE("RayIntervals: union, intersection, difference by hand", "[raymarch][csg]") {
    RayIntervals a = make({{0, 2}, {4, 6}, {8, 10}});
    RayIntervals b = make({{1, 5}, {9, 12}});
    CHECK(same(intervalUnion(a, b), {{0, 6}, {8, 12}}));
    CHECK(same(intervalIntersection(a, b), {{1, 2}, {4, 5}, {9, 10}}));
    CHECK(same(intervalDifference(a, b), {{0, 1}, {5, 6}, {8, 9}}));
    CHECK(same(intervalDifference(b, a), {{2, 4}, {10, 12}}));
    // A difference splits one interval in two
    CHECK(same(intervalDifference(make({{0, 10}}), make({{3, 4}})), {{0, 3}, {4, 10}}));
    CHECK(same(intervalDifference(make({{0, 10}}), make({{-1, 11}})), {}));
    CHECK(same(intervalDifference(make({{0, 10}}), make({{2, 3}, {5, 6}, {9, 12}})),
               {{0, 2}, {3, 5}, {6, 9}}));
    // Touching intervals merge in a union; a point subtracted leaves the closure
    CHECK(same(intervalUnion(make({{0, 1}}), make({{1, 2}})), {{0, 2}}));
    CHECK(same(intervalDifference(make({{0, 2}}), make({{1, 1}})), {{0, 2}}));
    CHECK(same(intervalIntersection(make({{0, 1}}), make({{1, 2}})), {{1, 1}}));
    // Empty operands
    CHECK(same(intervalUnion(RayIntervals(), b), {{1, 5}, {9, 12}}));
    CHECK(same(intervalIntersection(RayIntervals(), b), {}));
    CHECK(same(intervalDifference(a, RayIntervals()), {{0, 2}, {4, 6}, {8, 10}}));
    // Unbounded intervals
    CHECK(same(intervalDifference(make({{-kInfinity, kInfinity}}), make({{0, 1}})),
               {{-kInfinity, 0}, {1, kInfinity}}));
    // Dropping short intervals (the tolerance is the caller's)
    RayIntervals c = make({{0, 1e-12}, {1, 2}, {3, 3}});
    c.dropShorterThan(1e-9);
    CHECK(same(c, {{1, 2}}));
    // More than the inline storage
    RayIntervals many;
    for (int i = 0; i < 10; ++i) many.append(2 * i, 2 * i + 1);
    CHECK(many.size() == 10);
    CHECK(intervalUnion(many, make({{0, 100}})).size() == 1);
    CHECK(intervalDifference(make({{0, 100}}), many).size() == 10);
    RayIntervals clipped = many;
    clipped.clip(2.5, 7.5);
    CHECK(same(clipped, {{2.5, 3}, {4, 5}, {6, 7}}));
}

TEST_CASE("shapeIntervals: tangent rays give no zero-length intervals", "[raymarch][csg]") {
    ImplicitShape sphere;
    sphere.type = ShapeType::Sphere;
    sphere.center = Vec3::Zero();
    sphere.radius = 1;
    RayIntervals out;
    shapeIntervals(Ray(Vec3(-5, 1, 0), Vec3(1, 0, 0)), sphere, 0, kInfinity, out);
    for (const RayInterval& iv : out) CHECK(iv.t1 > iv.t0);
    ImplicitShape cyl;
    cyl.type = ShapeType::Cylinder;
    cyl.radius = 1;
    out.clear();
    shapeIntervals(Ray(Vec3(-5, 1, 0), Vec3(1, 0, 0)), cyl, 0, kInfinity, out);
    for (const RayInterval& iv : out) CHECK(iv.t1 > iv.t0);
    // The origin inside: the interval starts at tMin
    out.clear();
    shapeIntervals(Ray(Vec3(0, 0, 0), Vec3(1, 0, 0)), sphere, 0, kInfinity, out);
    REQUIRE(out.size() == 1);
    CHECK(out[0].t0 == 0);
    CHECK(out[0].t1 == 1);
    // tMax inside the solid closes the interval at tMax
    out.clear();
    shapeIntervals(Ray(Vec3(-5, 0, 0), Vec3(1, 0, 0)), sphere, 0, 5, out);
    REQUIRE(out.size() == 1);
    CHECK(out[0].t0 == 4);
    CHECK(out[0].t1 == 5);
}

TEST_CASE("CSG intervals of random shape pairs agree with min / max of F", "[raymarch][csg]") {
    const int pairs = 6000;
    const int samples = 48;
    const int nTypes = 11;
    std::vector<long> checkedPerType(nTypes, 0), wrongPerType(nTypes, 0);
    long checked = 0, wrongU = 0, wrongI = 0, wrongD = 0, skipped = 0;
    std::string firstFailure;
    for (int trial = 0; trial < pairs; ++trial) {
        Rng g(91, trial);
        int ta = trial % nTypes, tb = g.integer(0, nTypes - 1);
        ImplicitShape A = randomShape(g, ta), B = randomShape(g, tb);
        Ray ray(3 * g.uniform() * g.unitVector() * (g.chance(0.7) ? 1.0 : 5.0), g.unitVector());
        if (g.chance(0.5)) ray.d *= std::pow(10.0, g.uniform(-2, 2));
        double tMin = g.chance(0.5) ? 0.0 : -g.uniform(0, 5) / ray.d.norm();
        double tMax = g.chance(0.5) ? kInfinity : g.uniform(1, 10) / ray.d.norm();
        RayIntervals ia, ib;
        shapeIntervals(ray, A, tMin, tMax, ia);
        shapeIntervals(ray, B, tMin, tMax, ib);
        RayIntervals u = intervalUnion(ia, ib), in = intervalIntersection(ia, ib),
                     df = intervalDifference(ia, ib);
        double tEnd = std::isfinite(tMax) ? tMax : tMin + 12 / ray.d.norm();
        // Random samples, and samples just beside every interval end (adversarial: a wrong
        // end shows up there first)
        std::vector<double> ts;
        for (int k = 0; k < samples; ++k) ts.push_back(tMin + (tEnd - tMin) * g.uniform());
        for (const RayIntervals* list : {&ia, &ib})
            for (const RayInterval& iv : *list)
                for (double e : {iv.t0, iv.t1})
                    if (std::isfinite(e))
                        for (double side : {-1.0, 1.0})
                            ts.push_back(e + side * 1e-6 * (1 + std::fabs(e)));
        for (double t : ts) {
            if (!(t >= tMin && t <= tMax)) continue;
            Vec3 p = ray.at(t);
            // Away from the boundaries: 1e-9 in distance
            if (boundaryDistance(A, p) < 1e-9 || boundaryDistance(B, p) < 1e-9) {
                ++skipped;
                continue;
            }
            bool inA = referenceF(A, p) < 0, inB = referenceF(B, p) < 0;
            ++checked;
            ++checkedPerType[ta];
            ++checkedPerType[tb];
            bool bad = false;
            if (ia.contains(t) != inA) {
                ++wrongPerType[ta];
                bad = true;
            }
            if (ib.contains(t) != inB) {
                ++wrongPerType[tb];
                bad = true;
            }
            if (u.contains(t) != (inA || inB)) {
                ++wrongU;
                bad = true;
            }
            if (in.contains(t) != (inA && inB)) {
                ++wrongI;
                bad = true;
            }
            if (df.contains(t) != (inA && !inB)) {
                ++wrongD;
                bad = true;
            }
            if (bad && firstFailure.empty()) {
                std::ostringstream s;
                s.precision(17);
                s << "trial " << trial << " types " << ta << "," << tb << " o=" << ray.o.transpose()
                  << " d=" << ray.d.transpose() << " t=" << t << " inA=" << inA << " inB=" << inB
                  << " A=" << show(ia) << " B=" << show(ib);
                firstFailure = s.str();
            }
        }
    }
    std::printf(
        "[raymarch] CSG: %ld samples checked, %ld near boundaries skipped; wrong: union %ld "
        "intersection %ld difference %ld; per type checked/wrong:",
        checked, skipped, wrongU, wrongI, wrongD);
    for (int i = 0; i < nTypes; ++i)
        std::printf(" %s %ld/%ld", shapeNameLocal(static_cast<ShapeType>(i)), checkedPerType[i],
                    wrongPerType[i]);
    std::printf("\n");
    INFO(firstFailure);
    CHECK(wrongU == 0);
    CHECK(wrongI == 0);
    CHECK(wrongD == 0);
    for (int i = 0; i < nTypes; ++i) {
        CHECK(wrongPerType[i] == 0);
        CHECK(checkedPerType[i] > 1000);
    }
}

TEST_CASE("intersectShape agrees with the first interval for every shape type", "[raymarch][csg]") {
    const int nTypes = 11;
    long mismatches = 0, hits = 0, checked = 0;
    std::string firstFailure;
    for (int trial = 0; trial < 11000; ++trial) {
        Rng g(93, trial);
        int type = trial % nTypes;
        ImplicitShape s = randomShape(g, type);
        Ray ray(10 * g.unitVector(), Vec3::Zero());
        ray.d = (Vec3(g.uniform(-1, 1), g.uniform(-1, 1), g.uniform(-1, 1)) - ray.o) *
                (g.chance(0.5) ? 1.0 : std::pow(10.0, g.uniform(-2, 2)));
        if (referenceF(s, ray.o) < 0) continue;  // origin inside an unbounded shape
        ShapeHit hit;
        bool got = intersectShape(ray, s, 0, kInfinity, hit);
        RayIntervals iv;
        shapeIntervals(ray, s, 0, kInfinity, iv);
        ++checked;
        bool expected = !iv.empty();
        bool ok = got == expected;
        if (ok && got) {
            ++hits;
            ok = std::fabs(hit.t - iv[0].t0) <= 1e-9 * (1 + std::fabs(hit.t));
        }
        if (!ok) {
            // A tangent ray may report a hit without a (dropped) zero-length interval
            if (got && !expected && boundaryDistance(s, hit.p) < 1e-9) continue;
            ++mismatches;
            if (firstFailure.empty()) {
                std::ostringstream m;
                m.precision(17);
                m << "type " << type << " o=" << ray.o.transpose() << " d=" << ray.d.transpose()
                  << " hit " << got << " t " << hit.t << " intervals " << show(iv);
                firstFailure = m.str();
            }
        }
    }
    INFO(firstFailure);
    CHECK(mismatches == 0);
    CHECK(hits > checked / 5);
}
