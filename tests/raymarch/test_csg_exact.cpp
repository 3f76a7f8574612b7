// The CSG ray path of BlobIntersector on trees of implicit shapes (and mixed trees) against a
// long double reference (csg_reference.h: the formulas of implicit.h, transforms inverted in
// long double, CSG by max / min / min(g_a, -g_b)), and against the generic path.
//
// Margins, all relative to the scene's size S (the diagonal of a box holding the solid, known
// by construction):
//   - window 1e-9 S: a reported hit must show opposite reference signs at t -+ 1e-9 S / |d|;
//   - error 1e-12 S: the hit point's distance to the surface |g| / |grad g| (long double);
//   - touch 1e-9 S: a hit with no sign change in the window is a tangent graze if its point is
//     this close to the surface (counted, allowed);
//   - graze 1e-6 S (exact CSG) or 2e-5 S (generic path: twice its minFeature): a reference
//     crossing closer than this to its neighbour bounds a thin chord or gap, which may be
//     reported or not;
//   - seam 1e-9 S: every leaf this close to the hit point may be the one the normal comes from;
//     with the exact path the normal must be within 1e-9 rad of that leaf's exact normal.
// Runtime (Release, one core) is dominated by the reference's dense sampling. CSG_DEBUG=1 in
// the environment prints every failing ray, not only the first of each case.

#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/raymarch/csg_scene.h>
#include <blobtree/raymarch/render.h>
#include <blobtree/tree/program.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <sstream>
#include <string>

#include "raymarch/csg_reference.h"
#include "support/dense_ray_reference.h"
#include "support/random.h"

using namespace blobtree;
using blobtree::testing::CsgReference;
using blobtree::testing::LD;

namespace {

constexpr LD kWindow = 1e-9L;
constexpr LD kErrorTarget = 1e-12L;
constexpr LD kTouch = 1e-9L;
constexpr LD kExactGraze = 1e-6L;
constexpr LD kGenericGraze = 2e-5L;
constexpr LD kSeam = 1e-9L;
constexpr double kExactNormal = 1e-9;
/// Hits of the two paths on the same crossing agree in t within this, times S / |d|.
constexpr LD kSameT = 1e-8L;
/// Dense sampling of the reference over the ray's part inside the scene's box.
constexpr int kDenseSamples = 800;

/// A tree with a box holding its solid, built alongside the tree.
struct Solid {
    Tree tree;
    AABB box;
};

Solid leaf(const ImplicitShape& s, const AABB& box) { return {implicit(s), box}; }
Solid unite(const Solid& a, const Solid& b) {
    AABB box = a.box;
    box.extend(b.box);
    return {max({a.tree, b.tree}), box};
}
Solid intersect(const Solid& a, const Solid& b) {
    AABB box(a.box.lo.cwiseMax(b.box.lo), a.box.hi.cwiseMin(b.box.hi));
    return {min({a.tree, b.tree}), box};
}
Solid subtract(const Solid& a, const Solid& b) { return {difference(a.tree, b.tree), a.box}; }
Solid place(const Solid& a, const Affine& m) {
    // The box of the transformed box (Arvo): axis i spans b_i + sum_j A_ij [lo_j, hi_j]. A zero
    // coefficient adds nothing, so an infinite side reaches only the axes it maps to (and no
    // 0 * inf arises).
    AABB box(m.b, m.b);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            Real c = m.A(i, j);
            if (c == 0) continue;
            Real u = c * a.box.lo[j], v = c * a.box.hi[j];
            box.lo[i] += std::min(u, v);
            box.hi[i] += std::max(u, v);
        }
    // Outward by the rounding of the corners
    Vec3 pad = Vec3::Constant(1e-12 * (box.hi - box.lo).norm());
    return {transform(a.tree, m), AABB(box.lo - pad, box.hi + pad)};
}

struct Scene {
    std::string name;
    Solid solid;
    LD size() const { return LD((solid.box.hi - solid.box.lo).norm()); }
};

// Random draws are sequenced explicitly (named locals, testing::drawVec), never left to the
// unspecified order in which a compiler evaluates function arguments: GCC and clang then build
// the same scenes and rays from a seed.

Vec3 randomUnit(testing::Rng& rng) {
    while (true) {
        Vec3 v = testing::drawVec([&](int) { return testing::normal(rng); });
        if (v.norm() > 1e-3) return v.normalized();
    }
}

/// Rotation about a random axis, scales in [0.5, 2] (non-uniform), translation up to @p shift.
Affine randomAffine(testing::Rng& rng, Real shift) {
    Vec3 axis = randomUnit(rng);
    Real angle = testing::uniform(rng, 0, 360);
    Vec3 s = testing::drawVec([&](int) { return testing::uniform(rng, 0.5, 2); });
    Affine m = Affine::rotation(axis, angle) * Affine::scaling(s);
    m.b = shift * testing::drawVec([&](int) { return testing::uniform(rng, -1, 1); });
    return m;
}

struct CaseStats {
    std::string name;
    long rays = 0, hits = 0, touches = 0, dense = 0;
    long wrongHits = 0, missed = 0, errorFails = 0, enteringFails = 0, badHits = 0;
    long normalChecked = 0, normalFails = 0;
    long compared = 0, comparedGrazes = 0, compareFails = 0;
    double maxError = 0;        ///< max distance of a hit to the surface, / S
    double maxNormalAngle = 0;  ///< max angle to the nearest candidate leaf normal (rad)
    std::string firstFailure;

    void fail(const std::string& what) {
        if (std::getenv("CSG_DEBUG")) std::printf("FAIL %s\n", what.c_str());
        if (firstFailure.empty()) firstFailure = what;
    }
    void add(const CaseStats& o) {
        rays += o.rays;
        hits += o.hits;
        touches += o.touches;
        dense += o.dense;
        wrongHits += o.wrongHits;
        missed += o.missed;
        errorFails += o.errorFails;
        enteringFails += o.enteringFails;
        badHits += o.badHits;
        normalChecked += o.normalChecked;
        normalFails += o.normalFails;
        compared += o.compared;
        comparedGrazes += o.comparedGrazes;
        compareFails += o.compareFails;
        maxError = std::max(maxError, o.maxError);
        maxNormalAngle = std::max(maxNormalAngle, o.maxNormalAngle);
        if (firstFailure.empty() && !o.firstFailure.empty())
            firstFailure = o.name + ": " + o.firstFailure;
    }
    void print() const {
        std::printf(
            "[csg] %-34s rays %6ld hits %6ld touch %3ld dense %5ld | wrong %ld missed %ld err>tgt "
            "%ld "
            "entering %ld bad %ld | normals %ld fail %ld max %.2g rad | vs generic %ld graze %ld "
            "fail %ld | "
            "max err %.2g S\n",
            name.c_str(), rays, hits, touches, dense, wrongHits, missed, errorFails, enteringFails,
            badHits, normalChecked, normalFails, maxNormalAngle, compared, comparedGrazes,
            compareFails, maxError);
    }
    void check() const {
        print();
        INFO(name << ": " << firstFailure);
        CHECK(badHits == 0);
        CHECK(wrongHits == 0);
        CHECK(missed == 0);
        CHECK(errorFails == 0);
        CHECK(enteringFails == 0);
        CHECK(normalFails == 0);
        CHECK(compareFails == 0);
    }
};

std::string describe(const Ray& ray, LD tMin, LD tMax) {
    std::ostringstream s;
    s.precision(17);
    s << "o=(" << ray.o.transpose() << ") d=(" << ray.d.transpose() << ") t in (" << double(tMin)
      << ", " << double(tMax) << ")";
    return s.str();
}

/// Checks one ray; see the margins at the top.
class RayChecker {
  public:
    explicit RayChecker(const Scene& scene, const IntersectOptions& options = {})
        : m_program(compile(scene.solid.tree)),
          m_ref(scene.solid.tree, m_program.params()),
          m_bi(m_program, options),
          m_generic(m_program, genericOptions(options)),
          m_size(scene.size()) {
        AABB b = scene.solid.box;
        Vec3 pad = Vec3::Constant(1e-3 * double(m_size));
        m_box = AABB(b.lo - pad, b.hi + pad);
        stats.name = scene.name;
    }

    /// The counters of the rays checked.
    CaseStats stats;

    static IntersectOptions genericOptions(IntersectOptions o) {
        o.method = IntersectMethod::Generic;
        return o;
    }

