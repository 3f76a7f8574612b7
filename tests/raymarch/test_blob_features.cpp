// Ray hits on BlobTree features of known size: thin necks, grazing rays, thin gaps, sheets,
// tubes and shells, through the exact and the generic path, at scene scales 1e-6, 1 and 1e6.
//
// Cases (each at the three scales; sums of polynomial kernels through both paths, which must
// agree; the other kernels and difference nodes through the generic path):
// - necks: two point blobs at (+-D, 0, 0) with iso set for a neck of radius r_n = 1e-1 ... 1e-8
//   of the scene; rays in the neck plane at r_n (1 -+ delta), delta = 1e-1 ... 1e-12, and through
//   the axis; kernels poly 2, wyvill, metaball, blinn, inverse square, cubic spline; also built
//   at unit size under a scale transform.
// - grazing rays on one blob (point, segment, triangle, convex pentagon, box; wyvill, poly 3,
//   metaball, blinn, inverse square, cubic spline) at closest distance rho_iso (1 -+ delta) from
//   the skeleton:
//   random directions, and parallel to the segment or a face (the field is then a plateau).
// - thin tubes and sheets: segment, triangle, pentagon, rectangle, with R making the thickness
//   2 rho_iso a small fraction of the skeleton's size; rays through them at 0, 45 and 80 degrees,
//   grazing them and along them.
// - thin gaps between two parallel plates (the field just below iso in the gap; widths down to
//   1e-7 of the scene): rays in the gap miss, rays just outside it hit, allHits across it.
// - thin spherical shells (1e-2 ... 1e-7 of the scene), as the difference of two concentric
//   blobs and as the sum of a positive and a negative one.
//
// Measured limits with the default tolerances (the hidden "[.features-measure]" cases print
// them; chord: the length of a solid piece along the ray; scale: Program::scale()):
// - generic path: every piece with chord >= minFeature * scale = 1e-5 * scale is found, as
//   documented. The largest decidable pieces it missed were 6.9e-6 * scale (shells), 5.8e-6
//   (sheets, tubes), 4.6e-6 (grazes) and 2.8e-6 (necks); thinner pieces are found only when a
//   subdivision point lands in them. allHits resolves gaps and shells of 1e-5 * scale and
//   thicker (it missed some of 3e-6 and below).
// - exact path: no limit along the ray. Every hit that double precision decides (peak margin
//   above 4 E, down to 1.4e-13 of iso) was found: necks down to r_n = 1e-8 * scale (chords
//   8.5e-8 * scale), grazes down to delta = 1e-12 (chords 2.7e-7 * scale), gaps and shells down
//   to 1e-7 * scale, tubes and sheets down to a thickness of 5e-9 of the scene seen from 3 to 4
//   scene sizes away (the thinnest measured; below 3e-8 double precision decides fewer rays),
//   and point blobs of R = 1e-9 of their distance from the ray origin.
//
// Every expectation is computed from a long-double model of the scene, written here from the
// documented kernel formulas and skeleton distances (nothing of the library's evaluation is
// used): closed forms where there are any (neck radius, iso radius of a kernel, entry points of
// rays in a symmetry plane), otherwise bisection / golden-section search in long double on the
// model's field along the ray, whose monotone pieces are known from the construction.
//
// Decidability. The library evaluates the field in double. For each ray the test bounds the
// rounding error E of that evaluation at the ray's peak (16 u (|s| K + |s K_u| u) per primitive,
// plus |s K_u| 2 d / R^2 times the rounding of the point o + t d and of the skeleton distance).
// A ray is a required hit only if the exact peak margin max(f) - iso exceeds 4 E, a required
// miss only if it is below -4 E; in between double precision cannot tell, and either answer is
// accepted. The reported t must lie within tolerance * scale + 2 E / |df/ds| + 4 u |t d| of the
// exact entry (|df/ds| the field's slope along the ray there: the width of the band where the
// double field's sign is uncertain).

#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/tree/program.h>

#include <catch2/catch.hpp>
#include "support/test_stride.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "support/random.h"

using namespace blobtree;

namespace {

using LD = long double;
using VL = Eigen::Matrix<LD, 3, 1>;
constexpr LD kU = kMachineEpsilon;  // unit roundoff of the library's double
const LD kSqrt3 = std::sqrt(LD(3));

VL toL(const Vec3& v) { return v.cast<LD>(); }
LD maxAbs(const VL& v) { return v.cwiseAbs().maxCoeff(); }

// ---------------------------------------------------------------------------------------------
// Long-double model of a scene

/// K(u), u = (d / R)^2, as documented in kernels.h; cut kernels K(u) - K(u_c) inside u < u_c
/// with |s| K(u_c) = tau = cutoff * |iso|.
struct KernelModel {
    KernelType type = KernelType::Wyvill;
    int k = 3;
    LD b = 3;
    LD shift = 0, uCut = 1;

    KernelModel() = default;
    KernelModel(const KernelSpec& spec, Real strength, const FieldParams& fp)
        : type(spec.type), k(spec.exponent), b(spec.blobbiness) {
        if (spec.compact()) return;
        LD tau = fp.threshold();
        LD as = std::fabs(LD(strength));
        shift = tau / as;
        uCut = type == KernelType::Blinn ? std::log(as / tau) / b : as / tau;
    }
    /// The uncut kernel.
    LD raw(LD u) const {
        switch (type) {
            case KernelType::Wyvill: return u >= 1 ? 0 : (1 - u) * (1 - u) * (9 - 4 * u) / 9;
            case KernelType::Poly: return u >= 1 ? 0 : std::pow(1 - u, LD(k));
            case KernelType::Metaball: {
                if (u <= LD(1) / 9) return 1 - 3 * u;
                if (u >= 1) return 0;
                LD q = 1 - std::sqrt(u);
                return LD(1.5) * q * q;
            }
            case KernelType::Blinn: return std::exp(-b * u);
            case KernelType::InverseSquare: return u > 0 ? 1 / u : std::numeric_limits<LD>::infinity();
            case KernelType::CubicSpline: {
                if (u >= 1) return 0;
                LD a = std::sqrt(u);
                if (a <= LD(0.5)) return 6 * a * a * a - 6 * a * a + 1;
                return 2 * (1 - a) * (1 - a) * (1 - a);
            }
        }
        return 0;
    }
    LD value(LD u) const { return u < uCut ? std::max(raw(u) - shift, LD(0)) : 0; }
    /// dK/du.
    LD slope(LD u) const {
        if (!(u < uCut)) return 0;
        switch (type) {
            case KernelType::Wyvill: return u >= 1 ? 0 : -2 * (1 - u) * (11 - 6 * u) / 9;
            case KernelType::Poly: return u >= 1 ? 0 : -k * std::pow(1 - u, LD(k - 1));
            case KernelType::Metaball: {
                if (u <= LD(1) / 9) return -3;
                if (u >= 1) return 0;
                LD a = std::sqrt(u);
                return LD(-1.5) * (1 - a) / a;
            }
            case KernelType::Blinn: return -b * std::exp(-b * u);
            case KernelType::InverseSquare: return -1 / (u * u);
            case KernelType::CubicSpline: {
                // dK/da / (2a): (18 a^2 - 12 a) / (2a) and -6 (1 - a)^2 / (2a)
                if (u >= 1) return 0;
                LD a = std::sqrt(u);
                if (a <= LD(0.5)) return -3 * (2 - 3 * a);
                return -3 * (1 - a) * (1 - a) / a;
            }
        }
        return 0;
    }
    /// The u in [0, uCut) with value(u) = target (value is decreasing), by bisection.
    LD solve(LD target) const {
        LD lo = 0, hi = std::min(uCut, LD(1e6));
        for (int i = 0; i < 400; ++i) {
            LD m = 0.5L * (lo + hi);
            if (m <= lo || m >= hi) break;
            (value(m) > target ? lo : hi) = m;
        }
        return 0.5L * (lo + hi);
    }
};

const char* kernelLabel(const KernelSpec& k) {
    switch (k.type) {
        case KernelType::Wyvill: return "wyvill";
        case KernelType::Poly:
            return k.exponent == 2 ? "poly2" : k.exponent == 3 ? "poly3" : "poly";
        case KernelType::Metaball: return "metaball";
        case KernelType::Blinn: return "blinn";
        case KernelType::InverseSquare: return "inverse_square";
        case KernelType::CubicSpline: return "cubic_spline";
    }
    return "?";
}

VL closestOnSegment(const VL& a, const VL& b, const VL& p) {
    VL ab = b - a;
    LD t = (p - a).dot(ab) / ab.squaredNorm();
    t = std::min(std::max(t, LD(0)), LD(1));
    return a + t * ab;
}

struct SkeletonModel {
    SkeletonType type = SkeletonType::Point;
    std::vector<VL> v;  // point: c; segment: a, b; triangle / convex polygon: vertices; box: lo, hi

