#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/tree/program.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <random>

#include "support/notch_polygons.h"
#include "support/dense_ray_reference.h"
#include "support/random_trees.h"

using namespace blobtree;
using blobtree::testing::NotchPolygon;
using blobtree::testing::RandomTrees;
using blobtree::testing::referenceFirstHit;
using blobtree::testing::nearestEdge;
using blobtree::testing::notchPolygon;

namespace {

Ray randomRay(RandomTrees& r, const AABB& box) {
    // From outside the box towards a point inside it.
    Vec3 target(r.uniform(box.lo.x(), box.hi.x()), r.uniform(box.lo.y(), box.hi.y()),
                r.uniform(box.lo.z(), box.hi.z()));
    Vec3 dir = r.vec(1).normalized();
    Vec3 origin = target - dir * (box.diagonal() + 1);
    return Ray(origin, dir * r.uniform(0.5, 2));  // directions need not be unit
}

}  // namespace

TEST_CASE("polynomialRootsIn finds prescribed roots", "[raymarch][blob]") {
    std::mt19937_64 rng(5);
    testing::Uniform u(-1, 1);
    for (int trial = 0; trial < 20000; ++trial) {
        int n = 1 + trial % 8;
        std::vector<Real> roots;
        for (int i = 0; i < n; ++i) roots.push_back(u(rng) * 10);
        std::sort(roots.begin(), roots.end());
        // Skip clustered sets: separated roots are the claim here.
        bool separated = true;
        for (int i = 1; i < n; ++i) separated &= roots[i] - roots[i - 1] > 1e-3;
        if (!separated) continue;
        // c = prod (x - r_i), expanded in long double
        std::vector<long double> c(n + 1, 0);
        c[0] = 1;
        for (int i = 0; i < n; ++i) {
            for (int j = i + 1; j > 0; --j) c[j] = c[j - 1] - roots[i] * c[j];
            c[0] = -roots[i] * c[0];
        }
        Real cd[33];
        for (int i = 0; i <= n; ++i) cd[i] = Real(c[i]);
        // c was built with leading coefficient last: c[j] holds x^j
        Real out[32];
        int found = polynomialRootsIn(cd, n, -11, 11, out, false);
        INFO("trial " << trial << " degree " << n);
        REQUIRE(found == n);
        for (int i = 0; i < n; ++i) CHECK(std::fabs(out[i] - roots[i]) <= 1e-8 * (1 + std::fabs(roots[i])));
        Real first;
        REQUIRE(polynomialRootsIn(cd, n, -11, 11, &first, true) == 1);
        CHECK(first == out[0]);
    }
}

TEST_CASE("closest hits agree with a dense-sampling reference", "[raymarch][blob]") {
    int hits = 0, misses = 0, rays = 0;
    for (std::uint64_t seed = 1; seed <= 60; ++seed) {
        RandomTrees r(seed * 2654435761u);
        Tree t = r.tree(int(r.integer(1, 4)), seed % 3 == 0);
        FieldParams fp;
        Program p = compile(t, fp);
        if (!p.bounds().isFinite()) continue;
        ReferenceEvaluator ref(t, fp);
        BlobIntersector bi(p);
        for (int k = 0; k < 40; ++k) {
            Ray ray = randomRay(r, p.bounds());
            Real t0 = 0, t1 = (p.bounds().diagonal() * 2 + 2) / ray.d.norm();
            Real tRef, step;
            bool refHit = referenceFirstHit(ref, fp.iso, ray, t0, t1, 4000, tRef, step);
            BlobHit h;
            bool got = bi.closestHit(ray, t0, t1, h);
            ++rays;
            INFO("seed " << seed << " ray " << k << " o " << ray.o.transpose() << " d "
                         << ray.d.transpose() << " ref " << refHit << " " << tRef << " got " << got
                         << " " << h.t);
            if (refHit) {
                // The reference's first crossing is a real one: it must not be missed, and
                // nothing earlier may be reported unless it is a true crossing the sampling
                // stepped over (checked by the sign of f on both sides).
                REQUIRE(got);
                if (h.t < tRef - 1e-9 * (1 + tRef)) {
                    Real e = 1e-7 * p.scale() / ray.d.norm();
                    Real fa = ref.value(ray.at(h.t - e)) - fp.iso, fb = ref.value(ray.at(h.t + e)) - fp.iso;
                    REQUIRE((fa < 0) != (fb < 0));
                } else {
                    REQUIRE(std::fabs(h.t - tRef) * ray.d.norm() <= 1e-9 * p.scale());
                }
                ++hits;
            } else if (got) {
                // A crossing the sampling stepped over: it must be real.
                Real e = 1e-7 * p.scale() / ray.d.norm();
                Real fa = ref.value(ray.at(h.t - e)) - fp.iso, fb = ref.value(ray.at(h.t + e)) - fp.iso;
                REQUIRE((fa < 0) != (fb < 0));
            } else {
                ++misses;
            }
            // Any-hit agrees with closest-hit
            REQUIRE(bi.anyHit(ray, t0, t1) == got);
        }
    }
    INFO("rays " << rays << " hits " << hits << " misses " << misses);
    CHECK(hits > rays / 10);
}