    const Program& program() const { return m_program; }
    BlobIntersector& intersector() { return m_bi; }
    BlobIntersector& generic() { return m_generic; }
    const CsgReference& reference() const { return m_ref; }
    LD size() const { return m_size; }
    /// The graze margin: the exact one on the exact CSG path unless the tree is mixed (its blob
    /// side may be traced by the generic path), else the generic one.
    LD grazeMargin() const {
        return (m_bi.exactCsg() && !mixed ? kExactGraze : kGenericGraze) * m_size;
    }

    bool mixed = false;

    /// True if a reference crossing within @p margin of t (along the ray) has a neighbour
    /// closer than @p margin, or the ray is within 1e-3 of tangent to the surface at t.
    bool thinAt(const Ray& ray, LD t, LD margin) const {
        LD dn = LD(ray.d.norm());
        LD span = 2 * margin / dn;
        std::vector<testing::RefCrossing> c =
            testing::denseCrossings(m_ref, ray, t - span, t + span, 256);
        for (std::size_t i = 0; i < c.size(); ++i)
            if (testing::isGraze(c, i, margin, dn)) return true;
        testing::Dual g = m_ref.gradient(ray.at(double(t)));
        LD gn = sqrtl(g.g[0] * g.g[0] + g.g[1] * g.g[1] + g.g[2] * g.g[2]);
        LD gd = g.g[0] * ray.d[0] + g.g[1] * ray.d[1] + g.g[2] * ray.d[2];
        return gn > 0 && fabsl(gd) <= 1e-3L * gn * dn;
    }

    /// True if the ray stays within @p margin of the surface from t0 to t1 (sampled): a ray
    /// tangent to a leaf there, along which t is ill-conditioned (a double ray cannot tell
    /// where on the stretch the crossing lies) while a hit anywhere on it is on the surface.
    bool runsAlongSurface(const Ray& ray, LD t0, LD t1, LD margin) const {
        for (int k = 0; k <= 8; ++k) {
            LD t = t0 + (t1 - t0) * k / 8;
            if (CsgReference::distanceOf(m_ref.gradient(ray.at(double(t)))) > margin) return false;
        }
        return true;
    }

    /// closestHit on (tMin, tMax) against the reference; dense: also sample the reference
    /// before the hit (or along the whole ray for a miss); compare: also against the generic
    /// path. Returns the intersector's answer.
    bool check(const Ray& ray, Real tMin, Real tMax, bool dense, bool compare, CaseStats& st,
               BlobHit* out = nullptr) {
        BlobHit h;
        bool got = m_bi.closestHit(ray, tMin, tMax, h);
        if (out) *out = h;
        ++st.rays;
        const LD S = m_size, dn = LD(ray.d.norm()), margin = grazeMargin();
        const LD w = kWindow * S / dn;
        bool touch = false;
        if (got) {
            ++st.hits;
            if (!(h.t > tMin && h.t < tMax) || !h.p.allFinite() || !h.n.allFinite() ||
                std::fabs(h.n.norm() - 1) > 1e-12) {
                ++st.badHits;
                st.fail("hit outside the range or not finite: t=" + std::to_string(h.t) + " " +
                        describe(ray, tMin, tMax));
                return got;
            }
            bool in0 = m_ref.onRay(ray, LD(h.t) - w) > 0, in1 = m_ref.onRay(ray, LD(h.t) + w) > 0;
            testing::Dual gh = m_ref.gradient(h.p);
            LD dist = CsgReference::distanceOf(gh);
            st.maxError = std::max(st.maxError, double(dist / S));
            if (dist > kErrorTarget * S) {
                ++st.errorFails;
                std::ostringstream s;
                s << "hit " << double(dist / S) << " S from the surface, t=" << h.t << " "
                  << describe(ray, tMin, tMax);
                st.fail(s.str());
            }
            if (in0 == in1) {
                if (dist <= kTouch * S) {
                    ++st.touches;
                    touch = true;
                } else {
                    ++st.wrongHits;
                    std::ostringstream s;
                    s.precision(17);
                    s << "no sign change of the reference around t=" << h.t << " (inside " << in0
                      << "), " << describe(ray, tMin, tMax);
                    st.fail(s.str());
                }
            } else {
                if (h.entering != in1) {
                    ++st.enteringFails;
                    st.fail("entering flag wrong at t=" + std::to_string(h.t) + " " +
                            describe(ray, tMin, tMax));
                }
                checkNormal(h, st, ray, tMin, tMax);
            }
        }
        if (dense) {
            ++st.dense;
            LD lo, hi;
            testing::clipToBox(ray, m_box, lo, hi);
            lo = std::max(lo, LD(tMin));
            hi = std::min(hi, LD(tMax));
            if (got) hi = std::min(hi, LD(h.t) + 2 * margin / dn);
            if (lo < hi) {
                std::vector<testing::RefCrossing> c =
                    testing::denseCrossings(m_ref, ray, lo, hi, kDenseSamples);
                for (std::size_t i = 0; i < c.size(); ++i) {
                    if (got && c[i].t >= LD(h.t) - w) break;
                    if (testing::isGraze(c, i, margin, dn)) continue;
                    if (got && runsAlongSurface(ray, c[i].t, LD(h.t), margin)) continue;
                    ++st.missed;
                    std::ostringstream s;
                    s.precision(17);
                    s << "reference crossing at t=" << double(c[i].t) << " missed (reported "
                      << (got ? std::to_string(h.t) : std::string("no hit")) << ") "
                      << describe(ray, tMin, tMax);
                    st.fail(s.str());
                    break;
                }
            }
        }
        if (compare) {
            ++st.compared;
            BlobHit hg;
            bool gg = m_generic.closestHit(ray, tMin, tMax, hg);
            bool agree = got == gg && (!got || fabsl(LD(h.t) - LD(hg.t)) * dn <= kSameT * S);
            if (!agree) {
                LD first = std::min(got ? LD(h.t) : LD(INFINITY), gg ? LD(hg.t) : LD(INFINITY));
                if (touch || thinAt(ray, first, kGenericGraze * S)) {
                    ++st.comparedGrazes;
                } else {
                    ++st.compareFails;
                    std::ostringstream s;
                    s.precision(17);
                    s << "paths differ: " << got << " t=" << h.t << ", generic " << gg
                      << " t=" << hg.t << " " << describe(ray, tMin, tMax);
                    st.fail(s.str());
                }
            }
        }
        return got;
    }

  private:
    /// The normal must be that of a leaf within kSeam of the hit point (the leaf the hit is
    /// on), negated for a subtrahend: -grad c / |grad c| for its contribution c.
    void checkNormal(const BlobHit& h, CaseStats& st, const Ray& ray, Real tMin, Real tMax) {
        std::vector<testing::Dual> leaves = m_ref.leaves(h.p);
        double best = kInfinity;
        for (const testing::Dual& c : leaves) {
            if (CsgReference::distanceOf(c) > kSeam * m_size) continue;
            Vec3 n = CsgReference::normalOf(c);
            best = std::min(best, std::atan2(n.cross(h.n).norm(), n.dot(h.n)));
        }
        if (best == kInfinity) return;  // the hit's own distance check has failed
        ++st.normalChecked;
        st.maxNormalAngle = std::max(st.maxNormalAngle, best);
        // The generic path's normals are central differences across seams and edges: recorded
        // (maxNormalAngle), checked only on the exact path.
        if (m_bi.exactCsg() && best > kExactNormal) {
            ++st.normalFails;
            std::ostringstream s;
            s << "normal off by " << best << " rad at t=" << h.t << " "
              << describe(ray, tMin, tMax);
            st.fail(s.str());
        }
    }

    Program m_program;
    CsgReference m_ref;
    BlobIntersector m_bi, m_generic;
    LD m_size;
    AABB m_box;
};

