// RaySpans against the plain recursive tree: along random rays through piecewise polynomial
// scenes (every exact skeleton, non-convex and many-sided polygons among them, several frames,
// groups with and without a BVH), the spans come front to back without overlap, each span's
// polynomial equals the field wherever it is sampled, and the field is zero wherever no span
// covers the ray.

#include <blobtree/tree/ray_spans.h>
#include <blobtree/tree/tree.h>

#include <catch2/catch.hpp>
#include "support/test_stride.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "support/notch_polygons.h"
#include "support/random_trees.h"

using namespace blobtree;
using blobtree::testing::NotchPolygon;
using blobtree::testing::RandomTrees;
using blobtree::testing::nearestEdge;
using blobtree::testing::notchPolygon;

namespace {

/// Plane coordinates of an L: the notch's two sides meet at a reflex vertex.
std::vector<Vec2> lShape(RandomTrees& r) {
    Real w = r.uniform(0.25, 0.6);
    return {{0, 0}, {1, 0}, {1, w}, {w, w}, {w, 1}, {0, 1}};
}

/// A star with @p points spikes: 2 points vertices, every inner one reflex.
std::vector<Vec2> star(RandomTrees& r, int points) {
    Real inner = r.uniform(0.3, 0.6);
    std::vector<Vec2> pts;
    for (int j = 0; j < 2 * points; ++j) {
        Real a = kPi * j / points, rad = j % 2 ? inner : 1;
        pts.emplace_back(rad * std::cos(a), rad * std::sin(a));
    }
    return pts;
}

/// A comb (rectangular teeth) or a zigzag (triangular teeth) on a base strip: the teeth's
/// facing sides are non-adjacent edges.
std::vector<Vec2> comb(RandomTrees& r, bool zigzag) {
    int teeth = r.integer(2, 4);
    Real base = r.uniform(0.15, 0.4), h = 1;
    std::vector<Vec2> pts = {{0, 0}, {1, 0}};
    if (zigzag) {
        for (int j = 2 * teeth; j >= 0; --j) pts.emplace_back(Real(j) / (2 * teeth), j % 2 ? h : base);
    } else {
        Real tw = 1.0 / (2 * teeth - 1);
        for (int i = 2 * teeth - 2; i >= 0; --i) {
            Real y = i % 2 ? base : h;
            pts.emplace_back((i + 1) * tw, y);
            pts.emplace_back(i * tw, y);
        }
    }
    return pts;
}

/// Many vertices on an ellipse: convex.
std::vector<Vec2> manySided(RandomTrees& r, int n) {
    Real ratio = r.uniform(0.4, 1), phase = r.uniform(0, 2 * kPi);
    std::vector<Vec2> pts;
    for (int j = 0; j < n; ++j) {
        Real a = phase + 2 * kPi * j / n;
        pts.emplace_back(std::cos(a), ratio * std::sin(a));
    }
    return pts;
}

/// Plane coordinates placed about c, scaled, in a random plane at a random angle.
std::vector<Vec3> placed(RandomTrees& r, const Vec3& c, const std::vector<Vec2>& pts, Real scale) {
    Vec3 u = (r.vec(1) + Vec3(0, 0, 0.01)).normalized(), v = u.unitOrthogonal();
    Real a = r.uniform(0, 2 * kPi);
    Vec3 uu = std::cos(a) * u + std::sin(a) * v, vv = u.cross(uu).normalized();
    std::vector<Vec3> vs;
    for (const Vec2& p : pts) vs.push_back(c + scale * (p.x() * uu + p.y() * vv));
    return vs;
}

/// A polygon of one of the kinds above, checked to be convex or not as intended.
Tree shapedPolygon(RandomTrees& r, const Vec3& c, Real R, Real s, const KernelSpec& k,
                   std::vector<Vec3>* vertices = nullptr) {
    std::vector<Vec2> pts;
    bool convex = false;
    switch (r.integer(0, 5)) {
        case 0: pts = lShape(r); break;
        case 1: pts = star(r, r.integer(5, 8)); break;
        case 2: pts = star(r, 20); break;  // 40 vertices, 20 reflex
        case 3: pts = comb(r, false); break;
        case 4: pts = comb(r, true); break;
        default:
            pts = manySided(r, r.integer(17, 48));
            convex = true;
            break;
    }
    std::vector<Vec3> vs = placed(r, c, pts, r.uniform(0.3, 0.9));
    REQUIRE(PolygonSkeleton::make(vs).convex == convex);
    if (vertices) *vertices = vs;
    return polygon(vs, R, s, k);
}

Tree exactPrimitive(RandomTrees& r) {
    KernelSpec k = r.integer(0, 1) ? KernelSpec::wyvill() : KernelSpec::poly(r.integer(1, 16));
    Real s = r.integer(0, 4) == 0 ? -0.5 : r.uniform(0.5, 1.5);
    Real R = r.uniform(0.2, 0.8);
    Vec3 c = r.vec(2);
    switch (r.integer(0, 6)) {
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
        case 4:
        case 5: return shapedPolygon(r, c, R, s, k);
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

struct SpanStats {
    int rays = 0, spans = 0, gapSamples = 0;
    Real worst = 0;         ///< largest error over the field's size
    Real worstOfBound = 0;  ///< largest error over the span's own bound
};

/// Largest |f| sampled over the box, at least 1: the scale of the tolerances.
Real fieldMagnitude(RandomTrees& r, const ReferenceEvaluator& ref, const AABB& box) {
    Real mag = 0;
    for (int i = 0; i < 2000; ++i) {
        Vec3 u(r.uniform(0, 1), r.uniform(0, 1), r.uniform(0, 1));
        mag = std::max(mag, std::fabs(ref.value(box.lo + box.extent().cwiseProduct(u))));
    }
    return std::max(mag, Real(1));
}

/// The spans of one ray, checked against the plain tree: in order, each one's polynomial equal
/// to the field at @p samples points in it (its midpoint among them), the field zero between
/// and after them.
std::vector<PolynomialSpan> checkSpans(RaySpans& spans, const ReferenceEvaluator& ref, const FieldParams& fp,
                                       Real mag, RandomTrees& r, const Vec3& o, const Vec3& d, Real tMin,
                                       Real tMax, int samples, SpanStats& st) {
    INFO("o " << o.transpose() << " d " << d.transpose() << " t in [" << tMin << ", " << tMax << "]");
    spans.begin(o, d, tMin, tMax);
    std::vector<PolynomialSpan> all;
    PolynomialSpan s;
    while (spans.next(s)) all.push_back(s);
    ++st.rays;
    Real prev = tMin;
    for (const PolynomialSpan& sp : all) {
        INFO("span [" << sp.t0 << ", " << sp.t1 << "]");
        REQUIRE(sp.t0 >= prev);
        REQUIRE(sp.t1 > sp.t0);
        REQUIRE(sp.t1 <= tMax);
        REQUIRE(sp.active > 0);
        // Gap before the span: no support, the field is zero
        for (int j = 1; j < 4 && sp.t0 > prev; ++j) {
            Real tg = prev + (sp.t0 - prev) * j / 4;
            REQUIRE(std::fabs(ref.value(o + tg * d)) <= 1e-12 * mag);
            ++st.gapSamples;
        }
        for (int j = 0; j < samples; ++j) {
            Real u = j == 0 ? 0.5 : r.uniform(0, 1);
            Real tt = sp.t0 + u * (sp.t1 - sp.t0);
            Vec3 grad;
            Real want = ref.valueAndGradient(o + tt * d, grad) - fp.iso;
            Real got = horner(sp, tt - sp.tc);
            Real err = std::fabs(got - want);
            st.worst = std::max(st.worst, err / mag);
            st.worstOfBound = std::max(st.worstOfBound, err / sp.errorBound());
            INFO("t " << tt << " field " << want << " span " << got << " bound " << sp.errorBound());
            // The span's own rounding bound, plus the reference's: 1e-14 of the field's size,
            // and the rounding of the point o + t d (and of the pieces' w0 = o - p), a few ulps
            // of |o| + |t d|, times the gradient
            Real position = 8 * kMachineEpsilon * (o.norm() + std::fabs(tt) * d.norm()) * grad.norm();
            REQUIRE(err <= sp.errorBound() + 1e-14 * mag + position);
            REQUIRE(err <= 1e-10 * mag);
        }
        prev = sp.t1;
        ++st.spans;
    }
    for (int j = 1; j < 8 && prev < tMax; ++j) {  // after the last span
        Real tg = prev + (tMax - prev) * j / 8;
        REQUIRE(std::fabs(ref.value(o + tg * d)) <= 1e-12 * mag);
        ++st.gapSamples;
    }
    return all;
}

/// A scene compiled for the spans, with its reference and the scale of its field.
struct SpanScene {
    FieldParams fp;
    Program program;
    ReferenceEvaluator ref;
    RaySpans spans;
    AABB box;
    Real mag;
    SpanScene(const Tree& t, Real iso, RandomTrees& r)
        : fp(params(iso)), program(compile(t, fp)), ref(t, fp), spans(program), box(program.support()) {
        REQUIRE(isPiecewisePolynomial(program));
        REQUIRE(box.isFinite());
        mag = fieldMagnitude(r, ref, box);
    }
    static FieldParams params(Real iso) {
        FieldParams f;
        f.iso = iso;
        return f;
    }
    Vec3 randomPoint(RandomTrees& r) const {
        return Vec3(r.uniform(box.lo.x(), box.hi.x()), r.uniform(box.lo.y(), box.hi.y()),
                    r.uniform(box.lo.z(), box.hi.z()));
    }
};

}  // namespace

TEST_CASE("ray spans match the field and cover its support", "[tree][spans]") {
    int lazyRays = 0;
    SpanStats st;
    for (std::uint64_t seed = 1; seed <= 30; ++seed) {
        if (!testing::strideKeeps(seed - 1)) continue;
        RandomTrees r(seed * 7919);
        Tree t = exactScene(r);
        Real iso = r.uniform(0.2, 0.8);
        SpanScene sc(t, iso, r);
        RaySpans& spans = sc.spans;
        const AABB& box = sc.box;
        for (int k = 0; k < 60; ++k) {
            Vec3 target = sc.randomPoint(r);
            Vec3 dir = r.vec(1).normalized();
            if (k % 12 == 0) dir = Vec3::UnitY();  // parallel to box faces and BVH slabs
            Vec3 o = target - dir * (box.diagonal() + 1);
            Vec3 d = dir * r.uniform(0.5, 2);
            Real tMin = r.integer(0, 3) == 0 ? r.uniform(0, 2) : 0;
            Real tMax = 4 * (box.diagonal() + 1);
            INFO("seed " << seed << " ray " << k);
            std::vector<PolynomialSpan> all = checkSpans(spans, sc.ref, sc.fp, sc.mag, r, o, d, tMin, tMax, 5, st);
            // A caller that stops early sees the same first spans and opens no more nodes than
            // a full pass
            std::size_t fullNodes = spans.nodesOpened();
            PolynomialSpan s;
            spans.begin(o, d, tMin, tMax);
            if (!all.empty() && spans.next(s)) {
                REQUIRE(s.t0 == all[0].t0);
                REQUIRE(s.t1 == all[0].t1);
                REQUIRE(spans.nodesOpened() <= fullNodes);
                if (spans.nodesOpened() < fullNodes) ++lazyRays;
            }
        }
    }
    INFO("worst span error " << st.worst << " of the field, " << st.worstOfBound << " of its bound");
    CHECK(st.rays == testing::strided(30) * 60);
    CHECK(st.spans > testing::strided(5000));
    CHECK(st.gapSamples > testing::strided(5000));
    CHECK(lazyRays > testing::strided(100));  // the first span of many rays needs only part of the BVH
}

TEST_CASE("ray spans of non-convex and many-sided polygons", "[tree][spans]") {
    // Polygons only, rays aimed at points near them and often close to their planes: every
    // span holds polygon pieces, many of them lower envelopes of several edges. Kernels up to
    // degree 16 in d^2 (32 in t) over the long spans of grazing rays.
    SpanStats st;
    for (std::uint64_t seed = 1; seed <= 40; ++seed) {
        if (!testing::strideKeeps(seed - 1)) continue;
        RandomTrees r(seed * 104729);
        std::vector<Tree> prims;
        std::vector<std::vector<Vec3>> shapes;
        int n = r.integer(0, 2) == 0 ? r.integer(1, 3) : r.integer(10, 40);
        for (int i = 0; i < n; ++i) {
            KernelSpec k = r.integer(0, 1) ? KernelSpec::wyvill() : KernelSpec::poly(r.integer(1, 16));
            Real s = r.integer(0, 4) == 0 ? -0.5 : r.uniform(0.5, 1.5);
            shapes.emplace_back();
            prims.push_back(shapedPolygon(r, r.vec(2), r.uniform(0.1, 0.6), s, k, &shapes.back()));
        }
        Tree t = sum(prims);
        if (seed % 3 == 0) t = t.transformed(r.affine());
        Real iso = r.uniform(0.2, 0.8);
        SpanScene sc(t, iso, r);
        const AABB& box = sc.box;
        for (int k = 0; k < 50; ++k) {
            // A point on a polygon's plane between two vertices, a little off the plane
            // (untransformed scenes; transformed ones aim at random points of the box)
            Vec3 target = sc.randomPoint(r);
            Vec3 dir = r.vec(1).normalized();
            if (seed % 3 != 0) {
                const std::vector<Vec3>& vs = shapes[std::size_t(r.integer(0, n - 1))];
                std::size_t a = std::size_t(r.integer(0, int(vs.size()) - 1));
                std::size_t b = std::size_t(r.integer(0, int(vs.size()) - 1));
                Vec3 nrm = PolygonSkeleton::make(vs).normal;
                target = vs[a] + r.uniform(0, 1) * (vs[b] - vs[a]) + r.uniform(-0.05, 0.05) * nrm;
                // Mostly nearly parallel to the plane: long stretches outside the projection
                if (k % 4 != 0) dir = (dir - (dir.dot(nrm) - r.uniform(-0.1, 0.1)) * nrm).normalized();
            }
            Vec3 o = target - dir * (box.diagonal() + 1);
            Vec3 d = dir * r.uniform(0.5, 2);
            Real tMax = 4 * (box.diagonal() + 1);
            INFO("seed " << seed << " ray " << k);
            checkSpans(sc.spans, sc.ref, sc.fp, sc.mag, r, o, d, 0, tMax, 12, st);
        }
    }
    INFO("worst span error " << st.worst << " of the field, " << st.worstOfBound << " of its bound");
    CHECK(st.rays == testing::strided(40) * 50);
    CHECK(st.spans > testing::strided(5000));
}

TEST_CASE("ray spans through a polygon's concave notch", "[tree][spans]") {
    // Rays just above the plane of an L (through its notch: the nearest edge passes from one
    // side of the reflex corner to the other across their bisector, which no cut marks) and of
    // a U (across its gap: from one tooth's inner side to the other's, non-adjacent edges)
    RandomTrees r(77), sampler(78);
    SpanStats st;
    int notchChanges = 0, gapChanges = 0;
    for (int trial = 0; trial < 400; ++trial) {
        const bool gap = trial % 2 == 1;
        // A random rigid placement, the same for the polygon and the ray
        const NotchPolygon np = notchPolygon(r, gap);
        const std::vector<Vec3>& vs = np.vertices;
        REQUIRE(!PolygonSkeleton::make(vs).convex);
        const Real R = r.uniform(0.5, 0.9);
        KernelSpec k = trial % 4 < 2 ? KernelSpec::wyvill() : KernelSpec::poly(r.integer(2, 6));
        Tree t = polygon(vs, R, 1, k);
        FieldParams fp;
        fp.iso = r.uniform(0.1, 0.6);
        Program p = compile(t, fp);
        REQUIRE(isPiecewisePolynomial(p));
        ReferenceEvaluator ref(t, fp);
        RaySpans spans(p);
        // From one side of the notch or gap to the other, 0.01 to 0.15 over the plane
        Real z = r.uniform(0.01, 0.15) * (r.integer(0, 1) ? 1 : -1);
        const auto [a, b] = np.sides(r, z);
        // From well outside the support to well outside it
        Real scale = r.uniform(0.5, 2);
        Vec3 d = (b - a) * scale, o = a - 4 * (b - a);
        Real tMax = 9 / scale;
        INFO("trial " << trial);
        checkSpans(spans, ref, fp, 1, sampler, o, d, 0, tMax, 64, st);
        // The ray does what it is here for: the nearest edge changes in the notch (gap)
        // between the two sides (non-adjacent edges)
        int prevEdge = -1;
        bool changed = false;
        for (int j = 0; j <= 200; ++j) {
            Vec3 x = a + (b - a) * (j / 200.0);
            int e = nearestEdge(vs, x);
            if (prevEdge >= 0 && e != prevEdge) {
                if (gap) changed |= (prevEdge == 3 && e == 5) || (prevEdge == 5 && e == 3);
                else changed |= (prevEdge == 2 && e == 3) || (prevEdge == 3 && e == 2);
            }
            prevEdge = e;
        }
        if (changed) ++(gap ? gapChanges : notchChanges);
    }
    INFO("worst span error " << st.worst << " of the field, " << st.worstOfBound << " of its bound");
    CHECK(notchChanges > 100);
    CHECK(gapChanges > 100);
}