TEST_CASE("exact and generic paths agree on polynomial scenes", "[raymarch][blob]") {
    int compared = 0;
    for (std::uint64_t seed = 1; seed <= 40; ++seed) {
        RandomTrees r(seed * 97);
        std::vector<Tree> prims;
        int n = r.integer(1, 40);
        for (int i = 0; i < n; ++i) {
            KernelSpec k = r.integer(0, 1) ? KernelSpec::wyvill() : KernelSpec::poly(r.integer(1, 16));
            Real s = r.integer(0, 4) == 0 ? -0.5 : r.uniform(0.5, 1.5);
            Real R = r.uniform(0.4, 1.2);
            Vec3 c = r.vec(2);
            switch (r.integer(0, 6)) {
                case 0: prims.push_back(point(c, R, s, k)); break;
                case 5:
                case 6: {
                    // A non-convex polygon in a random plane: an L or a star with 5 to 8 points
                    Vec3 u = r.vec(1).normalized(), v = u.unitOrthogonal();
                    std::vector<Vec3> vs;
                    Real rad = r.uniform(0.3, 0.8);
                    if (r.integer(0, 1)) {
                        Real w = r.uniform(0.25, 0.6);
                        const Real pts[6][2] = {{0, 0}, {1, 0}, {1, w}, {w, w}, {w, 1}, {0, 1}};
                        for (const auto& q : pts) vs.push_back(c + rad * (q[0] * u + q[1] * v));
                    } else {
                        int points = r.integer(5, 8);
                        Real inner = r.uniform(0.3, 0.6);
                        for (int j = 0; j < 2 * points; ++j) {
                            Real a = kPi * j / points, rj = rad * (j % 2 ? inner : 1);
                            vs.push_back(c + rj * (std::cos(a) * u + std::sin(a) * v));
                        }
                    }
                    REQUIRE(!PolygonSkeleton::make(vs).convex);
                    prims.push_back(polygon(vs, R, s, k));
                    break;
                }
                case 3:
                    prims.push_back(triangle(c, c + r.vec(0.8) + Vec3(0.3, 0, 0), c + r.vec(0.8) + Vec3(0, 0.3, 0),
                                             R, s, k));
                    break;
                case 4: {
                    // A regular pentagon in a random plane (convex)
                    Vec3 u = r.vec(1).normalized(), v = u.unitOrthogonal();
                    std::vector<Vec3> vs;
                    Real rad = r.uniform(0.2, 0.7);
                    for (int j = 0; j < 5; ++j)
                        vs.push_back(c + rad * (std::cos(2 * kPi * j / 5) * u + std::sin(2 * kPi * j / 5) * v));
                    prims.push_back(polygon(vs, R, s, k));
                    break;
                }
                case 1: prims.push_back(segment(c, c + r.vec(1) + Vec3(0.2, 0, 0), R, s, k)); break;
                default:
                    prims.push_back(box(c, c + Vec3(r.uniform(0, 0.8), r.uniform(0, 0.8), r.uniform(0, 0.8)),
                                        R, s, k));
                    break;
            }
        }
        Tree t = sum(prims);
        if (seed % 2 == 0) t = t.transformed(r.affine());
        Program p = compile(t);
        REQUIRE(isPiecewisePolynomial(p));
        IntersectOptions exact, generic;
        exact.method = IntersectMethod::Exact;
        generic.method = IntersectMethod::Generic;
        BlobIntersector be(p, exact), bg(p, generic);
        REQUIRE(be.exact());
        REQUIRE(!bg.exact());
        if (!p.bounds().isFinite()) continue;
        for (int k = 0; k < 100; ++k) {
            Ray ray = randomRay(r, p.bounds());
            if (k % 10 == 0) ray.d = Vec3::UnitX() * ray.d.norm();  // parallel to box faces
            BlobHit he, hg;
            bool ge = be.closestHit(ray, 0, kInfinity, he);
            bool gg = bg.closestHit(ray, 0, kInfinity, hg);
            INFO("seed " << seed << " ray " << k << " exact " << ge << " " << he.t << " generic " << gg
                         << " " << hg.t);
            if (ge != gg) {
                // Only a graze below the generic path's resolution may differ: the exact hit
                // then has two crossings closer than minFeature * scale.
                std::vector<BlobHit> all;
                be.allHits(ray, 0, kInfinity, all);
                REQUIRE(all.size() >= 2);
                REQUIRE((all[1].t - all[0].t) * ray.d.norm() <= 1e-5 * p.scale());
                continue;
            }
            if (!ge) continue;
            REQUIRE(std::fabs(he.t - hg.t) * ray.d.norm() <= 1e-9 * p.scale());
            REQUIRE(he.n.dot(hg.n) > 1 - 1e-12);
            ++compared;
        }
    }
    CHECK(compared > 500);
}