/// A random ray for a scene in @p box: 25% from a point inside the box in a random direction,
/// else from 0.6 to 3 box diagonals away aimed at a point of the box (85%) or anywhere; half
/// the directions scaled by 10^U(-1, 1). tMin is 0 (or, 10%, a random start along the ray),
/// tMax infinite (or, 10%, a random finite end).
Ray randomRay(testing::Rng& rng, const AABB& box, Real& tMin, Real& tMax) {
    Vec3 c = 0.5 * (box.lo + box.hi);
    Real S = (box.hi - box.lo).norm();
    auto inBox = [&]() {
        return testing::drawVec([&](int i) { return testing::uniform(rng, box.lo[i], box.hi[i]); });
    };
    Ray r;
    if (testing::uniform01(rng) < 0.25) {
        r.o = inBox();
        r.d = randomUnit(rng);
    } else {
        Vec3 u = randomUnit(rng);
        Real dist = testing::uniform(rng, 0.6, 3);
        r.o = c + S * dist * u;
        r.d = testing::uniform01(rng) < 0.85 ? Vec3((inBox() - r.o).normalized()) : randomUnit(rng);
    }
    if (testing::uniform01(rng) < 0.5) r.d *= std::pow(10.0, testing::uniform(rng, -1, 1));
    Real reach = (r.o - c).norm() + S;
    tMin = testing::uniform01(rng) < 0.1 ? testing::uniform(rng, 0, reach) / r.d.norm() : 0;
    tMax = testing::uniform01(rng) < 0.1 ? tMin + testing::uniform(rng, 0.1, 2) * reach / r.d.norm()
                                         : kInfinity;
    return r;
}

/// Runs @p rays random rays on @p scene: every ray checked at its hit, every @p denseEvery-th
/// also by dense sampling, every @p compareEvery-th also against the generic path.
CaseStats runScene(const Scene& scene, int rays, std::uint64_t seed, int denseEvery,
                   int compareEvery) {
    RayChecker checker(scene);
    CaseStats& st = checker.stats;
    testing::Rng rng(seed);
    for (int k = 0; k < rays; ++k) {
        Real tMin, tMax;
        Ray ray = randomRay(rng, scene.solid.box, tMin, tMax);
        checker.check(ray, tMin, tMax, k % denseEvery == 0, k % compareEvery == 0, st);
    }
    INFO(scene.name << " exactCsg " << checker.intersector().exactCsg());
    return st;
}

// ---------------------------------------------------------------------------------------
// The leaves: one configuration of every shape type (two superellipsoids), each bounded: the
// unbounded ones (cylinder, paraboloid, hyperboloid) are cut by a cube.

AABB cubeBox(Real h) { return AABB(Vec3::Constant(-h), Vec3::Constant(h)); }

ImplicitShape tanglecube() {
    return ImplicitShape::polynomial({{16, 4, 0, 0},
                                      {-20, 2, 0, 0},
                                      {16, 0, 4, 0},
                                      {-20, 0, 2, 0},
                                      {16, 0, 0, 4},
                                      {-20, 0, 0, 2},
                                      {11.8, 0, 0, 0}});
}

std::vector<std::pair<std::string, Solid>> leafKinds() {
    std::vector<std::pair<std::string, Solid>> out;
    out.emplace_back("sphere", leaf(ImplicitShape::sphere(Vec3(0.1, -0.2, 0.3), 0.9),
                                    AABB(Vec3(0.1, -0.2, 0.3) - Vec3::Constant(0.9),
                                         Vec3(0.1, -0.2, 0.3) + Vec3::Constant(0.9))));
    out.emplace_back("cube", leaf(ImplicitShape::cube(Vec3(-0.8, -0.6, -0.7), Vec3(0.7, 0.9, 0.6)),
                                  AABB(Vec3(-0.8, -0.6, -0.7), Vec3(0.7, 0.9, 0.6))));
    out.emplace_back("torus", leaf(ImplicitShape::torus(0.8, 0.3),
                                   AABB(Vec3(-1.1, -1.1, -0.3), Vec3(1.1, 1.1, 0.3))));
    Solid bound = leaf(ImplicitShape::cube(Vec3::Constant(-1), Vec3::Constant(1)), cubeBox(1));
    out.emplace_back("cylinder",
                     intersect(leaf(ImplicitShape::cylinder(0.6), AABB::entire()), bound));
    out.emplace_back("paraboloid",
                     intersect(leaf(ImplicitShape::paraboloid(), AABB::entire()), bound));
    Solid bound15 =
        leaf(ImplicitShape::cube(Vec3::Constant(-1.5), Vec3::Constant(1.5)), cubeBox(1.5));
    out.emplace_back("hyperboloid",
                     intersect(leaf(ImplicitShape::hyperboloid(), AABB::entire()), bound15));
    // An ellipsoid with cross terms and a linear part (semi-axes below 1.3)
    out.emplace_back(
        "quadric",
        leaf(ImplicitShape::quadric({1 / 0.64, 1 / 1.21, 1 / 0.49, 0.2, 0, 0.1, 0.1, 0, 0, -1}),
             cubeBox(1.6)));
    out.emplace_back("superellipsoid(0.5,1.5)",
                     leaf(ImplicitShape::superellipsoid(0.5, 1.5), cubeBox(1)));
    out.emplace_back("superellipsoid(1.8,0.4)",
                     leaf(ImplicitShape::superellipsoid(1.8, 0.4), cubeBox(1)));
    out.emplace_back("supertoroid", leaf(ImplicitShape::supertoroid(0.8, 0.3, 0.6, 1.4),
                                         AABB(Vec3(-1.1, -1.1, -0.3), Vec3(1.1, 1.1, 0.3))));
    out.emplace_back("ratioquadric", leaf(ImplicitShape::ratioquadric(0.3, 0.7, 1), cubeBox(1)));
    // The tanglecube in 2p: 16 x^4 - 20 x^2 + ... + 11.8, whose solid lies in |x|, |y|, |z| < 1.32;
    // cut by a cube of half side 1.4 that does not touch it, since ImplicitShape::bounds() of a
    // polynomial is unbounded and an intersector clips a lone unbounded leaf to nothing (see
    // "a lone unbounded leaf is traced" below).
    out.emplace_back("polynomial",
                     intersect(leaf(tanglecube(), cubeBox(1.4)),
                               leaf(ImplicitShape::cube(Vec3::Constant(-1.4), Vec3::Constant(1.4)),
                                    cubeBox(1.4))));
    return out;
}

/// Variant v of a leaf K under the operators: 0 transform (rotation, non-uniform scale);
/// 1 union with a sphere; 2 a rotated cube minus K; 3 K transformed minus a sphere, intersected
/// with a rotated cube.
Scene operatorScene(const std::string& name, const Solid& k, int v, testing::Rng& rng) {
    Solid ball = leaf(ImplicitShape::sphere(Vec3(0.6, 0.3, -0.2), 0.5),
                      AABB(Vec3(0.1, -0.2, -0.7), Vec3(1.1, 0.8, 0.3)));
    Solid cube = leaf(ImplicitShape::cube(Vec3(-0.7, -0.9, -0.5), Vec3(0.9, 0.6, 0.8)),
                      AABB(Vec3(-0.7, -0.9, -0.5), Vec3(0.9, 0.6, 0.8)));
    switch (v) {
        case 0:
            return {name + " transform", place(k, randomAffine(rng, 0.5))};
        case 1:
            return {name + " max sphere", unite(place(k, randomAffine(rng, 0.3)), ball)};
        case 2: {
            Affine mk = randomAffine(rng, 0.3);
            Affine mc = randomAffine(rng, 0.2);
            return {"cube difference " + name, subtract(place(cube, mc), place(k, mk))};
        }
        default: {
            Affine mc = randomAffine(rng, 0.2);
            Affine mk = randomAffine(rng, 0.2);
            return {name + " difference sphere min cube",
                    intersect(subtract(place(k, mk), ball), place(cube, mc))};
        }
    }
}

/// (cube minus sphere) union torus: the instanced part of the issue's scene.
Solid issuePart() {
    Solid cube = leaf(ImplicitShape::cube(Vec3::Constant(-0.5), Vec3::Constant(0.5)), cubeBox(0.5));
    Solid ball = leaf(ImplicitShape::sphere(Vec3(0, 0, 0.5), 0.35), cubeBox(1));
    Solid ring = leaf(ImplicitShape::torus(0.55, 0.12),
                      AABB(Vec3(-0.67, -0.67, -0.12), Vec3(0.67, 0.67, 0.12)));
    Solid part = unite(subtract(cube, ball), ring);
    part.tree = part.tree.named("part");
    return part;
}

