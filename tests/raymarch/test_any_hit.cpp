// anyHit against closestHit: on the same ray and range (tMin, tMax), anyHit must be true exactly
// when closestHit finds a hit, which closestHit reports strictly inside the range. anyHit stops
// at the first proof of a crossing without locating it (a strict sign change of a span's
// polynomial or of the field at a segment's ends), so the two take different routes to the
// answer; over random scenes of each path the answers must be the same.
//
// Scenes, compiled from random trees:
// - exact path: sums of points, segments, triangles, boxes and polygons with poly (1 to 4) and
//   wyvill kernels, some strengths negative, parts of the sum transformed;
// - generic path: random trees of every node kind (support/random_trees.h: sum, max, min,
//   difference, transforms, instanced subtrees, all kernels, circles) without implicit leaves;
// - exact CSG: spheres, boxes, tori, cylinders and superellipsoids under random transforms,
//   combined by union (max), intersection (min) and difference.
// Rays: from outside the scene's box towards a point in it, and from points inside the box
// (inside the solid where a few draws find it); tMin 0 or a small offset as for a ray leaving a
// surface; tMax infinite, a random point short of the first hit, just beyond it, or a random one.

#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/tree/program.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "support/random_trees.h"

using namespace blobtree;
using blobtree::testing::RandomTrees;

namespace {

struct Tally {
    long rays = 0, hits = 0, inside = 0, shortRanges = 0, mismatches = 0;
    std::string firstMismatch;
};

/// The box rays are aimed at: the solid's bounds, else its modelled extent, else [-2, 2]^3.
AABB aimBox(const Program& p) {
    if (p.bounds().isFinite() && !p.bounds().empty()) return p.bounds();
    if (p.extent().isFinite() && !p.extent().empty()) return p.extent();
    return AABB(Vec3::Constant(-2), Vec3::Constant(2));
}

/// @p n rays through @p box, each compared on several ranges.
void compareRays(const Program& program, RandomTrees& r, int n, const std::string& scene,
                 Tally& tally) {
    BlobIntersector bi(program);
    Evaluator eval(program);
    const Real iso = program.params().iso;
    const AABB box = aimBox(program);
    const Real S = box.diagonal();
    auto inBox = [&] {
        return Vec3(r.uniform(box.lo.x(), box.hi.x()), r.uniform(box.lo.y(), box.hi.y()),
                    r.uniform(box.lo.z(), box.hi.z()));
    };
    for (int k = 0; k < n; ++k) {
        const Vec3 target = inBox();
        Vec3 o;
        if (k % 3 == 0) {
            // A point of the box, inside the solid if one of a few draws is
            o = inBox();
            for (int tries = 0; tries < 16 && !(eval.value(o) > iso); ++tries) o = inBox();
        } else {
            o = target - r.vec(1).normalized() * (S * r.uniform(0.6, 1.5));
        }
        Vec3 d = target - o;
        if (!(d.norm() > 1e-6 * S)) continue;
        d *= r.uniform(0.5, 2) / d.norm();  // directions need not be unit
        const Ray ray(o, d);
        tally.inside += eval.value(o) > iso;
        const Real tMin = k % 4 == 0 ? 1e-9 * S / d.norm() : 0;
        BlobHit first;
        const bool hitsAtAll = bi.closestHit(ray, tMin, kInfinity, first);
        std::vector<Real> ends = {kInfinity, tMin + r.uniform(0, 3) * S / d.norm()};
        if (hitsAtAll) {
            ends.push_back(tMin + (first.t - tMin) * r.uniform(0.05, 0.999));  // short of it
            ends.push_back(first.t + (first.t - tMin) * r.uniform(1e-3, 0.1) + 1e-3 * S / d.norm());
        }
        for (Real tMax : ends) {
            BlobHit h;
            const bool closest = bi.closestHit(ray, tMin, tMax, h);
            const bool any = bi.anyHit(ray, tMin, tMax);
            ++tally.rays;
            tally.hits += closest;
            tally.shortRanges += hitsAtAll && tMax < first.t;
            const bool inRange = !closest || (h.t > tMin && h.t < tMax);
            if (any == closest && inRange) continue;
            ++tally.mismatches;
            if (tally.firstMismatch.empty()) {
                std::ostringstream s;
                s.precision(17);
                s << scene << ": any " << any << " closest " << closest << " t " << h.t << " o ("
                  << o.transpose() << ") d (" << d.transpose() << ") tMin " << tMin << " tMax "
                  << tMax;
                tally.firstMismatch = s.str();
            }
        }
    }
}

/// A sum of primitives whose field along a ray is piecewise polynomial.
Tree polynomialSum(RandomTrees& r, int n) {
    std::vector<Tree> parts;
    for (int i = 0; i < n; ++i) {
        const Real R = r.uniform(0.3, 1.0);
        const Real s = r.integer(0, 5) == 0 ? -r.uniform(0.2, 0.8) : r.uniform(0.6, 1.5);
        const KernelSpec k =
            r.integer(0, 2) == 0 ? KernelSpec::wyvill() : KernelSpec::poly(r.integer(1, 4));
        const Vec3 c = r.vec(1.2);
        Tree t;
        switch (r.integer(0, 5)) {
            case 0:
            case 1:
                t = point(c, R, s, k);
                break;
            case 2:
                t = segment(c, c + r.vec(0.8), R, s, k);
                break;
            case 3:
                t = triangle(c, c + r.vec(0.7), c + r.vec(0.7), R, s, k);
                break;
            case 4:
                t = box(c, c + Vec3(r.uniform(0, 0.6), r.uniform(0, 0.6), r.uniform(0, 0.6)), R, s,
                        k);
                break;
            default: {
                // An L-shaped (non-convex) polygon in a random plane
                const Vec3 u = r.vec(1).normalized() + Vec3(0.01, 0, 0),
                           v = u.normalized().unitOrthogonal();
                const Real a = r.uniform(0.3, 0.8);
                const Real pts[6][2] = {{0, 0}, {1, 0}, {1, 0.4}, {0.4, 0.4}, {0.4, 1}, {0, 1}};
                std::vector<Vec3> vs;
                for (const auto& q : pts) vs.push_back(c + a * (q[0] * u.normalized() + q[1] * v));
                t = polygon(vs, R, s, k);
                break;
            }
        }
        parts.push_back(r.integer(0, 3) == 0 ? t.transformed(r.affine()) : t);
    }
    Tree t = sum(parts);
    return r.integer(0, 2) == 0 ? t.transformed(r.affine()) : t;
}

/// A random analytic shape, transformed.
Tree randomShape(RandomTrees& r) {
    ImplicitShape s = ImplicitShape::sphere(Vec3::Zero(), 1);
    switch (r.integer(0, 4)) {
        case 0:
            s = ImplicitShape::sphere(r.vec(0.5), r.uniform(0.3, 1));
            break;
        case 1: {
            const Vec3 lo = r.vec(1);
            s = ImplicitShape::cube(
                lo, lo + Vec3(r.uniform(0.3, 1), r.uniform(0.3, 1), r.uniform(0.3, 1)));
            break;
        }
        case 2:
            s = ImplicitShape::torus(r.uniform(0.5, 1), r.uniform(0.1, 0.4));
            break;
        case 3:
            s = ImplicitShape::cylinder(r.uniform(0.2, 0.6));
            break;
        default:
            s = ImplicitShape::superellipsoid(r.uniform(0.3, 2), r.uniform(0.3, 2));
            break;
    }
    Tree t = implicit(s);
    return r.integer(0, 1) ? t.transformed(r.affine()) : t;
}

/// Shapes under union, intersection and difference, @p depth levels.
Tree csgTree(RandomTrees& r, int depth) {
    if (depth <= 1) return randomShape(r);
    switch (r.integer(0, 3)) {
        case 0:
            return max({csgTree(r, depth - 1), csgTree(r, depth - 1), randomShape(r)});
        case 1:
            return max({csgTree(r, depth - 1), randomShape(r)});
        case 2:
            return min({csgTree(r, depth - 1), csgTree(r, depth - 1)});
        default:
            return difference(csgTree(r, depth - 1), csgTree(r, depth - 1));
    }
}

/// Prints the tally and checks it: no mismatch, and enough rays of each kind.
void check(const char* what, long scenes, const Tally& t) {
    std::printf(
        "[any-hit] %-8s scenes %ld rays %ld hits %ld short ranges %ld origins inside %ld "
        "mismatches %ld\n",
        what, scenes, t.rays, t.hits, t.shortRanges, t.inside, t.mismatches);
    INFO(t.firstMismatch);
    CHECK(t.mismatches == 0);
    CHECK(t.rays >= 35000);
    CHECK(t.hits > t.rays / 10);
    CHECK(t.shortRanges > t.rays / 20);
    CHECK(t.inside > t.rays / 40);
}

}  // namespace