TEST_CASE("exact hits through a polygon's concave notch agree with a dense-sampling reference",
          "[raymarch][blob]") {
    // Rays just above the plane of an L (across its notch: the nearest edge passes from one side
    // of the reflex corner to the other) and of a U (across its gap: from one tooth's inner side
    // to the other's, non-adjacent edges). The surface runs around both sides, so the ray leaves
    // it near the first side and meets it again near the second, where only the second side's
    // distance gives the right crossing.
    RandomTrees r(29);
    int rays = 0, secondSide = 0, compared = 0;
    for (int trial = 0; trial < 60; ++trial) {
        const bool gap = trial % 2 == 1;
        const NotchPolygon np = notchPolygon(r, gap);
        const std::vector<Vec3>& vs = np.vertices;
        REQUIRE(!PolygonSkeleton::make(vs).convex);
        KernelSpec k = trial % 4 < 2 ? KernelSpec::wyvill() : KernelSpec::poly(r.integer(2, 5));
        Tree t = polygon(vs, r.uniform(0.4, 0.7), 1, k);
        FieldParams fp;
        fp.iso = r.uniform(0.4, 0.6);
        Program p = compile(t, fp);
        REQUIRE(isPiecewisePolynomial(p));
        ReferenceEvaluator ref(t, fp);
        IntersectOptions exact, generic;
        exact.method = IntersectMethod::Exact;
        generic.method = IntersectMethod::Generic;
        BlobIntersector be(p, exact), bg(p, generic);
        REQUIRE(be.exact());
        for (int j = 0; j < 20; ++j) {
            Real z = r.uniform(0.01, 0.12) * (r.integer(0, 1) ? 1 : -1);
            const auto [a, b] = np.sides(r, z);
            // Starting between the two sides, outside the solid, towards the second side
            Vec3 mid = 0.5 * (a + b);
            if (ref.value(mid) >= fp.iso) continue;
            Ray ray(mid, (b - a) * r.uniform(0.5, 2));
            const Real t1 = 6 / r.uniform(0.5, 2);
            ++rays;
            INFO("trial " << trial << " ray " << j << " o " << ray.o.transpose() << " d " << ray.d.transpose());
            Real tRef, step;
            bool refHit = referenceFirstHit(ref, fp.iso, ray, 0, t1, 8000, tRef, step);
            BlobHit he, hg;
            bool ge = be.closestHit(ray, 0, t1, he);
            bool gg = bg.closestHit(ray, 0, t1, hg);
            REQUIRE(ge == refHit);
            REQUIRE(gg == refHit);
            if (!refHit) continue;
            REQUIRE(std::fabs(he.t - tRef) * ray.d.norm() <= 1e-9 * p.scale());
            REQUIRE(std::fabs(he.t - hg.t) * ray.d.norm() <= 1e-9 * p.scale());
            ++compared;
            // The nearest edge changed between the start and the hit, from one side to the other
            int e0 = nearestEdge(vs, ray.o), e1 = nearestEdge(vs, he.p);
            const int s0 = gap ? 3 : 2, s1 = gap ? 5 : 3;
            if ((e0 == s0 && e1 == s1) || (e0 == s1 && e1 == s0)) ++secondSide;
        }
    }
    INFO("rays " << rays << " compared " << compared << " second side " << secondSide);
    CHECK(compared > 400);
    CHECK(secondSide > 150);
}