/// 25 copies of the shared part on a 5 x 5 grid, rotated (and, with @p scaled, non-uniformly
/// scaled), the union minus an infinite cylinder along a tilted axis.
Scene issueScene(bool scaled) {
    testing::Rng rng(2026);
    Solid part = issuePart();
    Solid all;
    for (int i = 0; i < 25; ++i) {
        Real angle = testing::uniform(rng, 0, 360);
        Affine m = Affine::rotation(randomUnit(rng), angle);
        if (scaled)
            m = m * Affine::scaling(testing::drawVec([&](int) { return testing::uniform(rng, 0.6, 1.4); }));
        m.b = Vec3(1.6 * (i % 5 - 2), 1.6 * (i / 5 - 2), testing::uniform(rng, -0.3, 0.3));
        Solid copy = place(part, m);
        all = i == 0 ? copy : unite(all, copy);
    }
    Solid hole = place(leaf(ImplicitShape::cylinder(0.7), AABB::entire()),
                       Affine::rotation(Vec3(1, 1, 0), 35));
    hole.box = AABB::entire();
    return {scaled ? "25 scaled copies minus cylinder" : "25 copies minus cylinder",
            subtract(all, hole)};
}

}  // namespace

TEST_CASE("exact CSG: every shape kind under every operator against a long double reference",
          "[csg]") {
    // 12 leaf configurations x 4 operator variants x 2100 rays = 100800 rays; a quarter densely
    // sampled, a sixth compared with the generic path.
    CaseStats total;
    total.name = "all shape kinds";
    testing::Rng rng(17);
    for (const auto& [name, k] : leafKinds())
        for (int v = 0; v < 4; ++v) {
            Scene scene = operatorScene(name, k, v, rng);
            CaseStats st = runScene(scene, 2100, 1000 + 10 * total.rays, 4, 6);
            st.check();
            CHECK(st.hits > st.rays / 20);
            total.add(st);
        }
    total.print();
}

TEST_CASE("exact CSG: shared subtrees under two transforms and nested operators", "[csg]") {
    testing::Rng rng(23);
    // A shared (torus minus cube) under two transforms, the union cut by a supertoroid
    std::vector<std::pair<std::string, Solid>> kinds = leafKinds();
    Solid torus = kinds[2].second, supertoroid = kinds[9].second;
    Solid shared =
        subtract(torus, leaf(ImplicitShape::cube(Vec3(0, -2, -1), Vec3(2, 0, 1)), cubeBox(2)));
    Affine second = randomAffine(rng, 0.4);
    Affine first = randomAffine(rng, 0.4);
    Solid twice = unite(place(shared, first), place(shared, second));
    Scene a{"shared subtree under two transforms",
            subtract(twice, place(supertoroid, randomAffine(rng, 0.2)))};
    // Nested: transform(min(max(superellipsoid, quadric), transform(cylinder minus ratioquadric)))
    Affine mInner = randomAffine(rng, 0.1);
    Affine mQuadric = randomAffine(rng, 0.3);
    Solid nestedInner = intersect(unite(kinds[7].second, place(kinds[6].second, mQuadric)),
                                  place(subtract(kinds[3].second, kinds[10].second), mInner));
    Scene b{"nested operators under a transform", place(nestedInner, randomAffine(rng, 0.5))};
    for (const Scene* s : {&a, &b}) {
        CaseStats st = runScene(*s, 5000, s == &a ? 71 : 73, 4, 6);
        st.check();
        CHECK(st.hits > st.rays / 20);
    }
}

namespace {

/// A closed-form crossing list along a ray: t and the outward normal there (long double
/// parameters from the caller's formulas).
struct Expected {
    LD t;
    Vec3 n;
};

/// Checks @p got / @p h against the closed-form crossings @p ex (ascending, all after tMin):
/// a crossing closer than @p margin (along the ray) to a neighbour is a graze, which may be
/// reported or skipped; the first crossing that is not a graze must be reported unless an
/// earlier graze was. t within 1e-10 S / |d| (2e-12 S / (|d| |cos|) near tangency), the
/// normal within kExactNormal on the exact path.
void checkExpected(const std::vector<Expected>& ex, LD margin, LD S, const Ray& ray, bool got,
                   const BlobHit& h, bool exactPath, CaseStats& st, const std::string& what) {
    LD dn = LD(ray.d.norm());
    std::vector<bool> graze(ex.size(), false);
    for (std::size_t i = 0; i < ex.size(); ++i) {
        if (i > 0 && (ex[i].t - ex[i - 1].t) * dn <= margin) graze[i] = true;
        if (i + 1 < ex.size() && (ex[i + 1].t - ex[i].t) * dn <= margin) graze[i] = true;
    }
    bool missAllowed = true;
    std::size_t last = ex.size();
    for (std::size_t i = 0; i < ex.size(); ++i)
        if (!graze[i]) {
            missAllowed = false;
            last = i;
            break;
        }
    if (!got) {
        if (!missAllowed) {
            ++st.missed;
            st.fail(what + ": expected a hit at t=" + std::to_string(double(ex[last].t)) + " " +
                    describe(ray, 0, kInfinity));
        }
        return;
    }
    bool matched = false;
    for (std::size_t i = 0; i < ex.size() && i <= last; ++i) {
        LD cosT = fabsl(LD(ex[i].n.dot(ray.d.normalized())));
        LD tol =
            (graze[i] ? margin : std::max(1e-10L * S, 2e-12L * S / std::max(cosT, 1e-30L))) / dn;
        if (fabsl(LD(h.t) - ex[i].t) > tol) continue;
        matched = true;
        if (graze[i]) break;
        ++st.normalChecked;
        double angle = std::atan2(ex[i].n.cross(h.n).norm(), ex[i].n.dot(h.n));
        st.maxNormalAngle = std::max(st.maxNormalAngle, angle);
        if (exactPath && angle > kExactNormal) {
            ++st.normalFails;
            st.fail(what + ": normal off by " + std::to_string(angle));
        }
        break;
    }
    if (!matched) {
        ++st.wrongHits;
        std::ostringstream s;
        s.precision(17);
        s << what << ": hit at t=" << h.t << " matches no expected crossing (first "
          << double(ex.empty() ? -1 : ex[0].t) << ") " << describe(ray, 0, kInfinity);
        st.fail(s.str());
    }
}

/// The crossings of [-1, 1]^3 minus the ball (c, r) along @p ray (origin outside the cube), in
/// closed form: the cube's slab interval minus the ball's quadratic roots, in long double,
/// with the outward normal of the leaf each end comes from (a ball end: (c - p) / r).
std::vector<Expected> cubeMinusBall(const Ray& ray, const Vec3& c, Real r) {
    LD t0 = -LD(INFINITY), t1 = LD(INFINITY);
    Vec3 n0 = Vec3::Zero(), n1 = Vec3::Zero();
    for (int i = 0; i < 3; ++i) {
        if (ray.d[i] == 0) {
            if (std::fabs(ray.o[i]) > 1) return {};
            continue;
        }
        LD a = (-1 - LD(ray.o[i])) / ray.d[i], b = (1 - LD(ray.o[i])) / ray.d[i];
        LD sgn = ray.d[i] > 0 ? 1 : -1;
        if (a > b) std::swap(a, b);
        if (a > t0) {
            t0 = a;
            n0 = Vec3::Zero();
            n0[i] = double(-sgn);
        }
        if (b < t1) {
            t1 = b;
            n1 = Vec3::Zero();
            n1[i] = double(sgn);
        }
    }
    if (!(t0 < t1) || t1 <= 0) return {};
    LD o[3], d[3];
    for (int i = 0; i < 3; ++i) {
        o[i] = LD(ray.o[i]) - c[i];
        d[i] = ray.d[i];
    }
    LD A = d[0] * d[0] + d[1] * d[1] + d[2] * d[2], B = o[0] * d[0] + o[1] * d[1] + o[2] * d[2];
    LD C = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] - LD(r) * r, disc = B * B - A * C;
    auto ballNormal = [&](LD t) { return Vec3((c - ray.at(double(t))) / r); };
    std::vector<Expected> ex;
    auto piece = [&](LD a, Vec3 na, LD b, Vec3 nb) {
        if (a < b) {
            ex.push_back({a, na});
            ex.push_back({b, nb});
        }
    };
    if (disc <= 0) {
        piece(t0, n0, t1, n1);
    } else {
        LD b0 = (-B - sqrtl(disc)) / A, b1 = (-B + sqrtl(disc)) / A;
        if (b1 <= t0 || b0 >= t1) {
            piece(t0, n0, t1, n1);
        } else {
            if (t0 < b0) piece(t0, n0, b0, ballNormal(b0));
            if (b1 < t1) piece(b1, ballNormal(b1), t1, n1);
        }
    }
    return ex;
}

Mat3 randomRotation(testing::Rng& rng) {
    Real angle = testing::uniform(rng, 0, 360);
    return Affine::rotation(randomUnit(rng), angle).A;
}

}  // namespace

