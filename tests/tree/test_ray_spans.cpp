// RaySpans against the plain recursive tree: along random rays through piecewise polynomial
// scenes (every exact skeleton, several frames, groups with and without a BVH), the spans come
// front to back without overlap, each span's polynomial equals the field wherever it is
// sampled, and the field is zero wherever no span covers the ray.

#include <blobtree/tree/ray_spans.h>
#include <blobtree/tree/tree.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "support/random_trees.h"

using namespace blobtree;
using blobtree::testing::RandomTrees;

namespace {

Tree exactPrimitive(RandomTrees& r) {
    KernelSpec k = r.integer(0, 1) ? KernelSpec::wyvill() : KernelSpec::poly(r.integer(1, 8));
    Real s = r.integer(0, 4) == 0 ? -0.5 : r.uniform(0.5, 1.5);
    Real R = r.uniform(0.2, 0.8);
    Vec3 c = r.vec(2);
    switch (r.integer(0, 4)) {
        case 0: return point(c, R, s, k);
        case 1: return segment(c, c + r.vec(1) + Vec3(0.2, 0, 0), R, s, k);
        case 2: return triangle(c, c + r.vec(0.8) + Vec3(0.3, 0, 0), c + r.vec(0.8) + Vec3(0, 0.3, 0), R, s, k);
        case 3: {
            Vec3 u = r.vec(1).normalized(), v = u.unitOrthogonal();
            std::vector<Vec3> vs;
            Real rad = r.uniform(0.2, 0.7);
            int n = r.integer(3, 9);
            for (int j = 0; j < n; ++j)
                vs.push_back(c + rad * (std::cos(2 * kPi * j / n) * u + std::sin(2 * kPi * j / n) * v));
            return polygon(vs, R, s, k);
        }
        default:
            return box(c, c + Vec3(r.uniform(0, 0.8), r.uniform(0, 0.8), r.uniform(0, 0.8)), R, s, k);
    }
}

/// A sum of sums, some transformed: several groups in several frames; big groups get a BVH.
Tree exactScene(RandomTrees& r) {
    std::vector<Tree> parts;
    int groups = r.integer(1, 4);
    for (int gi = 0; gi < groups; ++gi) {
        std::vector<Tree> prims;
        int n = r.integer(0, 3) == 0 ? r.integer(1, 6) : r.integer(10, 120);
        for (int i = 0; i < n; ++i) prims.push_back(exactPrimitive(r));
        Tree t = sum(prims);
        if (gi > 0) t = t.transformed(r.affine());
        parts.push_back(t);
    }
    return sum(parts);
}

Real horner(const PolynomialSpan& s, Real x) {
    Real v = s.c[s.degree];
    for (int i = s.degree - 1; i >= 0; --i) v = v * x + s.c[i];
    return v;
}

}  // namespace

TEST_CASE("ray spans match the field and cover its support", "[tree][spans]") {
    int raysChecked = 0, spansChecked = 0, gapSamples = 0, lazyRays = 0;
    Real worst = 0;
    for (std::uint64_t seed = 1; seed <= 30; ++seed) {
        RandomTrees r(seed * 7919);
        Tree t = exactScene(r);
        FieldParams fp;
        fp.iso = r.uniform(0.2, 0.8);
        Program p = compile(t, fp);
        REQUIRE(isPiecewisePolynomial(p));
        ReferenceEvaluator ref(t, fp);
        RaySpans spans(p);
        AABB box = p.support();
        REQUIRE(box.isFinite());
        // The field's magnitude scale, sampled
        Real mag = 0;
        for (int i = 0; i < 2000; ++i) {
            Vec3 u(r.uniform(0, 1), r.uniform(0, 1), r.uniform(0, 1));
            mag = std::max(mag, std::fabs(ref.value(box.lo + box.extent().cwiseProduct(u))));
        }
        mag = std::max(mag, Real(1));
        for (int k = 0; k < 60; ++k) {
            Vec3 target(r.uniform(box.lo.x(), box.hi.x()), r.uniform(box.lo.y(), box.hi.y()),
                        r.uniform(box.lo.z(), box.hi.z()));
            Vec3 dir = r.vec(1).normalized();
            if (k % 12 == 0) dir = Vec3::UnitY();  // parallel to box faces and BVH slabs
            Vec3 o = target - dir * (box.diagonal() + 1);
            Vec3 d = dir * r.uniform(0.5, 2);
            Real tMin = r.integer(0, 3) == 0 ? r.uniform(0, 2) : 0;
            Real tMax = 4 * (box.diagonal() + 1);
            spans.begin(o, d, tMin, tMax);
            std::vector<PolynomialSpan> all;
            PolynomialSpan s;
            while (spans.next(s)) all.push_back(s);
            ++raysChecked;
            Real prev = tMin;
            for (const PolynomialSpan& sp : all) {
                INFO("seed " << seed << " ray " << k << " span [" << sp.t0 << ", " << sp.t1 << "]");
                REQUIRE(sp.t0 >= prev);
                REQUIRE(sp.t1 > sp.t0);
                REQUIRE(sp.t1 <= tMax);
                REQUIRE(sp.active > 0);
                // Gap before the span: no support, the field is zero
                for (int j = 1; j < 4 && sp.t0 > prev; ++j) {
                    Real tg = prev + (sp.t0 - prev) * j / 4;
                    REQUIRE(std::fabs(ref.value(o + tg * d)) <= 1e-12 * mag);
                    ++gapSamples;
                }
                for (int j = 0; j < 5; ++j) {
                    Real u = j == 0 ? 0.5 : r.uniform(0, 1);
                    Real tt = sp.t0 + u * (sp.t1 - sp.t0);
                    Real want = ref.value(o + tt * d) - fp.iso;
                    Real got = horner(sp, tt - sp.t0);
                    Real err = std::fabs(got - want) / mag;
                    worst = std::max(worst, err);
                    REQUIRE(err <= 1e-10);
                }
                prev = sp.t1;
                ++spansChecked;
            }
            for (int j = 1; j < 8; ++j) {  // after the last span
                Real tg = prev + (tMax - prev) * j / 8;
                REQUIRE(std::fabs(ref.value(o + tg * d)) <= 1e-12 * mag);
                ++gapSamples;
            }
            // A caller that stops early sees the same first spans and opens no more nodes than
            // a full pass
            std::size_t fullNodes = spans.nodesOpened();
            spans.begin(o, d, tMin, tMax);
            if (!all.empty() && spans.next(s)) {
                REQUIRE(s.t0 == all[0].t0);
                REQUIRE(s.t1 == all[0].t1);
                REQUIRE(spans.nodesOpened() <= fullNodes);
                if (spans.nodesOpened() < fullNodes) ++lazyRays;
            }
        }
    }
    INFO("worst span error " << worst);
    CHECK(raysChecked == 30 * 60);
    CHECK(spansChecked > 5000);
    CHECK(gapSamples > 5000);
    CHECK(lazyRays > 100);  // the first span of many rays needs only part of the BVH
}