    VL closest(const VL& p) const {
        switch (type) {
            case SkeletonType::Point: return v[0];
            case SkeletonType::Segment: return closestOnSegment(v[0], v[1], p);
            case SkeletonType::Box: return p.cwiseMax(v[0]).cwiseMin(v[1]);
            default: {
                // Convex planar polygon: the projection if it falls inside, else the nearest
                // edge point.
                VL n = (v[1] - v[0]).cross(v[2] - v[0]).normalized();
                VL q = p - n.dot(p - v[0]) * n;
                bool inside = true;
                for (std::size_t i = 0; i < v.size(); ++i) {
                    const VL& a = v[i];
                    const VL& b = v[(i + 1) % v.size()];
                    if ((b - a).cross(q - a).dot(n) < 0) inside = false;
                }
                if (inside) return q;
                VL best = v[0];
                LD bd = kInfinity;
                for (std::size_t i = 0; i < v.size(); ++i) {
                    VL c = closestOnSegment(v[i], v[(i + 1) % v.size()], p);
                    LD d = (p - c).squaredNorm();
                    if (d < bd) {
                        bd = d;
                        best = c;
                    }
                }
                return best;
            }
        }
    }
    LD distance(const VL& p) const { return (p - closest(p)).norm(); }
    LD coordMax() const {
        LD m = 0;
        for (const VL& x : v) m = std::max(m, maxAbs(x));
        return m;
    }
    void bounds(VL& lo, VL& hi) const {
        lo = v[0];
        hi = v[0];
        for (const VL& x : v) {
            lo = lo.cwiseMin(x);
            hi = hi.cwiseMax(x);
        }
    }
};

struct PrimModel {
    SkeletonModel sk;
    LD R = 1, s = 1;
    KernelModel k;
};

struct SceneModel {
    std::vector<PrimModel> prims;
    bool difference = false;  // prims[0] minus prims[1]: min(f0, 2 iso - f1)
    LD iso = 0.5;
    LD extraPosError = 0;     // relative rounding of coordinates by transforms in the tree

    LD primField(const PrimModel& pr, const VL& p, VL* g) const {
        VL q = pr.sk.closest(p);
        LD u = (p - q).squaredNorm() / (pr.R * pr.R);
        if (g) *g = pr.s * pr.k.slope(u) * 2 * (p - q) / (pr.R * pr.R);
        return pr.s * pr.k.value(u);
    }
    LD field(const VL& p, VL* g = nullptr) const {
        if (difference) {
            VL ga, gb;
            LD fa = primField(prims[0], p, &ga), fb = 2 * iso - primField(prims[1], p, &gb);
            if (g) *g = fa <= fb ? ga : VL(-gb);
            return std::min(fa, fb);
        }
        LD f = 0;
        if (g) g->setZero();
        for (const PrimModel& pr : prims) {
            VL gp;
            f += primField(pr, p, g ? &gp : nullptr);
            if (g) *g += gp;
        }
        return f;
    }
    /// Bound on the rounding error of the double field at p, whose coordinates carry an
    /// absolute error up to posError each.
    LD roundingBound(const VL& p, LD posError) const {
        posError += extraPosError * maxAbs(p);
        LD e = 0;
        for (const PrimModel& pr : prims) {
            VL q = pr.sk.closest(p);
            LD d = (p - q).norm();
            LD u = d * d / (pr.R * pr.R);
            if (!(u < pr.k.uCut)) continue;
            LD K = pr.k.raw(u), Ku = std::fabs(pr.k.slope(u));
            LD distError = pr.sk.type == SkeletonType::Point ? 0 : 8 * kU * kSqrt3 * (maxAbs(p) + pr.sk.coordMax());
            e += std::fabs(pr.s) * (16 * kU * (K + Ku * u) + Ku * 2 * d / (pr.R * pr.R) * (distError + kSqrt3 * posError));
        }
        return e;
    }
};

// ---------------------------------------------------------------------------------------------
// A scene: the tree, its parameters and its model, built from the same doubles

struct Scene {
    std::string name;
    std::vector<Tree> parts;
    FieldParams fp;
    SceneModel model;
    Tree tree;
    Program program;
    LD scale = 1;  // diagonal of the skeletons' boxes inflated by R (Program::scale's definition)