TEST_CASE("exact CSG: grazing rays at a sphere, a cube face plane and a torus silhouette",
          "[csg]") {
    const std::vector<double> offsets = {-1e-2, -1e-4, -1e-6, -1e-8, -1e-10, -1e-12, -1e-14, 0,
                                         1e-14, 1e-12, 1e-10, 1e-8,  1e-6,   1e-4,   1e-2};
    testing::Rng rng(31);
    // Sphere of radius 1: rays at distance 1 + delta from the centre, rotated at random. The
    // chord 2 sqrt(1 - (1 + delta)^2) decides: below the graze margin either answer.
    {
        Scene scene{"tangent sphere", leaf(ImplicitShape::sphere(Vec3::Zero(), 1), cubeBox(1))};
        RayChecker checker(scene);
        CaseStats& st = checker.stats;
        for (int k = 0; k < 40; ++k)
            for (double delta : offsets) {
                Mat3 q = randomRotation(rng);
                LD y0 = 1 + LD(delta);
                Ray ray(q * Vec3(-3, double(y0), 0), q * Vec3(1, 0, 0) * (k % 2 ? 1.0 : 3.7));
                BlobHit h;
                bool got = checker.check(ray, 0, kInfinity, true, false, st, &h);
                std::vector<Expected> ex;
                if (y0 <= 1) {
                    LD half = sqrtl(std::max(LD(0), 1 - y0 * y0));
                    for (LD x : {-half, half})
                        ex.push_back(
                            {(3 + x) / LD(ray.d.norm()), q * Vec3(double(x), double(y0), 0)});
                }
                checkExpected(ex, checker.grazeMargin(), checker.size(), ray, got, h,
                              checker.intersector().exactCsg(), st,
                              "sphere delta " + std::to_string(delta));
            }
        st.check();
    }
    // Cube [-1, 1]^3: rays in the plane z = 1 + delta, parallel to the top face, entering through
    // a side face. Inside the slab (delta < 0) they hit the side face, outside they miss; within
    // 1e-12 S of the plane either.
    {
        Scene scene{"cube face plane",
                    leaf(ImplicitShape::cube(Vec3::Constant(-1), Vec3::Constant(1)), cubeBox(1))};
        RayChecker checker(scene);
        CaseStats& st = checker.stats;
        for (int k = 0; k < 40; ++k)
            for (double delta : offsets) {
                Real y0 = testing::uniform(rng, -0.5, 0.5), s = testing::uniform(rng, -0.08, 0.08);
                Ray ray(Vec3(-3, y0, 1 + delta), Vec3(1, s, 0));
                BlobHit h;
                bool got = checker.check(ray, 0, kInfinity, true, false, st, &h);
                LD z = LD(ray.o.z());  // 1 + delta as stored
                std::vector<Expected> ex;
                if (fabsl(z - 1) > 1e-12L * checker.size()) {
                    if (z < 1) ex = {{LD(2), Vec3(-1, 0, 0)}, {LD(4), Vec3(1, 0, 0)}};
                } else {
                    ex = {{LD(2), Vec3(-1, 0, 0)}, {LD(2), Vec3(-1, 0, 0)}};  // either
                }
                checkExpected(ex, checker.grazeMargin(), checker.size(), ray, got, h,
                              checker.intersector().exactCsg(), st,
                              "cube face delta " + std::to_string(delta));
            }
        st.check();
    }
    // Torus (major 1, minor 0.25, axis z), rotated about z at random: rays along x' at height
    // z = 0.25 + delta over the axis (tangent to the top of the tube), and in the plane z = 0
    // at y' = 1.25 + delta (the outer silhouette) and y' = 0.75 + delta (the inner one: a thin
    // gap at the hole's edge).
    {
        Scene scene{"torus silhouette",
                    leaf(ImplicitShape::torus(1, 0.25),
                         AABB(Vec3(-1.25, -1.25, -0.25), Vec3(1.25, 1.25, 0.25)))};
        RayChecker checker(scene);
        CaseStats& st = checker.stats;
        for (int k = 0; k < 30; ++k)
            for (int kind = 0; kind < 3; ++kind)
                for (double delta : offsets) {
                    Mat3 q = Affine::rotation(Vec3::UnitZ(), testing::uniform(rng, 0, 360)).A;
                    Vec3 o = kind == 0 ? Vec3(-3, 0, 0.25 + delta)
                                       : Vec3(-3, (kind == 1 ? 1.25 : 0.75) + delta, 0);
                    Ray ray(q * o, q * Vec3(1, 0, 0));
                    BlobHit h;
                    // From tMin = 0, and (inner silhouette) from just past the first entry
                    Real tMin = kind == 2 ? 3 - std::sqrt(1.5625 - sqr(0.75 + delta)) + 0.01 : 0;
                    bool got = checker.check(ray, tMin, kInfinity, true, false, st, &h);
                    // Closed-form crossings in the unrotated frame, t = x + 3 (|d| = 1)
                    std::vector<Expected> ex;
                    auto normalAt = [&](LD x, LD y, LD z) {
                        LD rho = sqrtl(x * x + y * y);
                        Vec3 ring(double(x / rho), double(y / rho), 0);
                        return Vec3(q *
                                    (Vec3(double(x), double(y), double(z)) - ring).normalized());
                    };
                    LD z0 = LD(o.z()), y0 = LD(o.y());
                    LD xs[4];
                    int nx = 0;
                    if (kind == 0) {
                        LD w = sqrtl(std::max(LD(0), 0.0625L - z0 * z0));
                        if (0.0625L - z0 * z0 >= 0)
                            for (LD x : {-1 - w, -1 + w, 1 - w, 1 + w}) xs[nx++] = x;
                    } else {
                        LD outer = 1.5625L - y0 * y0, inner = 0.5625L - y0 * y0;
                        if (outer >= 0) xs[nx++] = -sqrtl(outer);
                        if (outer >= 0 && inner >= 0) {
                            xs[nx++] = -sqrtl(inner);
                            xs[nx++] = sqrtl(inner);
                        }
                        if (outer >= 0) xs[nx++] = sqrtl(outer);
                    }
                    for (int i = 0; i < nx; ++i)
                        if (xs[i] + 3 > LD(tMin))
                            ex.push_back({xs[i] + 3, normalAt(xs[i], y0, z0)});
                    checkExpected(
                        ex, checker.grazeMargin(), checker.size(), ray, got, h,
                        checker.intersector().exactCsg(), st,
                        "torus kind " + std::to_string(kind) + " delta " + std::to_string(delta));
                }
        st.check();
    }
}