TEST_CASE("normals agree with the analytic gradient at every scale", "[raymarch][blob]") {
    for (Real scale : {1e-6, 1.0, 1e6}) {
        Tree t = sum({point(Vec3(0, 0, 0), 1), point(Vec3(0.8, 0.3, 0), 0.9, 0.8, KernelSpec::poly(2)),
                      segment(Vec3(-1, 0.5, 0), Vec3(0, 1, 0.3), 0.6)})
                     .scaled(scale);
        Program p = compile(t);
        BlobIntersector bi(p);
        IntersectOptions analytic;
        analytic.analyticNormals = true;
        BlobIntersector ba(p, analytic);
        RandomTrees r(11);
        int checked = 0;
        for (int k = 0; k < 300; ++k) {
            Ray ray = randomRay(r, p.bounds());
            BlobHit h, ha;
            if (!bi.closestHit(ray, 0, kInfinity, h)) continue;
            REQUIRE(ba.closestHit(ray, 0, kInfinity, ha));
            REQUIRE(ha.t == h.t);
            Real angle = std::atan2(h.n.cross(ha.n).norm(), h.n.dot(ha.n));
            INFO("scale " << scale << " ray " << k);
            REQUIRE(angle < 1e-8);
            // Hit points lie on the surface within their error bound
            Evaluator e(p);
            Vec3 g;
            Real f = e.valueAndGradient(h.p, g) - p.params().iso;
            REQUIRE(std::fabs(f) / g.norm() <= h.error);
            REQUIRE(h.error <= 1e-9 * p.scale());
            ++checked;
        }
        CHECK(checked > 50);
    }
}

TEST_CASE("secondary rays from an offset origin do not re-hit their surface", "[raymarch][blob]") {
    Tree t = sum({point(Vec3(0, 0, 0), 1), point(Vec3(0.9, 0, 0), 1)});
    Program p = compile(t);
    BlobIntersector bi(p);
    RandomTrees r(3);
    int n = 0;
    for (int k = 0; k < 2000; ++k) {
        Ray ray = randomRay(r, p.bounds());
        BlobHit h;
        if (!bi.closestHit(ray, 0, kInfinity, h)) continue;
        // Leave the surface outwards (away from the solid): nothing can be hit right there.
        Vec3 dir = (h.n + 0.5 * r.vec(1)).normalized();
        if (dir.dot(h.n) <= 0.05) continue;
        Ray out(BlobIntersector::offsetOrigin(h, dir), dir);
        BlobHit h2;
        if (bi.closestHit(out, 0, kInfinity, h2)) REQUIRE(h2.t * dir.norm() > 10 * h.error);
        ++n;
    }
    CHECK(n > 100);
}