    void add(SkeletonType type, const std::vector<Vec3>& verts, Real R, Real s, const KernelSpec& k) {
        switch (type) {
            case SkeletonType::Point: parts.push_back(point(verts[0], R, s, k)); break;
            case SkeletonType::Segment: parts.push_back(segment(verts[0], verts[1], R, s, k)); break;
            case SkeletonType::Triangle: parts.push_back(triangle(verts[0], verts[1], verts[2], R, s, k)); break;
            case SkeletonType::Polygon: parts.push_back(polygon(verts, R, s, k)); break;
            case SkeletonType::Box: parts.push_back(box(verts[0], verts[1], R, s, k)); break;
            default: FAIL("unsupported skeleton");
        }
        PrimModel pm;
        pm.sk.type = type == SkeletonType::Triangle ? SkeletonType::Polygon : type;
        for (const Vec3& x : verts) pm.sk.v.push_back(toL(x));
        pm.R = R;
        pm.s = s;
        pm.k = KernelModel(k, s, fp);
        model.prims.push_back(pm);
    }
    /// Compiles the sum of the parts (or parts[0] - parts[1]), optionally scaled by a transform.
    void finish(Real transformScale = 1) {
        model.iso = fp.iso;
        tree = model.difference ? difference(parts[0], parts[1]) : sum(parts);
        if (transformScale != 1) {
            tree = tree.scaled(transformScale);
            // Move the model to world space: skeletons and radii scale exactly in long double
            for (PrimModel& pm : model.prims) {
                for (VL& x : pm.sk.v) x *= transformScale;
                pm.R *= transformScale;
            }
            model.extraPosError = 8 * kU;
        }
        program = compile(tree, fp);
        VL lo = VL::Constant(kInfinity), hi = VL::Constant(-kInfinity);
        for (const PrimModel& pm : model.prims) {
            VL a, b;
            pm.sk.bounds(a, b);
            lo = lo.cwiseMin(a - VL::Constant(pm.R));
            hi = hi.cwiseMax(b + VL::Constant(pm.R));
        }
        scale = (hi - lo).norm();
        // The tolerances here are relative to the same scale as the library's
        REQUIRE(std::fabs(scale - LD(program.scale())) <= 1e-9L * scale);
    }
};

// ---------------------------------------------------------------------------------------------
// Expectations and checks

VL rayAt(const Ray& r, LD t) { return toL(r.o) + t * toL(r.d); }

template <class F>
LD bisectRoot(F f, LD a, LD b) {
    LD fa = f(a);
    for (int i = 0; i < 400; ++i) {
        LD m = 0.5L * (a + b);
        if (m <= a || m >= b) break;
        LD fm = f(m);
        if ((fm < 0) == (fa < 0)) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    return 0.5L * (a + b);
}

/// Minimum of a convex function on [a, b] by golden-section search.
template <class F>
LD argminConvex(F f, LD a, LD b) {
    const LD g = (std::sqrt(LD(5)) - 1) / 2;
    LD c = b - g * (b - a), d = a + g * (b - a), fc = f(c), fd = f(d);
    for (int i = 0; i < 400 && c < d; ++i) {
        if (fc < fd) {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    return 0.5L * (a + b);
}

/// A solid piece along a ray: where it is entered and its length (world units).
struct Piece {
    LD tEntry, chord;
};

/// What the exact field does along a ray.
struct Expect {
    bool crosses = false;  // the exact field exceeds iso somewhere on the ray
    LD tPeak = 0;          // where f - iso is largest (on the first solid piece if it crosses)
    LD tEntry = 0;         // first crossing
    LD chord = 0;          // length of the first solid piece along the ray (world units)
    std::vector<Piece> later;  // the solid pieces after the first, front to back
};

enum class Verdict { Hit, Miss, Unclear };

struct Classified {
    Verdict verdict = Verdict::Unclear;
    LD margin = 0, bound = 0;  // peak f - iso and the rounding bound there
    LD tBound = 0;             // allowed |t - tEntry| |d|
};

LD posError(const Ray& r, LD t) { return 2 * kU * (maxAbs(toL(r.o)) + std::fabs(t) * maxAbs(toL(r.d))); }

/// Rounding band about a crossing at t: 2 E / |df/ds| + tolerance * scale + 4 u |t d|.
LD crossingBound(const Scene& sc, const Ray& r, LD t, Real tolerance) {
    VL g;
    VL p = rayAt(r, t);
    sc.model.field(p, &g);
    LD dn = toL(r.d).norm();
    LD slope = std::fabs(g.dot(toL(r.d))) / dn;
    LD E = sc.model.roundingBound(p, posError(r, t));
    return tolerance * sc.scale + (slope > 0 ? 2 * E / slope : LD(kInfinity)) + 4 * kU * std::fabs(t) * dn;
}

Classified classify(const Scene& sc, const Ray& r, const Expect& ex, Real tolerance) {
    Classified c;
    VL p = rayAt(r, ex.tPeak);
    c.margin = sc.model.field(p) - sc.model.iso;
    c.bound = sc.model.roundingBound(p, posError(r, ex.tPeak));
    if (ex.crosses && c.margin > 4 * c.bound) c.verdict = Verdict::Hit;
    if (!ex.crosses && c.margin < -4 * c.bound) c.verdict = Verdict::Miss;
    if (ex.crosses) c.tBound = crossingBound(sc, r, ex.tEntry, tolerance);
    return c;
}

std::string describeRay(const Ray& r) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "o (%.17g, %.17g, %.17g) d (%.17g, %.17g, %.17g)", r.o.x(), r.o.y(), r.o.z(),
                  r.d.x(), r.d.y(), r.d.z());
    return buf;
}

/// Per path and family: what was required, what was found, and the largest feature missed.
struct Tally {
    int clearHits = 0, found = 0, clearMisses = 0, falseHits = 0, unclear = 0, tErrors = 0;
    LD largestMissed = 0;          // chord / scale of the largest clear hit not found
    LD smallestFound = kInfinity;  // chord / scale of the smallest clear hit found
    LD smallestMarginFound = kInfinity;  // margin / iso of the weakest clear hit found
    LD worstTRatio = 0;            // max |t - tEntry| / tBound over found hits
};

struct Report {
    std::map<std::string, Tally> tallies;  // "family / path"
    std::vector<std::string> failures;
    std::size_t rays = 0;
    long scenes = 0;  // scenes given to runPaths, run or not (BLOBTREE_TEST_STRIDE)

    std::map<std::string, int> failureGroups;  // "what: path | scene" -> count
    void fail(const std::string& s) {
        if (failures.size() < 40) failures.push_back(s);
        else if (failures.size() == 40) failures.push_back("... (more)");
        // Group by the failure's kind, path and scene (the text before the second " | ")
        std::size_t a = s.find(" | ");
        std::size_t b = a == std::string::npos ? a : s.find(" | ", a + 3);
        std::string key = s.substr(0, b);
        std::size_t colon = key.find(": ");
        if (colon != std::string::npos && key.compare(0, 5, "hit p") == 0) key = "hit point off the surface" + key.substr(colon);
        if (colon != std::string::npos && key.compare(0, 7, "hit off") == 0) key = "hit off the entry" + key.substr(colon);
        ++failureGroups[key];
    }
};

struct PathSpec {
    const char* name;
    IntersectMethod method;
    LD featureLimit;  // chord / scale below which a clear hit may be missed
};

/// Runs one ray through one intersector and compares with the expectation; returns the
/// closest hit in @p h.
bool checkRay(Report& rep, const std::string& family, const Scene& sc, BlobIntersector& bi, const PathSpec& path,
              const Ray& ray, const Expect& ex, const std::string& what, BlobHit& h) {
    ++rep.rays;
    const Real tol = IntersectOptions().tolerance;
    Classified c = classify(sc, ray, ex, tol);
    Tally& ta = rep.tallies[family + " / " + path.name];
    bool got = bi.closestHit(ray, 0, kInfinity, h);
    bool any = bi.anyHit(ray, 0, kInfinity);
    LD dn = toL(ray.d).norm();
    LD chordRel = ex.chord / sc.scale;
    std::ostringstream ctx;
    ctx.precision(17);
    ctx << path.name << " | " << sc.name << " | " << what << " | " << describeRay(ray) << " | expected "
        << (c.verdict == Verdict::Hit ? "hit" : c.verdict == Verdict::Miss ? "miss" : "unclear")
        << " t " << double(ex.tEntry) << " chord/scale " << double(chordRel) << " margin/iso "
        << double(c.margin / sc.model.iso) << " (rounding bound/iso " << double(c.bound / sc.model.iso)
        << ") | got " << (got ? "hit" : "miss") << " t " << h.t << " anyHit " << any;
    if (c.verdict == Verdict::Miss) {
        ++ta.clearMisses;
        if (got || any) {
            ++ta.falseHits;
            rep.fail("false hit: " + ctx.str());
        }
        return got;
    }
    // Any reported hit lies within its error bound of the surface (first order in the model's
    // field, with the rounding band 4 E / |grad f| on top)
    auto checkPoint = [&] {
        VL g;
        VL p = toL(h.p);
        LD f = sc.model.field(p, &g) - sc.model.iso;
        LD gn = g.norm();
        LD dist = std::fabs(f) / gn, slack = 4 * sc.model.roundingBound(p, 0) / gn;
        if (!(dist <= LD(h.error) + slack)) {
            char b[160];
            std::snprintf(b, sizeof b, "hit point %.3g from the surface, error bound %.3g: ", double(dist), h.error);
            rep.fail(b + ctx.str());
        }
    };
    if (c.verdict == Verdict::Unclear) {
        // Double precision cannot tell whether the ray touches the surface: any answer, but a
        // reported hit must be on the surface
        ++ta.unclear;
        if (got) checkPoint();
        return got;
    }
    ++ta.clearHits;
    if (got && !ex.later.empty() && std::fabs(LD(h.t) - ex.tEntry) * dn > c.tBound) {
        // The first piece skipped: allowed below the path's limit if the hit is the next piece's
        // entry (and so on)
        LD skipped = ex.chord;
        for (const Piece& pc : ex.later) {
            LD err = std::fabs(LD(h.t) - pc.tEntry) * dn;
            if (err <= crossingBound(sc, ray, pc.tEntry, tol)) {
                ta.largestMissed = std::max(ta.largestMissed, skipped / sc.scale);
                if (skipped / sc.scale >= path.featureLimit) rep.fail("missed first hit (a later piece hit): " + ctx.str());
                checkPoint();
                return got;
            }
            skipped = std::max(skipped, pc.chord);
        }
    }
    if (got) {
        ++ta.found;
        ta.smallestFound = std::min(ta.smallestFound, chordRel);
        ta.smallestMarginFound = std::min(ta.smallestMarginFound, c.margin / sc.model.iso);
        LD err = std::fabs(LD(h.t) - ex.tEntry) * dn;
        ta.worstTRatio = std::max(ta.worstTRatio, err / c.tBound);
        if (!(err <= c.tBound)) {
            ++ta.tErrors;
            char b[128];
            std::snprintf(b, sizeof b, "hit off the exact entry by %.3g scale (allowed %.3g): ", double(err / sc.scale),
                          double(c.tBound / sc.scale));
            rep.fail(b + ctx.str());
        }
        checkPoint();
        if (!any) rep.fail("closestHit hits but anyHit does not: " + ctx.str());
    } else {
        ta.largestMissed = std::max(ta.largestMissed, chordRel);
        if (chordRel >= path.featureLimit) rep.fail("missed hit: " + ctx.str());
        if (any) rep.fail("anyHit hits but closestHit does not: " + ctx.str());
    }
    return got;
}

/// allHits against the exact crossings (all of them clear).
void checkAllHits(Report& rep, const std::string& family, const Scene& sc, BlobIntersector& bi, const PathSpec& path,
                  const Ray& ray, const std::vector<LD>& crossings, LD thinnest, const std::string& what) {
    const Real tol = IntersectOptions().tolerance;
    std::vector<BlobHit> hits;
    bi.allHits(ray, 0, kInfinity, hits);
    Tally& ta = rep.tallies[family + " allHits / " + path.name];
    ++ta.clearHits;
    LD dn = toL(ray.d).norm();
    std::ostringstream ctx;
    ctx.precision(17);
    ctx << path.name << " | " << sc.name << " | " << what << " | " << describeRay(ray) << " | expected "
        << crossings.size() << " crossings, thinnest piece/scale " << double(thinnest / sc.scale) << " | got "
        << hits.size() << ":";
    for (const BlobHit& h : hits) ctx << " " << h.t;
    bool ok = hits.size() == crossings.size();
    for (std::size_t i = 0; ok && i < crossings.size(); ++i) {
        LD err = std::fabs(LD(hits[i].t) - crossings[i]) * dn;
        LD bound = crossingBound(sc, ray, crossings[i], tol);
        ok = err <= bound;
        if (!ok) ctx << " (crossing " << i << " off by " << double(err) << ", allowed " << double(bound) << ")";
        if (hits[i].entering != (i % 2 == 0)) {
            ok = false;
            ctx << " (crossing " << i << " has the wrong direction)";
        }
    }
    if (ok) {
        ++ta.found;
        ta.smallestFound = std::min(ta.smallestFound, thinnest / sc.scale);
        return;
    }
    ta.largestMissed = std::max(ta.largestMissed, thinnest / sc.scale);
    // Each reported crossing must be real even below the limit
    for (const BlobHit& h : hits) {
        bool near = false;
        for (LD c : crossings) near |= std::fabs(LD(h.t) - c) * dn <= crossingBound(sc, ray, c, tol);
        if (!near) rep.fail("allHits reports a crossing that does not exist: " + ctx.str());
    }
    if (thinnest / sc.scale >= path.featureLimit) rep.fail("allHits: " + ctx.str());
}

// ---------------------------------------------------------------------------------------------
// Parameters

const Real kScales[] = {1e-6, 1, 1e6};
const Real kDeltas[] = {1e-1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12};

/// Feature limits used for the required hits (chord of the solid along the ray / scale).
struct Limits {
    LD exact = 0, generic = 0;
};

/// The exact path for sums of polynomial kernels, the generic path always.
std::vector<PathSpec> pathsFor(const Scene& sc, const KernelSpec& k, const Limits& lim) {
    std::vector<PathSpec> p;
    bool poly = k.type == KernelType::Wyvill || k.type == KernelType::Poly;
    if (poly && !sc.model.difference) p.push_back({"exact", IntersectMethod::Exact, lim.exact});
    if (lim.generic >= 0) p.push_back({"generic", IntersectMethod::Generic, lim.generic});
    return p;
}

/// Runs every path on a scene: @p rays gives the rays and their expectations. Where both paths
/// run, they must agree on every ray that must hit.
void runPaths(Report& rep, const std::string& family, Scene& sc, const KernelSpec& k, const Limits& lim,
              const std::vector<std::pair<Ray, Expect>>& rays, const std::vector<std::string>& labels) {
    if (!testing::strideKeeps(rep.scenes++)) return;
    std::vector<std::vector<BlobHit>> results;
    std::vector<std::vector<char>> gotAll;
    for (const PathSpec& path : pathsFor(sc, k, lim)) {
        auto t0 = std::chrono::steady_clock::now();
        IntersectOptions o;
        o.method = path.method;
        BlobIntersector bi(sc.program, o);
        bool wantExact = path.method == IntersectMethod::Exact;
        if (bi.exact() != wantExact) rep.fail(sc.name + ": intersector path is not " + path.name);
        results.emplace_back();
        gotAll.emplace_back();
        for (std::size_t i = 0; i < rays.size(); ++i) {
            BlobHit h;
            gotAll.back().push_back(checkRay(rep, family, sc, bi, path, rays[i].first, rays[i].second, labels[i], h));
            results.back().push_back(h);
        }
        if (std::getenv("BLOBTREE_FEATURES_VERBOSE"))
            std::fprintf(stderr, "%8.1f ms  %s  %s (%zu rays)\n",
                         std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count(),
                         path.name, sc.name.c_str(), rays.size());
    }
    if (results.size() != 2 || !(lim.generic >= 0)) return;
    for (std::size_t i = 0; i < rays.size(); ++i) {
        const Ray& ray = rays[i].first;
        const Expect& ex = rays[i].second;
        Classified c = classify(sc, ray, ex, IntersectOptions().tolerance);
        if (c.verdict != Verdict::Hit || !gotAll[0][i] || !gotAll[1][i]) continue;
        LD d = std::fabs(LD(results[0][i].t) - LD(results[1][i].t)) * toL(ray.d).norm();
        if (!(d <= 2 * c.tBound) && ex.later.empty()) {
            std::ostringstream s;
            s.precision(17);
            s << "paths disagree: " << sc.name << " | " << labels[i] << " | " << describeRay(ray) << " | exact t "
              << results[0][i].t << " generic t " << results[1][i].t << " allowed " << double(2 * c.tBound);
            rep.fail(s.str());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Family 1: thin necks. Two equal point blobs at (+-D, 0, 0); in the plane x = 0 the field is
// 2 s K((D^2 + rho^2) / R^2), rho the distance from the x axis, so the neck is the disc of
// radius r_n with 2 s K((D^2 + r_n^2) / R^2) = iso, and a ray in that plane (o.x = d.x = 0, so
// every point on it has x = 0 exactly) hits iff its distance to the axis is below r_n, entering
// at sqrt(r_n^2 - rho^2) before its closest approach.

const Real kNeckRel[] = {1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 3e-6, 1e-6, 1e-7, 1e-8};

void neckFamily(Report& rep, const Limits& lim, const std::vector<KernelSpec>& kernels, bool viaTransform,
                const std::vector<Real>& neckRel) {
    const Real D = 0.7, R = 1;
    const LD scale0 = std::sqrt(sqr(2 * LD(D) + 2 * LD(R)) + 8 * LD(R) * LD(R));
    for (const KernelSpec& k : kernels)
        for (Real S : kScales)
            for (Real rel : neckRel) {
                Scene sc;
                // Strength for the intended neck: 2 (s K(u_n) - tau) = iso
                LD r0 = rel * scale0;
                KernelModel km(k, 1, sc.fp);
                LD tau = k.compact() ? 0 : LD(sc.fp.threshold());
                Real s = Real((LD(sc.fp.iso) / 2 + tau) / km.raw((LD(D) * D + r0 * r0) / (LD(R) * R)));
                Real T = viaTransform ? S : 1, C = viaTransform ? 1 : S;
                sc.add(SkeletonType::Point, {Vec3(-D * C, 0, 0)}, R * C, s, k);
                sc.add(SkeletonType::Point, {Vec3(D * C, 0, 0)}, R * C, s, k);
                sc.finish(T);
                const PrimModel& pm = sc.model.prims[0];
                // The neck of the scene as built (from the double parameters)
                LD un = pm.k.solve(LD(sc.fp.iso) / (2 * pm.s));
                LD Dw = pm.sk.v[0].x();
                LD rn2 = un * pm.R * pm.R - Dw * Dw;
                REQUIRE(rn2 > 0);
                LD rn = std::sqrt(rn2);
                char name[160];
                std::snprintf(name, sizeof name, "neck %s S %g r_n/scale %.3g%s", kernelLabel(k), S,
                              double(rn / sc.scale), viaTransform ? " (scaled by a transform)" : "");
                sc.name = name;
                std::vector<std::pair<Ray, Expect>> rays;
                std::vector<std::string> labels;
                for (int dir = 0; dir < 2; ++dir) {
                    Real th = dir == 0 ? 0 : 37 * kPi / 180;
                    Vec3 e1(0, std::cos(th), std::sin(th)), e2(0, -std::sin(th), std::cos(th));
                    Real dmag = dir == 0 ? 1 : 2.5;
                    std::vector<LD> offsets{0};
                    for (Real dl : kDeltas) {
                        offsets.push_back(rn * (1 - dl));
                        offsets.push_back(rn * (1 + dl));
                    }
                    for (LD y0 : offsets) {
                        Ray ray(Real(y0) * e1 - (3 * S) * e2, e2 * dmag);
                        VL o = toL(ray.o), d = toL(ray.d);
                        LD dn2 = d.squaredNorm();
                        LD rho = std::fabs(o.y() * d.z() - o.z() * d.y()) / std::sqrt(dn2);
                        LD tc = -o.dot(d) / dn2;
                        Expect ex;
                        ex.tPeak = tc;
                        ex.crosses = rho < rn;
                        if (ex.crosses) {
                            LD half = std::sqrt(rn2 - rho * rho);
                            ex.tEntry = tc - half / std::sqrt(dn2);
                            ex.chord = 2 * half;
                        }
                        rays.push_back({ray, ex});
                        char lab[96];
                        std::snprintf(lab, sizeof lab, "offset/r_n %.15g dir %d", double(rho / rn), dir);
                        labels.push_back(lab);
                    }
                }
                runPaths(rep, "neck", sc, k, lim, rays, labels);
            }
}

// ---------------------------------------------------------------------------------------------
// Family 2: grazing rays on one blob, and (with a small R) thin tubes and sheets. The field of
// one primitive with s > 0 decreases with the distance to its convex skeleton, so the surface
// is the offset surface at rho_iso = R sqrt(u_iso), s K(u_iso) = iso. A ray built as
// q + D n + t d, with q the skeleton's closest point to some x, n = (x - q) / |x - q| and d
// orthogonal to n, has its closest approach D at t = 0 (the skeleton lies in the half-space
// n.(y - q) <= 0 and the line in the plane n.(y - q) = D). The test recomputes that minimum for
// the rounded ray by golden-section search on the (convex) distance in long double, and the
// entry and exit by bisection on the two monotone sides.

struct SkeletonCase {
    SkeletonType type;
    std::vector<Vec3> verts;  // scene units, scaled by S
    const char* label;
};

/// @p flat: the box is a rectangle (zero extent in z), for the thin-sheet cases.
std::vector<SkeletonCase> skeletonCases(bool flat) {
    std::vector<SkeletonCase> c;
    c.push_back({SkeletonType::Point, {Vec3(0.11, -0.23, 0.31)}, "point"});
    c.push_back({SkeletonType::Segment, {Vec3(-0.6, -0.1, 0.2), Vec3(0.5, 0.3, -0.1)}, "segment"});
    c.push_back({SkeletonType::Triangle, {Vec3(-0.5, -0.4, 0.1), Vec3(0.6, -0.2, -0.1), Vec3(0.0, 0.5, 0.2)},
                 "triangle"});
    {
        Vec3 n = Vec3(0.3, 0.5, 0.8).normalized(), u = n.unitOrthogonal(), v = n.cross(u);
        std::vector<Vec3> vs;
        for (int j = 0; j < 5; ++j)
            vs.push_back(Vec3(0.05, 0.1, -0.1) + 0.5 * (std::cos(2 * kPi * j / 5) * u + std::sin(2 * kPi * j / 5) * v));
        c.push_back({SkeletonType::Polygon, vs, "pentagon"});
    }
    c.push_back({SkeletonType::Box, {Vec3(-0.4, -0.3, flat ? 0.25 : -0.2), Vec3(0.3, 0.35, 0.25)},
                 flat ? "rectangle" : "box"});
    return c;
}

VL unitOrthogonalTo(const VL& n, std::mt19937_64& rng) {
    testing::Normal g;
    for (;;) {
        VL r(g(rng), g(rng), g(rng));
        r -= r.dot(n) * n;
        if (r.norm() > 1e-3) return r.normalized();
    }
}

/// Ray kinds for one skeleton: "graze" (random approach direction), "plateau" (parallel to the
/// segment or to the face, over its interior), "through" (crossing the skeleton at an angle).
struct RayFrame {
    VL q, n, d;  // closest point, outward normal there, direction (unit, orthogonal to n unless through)
    const char* kind;
};

std::vector<RayFrame> rayFrames(const SkeletonModel& sk, LD sceneScale, std::mt19937_64& rng, int grazes,
                                int plateaus, bool throughs) {
    std::vector<RayFrame> f;
    testing::Uniform U(-1, 1);
    VL lo, hi;
    sk.bounds(lo, hi);
    VL mid = 0.5L * (lo + hi);
    LD size = std::max((hi - lo).norm(), sceneScale / 4);
    for (int i = 0; i < grazes; ++i) {
        for (;;) {
            VL x = mid + size * VL(U(rng), U(rng), U(rng));
            VL q = sk.closest(x);
            if ((x - q).norm() < 1e-3L * size) continue;
            VL n = (x - q).normalized();
            f.push_back({q, n, unitOrthogonalTo(n, rng), "graze"});
            break;
        }
    }
    if (sk.type == SkeletonType::Point) return f;
    // Interior point and normal of the skeleton's flat part
    auto interior = [&](VL& q, VL& n, VL& along) {
        testing::Uniform W(0.3, 0.7);
        if (sk.type == SkeletonType::Segment) {
            q = sk.v[0] + LD(W(rng)) * (sk.v[1] - sk.v[0]);
            along = (sk.v[1] - sk.v[0]).normalized();
            n = unitOrthogonalTo(along, rng);
        } else if (sk.type == SkeletonType::Box) {
            int axis = int(rng() % 3);
            for (int a = 0; a < 3; ++a)
                if (hi[a] == lo[a]) axis = a;  // a flat box: through its flat side
            bool up = rng() % 2;
            q = mid;
            for (int a = 0; a < 3; ++a) q[a] = lo[a] + LD(W(rng)) * (hi[a] - lo[a]);
            q[axis] = up ? hi[axis] : lo[axis];
            n = VL::Zero();
            n[axis] = up ? 1 : -1;
            along = unitOrthogonalTo(n, rng);
        } else {
            // Barycentric point of the fan triangle (v0, v1, v2)
            LD a = W(rng) * 0.5, b = W(rng) * 0.5;
            q = sk.v[0] + a * (sk.v[1] - sk.v[0]) + b * (sk.v[2] - sk.v[0]);
            n = (sk.v[1] - sk.v[0]).cross(sk.v[2] - sk.v[0]).normalized();
            if (rng() % 2) n = -n;
            along = unitOrthogonalTo(n, rng);
        }
    };
    for (int i = 0; i < plateaus; ++i) {
            VL q, n, along;
            interior(q, n, along);
            if (sk.type == SkeletonType::Segment && i == 0) along = (sk.v[1] - sk.v[0]).normalized();
            f.push_back({q, n, along, "plateau"});
    }
    if (throughs)
        for (LD deg : {LD(0), LD(45), LD(80)}) {
            VL q, n, along;
            interior(q, n, along);
            LD th = deg * LD(kPi) / 180;
            f.push_back({q, n, VL(-(std::cos(th) * n + std::sin(th) * along)), "through"});
        }
    return f;
}

/// Expectation for a ray on a single primitive with s > 0: from the distance along the ray.
Expect singlePrimExpect(const Scene& sc, const Ray& ray, LD tEnd, LD rhoIso) {
    const SkeletonModel& sk = sc.model.prims[0].sk;
    auto dist = [&](LD t) { return sk.distance(rayAt(ray, t)); };
    Expect ex;
    ex.tPeak = argminConvex(dist, 0, tEnd);
    LD dmin = dist(ex.tPeak);
    ex.crosses = dmin < rhoIso;
    if (ex.crosses) {
        auto g = [&](LD t) { return dist(t) - rhoIso; };
        ex.tEntry = bisectRoot(g, 0, ex.tPeak);
        LD tExit = bisectRoot(g, ex.tPeak, tEnd);
        ex.chord = (tExit - ex.tEntry) * toL(ray.d).norm();
    }
    return ex;
}

/// What singlePrimFamily runs.
struct SingleConfig {
    bool blobs = true;                 // R = S (a blob) or R from the thickness (a tube or sheet)
    std::vector<KernelSpec> kernels;
    std::vector<Real> thickness{1};    // thin: 2 rho_iso / size of the skeleton
    int grazes = 3, plateaus = 2;      // ray frames per scene
    std::vector<Real> grazeDeltas, plateauDeltas;
};

/// One primitive per skeleton and kernel, blobs (R = S) or thin tubes and sheets (small R);
/// rays at closest distance rho_iso (1 -+ delta) and, for thin ones, rays through them.
void singlePrimFamily(Report& rep, const std::string& family, const Limits& lim, const SingleConfig& cfg) {
    std::mt19937_64 rng(20240917);
    const bool blobs = cfg.blobs;
    for (const SkeletonCase& skc : skeletonCases(!blobs)) {
        if (!blobs && skc.type == SkeletonType::Point) continue;  // a lone tiny point is not thin
        for (const KernelSpec& k : cfg.kernels)
            for (Real S : kScales)
                for (Real wRel : cfg.thickness) {
                    Scene sc;
                    std::vector<Vec3> verts;
                    for (const Vec3& v : skc.verts) verts.push_back(v * S);
                    KernelModel km(k, 1, sc.fp);
                    LD uIso0 = km.solve(LD(sc.fp.iso));
                    // blobs: R = S; thin: R so that the thickness 2 rho_iso is wRel of the size
                    VL lo, hi;
                    {
                        SkeletonModel tmp;
                        for (const Vec3& v : verts) tmp.v.push_back(toL(v));
                        tmp.bounds(lo, hi);
                    }
                    LD size = (hi - lo).norm();
                    Real R = blobs ? S : Real(wRel * size / (2 * std::sqrt(uIso0)));
                    sc.add(skc.type, verts, R, 1, k);
                    sc.finish();
                    const PrimModel& pm = sc.model.prims[0];
                    LD rhoIso = pm.R * std::sqrt(pm.k.solve(LD(sc.fp.iso) / pm.s));
                    char name[160];
                    std::snprintf(name, sizeof name, "%s %s %s S %g R/scale %.3g rho_iso/scale %.3g", family.c_str(),
                                  skc.label, kernelLabel(k), S, double(pm.R / sc.scale),
                                  double(rhoIso / sc.scale));
                    sc.name = name;
                    std::vector<std::pair<Ray, Expect>> rays;
                    std::vector<std::string> labels;
                    LD Lr = 4 * S;  // origin distance: outside the solid
                    int fi = 0;
                    for (const RayFrame& fr : rayFrames(pm.sk, sc.scale, rng, cfg.grazes, cfg.plateaus, !blobs)) {
                        std::vector<LD> dists;
                        std::string kind = fr.kind;
                        if (kind == "through") {
                            dists.push_back(0);
                        } else {
                            for (Real dl : kind == "graze" ? cfg.grazeDeltas : cfg.plateauDeltas) {
                                dists.push_back(rhoIso * (1 - dl));
                                dists.push_back(rhoIso * (1 + dl));
                            }
                        }
                        Real dmag = (fi++ % 2) ? 2.5 : 1;
                        for (LD D : dists) {
                            VL start = fr.q + D * fr.n - Lr * fr.d;
                            Ray ray(Vec3(double(start.x()), double(start.y()), double(start.z())),
                                    Vec3(double(fr.d.x()), double(fr.d.y()), double(fr.d.z())) * dmag);
                            LD tEnd = 2 * Lr / toL(ray.d).norm();
                            REQUIRE(pm.sk.distance(toL(ray.o)) > rhoIso);
                            Expect ex = singlePrimExpect(sc, ray, tEnd, rhoIso);
                            rays.push_back({ray, ex});
                            char lab[96];
                            std::snprintf(lab, sizeof lab, "%s distance/rho_iso %.15g", fr.kind, double(D / rhoIso));
                            labels.push_back(lab);
                        }
                    }
                    runPaths(rep, family, sc, k, lim, rays, labels);
                }
    }
}

// ---------------------------------------------------------------------------------------------
// Family 3a: a thin gap between two parallel box plates B1 = [-h - T, -h] x Y x Z and
// B2 = [h, h + T] x Y x Z. Over the faces the field at x = xi is
// g(xi) = s (K((h + xi)^2 / R^2) + K((h - xi)^2 / R^2)), increasing in |xi| on the range used
// (the kernels are convex in the distance there); s is set so that g(xi_g) = iso, so the gap is
// the slab |x| < xi_g. A ray in the plane x = xi (o.x = xi, d.x = 0) sees the plateau g(xi) over
// the faces and less elsewhere: it misses for |xi| < xi_g and enters where its distance e to the
// face rectangle solves s (K(((h + xi)^2 + e^2) / R^2) + K(((h - xi)^2 + e^2) / R^2)) = iso.
// A ray along x crosses four times: the plates' outer sides and the gap at -+xi_g.

const Real kGapRel[] = {1e-2, 1e-3, 1e-4, 1e-5, 3e-6, 1e-6, 1e-7};

void gapFamily(Report& rep, const Limits& lim, const std::vector<KernelSpec>& kernels,
               const std::vector<Real>& gapRel, const std::vector<Real>& deltas) {
    const Real h = 0.72, T = 0.25, Y = 0.8, Z = 0.6, R = 1;
    for (const KernelSpec& k : kernels)
        for (Real S : kScales)
            for (Real rel : gapRel) {
                Scene sc;
                LD scale0 = VL(2 * (LD(h) + T + R), 2 * (LD(Y) + R), 2 * (LD(Z) + R)).norm();
                LD xi0 = rel * scale0 / 2;
                KernelModel km(k, 1, sc.fp);
                LD tau = k.compact() ? 0 : LD(sc.fp.threshold());
                Real s = Real((LD(sc.fp.iso) + 2 * tau) /
                              (km.raw(sqr(LD(h) + xi0) / (LD(R) * R)) + km.raw(sqr(LD(h) - xi0) / (LD(R) * R))));
                sc.add(SkeletonType::Box, {Vec3(-(h + T) * S, -Y * S, -Z * S), Vec3(-h * S, Y * S, Z * S)}, R * S, s, k);
                sc.add(SkeletonType::Box, {Vec3(h * S, -Y * S, -Z * S), Vec3((h + T) * S, Y * S, Z * S)}, R * S, s, k);
                sc.finish();
                const SceneModel& m = sc.model;
                LD hw = -m.prims[0].sk.v[1].x();  // h as built
                auto gxi = [&](LD xi) { return m.field(VL(xi, 0, 0)) - m.iso; };
                REQUIRE(gxi(0) < 0);
                LD xig = bisectRoot(gxi, 0, hw / 4);
                REQUIRE(gxi(hw / 4) > 0);
                char name[160];
                std::snprintf(name, sizeof name, "gap %s S %g width/scale %.3g", kernelLabel(k), S,
                              double(2 * xig / sc.scale));
                sc.name = name;
                std::vector<std::pair<Ray, Expect>> rays;
                std::vector<std::string> labels;
                for (int dir = 0; dir < 2; ++dir) {
                    Real ph = dir == 0 ? 0 : 30 * kPi / 180;
                    Vec3 e(0, std::cos(ph), std::sin(ph));
                    Real dmag = dir == 0 ? 1 : 2.5;
                    std::vector<LD> xs{0};
                    for (Real dl : deltas) {
                        xs.push_back(xig * (1 - dl) * (dir ? -1 : 1));
                        xs.push_back(xig * (1 + dl) * (dir ? -1 : 1));
                    }
                    for (LD xi : xs) {
                        Vec3 through(double(xi), 0, 0.1 * S);
                        Ray ray(through - (3 * S) * e, e * dmag);
                        LD tMid = 3 * S / LD(dmag);
                        LD tEnd = 2 * tMid;
                        auto f = [&](LD t) { return m.field(rayAt(ray, t)) - m.iso; };
                        Expect ex;
                        ex.tPeak = tMid;  // over the faces: the plateau
                        ex.crosses = f(tMid) > 0;
                        if (ex.crosses) {
                            ex.tEntry = bisectRoot(f, 0, tMid);
                            ex.chord = (bisectRoot(f, tMid, tEnd) - ex.tEntry) * toL(ray.d).norm();
                        }
                        rays.push_back({ray, ex});
                        char lab[96];
                        std::snprintf(lab, sizeof lab, "x/half-gap %.15g dir %d", double(toL(ray.o).x() / xig), dir);
                        labels.push_back(lab);
                    }
                }
                runPaths(rep, "gap", sc, k, lim, rays, labels);
                // Along x through the plates and the gap: four crossings
                for (const PathSpec& path : pathsFor(sc, k, lim)) {
                    IntersectOptions o;
                    o.method = path.method;
                    BlobIntersector bi(sc.program, o);
                    Ray ray(Vec3(-4 * S, 0.1 * S, -0.05 * S), Vec3(1, 0, 0));
                    auto f = [&](LD t) { return m.field(rayAt(ray, t)) - m.iso; };
                    LD x0 = toL(ray.o).x();
                    LD outer = hw + m.prims[1].sk.v[1].x() - m.prims[1].sk.v[0].x();
                    std::vector<LD> c{bisectRoot(f, 0, -outer - x0), -xig - x0, xig - x0,
                                      bisectRoot(f, outer - x0, -2 * x0)};
                    checkAllHits(rep, "gap", sc, bi, path, ray, c, 2 * xig, "along the plates' normal");
                }
            }
}

// ---------------------------------------------------------------------------------------------
// Family 3b: thin spherical shells. Either the difference of two concentric point blobs of
// radii R_a > R_b with one kernel and strength (the solid rho_b < r < rho_a, rho = R sqrt(u_iso)),
// or the sum of a positive and a negative concentric blob, f(r) = K(r^2 / R1^2) - K(r^2 / R2^2),
// with iso just below the maximum of f(r), so that f > iso on a thin band around its maximum.
// Rays at distance D from the centre enter at r = rho_a; their first solid piece has length
// sqrt(rho_a^2 - D^2) - sqrt(rho_b^2 - D^2) (the shell's thickness for D = 0).

const Real kShellRel[] = {1e-2, 1e-3, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 1e-7};

void shellFamily(Report& rep, const Limits& lim, const std::vector<KernelSpec>& kernels, bool asDifference,
                 const std::vector<Real>& shellRel) {
    std::mt19937_64 rng(77);
    const Vec3 c0(0.1, -0.2, 0.05);
    for (const KernelSpec& k : kernels)
        for (Real S : kScales)
            for (Real rel : shellRel) {
                Scene sc;
                Vec3 c = c0 * S;
                LD rhoA, rhoB;
                if (asDifference) {
                    sc.model.difference = true;
                    KernelModel km(k, 1, sc.fp);
                    LD a = std::sqrt(km.solve(LD(sc.fp.iso)));
                    LD scale0 = 2 * std::sqrt(LD(3));
                    Real Ra = S, Rb = Real(S * (1 - LD(rel) * scale0 / a));
                    sc.add(SkeletonType::Point, {c}, Ra, 1, k);
                    sc.add(SkeletonType::Point, {c}, Rb, 1, k);
                    sc.finish();
                    const SceneModel& m = sc.model;
                    rhoA = m.prims[0].R * std::sqrt(m.prims[0].k.solve(m.iso));
                    rhoB = m.prims[1].R * std::sqrt(m.prims[1].k.solve(m.iso));
                } else {
                    // f(r) = K(r^2) - K(r^2 / 0.36) in units of S; iso = max f - margin
                    const Real R1 = S, R2 = 0.6 * S;
                    KernelModel km(k, 1, sc.fp);
                    auto fr = [&](LD r) {
                        return km.value(r * r / (LD(R1) * R1)) - km.value(r * r / (LD(R2) * R2));
                    };
                    LD rm = argminConvex([&](LD r) { return -fr(r); }, 0, R2);
                    LD hh = 1e-4L * S;
                    LD f2 = std::fabs((fr(rm + hh) - 2 * fr(rm) + fr(rm - hh)) / (hh * hh));
                    LD scale0 = 2 * std::sqrt(LD(3)) * S;
                    LD w = rel * scale0;
                    sc.fp.iso = Real(fr(rm) - f2 * w * w / 8);
                    sc.add(SkeletonType::Point, {c}, R1, 1, k);
                    sc.add(SkeletonType::Point, {c}, R2, -1, k);
                    sc.finish();
                    const SceneModel& m = sc.model;
                    VL cl = toL(c);
                    auto g = [&](LD r) { return m.field(cl + VL(r, 0, 0)) - m.iso; };
                    rhoB = bisectRoot(g, 0, rm);
                    rhoA = bisectRoot(g, rm, R1);
                }
                char name[160];
                std::snprintf(name, sizeof name, "shell (%s) %s S %g thickness/scale %.3g",
                              asDifference ? "difference" : "sum", kernelLabel(k), S,
                              double((rhoA - rhoB) / sc.scale));
                sc.name = name;
                std::vector<std::pair<Ray, Expect>> rays;
                std::vector<std::string> labels;
                VL cl = toL(c);
                std::vector<Ray> central;
                testing::Normal gauss;
                for (int i = 0; i < 3; ++i) {
                    VL dir = VL(gauss(rng), gauss(rng), gauss(rng)).normalized();
                    VL side = unitOrthogonalTo(dir, rng);
                    Real dmag = i == 1 ? 2.5 : 1;
                    for (LD Drel : {LD(0), LD(0.5), LD(0.9)}) {
                        VL start = cl + Drel * rhoB * side - 3 * LD(S) * dir;
                        Ray ray(Vec3(double(start.x()), double(start.y()), double(start.z())),
                                Vec3(double(dir.x()), double(dir.y()), double(dir.z())) * dmag);
                        VL o = toL(ray.o), d = toL(ray.d);
                        LD dn = d.norm();
                        LD tc = (cl - o).dot(d) / (dn * dn);
                        LD D = (rayAt(ray, tc) - cl).norm();
                        Expect ex;
                        ex.crosses = true;
                        LD ea = std::sqrt(rhoA * rhoA - D * D), eb = std::sqrt(rhoB * rhoB - D * D);
                        ex.tEntry = tc - ea / dn;
                        ex.chord = ea - eb;
                        ex.tPeak = tc - (ea + eb) / (2 * dn);
                        ex.later.push_back({tc + eb / dn, ea - eb});
                        rays.push_back({ray, ex});
                        char lab[96];
                        std::snprintf(lab, sizeof lab, "offset/rho_b %.3g dir %d", double(D / rhoB), i);
                        labels.push_back(lab);
                        if (Drel == 0) central.push_back(ray);
                    }
                }
                runPaths(rep, asDifference ? "shell (difference)" : "shell (sum)", sc, k, lim, rays, labels);
                for (const PathSpec& path : pathsFor(sc, k, lim)) {
                    IntersectOptions o;
                    o.method = path.method;
                    BlobIntersector bi(sc.program, o);
                    for (const Ray& ray : central) {
                        VL ol = toL(ray.o), d = toL(ray.d);
                        LD dn = d.norm();
                        LD tc = (cl - ol).dot(d) / (dn * dn);
                        LD D = (rayAt(ray, tc) - cl).norm();
                        LD ea = std::sqrt(rhoA * rhoA - D * D), eb = std::sqrt(rhoB * rhoB - D * D);
                        std::vector<LD> cr{tc - ea / dn, tc - eb / dn, tc + eb / dn, tc + ea / dn};
                        checkAllHits(rep, asDifference ? "shell (difference)" : "shell (sum)", sc, bi, path, ray, cr,
                                     ea - eb, "through the centre");
                    }
                }
            }
}

// ---------------------------------------------------------------------------------------------

const KernelSpec kPoly2 = KernelSpec::poly(2), kPoly3 = KernelSpec::poly(3), kWyvill = KernelSpec::wyvill(),
                 kMetaball = KernelSpec::metaball(), kBlinn = KernelSpec::blinn(3),
                 kInvSq = KernelSpec::inverseSquare(), kCubic = KernelSpec::cubicSpline();

void printReport(const Report& rep) {
    std::printf("%-40s %8s %8s %8s %8s %8s %12s %12s %12s %10s\n", "family / path", "clear", "found", "misses",
                "false", "unclear", "max missed", "min found", "min margin", "t/bound");
    for (const auto& [key, t] : rep.tallies)
        std::printf("%-40s %8d %8d %8d %8d %8d %12.3g %12.3g %12.3g %10.3g\n", key.c_str(), t.clearHits, t.found,
                    t.clearMisses, t.falseHits, t.unclear, double(t.largestMissed), double(t.smallestFound),
                    double(t.smallestMarginFound), double(t.worstTRatio));
    std::printf("rays %zu, failure groups %zu\n", rep.rays, rep.failureGroups.size());
    for (const auto& [key, n] : rep.failureGroups) std::printf("  %5d  %s\n", n, key.c_str());
    for (const std::string& f : rep.failures) std::printf("  %s\n", f.c_str());
}

}  // namespace

namespace {
Limits measureLimits() {
    Limits lim;  // nothing required: measure
    lim.exact = kInfinity;
    lim.generic = kInfinity;
    return lim;
}
void finishMeasure(const Report& rep, std::chrono::steady_clock::time_point t0) {
    printReport(rep);
    std::printf("%.2f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}
}  // namespace

TEST_CASE("feature sweep: necks", "[.features-measure][.neck]") {
    Report rep;
    auto t0 = std::chrono::steady_clock::now();
    std::vector<Real> neck(std::begin(kNeckRel), std::end(kNeckRel));
    neckFamily(rep, measureLimits(), {kPoly2, kWyvill, kMetaball, kBlinn, kInvSq, kCubic}, false, neck);
    neckFamily(rep, measureLimits(), {kPoly2, kMetaball, kCubic}, true, neck);
    finishMeasure(rep, t0);
}

TEST_CASE("feature sweep: grazing rays", "[.features-measure][.graze]") {
    Report rep;
    auto t0 = std::chrono::steady_clock::now();
    std::vector<Real> d(std::begin(kDeltas), std::end(kDeltas));
    SingleConfig cfg;
    cfg.kernels = {kWyvill, kPoly3, kMetaball, kBlinn, kInvSq, kCubic};
    cfg.grazeDeltas = cfg.plateauDeltas = d;
    singlePrimFamily(rep, "graze", measureLimits(), cfg);
    finishMeasure(rep, t0);
}

TEST_CASE("feature sweep: thin sheets and tubes", "[.features-measure][.thin]") {
    Report rep;
    auto t0 = std::chrono::steady_clock::now();
    SingleConfig cfg;
    cfg.blobs = false;
    cfg.kernels = {kWyvill, kPoly2, kMetaball, kBlinn, kCubic};
    cfg.thickness = {1e-2, 1e-3, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 1e-7, 1e-8};
    cfg.grazes = 1;
    cfg.grazeDeltas = cfg.plateauDeltas = {1e-1, 1e-2, 1e-4};
    singlePrimFamily(rep, "thin", measureLimits(), cfg);
    finishMeasure(rep, t0);
}

TEST_CASE("feature sweep: the exact path on thin tubes and sheets", "[.features-measure][.thin-exact]") {
    Limits lim = measureLimits();
    lim.generic = -1;  // exact only
    SingleConfig cfg;
    cfg.blobs = false;
    cfg.kernels = {kWyvill, kPoly2, kPoly3};
    cfg.thickness = {3e-6, 2e-6, 1e-6, 7e-7, 5e-7, 3e-7, 2e-7, 1.5e-7, 1e-7, 7e-8, 5e-8, 3e-8, 2e-8, 1e-8, 5e-9};
    cfg.grazes = 4;
    cfg.plateaus = 6;
    cfg.grazeDeltas = cfg.plateauDeltas = {1e-1, 1e-2, 1e-3, 1e-4, 1e-6};
    for (Real w : cfg.thickness) {
        Report r;
        SingleConfig c1 = cfg;
        c1.thickness = {w};
        singlePrimFamily(r, "thin", lim, c1);
        const Tally& t = r.tallies["thin / exact"];
        int nf = 0;
        for (const auto& g : r.failureGroups) nf += g.second;
        std::printf("thickness/size %-8.3g clear hits %5d found %5d  clear misses %5d false hits %4d  failures %d\n", w,
                    t.clearHits, t.found, t.clearMisses, t.falseHits, nf);
        if (nf > 0 && nf < 4)
            for (const std::string& f : r.failures) std::printf("    %s\n", f.c_str());
    }
}

TEST_CASE("feature sweep: gaps", "[.features-measure][.gap]") {
    Report rep;
    auto t0 = std::chrono::steady_clock::now();
    std::vector<Real> gap(std::begin(kGapRel), std::end(kGapRel));
    std::vector<Real> d(std::begin(kDeltas), std::end(kDeltas));
    gapFamily(rep, measureLimits(), {kPoly2, kWyvill, kMetaball, kBlinn, kInvSq, kCubic}, gap, d);
    finishMeasure(rep, t0);
}

TEST_CASE("feature sweep: shells", "[.features-measure][.shell]") {
    Report rep;
    auto t0 = std::chrono::steady_clock::now();
    std::vector<Real> sh(std::begin(kShellRel), std::end(kShellRel));
    shellFamily(rep, measureLimits(), {kWyvill, kMetaball, kBlinn, kCubic}, true, sh);
    shellFamily(rep, measureLimits(), {kPoly2, kWyvill}, false, sh);
    finishMeasure(rep, t0);
}

// ---------------------------------------------------------------------------------------------
// The requirements, on a subset of the sweeps above (the sweeps print the measured limits).

namespace {

/// The documented limits: the generic path finds every piece at least minFeature * scale long
/// along the ray; the exact path every piece whose peak double precision can decide.
Limits requiredLimits() {
    Limits lim;
    lim.exact = 0;
    lim.generic = IntersectOptions().minFeature;
    return lim;
}

void requireClean(const Report& rep, int minClearHits, int minClearMisses) {
    int hits = 0, misses = 0;
    for (const auto& [key, t] : rep.tallies) {
        hits += t.clearHits;
        misses += t.clearMisses;
    }
    std::ostringstream s;
    for (const auto& [key, n] : rep.failureGroups) s << n << " x " << key << "\n";
    s << "first failures:\n";
    for (const std::string& f : rep.failures) s << f << "\n";
    INFO(s.str());
    INFO("decidable rays: " << hits << " must hit, " << misses << " must miss");
    CHECK(rep.failures.empty());
    // The cases are not vacuous: enough rays are decidable either way
    CHECK(hits >= testing::strided(minClearHits));
    CHECK(misses >= testing::strided(minClearMisses));
}

}  // namespace

TEST_CASE("thin necks between two blobs: hits inside the neck radius, misses outside",
          "[raymarch][blob][features]") {
    Report rep;
    std::vector<Real> neck(std::begin(kNeckRel), std::end(kNeckRel));
    neckFamily(rep, requiredLimits(), {kPoly2, kWyvill, kMetaball, kBlinn, kInvSq, kCubic}, false, neck);
    // The same scenes built at unit size under a scale transform
    neckFamily(rep, requiredLimits(), {kPoly2, kMetaball, kCubic}, true, {1e-2, 1e-4, 1e-6, 1e-8});
    requireClean(rep, 2000, 1600);
}

TEST_CASE("grazing rays on one blob of every skeleton and kernel", "[raymarch][blob][features]") {
    Report rep;
    SingleConfig cfg;
    cfg.kernels = {kWyvill, kPoly3, kMetaball, kBlinn, kInvSq, kCubic};
    cfg.grazes = 2;
    cfg.plateaus = 1;
    cfg.grazeDeltas = {1e-1, 1e-2, 1e-4, 1e-6, 1e-9, 1e-12};
    cfg.plateauDeltas = {1e-2, 1e-6, 1e-12};
    singlePrimFamily(rep, "graze", requiredLimits(), cfg);
    requireClean(rep, 1400, 1400);
}

TEST_CASE("thin tubes and sheets: rays through them and along them", "[raymarch][blob][features]") {
    Report rep;
    SingleConfig cfg;
    cfg.blobs = false;
    cfg.kernels = {kWyvill, kPoly2, kMetaball, kCubic};
    cfg.thickness = {1e-4, 2e-7};
    cfg.grazes = 1;
    cfg.plateaus = 1;
    cfg.grazeDeltas = {1e-2};
    cfg.plateauDeltas = {1e-1};
    singlePrimFamily(rep, "thin", requiredLimits(), cfg);
    requireClean(rep, 540, 215);
}

TEST_CASE("thin gaps between two plates: no hit in the gap, four crossings across it",
          "[raymarch][blob][features]") {
    Report rep;
    gapFamily(rep, requiredLimits(), {kPoly2, kWyvill, kMetaball, kBlinn, kInvSq, kCubic}, {1e-3, 1e-5, 1e-7},
              {1e-2, 1e-6, 1e-12});
    requireClean(rep, 170, 220);
}

TEST_CASE("thin spherical shells: the first hit is on the outer sphere", "[raymarch][blob][features]") {
    Report rep;
    std::vector<Real> sh(std::begin(kShellRel), std::end(kShellRel));
    shellFamily(rep, requiredLimits(), {kWyvill, kMetaball, kBlinn, kCubic}, true, sh);
    shellFamily(rep, requiredLimits(), {kPoly2, kWyvill}, false, sh);
    requireClean(rep, 1800, 0);
}

// Primitives much smaller than their distance from the ray origin: R down to 1e-9 of it. The
// part of the ray inside a support must come from a discriminant that does not cancel there
// (a r2 - |w x d|^2 rather than (w.d)^2 - a (|w|^2 - r2)). Regression case: segment
// (-0.6, -0.1, 0.2)-(0.5, 0.3, -0.1), R = 1.2083045973594573e-8, wyvill, iso 0.5; ray
// o (-3.6247912482630822, -1.199924096705385, 1.0249430682872533),
// d (2.2759161936565118, 0.82760588860236795, -0.62070441645177599): entry at
// t = 1.3290433359032063.
TEST_CASE("exact path on primitives much smaller than the ray origin's distance",
          "[raymarch][blob][features]") {
    Report rep;
    Limits lim = requiredLimits();
    lim.generic = -1;  // exact only (the generic path is checked on the same scenes above)
    SingleConfig cfg;
    cfg.blobs = false;
    cfg.kernels = {kWyvill, kPoly2};
    cfg.thickness = {5e-8, 1e-8};
    cfg.grazes = 2;
    cfg.plateaus = 2;
    cfg.grazeDeltas = cfg.plateauDeltas = {1e-1, 1e-2, 1e-4};
    singlePrimFamily(rep, "thin", lim, cfg);
    // A small point blob beside a big one, seen from 3 units away: surface radius R / 2
    for (Real R : {1e-7, 1e-8, 1e-9}) {
        Scene sc;
        sc.add(SkeletonType::Point, {Vec3(0, 0, 0)}, 1, 1, kWyvill);
        sc.add(SkeletonType::Point, {Vec3(2, 0, 0)}, R, 1, kWyvill);
        sc.finish();
        char name[64];
        std::snprintf(name, sizeof name, "small point blob R %g at distance 3", R);
        sc.name = name;
        std::vector<std::pair<Ray, Expect>> rays;
        std::vector<std::string> labels;
        for (Real off : {0.0, 0.5, 0.9, 1.1}) {
            Ray ray(Vec3(2, off * R / 2, -3), Vec3(0, 0, 1));
            LD y = ray.o.y(), rho = LD(R) / 2;
            Expect ex;
            ex.tPeak = 3;
            ex.crosses = y < rho;
            if (ex.crosses) {
                ex.tEntry = 3 - std::sqrt(rho * rho - y * y);
                ex.chord = 2 * std::sqrt(rho * rho - y * y);
            }
            rays.push_back({ray, ex});
            labels.push_back("offset/rho_iso " + std::to_string(off));
        }
        Limits both = requiredLimits();
        runPaths(rep, "small blob", sc, kWyvill, both, rays, labels);
    }
    requireClean(rep, 0, 0);
}

// The cubic spline is piecewise polynomial in the distance a, not in u = a^2: a ray's field
// through it is not a polynomial in t, so the exact path must not take it, alone or mixed
// with polynomial kernels, whatever method is asked for.
TEST_CASE("the cubic spline kernel takes the generic ray path", "[raymarch][blob][features]") {
    Tree mixed = sum({point(Vec3(0, 0, 0), 1, 1, kCubic), point(Vec3(0.5, 0, 0), 1, 1, kWyvill)});
    Tree alone = sum({point(Vec3(0, 0, 0), 1, 1, kCubic), segment(Vec3(0, 0, 0), Vec3(1, 0, 0), 0.5, 1, kCubic)});
    Program polynomial = compile(sum({point(Vec3(0, 0, 0), 1, 1, kWyvill), point(Vec3(0.5, 0, 0), 1, 1, kPoly2)}));
    REQUIRE(isPiecewisePolynomial(polynomial));  // the control: the same scene with polynomials
    for (const Tree& t : {mixed, alone}) {
        Program p = compile(t);
        CHECK_FALSE(isPiecewisePolynomial(p));
        for (IntersectMethod m : {IntersectMethod::Auto, IntersectMethod::Exact}) {
            IntersectOptions o;
            o.method = m;
            BlobIntersector bi(p, o);
            CHECK_FALSE(bi.exact());
            // And the generic path hits: the ray along x from -3 enters the blob at its iso
            // radius, a = 0.3611758622321881 (12 a^3 - 12 a^2 + 1 = 0) for the lone point at 0
            BlobHit h;
            REQUIRE(bi.closestHit(Ray(Vec3(-3, 0, 0), Vec3(1, 0, 0)), 0, kInfinity, h));
            CHECK(h.t < 3);
        }
    }
    Program one = compile(point(Vec3(0, 0, 0), 1, 1, kCubic));
    BlobIntersector bi(one, IntersectOptions());
    CHECK_FALSE(bi.exact());
    BlobHit h;
    REQUIRE(bi.closestHit(Ray(Vec3(-3, 0, 0), Vec3(1, 0, 0)), 0, kInfinity, h));
    CHECK(std::fabs(h.t - (3 - 0.3611758622321881)) <= 1e-9);
}