TEST_CASE("exact CSG: rays along seams, normals from the leaf the hit is on", "[csg]") {
    const std::vector<double> offsets = {-1e-2, -1e-5, -1e-8, -1e-11, -1e-14, 0,
                                         1e-14, 1e-11, 1e-8,  1e-5,   1e-2};
    testing::Rng rng(37);
    // Cube [-1, 1]^3 minus the sphere of radius 0.5 about (0, 0, 1): the sphere cuts the top
    // face in the circle rho = 0.5. Rays from above at rho = 0.5 + eps: outside the circle they
    // hit the top face (normal +z), inside it the cut face at z = 1 - sqrt(0.25 - rho^2), whose
    // outward normal is -grad F_b / |grad F_b| = (c - p) / 0.5. Within 1e-12 S of the seam either.
    {
        Solid cube = leaf(ImplicitShape::cube(Vec3::Constant(-1), Vec3::Constant(1)), cubeBox(1));
        Solid ball = leaf(ImplicitShape::sphere(Vec3(0, 0, 1), 0.5), cubeBox(2));
        Scene scene{"cube minus sphere seam", subtract(cube, ball)};
        RayChecker checker(scene);
        CaseStats& st = checker.stats;
        for (int k = 0; k < 60; ++k)
            for (double eps : offsets) {
                Real phi = testing::uniform(rng, 0, 2 * kPi);
                Vec3 radial(std::cos(phi), std::sin(phi), 0);
                Vec3 target = (0.5 + eps) * radial + Vec3(0, 0, 1);
                // Vertical (k even) or tilted by up to 0.3 rad about the tangent
                Vec3 d = -Vec3::UnitZ();
                if (k % 2)
                    d = Affine::rotation(radial.cross(Vec3::UnitZ()),
                                         testing::uniform(rng, -17, 17))
                            .A *
                        d;
                Ray ray(target - 2 * d, d);
                BlobHit h;
                bool got = checker.check(ray, 0, kInfinity, true, false, st, &h);
                std::vector<Expected> ex = cubeMinusBall(ray, Vec3(0, 0, 1), 0.5);
                LD rho = sqrtl(LD(target.x()) * target.x() + LD(target.y()) * target.y());
                if (!ex.empty() && fabsl(rho - 0.5L) <= 1e-12L * checker.size()) {
                    // Either: the top face at the seam (a touch, or a sliver that the rounded
                    // ray keeps outside the ball), listed twice so that it may also be missed
                    LD tFace = (1 - LD(ray.o.z())) / LD(ray.d.z());
                    Expected face{tFace, Vec3::UnitZ()};
                    if (tFace < ex.front().t) ex.insert(ex.begin(), {face, face});
                    else ex.insert(ex.begin(), ex.front());
                }
                checkExpected(ex, checker.grazeMargin(), checker.size(), ray, got, h,
                              checker.intersector().exactCsg(), st,
                              "seam eps " + std::to_string(eps));
            }
        st.check();
    }
    // Two cubes touching along x = 0. Union: rays through the interior along x see one solid
    // (entry at x = -1, exit at x = 1, nothing at the seam); rays aimed at the seam on the top
    // face from above hit it with normal +z; rays along the top edge line z = 1 + delta miss
    // or hit the front face, either within 1e-12 S. Intersection: the zero-thickness slab x = 0
    // has no interior: a miss, or a touch.
    {
        Solid left = leaf(ImplicitShape::cube(Vec3(-1, -1, -1), Vec3(0, 1, 1)),
                          AABB(Vec3(-1, -1, -1), Vec3(0, 1, 1)));
        Solid right = leaf(ImplicitShape::cube(Vec3(0, -1, -1), Vec3(1, 1, 1)),
                           AABB(Vec3(0, -1, -1), Vec3(1, 1, 1)));
        Scene scene{"touching cubes union", unite(left, right)};
        RayChecker checker(scene);
        CaseStats& st = checker.stats;
        for (int k = 0; k < 100; ++k) {
            Vec3 start = testing::drawVec([&](int i) { return i ? testing::uniform(rng, -0.7, 0.7) : -3.0; });
            Vec3 dir = testing::drawVec([&](int i) { return i ? testing::uniform(rng, -0.05, 0.05) : 1.0; });
            Ray ray(start, dir);
            BlobHit h;
            bool got = checker.check(ray, 0, kInfinity, true, false, st, &h);
            checkExpected({{2, -Vec3::UnitX()}, {4, Vec3::UnitX()}}, checker.grazeMargin(),
                          checker.size(), ray, got, h, checker.intersector().exactCsg(), st,
                          "through the seam");
            std::vector<BlobHit> all;
            checker.intersector().allHits(ray, 0, kInfinity, all);
            INFO("allHits " << all.size() << " first " << (all.empty() ? -1.0 : all[0].t));
            CHECK(all.size() == 2);
            // From inside the first cube, the next crossing is the exit at x = 1
            BlobHit next;
            bool gotNext = checker.check(ray, 2.5, kInfinity, true, false, st, &next);
            checkExpected({{4, Vec3::UnitX()}}, checker.grazeMargin(), checker.size(), ray, gotNext,
                          next, checker.intersector().exactCsg(), st, "exit past the seam");
        }
        for (int k = 0; k < 60; ++k)
            for (double delta : offsets) {
                Vec3 target(delta, testing::uniform(rng, -0.8, 0.8), 1);
                Vec3 d = -Vec3::UnitZ();
                if (k % 2)
                {
                    Real angle = testing::uniform(rng, 0, 60);
                    d = Affine::rotation(randomUnit(rng), angle).A * d;
                }
                if (d.z() > -0.2) d = -Vec3::UnitZ();
                Ray ray(target - 2 * d, d);
                BlobHit h;
                bool got = checker.check(ray, 0, kInfinity, true, false, st, &h);
                // In the seam plane itself (|delta| <= 1e-12 S) the ray lies in {f = iso}: any
                // answer
                if (std::fabs(delta) > 1e-12 * double(checker.size()))
                    checkExpected({{2, Vec3::UnitZ()}}, checker.grazeMargin(), checker.size(), ray,
                                  got, h, checker.intersector().exactCsg(), st,
                                  "top face at the seam");
                // Along the top edge line, entering through the front face y = -1
                Ray edge(Vec3(0, -3, 1 + delta), Vec3(testing::uniform(rng, -0.1, 0.1), 1, 0));
                got = checker.check(edge, 0, kInfinity, true, false, st, &h);
                std::vector<Expected> ex;
                if (fabsl(LD(edge.o.z()) - 1) <= 1e-12L * checker.size())
                    ex = {{2, -Vec3::UnitY()}, {2, -Vec3::UnitY()}};
                else if (edge.o.z() < 1)
                    ex = {{2, -Vec3::UnitY()}};
                checkExpected(ex, checker.grazeMargin(), checker.size(), edge, got, h,
                              checker.intersector().exactCsg(), st, "along the top edge");
            }
        st.check();

        Scene slab{"touching cubes intersection", intersect(left, right)};
        RayChecker slabChecker(slab);
        CaseStats& ss = slabChecker.stats;
        for (int k = 0; k < 200; ++k) {
            Real tMin, tMax;
            Ray ray = randomRay(rng, AABB(Vec3(-1, -1, -1), Vec3(1, 1, 1)), tMin, tMax);
            BlobHit h;
            // Every hit must be a touch (within 1e-9 S of the plane, no sign change)
            slabChecker.check(ray, tMin, tMax, true, false, ss, &h);
        }
        CHECK(ss.hits == ss.touches);
        ss.check();
    }
}

TEST_CASE("exact CSG: a sphere under a non-uniform scale is the closed-form ellipsoid", "[csg]") {
    // transform(sphere(c, r), M), M = R1 S R2 + b with scales in [0.5, 2]: the world hit solves
    // |A^-1 (o + t d - b) - c|^2 = r^2 (long double), the normal is A^-T (A^-1 (p - b) - c)
    // normalised. 2000 rays over 20 maps.
    CaseStats st;
    st.name = "ellipsoid";
    testing::Rng rng(41);
    for (int m = 0; m < 20; ++m) {
        Affine a =
            randomAffine(rng, 1) * Affine::rotation(randomUnit(rng), testing::uniform(rng, 0, 360));
        Vec3 c(testing::uniform(rng, -0.5, 0.5), testing::uniform(rng, -0.5, 0.5),
               testing::uniform(rng, -0.5, 0.5));
        Real r = testing::uniform(rng, 0.5, 1.2);
        Solid ball =
            leaf(ImplicitShape::sphere(c, r), AABB(c - Vec3::Constant(r), c + Vec3::Constant(r)));
        Scene scene{"ellipsoid", place(ball, a)};
        RayChecker checker(scene);
        LD inv[3][3];
        testing::inverseLD(a.A, inv);
        for (int k = 0; k < 100; ++k) {
            Real tMin, tMax;
            Ray ray = randomRay(rng, scene.solid.box, tMin, tMax);
            BlobHit h;
            bool got = checker.check(ray, tMin, tMax, k % 4 == 0, false, st, &h);
            // Closed form, long double: local o' = A^-1 (o - b) - c, d' = A^-1 d
            LD o[3], d[3];
            for (int i = 0; i < 3; ++i) {
                o[i] = -LD(c[i]);
                d[i] = 0;
                for (int j = 0; j < 3; ++j) {
                    o[i] += inv[i][j] * (LD(ray.o[j]) - a.b[j]);
                    d[i] += inv[i][j] * ray.d[j];
                }
            }
            LD A = d[0] * d[0] + d[1] * d[1] + d[2] * d[2],
               B = o[0] * d[0] + o[1] * d[1] + o[2] * d[2];
            LD C = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] - LD(r) * r, disc = B * B - A * C;
            std::vector<Expected> ex;
            if (disc >= 0) {
                for (LD t : {(-B - sqrtl(disc)) / A, (-B + sqrtl(disc)) / A}) {
                    if (!(t > tMin && t < tMax)) continue;
                    // grad F_w / 2 = A^-T (A^-1 (p - b) - c)
                    Vec3 n;
                    for (int i = 0; i < 3; ++i)
                        n[i] =
                            double(inv[0][i] * (o[0] + t * d[0]) + inv[1][i] * (o[1] + t * d[1]) +
                                   inv[2][i] * (o[2] + t * d[2]));
                    ex.push_back({t, n.normalized()});
                }
            }
            checkExpected(ex, checker.grazeMargin(), checker.size(), ray, got, h,
                          checker.intersector().exactCsg(), st,
                          "ellipsoid map " + std::to_string(m) + " ray " + std::to_string(k));
        }
    }
    st.check();
    CHECK(st.hits > st.rays / 10);
}

