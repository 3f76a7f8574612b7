// Micro-benchmark of the exact ray tests on the same random rays per shape:
//   sphere: geometric vs algebraic; triangle: Moller-Trumbore vs Badouel vs watertight;
//   torus: the factored quartic (the default) vs closed-form vs Sturm vs Laguerre.
// For each: million rays per second (best of 5 passes over the ray set), the largest relative
// t error against a __float128 reference, and the misses / false hits outside the grazing
// margin 2^8 u (|o| + scale) of the tests. Prints a Markdown table.

#include <blobtree/raymarch/sphere.h>
#include <blobtree/raymarch/torus.h>
#include <blobtree/raymarch/triangle.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "reference.h"

#ifndef BLOBTREE_BENCH_FLAGS
#define BLOBTREE_BENCH_FLAGS "unknown"
#endif
#ifndef BLOBTREE_BENCH_BUILD_TYPE
#define BLOBTREE_BENCH_BUILD_TYPE "unknown"
#endif
#ifndef BLOBTREE_BENCH_COMPILER
#define BLOBTREE_BENCH_COMPILER "unknown"
#endif

using namespace blobtree;
using namespace blobtree::test;

namespace {

/// A ray and its reference answer.
struct Case {
    Ray ray;
    bool refHit = false;
    double tRef = 0;
    bool grazing = false;
    // Shape parameters (sphere: center/radius; triangle: vertices; torus: R, r)
    Vec3 a, b, c;
    double p0 = 0, p1 = 0;
};

struct Row {
    std::string name;
    double mrays = 0;
    double maxRelErr = 0;
    long misses = 0, falseHits = 0, grazing = 0, rays = 0;
};

/// Times @p run over all cases (best of 5 passes) and compares the hits with the reference.
Row measure(const std::string& name, const std::vector<Case>& cases,
            const std::function<bool(const Case&, double&)>& run) {
    Row row;
    row.name = name;
    double best = 1e300;
    volatile double sink = 0;
    for (int pass = 0; pass < 5; ++pass) {
        auto start = std::chrono::steady_clock::now();
        double acc = 0;
        for (const Case& cs : cases) {
            double t = 0;
            if (run(cs, t)) acc += t;
        }
        auto end = std::chrono::steady_clock::now();
        sink = sink + acc;
        best = std::min(best, std::chrono::duration<double>(end - start).count());
    }
    row.mrays = cases.size() / best * 1e-6;
    for (const Case& cs : cases) {
        double t = 0;
        bool got = run(cs, t);
        ++row.rays;
        if (cs.grazing) {
            ++row.grazing;
            continue;
        }
        if (got != cs.refHit) {
            (got ? row.falseHits : row.misses)++;
            continue;
        }
        if (got)
            row.maxRelErr = std::max(row.maxRelErr, std::fabs(t - cs.tRef) / std::fabs(cs.tRef));
    }
    return row;
}

std::vector<Case> sphereCases(int n) {
    std::vector<Case> cases;
    for (int i = 0; i < n; ++i) {
        Rng g(201, i);
        Case cs;
        cs.a = Vec3(g.uniform(-1, 1), g.uniform(-1, 1), g.uniform(-1, 1));
        cs.p0 = g.uniform(0.5, 2);
        cs.ray = makeTestRay(g, cs.a, cs.p0, Vec3::Constant(1.3), false, Vec3::Zero());
        QVec o(cs.ray.o), d(cs.ray.d), oc = o - QVec(cs.a);
        Q r = cs.p0;
        Q a = dot(d, d), b = 2 * dot(d, oc), c = dot(oc, oc) - r * r;
        Q tStar = -b / (2 * a), f = qsqrt(qmax(0, dot(oc, oc) - b * b / (4 * a)));
        Q margin = qmin(qabs(norm(oc) - r), tStar > 0 ? qabs(f - r) : Q(1e300));
        cs.grazing = D(margin) < 256 * kU * (cs.ray.o.norm() + cs.a.norm() + cs.p0);
        Q disc = b * b - 4 * a * c;
        if (disc >= 0) {
            Q s = qsqrt(disc), q = b < 0 ? -(b - s) / 2 : -(b + s) / 2;
            Q t0 = q / a, t1 = c / q;
            if (t0 > t1) std::swap(t0, t1);
            if (t0 > 0 || t1 > 0) {
                cs.refHit = true;
                cs.tRef = D(t0 > 0 ? t0 : t1);
            }
        }
        cases.push_back(cs);
    }
    return cases;
}

std::vector<Case> triangleCases(int n) {
    std::vector<Case> cases;
    for (int i = 0; i < n; ++i) {
        Rng g(202, i);
        Case cs;
        Vec3 c = 10 * g.unitVector();
        cs.a = c + g.unitVector();
        cs.b = c + g.unitVector();
        cs.c = c + g.unitVector();
        double u = g.uniform(-0.3, 1.3), v = g.uniform(-0.3, 1.3);
        Vec3 target = cs.a + u * (cs.b - cs.a) + v * (cs.c - cs.a);
        Vec3 o = target + std::pow(10.0, g.uniform(0, 4)) * g.unitVector();
        cs.ray = Ray(o, target - o);
        // Reference (Cramer's rule in __float128) and margin (distance of the ray to an edge)
        QVec oq(cs.ray.o), dq(cs.ray.d), p0(cs.a), p1(cs.b), p2(cs.c);
        QVec e1 = p1 - p0, e2 = p2 - p0, s = oq - p0;
        auto cross = [](const QVec& x, const QVec& y) {
            return QVec(x.y * y.z - x.z * y.y, x.z * y.x - x.x * y.z, x.x * y.y - x.y * y.x);
        };
        QVec pv = cross(dq, e2);
        Q det = dot(e1, pv);
        if (det != 0) {
            Q uu = dot(s, pv) / det;
            QVec qv = cross(s, e1);
            Q vv = dot(dq, qv) / det, tt = dot(e2, qv) / det;
            cs.refHit = tt > 0 && uu >= 0 && vv >= 0 && uu + vv <= 1;
            cs.tRef = D(tt);
            // Barycentric distance to the nearest edge, times the edge scale
            Q m = qmin(qabs(uu), qmin(qabs(vv), qabs(1 - uu - vv)));
            cs.grazing = D(m) * 1.0 < 1e-9;
        }
        cases.push_back(cs);
    }
    return cases;
}

std::vector<Case> torusCases(int n) {
    std::vector<Case> cases;
    for (int i = 0; i < n; ++i) {
        Rng g(203, i);
        Case cs;
        cs.p0 = 1;
        cs.p1 = g.uniform(0.1, 0.6);
        double scale = cs.p0 + cs.p1;
        cs.ray =
            makeTestRay(g, Vec3::Zero(), scale, Vec3(1.2, 1.2, cs.p1 / scale), false, Vec3::Zero());
        // Reference: quartic from the closest point to the centre, in __float128
        QVec o0(cs.ray.o), d(cs.ray.d);
        Q R = cs.p0, r = cs.p1, A = dot(d, d), tc = -dot(o0, d) / A;
        QVec o = o0 + tc * d;
        Q B = 2 * dot(o, d), K = dot(o, o) + R * R - r * r;
        Q a2 = d.x * d.x + d.y * d.y, b2 = 2 * (o.x * d.x + o.y * d.y), c2 = o.x * o.x + o.y * o.y;
        QPoly sq{K, B, A};
        QPoly quartic =
            addQ(mulQ(sq, sq), QPoly{-4 * R * R * c2, -4 * R * R * b2, -4 * R * R * a2});
        Q rb = (R + r) * Q(1.01), f2 = dot(o, o);
        if (f2 < rb * rb) {
            Q half = qsqrt((rb * rb - f2) / A);
            Q lo = qmax(-half, -tc), hi = half;
            if (lo < hi) {
                std::vector<Q> roots = refRootsQ(quartic, lo, hi);
                if (!roots.empty()) {
                    cs.refHit = true;
                    cs.tRef = D(tc + roots[0]);
                }
                Q margin = 1e300;
                for (Q s : refRootsQ(derivQ(quartic), lo, hi)) {
                    QVec p = o + s * d;
                    Q rho = qsqrt(p.x * p.x + p.y * p.y);
                    Q f = (R - rho) * (R - rho) + p.z * p.z - r * r;
                    Q gn = 2 * qsqrt((rho - R) * (rho - R) + p.z * p.z);
                    margin = qmin(margin, qabs(f) / gn);
                }
                cs.grazing = D(margin) < 256 * kU * (cs.ray.o.norm() + scale);
            }
        }
        cases.push_back(cs);
    }
    return cases;
}

}  // namespace

