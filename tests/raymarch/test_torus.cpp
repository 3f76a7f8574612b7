// Torus tests against a __float128 reference: the quartic is built in __float128 from the
// ray's closest point to the centre (a different shift from the code's, which moves the
// origin to the bounding sphere in double), its real roots on the bounding-sphere chord are
// found by derivative bracketing, and each reference root is validated with the analytic F. The
// grazing margin is the distance |F| / |grad F| (analytic, __float128) at the critical points of
// the quartic along the ray, i.e. the distance from the ray to a tangency.

#include <blobtree/raymarch/torus.h>

#include <catch2/catch.hpp>

#include "reference.h"
#include "shape_stats.h"

using namespace blobtree;
using namespace blobtree::test;

namespace {

struct TorusReference {
    std::vector<Q> roots;  ///< all crossings on the chord, ascending
    Q margin = 1e300;
    int badRoots = 0;  ///< reference roots whose analytic F is not ~0 (must stay 0)
};

/// Analytic F and |grad F| of the torus.
void torusF(const QVec& p, Q R, Q r, Q& f, Q& g) {
    Q rho = qsqrt(p.x * p.x + p.y * p.y);
    f = (R - rho) * (R - rho) + p.z * p.z - r * r;
    // |grad F| = 2 sqrt((rho - R)^2 + z^2)
    g = 2 * qsqrt((rho - R) * (rho - R) + p.z * p.z);
}

TorusReference torusReference(const Ray& ray, double major, double minor, double tMin) {
    TorusReference ref;
    QVec o0(ray.o), d(ray.d);
    Q R = major, r = minor;
    // Work from the closest point to the centre, t = tc + s (in __float128 the shift is exact
    // to ~1e-34 |o|, so the quartic's coefficients are of the torus's size)
    Q A = dot(d, d);
    Q tc = -dot(o0, d) / A;
    QVec o = o0 + tc * d;
    // Quartic in s: (A s^2 + B s + K)^2 - 4 R^2 (a s^2 + b s + c)
    Q B = 2 * dot(o, d), K = dot(o, o) + R * R - r * r;
    Q a = d.x * d.x + d.y * d.y, b = 2 * (o.x * d.x + o.y * d.y), c = o.x * o.x + o.y * o.y;
    QPoly sq{K, B, A};
    QPoly quartic = addQ(mulQ(sq, sq), QPoly{-4 * R * R * c, -4 * R * R * b, -4 * R * R * a});
    // Chord of a slightly larger bounding sphere
    Q rb = (R + r) * Q(1.01);
    Q f2 = dot(o, o);
    if (f2 >= rb * rb) return ref;
    Q half = qsqrt((rb * rb - f2) / A);
    Q lo = qmax(-half, tMin - tc), hi = half;
    if (!(lo < hi)) return ref;
    for (Q s : refRootsQ(quartic, lo, hi)) {
        // Q = F ((R + rho)^2 + z^2 - r^2) with F = u - 2 R rho, u = |p|^2 + R^2 - r^2: a root
        // of the second factor (spindle tori) has u = -2 R rho < 0
        QVec p = o + s * d;
        if (dot(p, p) + R * R - r * r < 0) continue;
        ref.roots.push_back(tc + s);
        Q fv = 0, gv = 0;
        torusF(o + s * d, R, r, fv, gv);
        if (qabs(fv) / gv > 1e-24 * (norm(o0) + R + r)) ++ref.badRoots;
    }
    // Margin: critical points of the quartic in [lo, hi], and the origin
    for (Q s : refRootsQ(derivQ(quartic), lo, hi)) {
        Q fv = 0, gv = 0;
        torusF(o + s * d, R, r, fv, gv);
        if (gv > 0) ref.margin = qmin(ref.margin, qabs(fv) / gv);
    }
    Q fo = 0, go = 0;
    torusF(o0, R, r, fo, go);
    if (go > 0) ref.margin = qmin(ref.margin, qabs(fo) / go);
    if (r >= R) {
        // For a spindle torus the second factor of the quartic changes sign, so its critical
        // points are not those of F: find F's own along the ray (dF/ds sign changes on 256
        // samples, then bisection, __float128)
        auto dF = [&](Q sv) {
            QVec p = o + sv * d;
            Q rho = qsqrt(p.x * p.x + p.y * p.y);
            Q drho = rho > 0 ? (p.x * d.x + p.y * d.y) / rho : Q(0);
            return -2 * (R - rho) * drho + 2 * p.z * d.z;
        };
        const int ns = 256;
        Q prevS = lo, prevD = dF(lo);
        for (int i = 1; i <= ns; ++i) {
            Q sv = lo + (hi - lo) * Q(double(i)) / Q(double(ns));
            Q dv = dF(sv);
            if ((dv < 0) != (prevD < 0)) {
                Q a0 = prevS, b0 = sv, fa = prevD;
                for (int it = 0; it < 100; ++it) {
                    Q m = a0 / 2 + b0 / 2;
                    Q fm = dF(m);
                    if ((fm < 0) == (fa < 0)) {
                        a0 = m;
                        fa = fm;
                    } else {
                        b0 = m;
                    }
                }
                Q fv = 0, gv = 0;
                torusF(o + (a0 / 2 + b0 / 2) * d, R, r, fv, gv);
                if (gv > 0) ref.margin = qmin(ref.margin, qabs(fv) / gv);
            }
            prevS = sv;
            prevD = dv;
        }
        // A spindle torus has conical singular points (0, 0, +-sqrt(r^2 - R^2)) where the
        // surface meets the axis; as at a cone's apex, rounding resolves distances there only
        // to about sqrt(u (|o| + s) s): margin rho^2 / (R + r) for a ray passing at rho
        Q zs = qsqrt(r * r - R * R);
        for (Q sz : {zs, -zs}) {
            QVec w = QVec(0, 0, sz) - o;
            Q ts = dot(w, d) / A;
            Q rho = norm(w - ts * d);
            ref.margin = qmin(ref.margin, rho * rho / (R + r));
        }
    }
    return ref;
}

struct TorusCase {
    Ray ray;
    double major = 1, minor = 0.25;
    TorusReference ref;     ///< crossings with t > 0
    TorusReference refAll;  ///< all crossings on the chord
};

/// Rays for tori of every size; @p hard: thin (r / R in [0.005, 0.05]) and spindle
/// (r / R in [1, 1.5]) tori instead of r / R in [0.05, 0.9].
std::vector<TorusCase> makeTorusCases(int n, bool hard) {
    std::vector<TorusCase> cases;
    cases.reserve(n);
    for (int trial = 0; trial < n; ++trial) {
        Rng g(hard ? 52 : 51, trial);
        TorusCase tc;
        tc.major = g.logUniform(1e-3, 1e3);
        tc.minor =
            tc.major * (!hard ? g.uniform(0.05, 0.9)
                              : (g.chance(0.5) ? g.uniform(0.005, 0.05) : g.uniform(1, 1.5)));
        double R = tc.major, r = tc.minor;
        double scale = R + r;
        // A point inside the tube
        double th = g.uniform(0, 2 * kPi), ph = g.uniform(0, 2 * kPi),
               rr = 0.999 * r * std::sqrt(g.uniform());
        Vec3 pIn((R + rr * std::cos(ph)) * std::cos(th), (R + rr * std::cos(ph)) * std::sin(th),
                 rr * std::sin(ph));
        bool inside = g.chance(0.15);
        tc.ray = makeTestRay(g, Vec3::Zero(), scale, Vec3(1.2, 1.2, r / scale * 1.5), inside, pIn);
        if (!inside && g.chance(0.3)) {
            // Adversarial: tangent to the surface at a random point, offset along the normal
            // by +-10^U(-15, -2) r
            Vec3 nrm(std::cos(ph) * std::cos(th), std::cos(ph) * std::sin(th), std::sin(ph));
            Vec3 p((R + r * std::cos(ph)) * std::cos(th), (R + r * std::cos(ph)) * std::sin(th),
                   r * std::sin(ph));
            Vec3 t = nrm.cross(g.unitVector()).normalized();
            p += (g.chance(0.5) ? 1 : -1) * std::pow(10.0, g.uniform(-15, -2)) * r * nrm;
            tc.ray.o = p - scale * std::pow(10.0, g.uniform(0.01, 6)) * t;
            tc.ray.d = t * (g.chance(0.5) ? 1.0 : std::pow(10.0, g.uniform(-3, 3)));
        }
        tc.ref = torusReference(tc.ray, R, r, 0);
        tc.refAll = torusReference(tc.ray, R, r, -1e300);
        cases.push_back(tc);
    }
    return cases;
}

/// Rays on which Ferrari's resolvent of the depressed quartic (QuarticMethod::Factored) sits at
/// an end of its bracket [0, 2 R^2 h] or degenerates, on tori of every size (R in 1e-3..1e3,
/// r / R in 0.005..0.9), from origins 10^U(0.01, 6) sizes away; a sixth of the rays each:
///  0. in a plane through the axis (h w = e^2: the largest root is 2 R^2 h), the xz-plane or a
///     rotation of it about the axis;
///  1. with the closest point's horizontal part perpendicular to d_xy (e = 0: no linear term,
///     the resolvent has a root at 0);
///  2. parallel to the axis (h = 0) or nearly (|d_xy| = 10^U(-12, -3));
///  3. through the centre (the resolvent's roots are 0, 2 R^2 h and 2 R^2 h - 2 (R^2 - r^2));
///  4. touching the tube: horizontal lines at height r (a double root at each of two points of
///     the top circle), at distance R + r from the axis in the equatorial plane (a double root
///     on the outer equator) or at R - r (a double root on the inner equator between two
///     crossings), each moved off by +-10^U(-15, -2) r;
///  5. horizontal lines through the hole at |z| < r (four crossings).
std::vector<TorusCase> makeStructuredTorusCases(int n) {
    std::vector<TorusCase> cases;
    cases.reserve(n);
    for (int trial = 0; trial < n; ++trial) {
        Rng g(53, trial);
        TorusCase tc;
        double R = g.logUniform(1e-3, 1e3);
        double r = R * (g.chance(0.2) ? g.uniform(0.005, 0.05) : g.uniform(0.05, 0.9));
        tc.major = R;
        tc.minor = r;
        double scale = R + r;
        double offset = (g.chance(0.5) ? 1 : -1) * std::pow(10.0, g.uniform(-15, -2)) * r;
        Vec3 p, d;  // a point of the line and its direction, before a rotation about the axis
        double b = g.uniform(0, 2 * kPi);
        switch (trial % 6) {
            case 0:
                d = Vec3(std::cos(b), 0, std::sin(b));
                p = Vec3(g.uniform(-1.2, 1.2) * scale, 0, g.uniform(-1.5, 1.5) * r);
                break;
            case 1:
                d = Vec3(std::cos(b), 0, std::sin(b));
                p = Vec3(0, g.uniform(0, 1.1) * scale, 0);
                break;
            case 2: {
                double eps = g.chance(0.5) ? 0 : std::pow(10.0, g.uniform(-12, -3));
                d = Vec3(eps * std::cos(b), eps * std::sin(b), 1);
                p = Vec3(g.uniform(-1.1, 1.1) * scale, g.uniform(-1.1, 1.1) * scale, 0);
                break;
            }
            case 3:
                d = g.unitVector();
                p = Vec3::Zero();
                break;
            case 4: {
                d = Vec3(1, 0, 0);
                int circle = g.integer(0, 2);
                if (circle == 0) {
                    p = Vec3(0, g.uniform(0, 0.95) * R, r + offset);
                } else {
                    p = Vec3(0, (circle == 1 ? R + r : R - r) + offset, 0);
                }
                break;
            }
            default:
                d = Vec3(1, 0, 0);
                p = Vec3(0, g.uniform(0, 0.95) * (R - r), g.uniform(-0.95, 0.95) * r);
                break;
        }
        if (g.chance(0.5)) {
            double a = g.uniform(0, 2 * kPi), ca = std::cos(a), sa = std::sin(a);
            d = Vec3(ca * d.x() - sa * d.y(), sa * d.x() + ca * d.y(), d.z());
            p = Vec3(ca * p.x() - sa * p.y(), sa * p.x() + ca * p.y(), p.z());
        }
        if (g.chance(0.5)) d = -d;
        tc.ray.o = p - scale * std::pow(10.0, g.uniform(0.01, 6)) * d.normalized();
        tc.ray.d = d * (g.chance(0.5) ? 1.0 : std::pow(10.0, g.uniform(-3, 3)));
        tc.ref = torusReference(tc.ray, R, r, 0);
        tc.refAll = torusReference(tc.ray, R, r, -1e300);
        cases.push_back(tc);
    }
    return cases;
}

ShapeStats checkTorus(const char* name, const std::vector<TorusCase>& cases, QuarticMethod method,
                      ShapeStats& crossingStats) {
    ShapeStats st;
    st.name = name;
    crossingStats.name = name;
    for (std::size_t trial = 0; trial < cases.size(); ++trial) {
        const TorusCase& tc = cases[trial];
        const Ray& ray = tc.ray;
        ShapeHit hit;
        bool got = intersectTorus(ray, tc.major, tc.minor, 0, kInfinity, hit, method);
        ++st.rays;
        double scale = tc.major + tc.minor;
        double on = ray.o.norm();
        if (got && !(std::isfinite(hit.t) && hit.p.allFinite())) ++st.nonFinite;
        if (D(tc.ref.margin) < grazingMargin(on, scale)) {
            ++st.grazing;
            continue;
        }
        Q tRef = 0;
        bool refHit = firstPositive(tc.ref.roots, tRef);
        st.refHits += refHit;
        // Built only for a failure; in long double, as the default margin (no critical point)
        // over u overflows a double
        auto desc = [&] {
            std::ostringstream d;
            d.precision(17);
            d << "trial " << trial << " o=" << ray.o.transpose() << " d=" << ray.d.transpose()
              << " R=" << tc.major << " r=" << tc.minor << " margin/u(|o|+s)="
              << static_cast<long double>(tc.ref.margin) / (kU * (on + scale));
            return d.str();
        };
        if (got != refHit) {
            (got ? st.falseHits : st.missed)++;
            st.fail(desc());
        } else if (got) {
            QVec p = QVec(ray.o) + tRef * QVec(ray.d);
            Q rho = qsqrt(p.x * p.x + p.y * p.y);
            QVec grad(2 * (rho - tc.major) * p.x / rho, 2 * (rho - tc.major) * p.y / rho, 2 * p.z);
            Q dLen = norm(QVec(ray.d));
            Q cosT = qabs(dot(grad, QVec(ray.d))) / (norm(grad) * dLen);
            Q tErr = qabs(Q(hit.t) - tRef) * dLen * cosT / (kU * (on + scale));
            st.maxTError = std::max(st.maxTError, D(tErr));
            Q fv = 0, gv = 0;
            torusF(QVec(hit.p), tc.major, tc.minor, fv, gv);
            Q dist = qabs(fv) / gv / (kU * (on + scale));
            st.maxDistError = std::max(st.maxDistError, D(dist));
            if (D(tErr) > 256 || D(dist) > 256) st.fail("accuracy: " + desc());
        }
        // All crossings: same count as the reference on the whole chord
        Real t4[4];
        int nc = torusCrossings(ray, tc.major, tc.minor, t4, method);
        ++crossingStats.rays;
        const TorusReference& all = tc.refAll;
        if (D(all.margin) < grazingMargin(on, scale)) {
            ++crossingStats.grazing;
            continue;
        }
        if (nc != static_cast<int>(all.roots.size())) {
            (nc > static_cast<int>(all.roots.size()) ? crossingStats.falseHits
                                                     : crossingStats.missed)++;
            crossingStats.fail(desc());
        }
    }
    return st;
}

/// Runs every method on @p cases against their reference: no miss, false hit, non-finite hit
/// or wrong crossing count outside the grazing margin, errors within 2^8 units, more than
/// @p minRefHits reference hits. @p factoredBound bounds the errors of the default method
/// (Factored) alone.
void checkMethods(const std::vector<TorusCase>& cases, const std::string& suffix, int minRefHits,
                  double factoredBound) {
    int badRef = 0;
    for (const TorusCase& tc : cases) badRef += tc.refAll.badRoots;
    CHECK(badRef == 0);
    struct M {
        const char* name;
        QuarticMethod method;
    } methods[] = {{"torus factored", QuarticMethod::Factored},
                   {"torus closed form", QuarticMethod::ClosedForm},
                   {"torus Sturm", QuarticMethod::Sturm},
                   {"torus Laguerre", QuarticMethod::Laguerre}};
    for (const M& m : methods) {
        ShapeStats cross;
        std::string name = std::string(m.name) + suffix;
        ShapeStats st = checkTorus(name.c_str(), cases, m.method, cross);
        st.print();
        std::printf("[raymarch]   all crossings: rays %d grazing %d fewer %d more %d\n", cross.rays,
                    cross.grazing, cross.missed, cross.falseHits);
        INFO(st.name << ": " << st.firstFailure << " | crossings: " << cross.firstFailure);
        CHECK(st.missed == 0);
        CHECK(st.falseHits == 0);
        CHECK(st.nonFinite == 0);
        CHECK(st.maxTError <= 256);
        CHECK(st.maxDistError <= 256);
        CHECK(cross.missed == 0);
        CHECK(cross.falseHits == 0);
        CHECK(st.refHits > minRefHits);
        if (m.method == QuarticMethod::Factored) {
            CHECK(st.maxTError <= factoredBound);
            CHECK(st.maxDistError <= factoredBound);
        }
    }
}

void runTorusTest(bool hard) {
    // 1e5 rays; the __float128 reference costs about 40 us a ray and is shared by the four
    // solvers
    const int n = 100000;
    checkMethods(makeTorusCases(n, hard), hard ? " (thin/spindle)" : "", n / 10, 256);
}

}  // namespace

TEST_CASE("Torus: closed form, Sturm and Laguerre against a __float128 reference",
          "[raymarch][torus]") {
    runTorusTest(false);
}

TEST_CASE("Torus: thin and spindle tori", "[raymarch][torus]") { runTorusTest(true); }

// The default method's errors are bounded by 16 units: every hit is a zero of F within its
// rounding after one Newton step on F, which leaves about u times F's terms over |grad F|, a
// few units (|p| + R + r); the largest on all the torus tests' rays is 3.1.
TEST_CASE("Torus: rays at the ends of the resolvent's bracket and tangent rays",
          "[raymarch][torus]") {
    const int n = 30000;
    checkMethods(makeStructuredTorusCases(n), " (structured)", n / 4, 16);
}