TEST_CASE("exact CSG: 25 instanced copies of a shared subtree minus an infinite cylinder",
          "[csg]") {
    // The issue's scene: ((cube minus sphere) union torus) shared by 25 rotated, translated
    // copies (and, second scene, non-uniformly scaled ones), the union minus a tilted infinite
    // cylinder. 3000 random rays each, a quarter densely sampled, a sixth compared with the
    // generic path.
    for (bool scaled : {false, true}) {
        Scene scene = issueScene(scaled);
        CaseStats st = runScene(scene, 3000, scaled ? 53 : 51, 4, 6);
        st.check();
        CHECK(st.hits > st.rays / 10);
    }
}

TEST_CASE("exact CSG: an image's silhouette matches the generic path's", "[csg]") {
    // 96 x 72 pixels of the 25-copy scene, rendered with Auto and Generic: the hit masks
    // (colour != background) may differ only on pixels whose ray is a graze by the reference
    // (a crossing within the generic graze margin of a neighbour, or within 1e-3 of tangent),
    // at most 0.5% of them. Every 8th pixel's ray is also checked against the reference.
    Scene scene = issueScene(false);
    RayChecker checker(scene);
    const Program& program = checker.program();
    RenderSettings settings;
    settings.width = 96;
    settings.height = 72;
    settings.threads = 1;
    settings.shadows = false;
    settings.camera.eye = Vec3(1.5, -9, 8);
    settings.camera.target = Vec3(0, 0, 0);
    settings.camera.up = Vec3::UnitZ();
    settings.camera.fovDeg = 45;
    settings.intersect.method = IntersectMethod::Auto;
    Image autoImage = render(program, settings);
    settings.intersect.method = IntersectMethod::Generic;
    Image genericImage = render(program, settings);
    REQUIRE(autoImage.width == 96);
    REQUIRE(genericImage.height == 72);
    const Vec3 bg = settings.background.cast<float>().cast<double>();
    CaseStats& st = checker.stats;
    long differing = 0, hitPixels = 0, unexplained = 0;
    std::string firstUnexplained;
    for (int y = 0; y < 72; ++y)
        for (int x = 0; x < 96; ++x) {
            bool a = autoImage.pixel(x, y) != bg, g = genericImage.pixel(x, y) != bg;
            hitPixels += a;
            Ray ray = settings.camera.ray(x + 0.5, y + 0.5, 96, 72);
            if ((x + 96 * y) % 8 == 0) checker.check(ray, 0, kInfinity, true, true, st);
            if (a == g) continue;
            ++differing;
            BlobHit ha, hg;
            bool ga = checker.intersector().closestHit(ray, 0, kInfinity, ha);
            bool gg = checker.generic().closestHit(ray, 0, kInfinity, hg);
            LD first = std::min(ga ? LD(ha.t) : LD(INFINITY), gg ? LD(hg.t) : LD(INFINITY));
            if (!(first < LD(INFINITY)) ||
                !checker.thinAt(ray, first, kGenericGraze * checker.size())) {
                ++unexplained;
                if (firstUnexplained.empty())
                    firstUnexplained = "pixel " + std::to_string(x) + "," + std::to_string(y);
            }
        }
    st.check();
    std::printf("[csg] image: %ld hit pixels, %ld differ, %ld not grazes\n", hitPixels, differing,
                unexplained);
    INFO(firstUnexplained);
    CHECK(hitPixels > 96 * 72 / 10);
    CHECK(differing <= 96 * 72 / 200);
    CHECK(unexplained == 0);
}

TEST_CASE("exact CSG: anyHit agrees with closestHit on shadow rays", "[csg]") {
    // Segments from a point (inside or outside the solid, half of them in the scene's box) to a
    // light point (d = light - origin, tMax = 1), and the same rays with tMax = inf; tMin is
    // 1e-9 S / |d| as for rays leaving a surface. anyHit must equal closestHit unless the
    // closest hit lies within the window of tMax or is a graze (generic margin).
    std::vector<Scene> scenes = {issueScene(true)};
    testing::Rng rng(61);
    std::vector<std::pair<std::string, Solid>> kinds = leafKinds();
    for (int i : {0, 1, 2, 7, 9, 11})
        scenes.push_back(operatorScene(kinds[i].first, kinds[i].second, 2, rng));
    for (const Scene& scene : scenes) {
        RayChecker checker(scene);
        const AABB& box = scene.solid.box;
        Vec3 c = 0.5 * (box.lo + box.hi);
        Real S = double(checker.size());
        long rays = 0, agree = 0, near = 0, inside = 0;
        std::string firstFailure;
        for (int k = 0; k < 1500; ++k) {
            auto inBox = [&]() {
                return Vec3(testing::uniform(rng, box.lo.x(), box.hi.x()),
                            testing::uniform(rng, box.lo.y(), box.hi.y()),
                            testing::uniform(rng, box.lo.z(), box.hi.z()));
            };
            Vec3 o =
                k % 2 ? inBox() : Vec3(c + S * testing::uniform(rng, 0.6, 2) * randomUnit(rng));
            Vec3 light =
                k % 3 ? inBox() : Vec3(c + S * testing::uniform(rng, 0.6, 2) * randomUnit(rng));
            Ray ray(o, light - o);
            if (!(ray.d.norm() > 1e-6 * S)) continue;
            inside += checker.reference().g(o) > 0;
            for (Real tMax : {1.0, kInfinity}) {
                Real tMin = 1e-9 * S / ray.d.norm();
                ++rays;
                BlobHit h;
                bool closest = checker.intersector().closestHit(ray, tMin, tMax, h);
                bool any = checker.intersector().anyHit(ray, tMin, tMax);
                if (any == closest) {
                    ++agree;
                    continue;
                }
                LD dn = LD(ray.d.norm()), w = kWindow * checker.size() / dn;
                bool nearEnd = closest && fabsl(LD(h.t) - LD(tMax)) <= w;
                LD first = closest ? LD(h.t) : LD(tMin);
                if (nearEnd || checker.thinAt(ray, first, kGenericGraze * checker.size())) {
                    ++near;
                } else if (firstFailure.empty()) {
                    std::ostringstream s;
                    s.precision(17);
                    s << "any " << any << " closest " << closest << " t=" << h.t << " "
                      << describe(ray, tMin, tMax);
                    firstFailure = s.str();
                }
            }
        }
        std::printf("[csg] anyHit %-34s rays %ld agree %ld near-graze %ld (origins inside %ld)\n",
                    scene.name.c_str(), rays, agree, near, inside);
        INFO(scene.name << ": " << firstFailure);
        CHECK(firstFailure.empty());
        CHECK(inside > 25);
    }
}