int main() {
    std::printf("# bench_raytests\n\n");
    std::printf("Build: %s, %s, flags: %s\n\n", BLOBTREE_BENCH_COMPILER, BLOBTREE_BENCH_BUILD_TYPE,
                BLOBTREE_BENCH_FLAGS);
    std::printf(
        "Rays: origins at 10^U(0.01, 6) shape sizes, 60%% aimed at the shape, half of the\n"
        "directions scaled by 10^U(-3, 3); one thread; best of 5 passes.\n\n");
    std::vector<Row> rows;

    std::vector<Case> sc = sphereCases(200000);
    rows.push_back(measure("sphere geometric", sc, [](const Case& c, double& t) {
        ShapeHit h;
        bool hit = intersectSphereGeometric(c.ray, c.a, c.p0, 0, kInfinity, h);
        t = h.t;
        return hit;
    }));
    rows.push_back(measure("sphere algebraic", sc, [](const Case& c, double& t) {
        ShapeHit h;
        bool hit = intersectSphereAlgebraic(c.ray, c.a, c.p0, 0, kInfinity, h);
        t = h.t;
        return hit;
    }));

    std::vector<Case> tc = triangleCases(200000);
    std::vector<BadouelTriangle> pre;
    for (const Case& c : tc) pre.push_back(BadouelTriangle::make(c.a, c.b, c.c));
    rows.push_back(measure("triangle Moller-Trumbore", tc, [](const Case& c, double& t) {
        TriangleHit h;
        bool hit = intersectTriangleMollerTrumbore(c.ray, c.a, c.b, c.c, 0, kInfinity, h);
        t = h.t;
        return hit;
    }));
    const Case* base = tc.data();
    rows.push_back(measure("triangle Badouel (precomputed)", tc, [&](const Case& c, double& t) {
        TriangleHit h;
        bool hit = intersectTriangleBadouel(c.ray, pre[&c - base], 0, kInfinity, h);
        t = h.t;
        return hit;
    }));
    rows.push_back(measure("triangle watertight", tc, [](const Case& c, double& t) {
        TriangleHit h;
        bool hit = intersectTriangleWatertight(c.ray, c.a, c.b, c.c, 0, kInfinity, h);
        t = h.t;
        return hit;
    }));

    std::vector<Case> toc = torusCases(50000);
    for (auto m : {std::make_pair("torus factored (default)", QuarticMethod::Factored),
                   std::make_pair("torus closed form", QuarticMethod::ClosedForm),
                   std::make_pair("torus Sturm", QuarticMethod::Sturm),
                   std::make_pair("torus Laguerre", QuarticMethod::Laguerre)}) {
        QuarticMethod method = m.second;
        rows.push_back(measure(m.first, toc, [method](const Case& c, double& t) {
            ShapeHit h;
            bool hit = intersectTorus(c.ray, c.p0, c.p1, 0, kInfinity, h, method);
            t = h.t;
            return hit;
        }));
    }

    std::printf(
        "| test | Mrays/s | max rel. t error | misses | false hits | grazing (excluded) | rays "
        "|\n");
    std::printf("|---|---:|---:|---:|---:|---:|---:|\n");
    for (const Row& r : rows)
        std::printf("| %s | %.2f | %.2e | %ld | %ld | %ld | %ld |\n", r.name.c_str(), r.mrays,
                    r.maxRelErr, r.misses, r.falseHits, r.grazing, r.rays);
    return 0;
}