TEST_CASE("anyHit agrees with closestHit on the exact path", "[raymarch][blob][any-hit]") {
    Tally tally;
    long scenes = 0;
    for (std::uint64_t seed = 1; seed <= 60; ++seed) {
        RandomTrees r(seed * 7919);
        FieldParams fp;
        fp.iso = r.uniform(0.2, 0.7);
        const Program p = compile(polynomialSum(r, r.integer(1, 12)), fp);
        if (!p.bounds().isFinite() || p.bounds().empty()) continue;
        BlobIntersector probe(p);
        REQUIRE(probe.exact());
        ++scenes;
        compareRays(p, r, 300, "exact seed " + std::to_string(seed), tally);
    }
    check("exact", scenes, tally);
}

/// Scenes made by @p make from seeds times @p mult, those of the path @p onPath takes, until
/// 40000 rays are compared and every kind of ray that check() counts has its share (which
/// scenes a seed makes depends on the compiler's order of evaluating arguments), up to 240.
template <typename Make, typename OnPath>
void compareScenes(const char* what, std::uint64_t mult, int raysPerScene, Make&& make,
                   OnPath&& onPath) {
    Tally tally;
    long scenes = 0;
    auto enough = [&] {
        return tally.rays >= 40000 && tally.hits > tally.rays / 10 &&
               tally.shortRanges > tally.rays / 20 && tally.inside > tally.rays / 40;
    };
    for (std::uint64_t seed = 1; seed <= 240 && !enough(); ++seed) {
        RandomTrees r(seed * mult);
        const Program p = make(r);
        if (!onPath(BlobIntersector(p))) continue;
        ++scenes;
        compareRays(p, r, raysPerScene, std::string(what) + " seed " + std::to_string(seed), tally);
    }
    check(what, scenes, tally);
}

TEST_CASE("anyHit agrees with closestHit on the generic path", "[raymarch][blob][any-hit]") {
    compareScenes(
        "generic", 104729, 300,
        [](RandomTrees& r) { return compile(r.tree(r.integer(2, 4), false), FieldParams{}); },
        [](const BlobIntersector& bi) { return !bi.exact() && !bi.exactCsg(); });
}

TEST_CASE("anyHit agrees with closestHit on exact CSG", "[raymarch][csg][any-hit]") {
    compareScenes(
        "csg", 15485863, 150,
        [](RandomTrees& r) { return compile(csgTree(r, r.integer(1, 3)), FieldParams{}); },
        [](const BlobIntersector& bi) { return bi.exactCsg(); });
}