TEST_CASE("exact CSG: mixed trees of blobs and shapes", "[csg]") {
    // difference(sum of two point primitives, tilted cylinder) and max(point primitive, rotated
    // cube), and a min with a shape: the blob side's reference is primitiveField (double), the
    // rest long double. Graze margin: the generic one (the blob side may be traced by it).
    // 2500 random rays each, a quarter dense, a sixth compared with the generic path.
    Solid blobs{point(Vec3(-0.4, 0, 0), 1.2) + point(Vec3(0.5, 0.1, 0), 1.0),
                AABB(Vec3(-1.6, -1.2, -1.2), Vec3(1.5, 1.1, 1.2))};
    Solid hole = place(leaf(ImplicitShape::cylinder(0.3), AABB::entire()),
                       Affine::rotation(Vec3(1, 0, 0), 70));
    Solid one{point(Vec3(0.3, 0, 0.2), 1.1), AABB(Vec3(-0.8, -1.1, -0.9), Vec3(1.4, 1.1, 1.3))};
    Solid cube = place(leaf(ImplicitShape::cube(Vec3(-1, -0.5, -0.4), Vec3(-0.2, 0.5, 0.4)),
                            AABB(Vec3(-1, -0.5, -0.4), Vec3(-0.2, 0.5, 0.4))),
                       Affine::rotation(Vec3(1, 2, 3), 25));
    Solid ball = leaf(ImplicitShape::sphere(Vec3(0, 0, 0.3), 0.8),
                      AABB(Vec3(-0.8, -0.8, -0.5), Vec3(0.8, 0.8, 1.1)));
    std::vector<Scene> scenes = {{"sum of points minus cylinder", subtract(blobs, hole)},
                                 {"point max cube", unite(one, cube)},
                                 {"sum of points min sphere", intersect(blobs, ball)}};
    for (std::size_t i = 0; i < scenes.size(); ++i) {
        const Scene& scene = scenes[i];
        RayChecker checker(scene);
        checker.mixed = true;
        CaseStats& st = checker.stats;
        testing::Rng rng(81 + i);
        for (int k = 0; k < 2500; ++k) {
            Real tMin, tMax;
            Ray ray = randomRay(rng, scene.solid.box, tMin, tMax);
            checker.check(ray, tMin, tMax, k % 4 == 0, k % 6 == 0, st);
        }
        INFO(scene.name << " exactCsg " << checker.intersector().exactCsg());
        st.check();
        CHECK(st.hits > st.rays / 10);
        // The dense double reference of tree.h agrees with the long double one on the first
        // crossing of a few rays (the two references are independent of each other for shapes)
        ReferenceEvaluator ref(scene.solid.tree);
        for (int k = 0; k < 50; ++k) {
            Real tMin, tMax;
            Ray ray = randomRay(rng, scene.solid.box, tMin, tMax);
            LD lo, hi;
            testing::clipToBox(ray, scene.solid.box, lo, hi);
            lo = std::max(lo, LD(0));
            if (!(lo < hi)) continue;
            Real tRef, step;
            bool refHit = testing::referenceFirstHit(ref, checker.program().params().iso, ray,
                                                     double(lo), double(hi), 4000, tRef, step);
            std::vector<testing::RefCrossing> c =
                testing::denseCrossings(checker.reference(), ray, lo, hi, 4000);
            INFO("ray " << k << " " << describe(ray, lo, hi));
            REQUIRE(refHit == !c.empty());
            if (refHit)
                CHECK(fabsl(LD(tRef) - c[0].t) * LD(ray.d.norm()) <= 1e-12L * checker.size());
        }
    }
}

// Which path each tree takes.
TEST_CASE("exact CSG: shape and mixed trees take the CSG path, Generic does not",
          "[csg][path]") {
    testing::Rng rng(91);
    std::vector<Scene> scenes;
    for (const auto& [name, k] : leafKinds())
        for (int v = 0; v < 4; ++v) scenes.push_back(operatorScene(name, k, v, rng));
    scenes.push_back(issueScene(true));
    scenes.push_back(
        {"point max cube",
         unite({point(Vec3::Zero(), 1), cubeBox(1)},
               leaf(ImplicitShape::cube(Vec3::Constant(-0.5), Vec3::Constant(0.8)), cubeBox(1)))});
    for (const Scene& scene : scenes) {
        Program program = compile(scene.solid.tree);
        IntersectOptions autoOptions, exactOptions, genericOptions;
        exactOptions.method = IntersectMethod::Exact;
        genericOptions.method = IntersectMethod::Generic;
        INFO(scene.name);
        CHECK(BlobIntersector(program, autoOptions).exactCsg());
        CHECK(BlobIntersector(program, exactOptions).exactCsg());
        CHECK_FALSE(BlobIntersector(program, genericOptions).exactCsg());
    }
}

// A crossing on the face of the solid's bounds: the cube's bounds are [-1, 1]^3, this ray
// enters the top face z = 1 at t = 2. Clipped exactly to the bounds, f - iso would be 0 at the
// clipped start, where bracketing reports no crossing (the exit at t = 4.036 would come back,
// with entering = false); the clip is widened so that no surface lies on it.
TEST_CASE("generic path: an entry on the clip box face is not lost", "[csg]") {
    Tree cube = implicit(ImplicitShape::cube(Vec3::Constant(-1), Vec3::Constant(1)));
    Program program = compile(cube);
    IntersectOptions options;
    options.method = IntersectMethod::Generic;
    BlobIntersector bi(program, options);
    Ray ray(Vec3(0.11106115701900526, -0.054280308185414433, 2.9642645261712839),
            Vec3(0.16907848800663253, -0.08263584391573911, -0.98213226308564194));
    BlobHit h;
    REQUIRE(bi.closestHit(ray, 0, kInfinity, h));
    CHECK(h.t == Approx(2).epsilon(1e-12));
    CHECK(h.entering);
}

// A tree whose only leaves are unbounded (ImplicitShape::bounds() is the whole space for a
// cylinder, and for every polynomial, even a bounded one such as the tanglecube) has an empty
// extent: the CSG path traces such a ray whole (the generic path, which needs a finite range to
// bisect, has nothing to clip to and reports no hit).
TEST_CASE("a lone unbounded leaf is traced", "[csg]") {
    for (const ImplicitShape& s : {ImplicitShape::cylinder(0.5), tanglecube()}) {
        Program program = compile(implicit(s));
        for (IntersectMethod m : {IntersectMethod::Auto, IntersectMethod::Exact}) {
            IntersectOptions options;
            options.method = m;
            BlobIntersector bi(program, options);
            // Aimed at a point of the solid: the cylinder's axis, the tanglecube's corner lobe
            Vec3 target = s.type == ShapeType::Cylinder ? Vec3(0, 0, 0.3) : Vec3(0.79, 0.79, 0.79);
            Ray ray(Vec3(5, 0.5, 0), target - Vec3(5, 0.5, 0));
            BlobHit h;
            INFO(shapeName(s.type) << " method " << int(m));
            CHECK(bi.closestHit(ray, 0, kInfinity, h));
        }
    }
}

// Nesting beyond CsgScene::kMaxDepth (after flattening) takes the generic path; below it, the
// CSG path. The chain alternates a union with a ball inside the unit sphere and an intersection
// with a box around it, so the solid stays the unit ball: every ray aimed at the centre from
// distance 5 hits at t = 4 with normal -d.
TEST_CASE("exact CSG: nesting deeper than kMaxDepth takes the generic path", "[csg]") {
    for (int depth : {100, CsgScene::kMaxDepth + 44}) {
        Tree t = implicit(ImplicitShape::sphere(Vec3::Zero(), 1));
        for (int i = 0; i < depth; ++i)
            t = i % 2 ? blobtree::min({t, implicit(ImplicitShape::cube(Vec3::Constant(-2),
                                                                          Vec3::Constant(2)))})
                      : blobtree::max({t, implicit(ImplicitShape::sphere(Vec3::Zero(), 0.5))});
        Program program = compile(t);
        BlobIntersector bi(program);
        INFO("depth " << depth);
        CHECK(bi.exactCsg() == (depth <= CsgScene::kMaxDepth));
        testing::Rng rng(5);
        for (int k = 0; k < 50; ++k) {
            Vec3 d = randomUnit(rng);
            BlobHit h;
            REQUIRE(bi.closestHit(Ray(-5 * d, d), 0, kInfinity, h));
            CHECK(std::fabs(h.t - 4) <= 1e-9);
            CHECK((h.n + d).norm() <= 1e-6);
        }
    }
}

TEST_CASE("exact CSG: a CSG root whose implicit shapes lie only under sums is not planned",
          "[csg]") {
    // No implicit shape is reachable through the CSG nodes: the whole tree would be one blob
    // leaf, the same program again (its intersector used to build the same plan without end)
    Tree blob = sum({implicit(ImplicitShape::sphere(Vec3(0, 0, 0), 0.6)),
                     point(Vec3(0.5, 0, 0), 0.8)});
    const Tree trees[] = {max({blob, point(Vec3(-0.7, 0, 0), 0.7)}),
                          blob.transformed(Affine::rotation(Vec3(0, 0, 1), 30)),
                          difference(blob, point(Vec3(0.9, 0, 0), 0.5))};
    for (const Tree& t : trees) {
        Program p = compile(t);
        CHECK(CsgScene::build(p) == nullptr);
        BlobIntersector isect(p);
        ReferenceEvaluator ref(t);
        for (int i = 0; i < 20; ++i) {
            Ray r(Vec3(-3, 0.05 * i - 0.5, 0.3), Vec3(1, 0, 0));
            Real tRef = 0, step = 0;
            bool refHit = testing::referenceFirstHit(ref, 0.5, r, 0, 6, 6000, tRef, step);
            BlobHit h;
            bool hit = isect.closestHit(r, 0, kInfinity, h);
            REQUIRE(hit == refHit);
            if (hit) CHECK(std::fabs(h.t - tRef) <= step);
        }
    }
}
