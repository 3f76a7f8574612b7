// Triangle tests: random rays against a __float128 reference (Cramer's rule on the exact
// doubles), and the watertightness test of reliability.md S1 on closed meshes.

#include <blobtree/raymarch/triangle.h>

#include <catch2/catch.hpp>
#include <map>

#include "support/fp_traps.h"

#include "reference.h"
#include "shape_stats.h"

using namespace blobtree;
using namespace blobtree::test;

namespace {

struct TriangleReference {
    bool hit = false;
    Q t = 0;
    Q margin = 0;  ///< distance from the ray to the nearest edge, or from the origin to the plane
    Q cosTheta = 0;
};

/// Distance from point p to the line o + t d.
Q pointLineDistance(const QVec& p, const QVec& o, const QVec& d) {
    QVec w = p - o;
    return norm(w - (dot(w, d) / dot(d, d)) * d);
}

/// Distance from the line o + t d to the segment ab (the ray's distance to a silhouette edge).
Q lineSegmentDistance(const QVec& o, const QVec& d, const QVec& a, const QVec& b) {
    QVec e = b - a, w0 = o - a;
    Q A = dot(d, d), B = dot(d, e), C = dot(e, e), Dd = dot(d, w0), E = dot(e, w0);
    Q den = A * C - B * B;
    Q best = qmin(pointLineDistance(a, o, d), pointLineDistance(b, o, d));
    if (den > 0) {
        Q s = (A * E - B * Dd) / den;
        if (s > 0 && s < 1) best = qmin(best, pointLineDistance(a + s * e, o, d));
    }
    return best;
}

TriangleReference triangleReference(const Ray& ray, const Vec3& v0, const Vec3& v1,
                                    const Vec3& v2) {
    TriangleReference ref;
    QVec o(ray.o), d(ray.d), p0(v0), p1(v1), p2(v2);
    QVec e1 = p1 - p0, e2 = p2 - p0;
    QVec n(e1.y * e2.z - e1.z * e2.y, e1.z * e2.x - e1.x * e2.z, e1.x * e2.y - e1.y * e2.x);
    Q nd = dot(n, d);
    Q nn = norm(n);
    ref.cosTheta = qabs(nd) / (nn * norm(d));
    Q originToPlane = qabs(dot(n, o - p0)) / nn;
    if (nd == 0) {
        ref.margin = originToPlane;
        return ref;
    }
    Q t = dot(n, p0 - o) / nd;
    QVec p = o + t * d;
    // Barycentrics by areas
    auto cross = [](const QVec& a, const QVec& b) {
        return QVec(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
    };
    Q b1 = dot(cross(p - p0, e2), n) / dot(cross(e1, e2), n);
    Q b2 = dot(cross(e1, p - p0), n) / dot(cross(e1, e2), n);
    Q b0 = 1 - b1 - b2;
    Q edgeDist = qmin(lineSegmentDistance(o, d, p0, p1),
                      qmin(lineSegmentDistance(o, d, p1, p2), lineSegmentDistance(o, d, p2, p0)));
    ref.margin = qmin(edgeDist, originToPlane);
    ref.hit = t > 0 && b0 >= 0 && b1 >= 0 && b2 >= 0;
    ref.t = t;
    return ref;
}

struct TriangleCase {
    int trial = 0;
    double size = 1;
    Vec3 c, v0, v1, v2;
    Ray ray;
    TriangleReference ref;
};

/// The random triangles and rays (built once, shared by the three tests).
const std::vector<TriangleCase>& triangleCases(int n) {
    static std::vector<TriangleCase> cases;
    if (!cases.empty()) return cases;
    for (int trial = 0; trial < n; ++trial) {
        Rng g(21, trial);
        TriangleCase tc;
        tc.trial = trial;
        double size = tc.size = g.logUniform(1e-3, 1e3);
        Vec3 c = tc.c = size * g.logUniform(1e-3, 1e3) * g.unitVector();
        Vec3 v0 = c + size * g.unitVector(), v1 = c + size * g.unitVector(),
             v2 = c + size * g.unitVector();
        // Skip near-degenerate triangles (pbrt's test does too): area below 1e-3 size^2
        if ((v1 - v0).cross(v2 - v0).norm() < 1e-3 * size * size) continue;
        // Aim at a barycentric point, near an edge a third of the time
        double a = g.uniform(-0.3, 1.3), b = g.uniform(-0.3, 1.3);
        if (trial % 3 == 0) b = (g.chance(0.5) ? 1 : -1) * std::pow(10.0, g.uniform(-16, -3));
        Vec3 target = v0 + a * (v1 - v0) + b * (v2 - v0);
        Vec3 o = target + size * std::pow(10.0, g.uniform(-1, 6)) * g.unitVector();
        tc.ray = Ray(o, target - o);
        if (g.chance(0.5)) tc.ray.d *= std::pow(10.0, g.uniform(-3, 3));
        tc.v0 = v0;
        tc.v1 = v1;
        tc.v2 = v2;
        tc.ref = triangleReference(tc.ray, v0, v1, v2);
        cases.push_back(tc);
    }
    return cases;
}

template <typename Test>
ShapeStats runTriangles(const char* name, Test&& test, int n) {
    ShapeStats st;
    st.name = name;
    for (const TriangleCase& tc : triangleCases(n)) {
        const int trial = tc.trial;
        const double size = tc.size;
        const Vec3 &c = tc.c, &v0 = tc.v0, &v1 = tc.v1, &v2 = tc.v2;
        const Ray& ray = tc.ray;
        const TriangleReference& ref = tc.ref;
        TriangleHit hit;
        bool got = test(ray, v0, v1, v2, hit);
        ++st.rays;
        double scale = c.norm() + size;
        double on = ray.o.norm();
        if (got && !std::isfinite(hit.t)) ++st.nonFinite;
        if (D(ref.margin) < grazingMargin(on, scale)) {
            ++st.grazing;
            continue;
        }
        st.refHits += ref.hit;
        std::ostringstream desc;
        desc.precision(17);
        desc << "trial " << trial << " o=" << ray.o.transpose() << " d=" << ray.d.transpose()
             << " margin/(u(|o|+s))=" << D(ref.margin) / (kU * (on + scale))
             << " cos=" << D(ref.cosTheta) << " t=" << D(ref.t) << " size=" << size
             << " |c|=" << c.norm();
        if (got != ref.hit) {
            (got ? st.falseHits : st.missed)++;
            st.fail(desc.str());
            continue;
        }
        if (!got) continue;
        Q dLen = norm(QVec(ray.d));
        Q tErr = qabs(Q(hit.t) - ref.t) * dLen * ref.cosTheta / (kU * (on + scale));
        st.maxTError = std::max(st.maxTError, D(tErr));
        // The barycentric point reconstructs the hit
        QVec pb = Q(hit.b0) * QVec(v0) + Q(hit.b1) * QVec(v1) + Q(hit.b2) * QVec(v2);
        QVec pRef = QVec(ray.o) + ref.t * QVec(ray.d);
        Q bErr = norm(pb - pRef) * ref.cosTheta / (kU * (on + scale));
        st.maxDistError = std::max(st.maxDistError, D(bErr));
        if (D(tErr) > 256 || D(bErr) > 256) st.fail("accuracy: " + desc.str());
    }
    return st;
}

// ---------------------------------------------------------------------------------------
// Closed meshes

struct Mesh {
    std::vector<Vec3> v;
    std::vector<std::array<int, 3>> f;
};

Mesh octahedron() {
    Mesh m;
    m.v = {Vec3(1, 0, 0),  Vec3(-1, 0, 0), Vec3(0, 1, 0),
           Vec3(0, -1, 0), Vec3(0, 0, 1),  Vec3(0, 0, -1)};
    m.f = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
    return m;
}

Mesh icosphere(int levels) {
    Mesh m;
    const double p = (1 + std::sqrt(5.0)) / 2;
    m.v = {Vec3(-1, p, 0), Vec3(1, p, 0), Vec3(-1, -p, 0), Vec3(1, -p, 0),
           Vec3(0, -1, p), Vec3(0, 1, p), Vec3(0, -1, -p), Vec3(0, 1, -p),
           Vec3(p, 0, -1), Vec3(p, 0, 1), Vec3(-p, 0, -1), Vec3(-p, 0, 1)};
    for (Vec3& x : m.v) x.normalize();
    m.f = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
           {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
           {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
    for (int l = 0; l < levels; ++l) {
        std::map<std::pair<int, int>, int> mid;
        auto midpoint = [&](int a, int b) {
            std::pair<int, int> key(std::min(a, b), std::max(a, b));
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            m.v.push_back((m.v[a] + m.v[b]).normalized());
            int id = static_cast<int>(m.v.size()) - 1;
            mid[key] = id;
            return id;
        };
        std::vector<std::array<int, 3>> nf;
        for (const auto& t : m.f) {
            int a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
            nf.push_back({t[0], a, c});
            nf.push_back({t[1], b, a});
            nf.push_back({t[2], c, b});
            nf.push_back({a, b, c});
        }
        m.f = nf;
    }
    return m;
}

std::vector<std::pair<int, int>> edgesOf(const Mesh& m) {
    std::map<std::pair<int, int>, int> e;
    for (const auto& t : m.f)
        for (int k = 0; k < 3; ++k)
            e[{std::min(t[k], t[(k + 1) % 3]), std::max(t[k], t[(k + 1) % 3])}] = 1;
    std::vector<std::pair<int, int>> out;
    for (const auto& kv : e) out.push_back(kv.first);
    return out;
}

}  // namespace

TEST_CASE("Triangle tests agree with a __float128 reference on random rays",
          "[raymarch][triangle]") {
    const int n = 100000;
    ShapeStats mt = runTriangles(
        "triangle Moller-Trumbore",
        [](const Ray& r, const Vec3& a, const Vec3& b, const Vec3& c, TriangleHit& h) {
            return intersectTriangleMollerTrumbore(r, a, b, c, 0, kInfinity, h);
        },
        n);
    ShapeStats bad = runTriangles(
        "triangle Badouel",
        [](const Ray& r, const Vec3& a, const Vec3& b, const Vec3& c, TriangleHit& h) {
            return intersectTriangleBadouel(r, BadouelTriangle::make(a, b, c), 0, kInfinity, h);
        },
        n);
    ShapeStats wt = runTriangles(
        "triangle watertight",
        [](const Ray& r, const Vec3& a, const Vec3& b, const Vec3& c, TriangleHit& h) {
            return intersectTriangleWatertight(r, a, b, c, 0, kInfinity, h);
        },
        n);
    for (const ShapeStats* st : {&mt, &bad, &wt}) checkShapeStats(*st, n / 10);
}

TEST_CASE("Watertight triangle test: no ray through closed meshes at edges and vertices",
          "[raymarch][triangle][watertight]") {
    const Mesh meshes[2] = {octahedron(), icosphere(2)};
    const double offsets[] = {0, 1e3};
    const double sizes[] = {1e-3, 1, 1e3};
    long totalRays = 0, wtHoles = 0, mtHoles = 0;
    for (int mi = 0; mi < 2; ++mi) {
        for (double offset : offsets) {
            for (double size : sizes) {
                Rng g(31, mi * 100 + static_cast<int>(std::log10(size) + 3) * 10 + (offset > 0));
                // Rotate, scale and translate the mesh (in double)
                Mat3 rot = Eigen::AngleAxis<double>(g.uniform(0, 2 * kPi), g.unitVector())
                               .toRotationMatrix();
                Vec3 shift = offset * g.unitVector();
                std::vector<Vec3> v;
                for (const Vec3& x : meshes[mi].v) v.push_back(Vec3(rot * (size * x)) + shift);
                std::vector<std::pair<int, int>> edges = edgesOf(meshes[mi]);
                // Targets: vertices, edge midpoints and random points on edges
                std::vector<Vec3> targets = v;
                for (const auto& e : edges) {
                    targets.push_back(0.5 * (v[e.first] + v[e.second]));
                    double s = g.uniform();
                    targets.push_back(v[e.first] + s * (v[e.second] - v[e.first]));
                }
                long cellRays = 0, cellWt = 0, cellMt = 0;
                int origins = mi == 0 ? 4000 : 40;
                for (int k = 0; k < origins; ++k) {
                    // Origin inside (the inscribed ball of both meshes has radius > 0.5)
                    Vec3 o = shift + size * 0.5 * std::cbrt(g.uniform()) * g.unitVector();
                    for (const Vec3& target : targets) {
                        Ray ray(o, target - o);
                        WatertightRay wr(ray);
                        bool wtHit = false, mtHit = false;
                        for (const auto& f : meshes[mi].f) {
                            TriangleHit h;
                            if (!wtHit && intersectTriangleWatertight(wr, v[f[0]], v[f[1]], v[f[2]],
                                                                      0, kInfinity, h))
                                wtHit = true;
                            if (!mtHit && intersectTriangleMollerTrumbore(ray, v[f[0]], v[f[1]],
                                                                          v[f[2]], 0, kInfinity, h))
                                mtHit = true;
                            if (wtHit && mtHit) break;
                        }
                        ++cellRays;
                        cellWt += !wtHit;
                        cellMt += !mtHit;
                    }
                }
                std::printf(
                    "[raymarch] watertight %-11s offset %-5g size %-5g rays %7ld  watertight "
                    "holes %ld  MT holes %ld\n",
                    mi == 0 ? "octahedron" : "icosphere2", offset, size, cellRays, cellWt, cellMt);
                INFO("mesh " << mi << " offset " << offset << " size " << size << ": MT holes "
                             << cellMt << " of " << cellRays);
                CHECK(cellWt == 0);
                totalRays += cellRays;
                wtHoles += cellWt;
                mtHoles += cellMt;
            }
        }
    }
    INFO("Moller-Trumbore holes (reported only): " << mtHoles << " of " << totalRays);
    CHECK(wtHoles == 0);
    CHECK(totalRays > 100000);
}

TEST_CASE("Triangle tests: tiny triangles, degenerate triangles, NaN", "[raymarch][triangle]") {
    // A triangle of size 1e-9 at 1e-9 from the origin is hit at its centroid by all three
    // tests (an absolute determinant epsilon would lose it)
    for (double s : {1e-9, 1.0, 1e9}) {
        Vec3 a(s, 0, s), b(0, s, s), c(-s, -s, s);
        Vec3 centroid = (a + b + c) / 3;
        Ray ray(Vec3(0, 0, 0), centroid);
        TriangleHit h;
        REQUIRE(intersectTriangleMollerTrumbore(ray, a, b, c, 0, kInfinity, h));
        CHECK(h.t == Approx(1).epsilon(1e-14));
        REQUIRE(intersectTriangleBadouel(ray, BadouelTriangle::make(a, b, c), 0, kInfinity, h));
        CHECK(h.t == Approx(1).epsilon(1e-14));
        REQUIRE(intersectTriangleWatertight(ray, a, b, c, 0, kInfinity, h));
        CHECK(h.t == Approx(1).epsilon(1e-14));
        CHECK(h.b0 + h.b1 + h.b2 == Approx(1).epsilon(1e-14));
        CHECK(h.b0 == Approx(1.0 / 3).epsilon(1e-12));
    }
    TriangleHit h;
    Vec3 a(0, 0, 1), b(1, 0, 1), c(2, 0, 1);  // collinear
    CHECK_FALSE(
        intersectTriangleWatertight(Ray(Vec3(0.5, 0, 0), Vec3(0, 0, 1)), a, b, c, 0, kInfinity, h));
    CHECK_FALSE(intersectTriangleMollerTrumbore(Ray(Vec3(0.5, 0, 0), Vec3(0, 0, 1)), a, b, c, 0,
                                                kInfinity, h));
    CHECK_FALSE(BadouelTriangle::make(a, b, c).valid);
    Vec3 p(0, 0, 1), q(1, 0, 1), r(0, 1, 1);
    {
        testing::FpTrapsPaused paused;  // a NaN direction, on purpose
        Ray nanRay(Vec3(0.2, 0.2, 0), Vec3(0, std::nan(""), 1));
        CHECK_FALSE(intersectTriangleWatertight(nanRay, p, q, r, 0, kInfinity, h));
        CHECK_FALSE(intersectTriangleMollerTrumbore(nanRay, p, q, r, 0, kInfinity, h));
        CHECK_FALSE(
            intersectTriangleBadouel(nanRay, BadouelTriangle::make(p, q, r), 0, kInfinity, h));
    }
    // Behind the origin: not reported with tMin = 0; reported with tMin = -inf
    Ray back(Vec3(0.2, 0.2, 2), Vec3(0, 0, 1));
    CHECK_FALSE(intersectTriangleWatertight(back, p, q, r, 0, kInfinity, h));
    REQUIRE(intersectTriangleWatertight(back, p, q, r, -kInfinity, kInfinity, h));
    CHECK(h.t == -1);
    CHECK(triangleNormal(p, q, r).isApprox(Vec3(0, 0, 1)));
}