#include <blobtree/raymarch/render.h>

TEST_CASE("a rendered sphere blob has the analytic silhouette", "[raymarch][render][threads]") {
    // One wyvill point: K(a) = 1/2 at a = 1/2, so with iso 0.5 the surface is the sphere of
    // radius R/2 about the centre.
    const Real R = 1.2;
    const Vec3 c(0.3, -0.2, 0.1);
    Program p = compile(point(c, R));
    RenderSettings s;
    s.width = 96;
    s.height = 72;
    s.threads = 2;
    s.camera.eye = Vec3(0.5, 0.4, 4);
    s.camera.target = c;
    s.background = Vec3(0, 0, 1);
    Image img = render(p, s);
    int checked = 0;
    for (int y = 0; y < s.height; ++y)
        for (int x = 0; x < s.width; ++x) {
            Ray ray = s.camera.ray(x + 0.5, y + 0.5, s.width, s.height);
            // Distance from the centre to the ray's line, in long double
            Eigen::Matrix<long double, 3, 1> o = ray.o.cast<long double>(), d = ray.d.cast<long double>(),
                                               cc = c.cast<long double>();
            long double dist = (cc - o).cross(d).norm() / d.norm();
            long double margin = dist - R / 2;
            if (std::fabs(double(margin)) < 1e-9) continue;  // grazing: either answer is right
            bool hit = (img.pixel(x, y) - Vec3(0, 0, 1)).norm() > 0;
            INFO("pixel " << x << "," << y << " margin " << double(margin));
            REQUIRE(hit == (margin < 0));
            ++checked;
        }
    CHECK(checked > s.width * s.height - 10);
}

TEST_CASE("a rendered image does not depend on the thread count", "[raymarch][render][threads]") {
    // Blobs, a CSG difference (the shared CSG plan) and an implicit sphere; shadows and two
    // samples per axis. Every pixel is computed from its own rays: the images are equal bit for
    // bit to the one-thread image, and so are the ray counts.
    Tree blobs = point(Vec3(0, 0, 0), 1.0) +
                 segment(Vec3(-0.6, 0.2, 0), Vec3(0.6, -0.1, 0.2), 0.5) +
                 box(Vec3(0.2, 0.3, -0.4), Vec3(0.6, 0.5, 0.1), 0.3);
    Tree t = max({difference(blobs, implicit(ImplicitShape::sphere(Vec3(0.3, 0.2, 0.6), 0.35))),
                  implicit(ImplicitShape::sphere(Vec3(-0.8, -0.5, 0.3), 0.25))});
    Program p = compile(t);
    RenderSettings s;
    s.width = 70;  // not a multiple of the 16-pixel tiles
    s.height = 45;
    s.samples = 2;
    s.camera.eye = Vec3(0.4, 0.9, 3.2);
    s.camera.target = Vec3(0, 0, 0);
    s.threads = 1;
    RenderStats one;
    Image ref = render(p, s, &one);
    REQUIRE(one.primaryHits > 0);
    REQUIRE(one.shadowRays > 0);
    for (int threads : {2, 3, 4}) {
        INFO("threads " << threads);
        s.threads = threads;
        // Progress comes from the workers one call at a time: one call per 16x16 tile
        std::vector<double> fractions;
        s.progress = [&](double f) { fractions.push_back(f); };
        RenderStats st;
        Image img = render(p, s, &st);
        s.progress = nullptr;
        CHECK(fractions.size() == std::size_t(5 * 3));
        CHECK(*std::max_element(fractions.begin(), fractions.end()) == 1.0);
        REQUIRE(img.rgb.size() == ref.rgb.size());
        CHECK(img.rgb == ref.rgb);
        CHECK(st.rays == one.rays);
        CHECK(st.primaryHits == one.primaryHits);
        CHECK(st.shadowRays == one.shadowRays);
    }
}
