// The exact ray path is an allow-list (kExactRaySkeletons): a skeleton that is not on it takes
// the generic path and still renders correctly. Each kind on the list is taken off it in turn;
// the hits of the generic path that then serves the scene are checked against a dense-sampling
// reference of the plain tree, and its image against the exact path's. The circle, which is not
// on the list, is checked the same way.

#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/raymarch/render.h>
#include <blobtree/tree/program.h>

#include <catch2/catch.hpp>

#include <cmath>

#include "support/dense_ray_reference.h"
#include "support/test_stride.h"
#include "support/random_trees.h"

using namespace blobtree;
using blobtree::testing::RandomTrees;
using blobtree::testing::referenceFirstHit;

namespace {

/// A sum of 12 primitives of skeleton type @p type with polynomial kernels.
Tree sceneOf(SkeletonType type, RandomTrees& r) {
    std::vector<Tree> prims;
    for (int i = 0; i < 12; ++i) {
        KernelSpec k = r.integer(0, 1) ? KernelSpec::wyvill() : KernelSpec::poly(r.integer(2, 4));
        Real R = r.uniform(0.5, 1.0);
        Vec3 c = r.vec(1.5);
        Vec3 u = r.vec(1).normalized(), v = u.unitOrthogonal();
        switch (type) {
            case SkeletonType::Point: prims.push_back(point(c, R, 1, k)); break;
            case SkeletonType::Segment: prims.push_back(segment(c, c + 0.8 * u, R, 1, k)); break;
            case SkeletonType::Triangle: prims.push_back(triangle(c, c + 0.6 * u, c + 0.6 * v, R, 1, k)); break;
            case SkeletonType::Polygon: {
                // An L: not convex
                const Real pts[6][2] = {{0, 0}, {1, 0}, {1, 0.4}, {0.4, 0.4}, {0.4, 1}, {0, 1}};
                std::vector<Vec3> vs;
                for (const auto& q : pts) vs.push_back(c + 0.7 * (q[0] * u + q[1] * v));
                prims.push_back(polygon(vs, R, 1, k));
                break;
            }
            case SkeletonType::Circle: prims.push_back(circle(c, u, 0.4, R, 1, k)); break;
            case SkeletonType::Box: prims.push_back(box(c, c + Vec3(0.5, 0.3, 0.4), R, 1, k)); break;
        }
    }
    return sum(prims);
}

/// Checks that a program whose skeletons are all off @p exact takes the generic path and that
/// its hits agree with the dense-sampling reference and with @p full's (the exact path's, when
/// the kind is on the allow-list).
void checkGenericPath(const Tree& tree, SkeletonSet exact, bool fullIsExact) {
    Program p = compile(tree);
    REQUIRE(!isPiecewisePolynomial(p, exact));
    REQUIRE(isPiecewisePolynomial(p) == fullIsExact);
    IntersectOptions reduced;
    reduced.exactSkeletons = exact;
    BlobIntersector off(p, reduced), full(p);
    REQUIRE(!off.exact());
    REQUIRE(full.exact() == fullIsExact);
    ReferenceEvaluator ref(tree, p.params());
    const Real iso = p.params().iso;
    const AABB b = p.bounds();
    REQUIRE(b.isFinite());
    RandomTrees r(1234);
    int hits = 0;
    for (int k = 0; k < 400; ++k) {
        Vec3 target(r.uniform(b.lo.x(), b.hi.x()), r.uniform(b.lo.y(), b.hi.y()),
                    r.uniform(b.lo.z(), b.hi.z()));
        Vec3 dir = r.vec(1).normalized();
        Ray ray(target - dir * (b.diagonal() + 1), dir);
        if (!testing::strideKeeps(k)) continue;
        Real t1 = 2 * (b.diagonal() + 1);
        Real tRef = 0, step = 0;
        bool gRef = referenceFirstHit(ref, iso, ray, 0, t1, 20000, tRef, step);
        BlobHit hOff, hFull;
        bool gOff = off.closestHit(ray, 0, t1, hOff);
        bool gFull = full.closestHit(ray, 0, t1, hFull);
        INFO("ray " << k << " reference " << gRef << " " << tRef << " off-list " << gOff << " "
                    << hOff.t << " full " << gFull << " " << hFull.t);
        // The reference samples every 1/20000 of the ray: a graze thinner than that may be missed
        // by it; then the path's two crossings lie within one sample.
        if (gRef != gOff) {
            std::vector<BlobHit> all;
            off.allHits(ray, 0, t1, all);
            REQUIRE(all.size() >= 2);
            REQUIRE(all[1].t - all[0].t <= 2 * step);
            continue;
        }
        REQUIRE(gOff == gFull);
        if (!gOff) continue;
        ++hits;
        CHECK(std::fabs(hOff.t - tRef) <= 2 * step);
        CHECK(std::fabs(hOff.t - hFull.t) <= 1e-9 * p.scale());
        CHECK(hOff.n.dot(hFull.n) > 1 - 1e-9);
    }
    CHECK(hits > testing::strided(40));

    // The image: the same silhouette as with the full allow-list, and close shading
    RenderSettings s;
    s.width = 64;
    s.height = 48;
    s.threads = 2;
    s.camera.eye = b.center() + Vec3(0.3, 0.5, 1) * (0.7 * b.diagonal());
    s.camera.target = b.center();
    s.background = Vec3(0, 0, 1);
    Image img = render(p, s);
    s.intersect.exactSkeletons = exact;
    Image imgOff = render(p, s);
    int silhouette = 0, shading = 0, covered = 0;
    for (int y = 0; y < s.height; ++y)
        for (int x = 0; x < s.width; ++x) {
            bool a = (img.pixel(x, y) - s.background).norm() > 0;
            bool c = (imgOff.pixel(x, y) - s.background).norm() > 0;
            if (a != c) ++silhouette;
            else if (a && (img.pixel(x, y) - imgOff.pixel(x, y)).norm() > 1e-6) ++shading;
            covered += a;
        }
    // Only grazing primary or shadow rays, where either answer is right, may differ
    CHECK(covered > s.width * s.height / 10);
    CHECK(silhouette <= 2);
    CHECK(shading <= 2);
}

}  // namespace

TEST_CASE("a skeleton taken off the exact allow-list renders correctly on the generic path",
          "[raymarch][blob][allowlist]") {
    forEachSkeletonType([](auto kind) {
        using S = typename decltype(kind)::type;
        constexpr SkeletonType type = skeletonTypeOf<S>;
        RandomTrees r(77 + static_cast<int>(type));
        Tree t = sceneOf(type, r);
        INFO("skeleton " << skeletonName(type));
        if (kExactRaySkeletons.contains(type)) {
            checkGenericPath(t, kExactRaySkeletons.without(type), true);
        } else {
            checkGenericPath(t, kExactRaySkeletons, false);
        }
    });
}
