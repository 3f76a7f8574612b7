#include <blobtree/raymarch/polynomial.h>
#include <blobtree/raymarch/torus.h>

#include <algorithm>
#include <cmath>

namespace blobtree {

namespace {

/// F = (R - rho)^2 + z^2 - r^2 and dF/ds along the unit direction.
void torusFAlong(const TorusQuartic& tq, Real major, Real minor, Real s, Real& f, Real& df) {
    Vec3 p = tq.o + s * tq.d;
    Real rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
    f = sqr(major - rho) + p.z() * p.z() - minor * minor;
    Real drho = rho > 0 ? (p.x() * tq.d.x() + p.y() * tq.d.y()) / rho : 0;
    df = -2 * (major - rho) * drho + 2 * p.z() * tq.d.z();
}

/// True if F at s is zero within its own rounding: 64 u times its term magnitude plus
/// |grad F| times the point's own rounding (|p| + R + r).
bool zeroOfF(const TorusQuartic& tq, Real major, Real minor, Real s) {
    Vec3 p = tq.o + s * tq.d;
    Real rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
    Real f = sqr(major - rho) + p.z() * p.z() - minor * minor;
    Real grad = 2 * std::sqrt(sqr(rho - major) + p.z() * p.z());
    Real mag = sqr(major - rho) + p.z() * p.z() + minor * minor + grad * (p.norm() + major + minor);
    return std::fabs(f) <= 64 * kMachineEpsilon * mag;
}

/// Two Newton steps on F itself, kept only while |F| decreases: the quartic is F times
/// (R + rho)^2 + z^2 - r^2, and where that factor is small (near the axis points of a
/// spindle torus) the quartic's root is less accurate than F allows. A root that is already a
/// zero of F within its rounding (zeroOfF, as nearly all are) is kept as it is.
Real polishOnF(const TorusQuartic& tq, Real major, Real minor, Real s, bool& isZero) {
    isZero = zeroOfF(tq, major, minor, s);
    if (isZero) return s;
    Real f = 0, df = 0;
    torusFAlong(tq, major, minor, s, f, df);
    for (int i = 0; i < 2 && f != 0 && df != 0; ++i) {
        Real sn = s - f / df;
        Real fn = 0, dfn = 0;
        torusFAlong(tq, major, minor, sn, fn, dfn);
        if (!(std::fabs(fn) < std::fabs(f))) break;
        s = sn;
        f = fn;
        df = dfn;
    }
    return s;
}

/// True if F itself has a root at s: F is zero within its own rounding, or changes sign
/// within 64 u (|s| + R + r). F's rounding is 64 u times its term magnitude plus |grad F| times
/// the point's own rounding (|p| + R + r). This rejects near-tangent double roots that the
/// quartic cannot tell from a tangency (its rounding scale is (R + r)^4 where F's is
/// (R + r)^2) but F can, near the axis of a spindle torus in particular.
bool rootOfF(const TorusQuartic& tq, Real major, Real minor, Real s) {
    if (zeroOfF(tq, major, minor, s)) return true;
    Real h = 64 * kMachineEpsilon * (std::fabs(s) + major + minor);
    Real fa = 0, fb = 0, df = 0;
    torusFAlong(tq, major, minor, s - h, fa, df);
    torusFAlong(tq, major, minor, s + h, fb, df);
    return (fa < 0) != (fb < 0);
}

/// Real roots s of the quartic within [sLo, sHi] by the chosen method, ascending, with the
/// spindle roots discarded, each root polished on F and kept only if it is a root of F.
int torusRoots(const TorusQuartic& tq, Real major, Real minor, Real sLo, Real sHi,
               QuarticMethod method, Real s[4]) {
    Real r[4];
    int n = 0;
    switch (method) {
        case QuarticMethod::ClosedForm:
            n = solveQuartic(tq.c, r);
            break;
        case QuarticMethod::Sturm:
            // (lo, hi]: open the lower end by one ulp so that a root at sLo is kept
            n = realRootsSturm(tq.c, 4, nextDown(sLo), sHi, r, SturmPrecision::Extended);
            break;
        case QuarticMethod::Laguerre:
            n = realRootsLaguerre(tq.c, 4, r);
            break;
    }
    int m = 0;
    for (int i = 0; i < n; ++i) {
        if (!(r[i] >= sLo && r[i] <= sHi)) continue;
        // Discard roots of the second factor (spindle torus only): there |p|^2 + R^2 - r^2 < 0
        Vec3 p = tq.o + r[i] * tq.d;
        if (p.squaredNorm() + major * major - minor * minor < 0) continue;
        bool isZero = false;
        Real x = polishOnF(tq, major, minor, r[i], isZero);
        if (isZero || rootOfF(tq, major, minor, x)) s[m++] = x;
    }
    std::sort(s, s + m);
    return m;
}

/// Sign of the torus function F = (R - rho)^2 + z^2 - r^2 at the shifted-frame parameter s.
bool insideTorus(const TorusQuartic& tq, Real major, Real minor, Real s) {
    Vec3 p = tq.o + s * tq.d;
    Real rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
    return sqr(major - rho) + p.z() * p.z() < minor * minor;
}

/// True if the chord [sLo, sHi] of @p tq, within the slab |z| <= minor, lies inside the hole
/// or outside the outer cylinder of the torus (the thick cylinder that holds it, as POV-Ray
/// tests before its quartic), each by a relative margin of 1e-9: the torus has no point there.
/// rho^2(s) = w + 2 e s + h s^2 along the chord (the quartic's own terms).
bool missesThickCylinder(const TorusQuartic& tq, Real major, Real minor, Real h, Real e, Real w) {
    const Vec3& o = tq.o;
    const Vec3& d = tq.d;
    Real zMax = minor * (1 + 1e-9);
    Real s0 = tq.sLo, s1 = tq.sHi;
    if (d.z() != 0) {
        Real a = (-zMax - o.z()) / d.z(), b = (zMax - o.z()) / d.z();
        if (a > b) std::swap(a, b);
        s0 = std::max(s0, a);
        s1 = std::min(s1, b);
    } else if (std::fabs(o.z()) > zMax) {
        return true;
    }
    if (!(s0 <= s1)) return true;
    // rho^2 is convex in s
    auto rho2 = [&](Real s) { return w + s * (2 * e + s * h); };
    Real r0 = rho2(s0), r1 = rho2(s1);
    Real inner = major - minor;
    if (inner > 0 && std::max(r0, r1) < inner * inner * (1 - 1e-9)) return true;
    Real sv = h > 0 ? std::min(std::max(-e / h, s0), s1) : s0;
    Real rMin = std::min({r0, r1, rho2(sv)});
    Real outer = major + minor;
    return rMin > outer * outer * (1 + 1e-9);
}

}  // namespace

bool torusQuartic(const Ray& ray, Real major, Real minor, TorusQuartic& tq) {
    Real len = ray.d.norm();
    if (!(len > 0) || !std::isfinite(len)) return false;
    Vec3 d = ray.d / len;
    // Chord of the bounding sphere, in distance units from the original origin
    Real rb = (major + minor) * (1 + std::ldexp(Real(1), -12));
    Real g0 = ray.o.dot(d);
    Vec3 f = ray.o - g0 * d;  // closest point to the centre (pbrt's discriminant form)
    Real lenF = f.norm();
    if (!(lenF <= rb)) return false;
    Real half = std::sqrt((rb + lenF) * (rb - lenF));
    Real sEnter = -g0 - half, sExit = -g0 + half;
    // Move the origin to the sphere if it is outside
    Real shift = 0;
    if (ray.o.squaredNorm() > rb * rb) shift = sEnter;
    tq.o = ray.o + shift * d;
    tq.d = d;
    tq.tScale = 1 / len;
    tq.tShift = shift / len;
    tq.sLo = sEnter - shift;
    tq.sHi = sExit - shift;
    // Compute the quartic coefficients
    // (dd s^2 + 2 g s + k)^2 - 4 R^2 (h s^2 + 2 e s + w)
    const Vec3& o = tq.o;
    Real dd = d.squaredNorm();
    Real g = o.dot(d);
    Real k = o.squaredNorm() + (major - minor) * (major + minor);
    Real h = d.x() * d.x() + d.y() * d.y();
    Real e = o.x() * d.x() + o.y() * d.y();
    Real w = o.x() * o.x() + o.y() * o.y();
    if (missesThickCylinder(tq, major, std::fabs(minor), h, e, w)) return false;
    Real fourR2 = 4 * major * major;
    tq.c[4] = dd * dd;
    tq.c[3] = 4 * dd * g;
    tq.c[2] = 2 * dd * k + 4 * g * g - fourR2 * h;
    tq.c[1] = 4 * g * k - 2 * fourR2 * e;
    tq.c[0] = differenceOfProducts(k, k, fourR2, w);
    return true;
}

int torusCrossings(const Ray& ray, Real major, Real minor, Real t[4], QuarticMethod method) {
    TorusQuartic tq;
    if (!torusQuartic(ray, major, minor, tq)) return 0;
    Real s[4];
    int n = torusRoots(tq, major, minor, tq.sLo, tq.sHi, method, s);
    for (int i = 0; i < n; ++i) t[i] = tq.tShift + s[i] * tq.tScale;
    return n;
}

bool intersectTorus(const Ray& ray, Real major, Real minor, Real tMin, Real tMax, ShapeHit& hit,
                    QuarticMethod method) {
    TorusQuartic tq;
    if (!torusQuartic(ray, major, minor, tq)) return false;
    // Restrict the search to the chord and to (tMin, tMax), in s
    Real sLo = std::max(tq.sLo, (tMin - tq.tShift) / tq.tScale);
    Real sHi = std::min(tq.sHi, (tMax - tq.tShift) / tq.tScale);
    if (!(sLo <= sHi)) return false;
    Real s[4];
    int n = torusRoots(tq, major, minor, sLo, sHi, method, s);
    for (int i = 0; i < n; ++i) {
        Real t = tq.tShift + s[i] * tq.tScale;
        if (!(t > tMin && t < tMax)) continue;
        hit.t = t;
        Vec3 local = tq.o + s[i] * tq.d;
        hit.p = local;
        // Rounding of the shifted origin, and the root's first-order error along d
        HornerValue hv = evaluatePolynomialWithBound(tq.c, 4, s[i]);
        Real dq = 0, q = 0;
        evaluatePolynomialAndDerivative(tq.c, 4, s[i], q, dq);
        Real ds = dq != 0 ? (hv.errorBound + gamma(8) * std::fabs(q)) / std::fabs(dq) : 0;
        hit.pError = gamma(4) * (ray.o.cwiseAbs() + (std::fabs(tq.tShift) * ray.d).cwiseAbs()) +
                     gamma(3) * local.cwiseAbs() +
                     (ds + gamma(2) * std::fabs(s[i])) * tq.d.cwiseAbs();
        return true;
    }
    return false;
}

void torusIntervals(const Ray& ray, Real major, Real minor, Real tMin, Real tMax, RayIntervals& out,
                    QuarticMethod method) {
    TorusQuartic tq;
    if (!torusQuartic(ray, major, minor, tq)) return;
    Real s[4];
    int n = torusRoots(tq, major, minor, tq.sLo, tq.sHi, method, s);
    // No crossing on the whole chord (whose ends are outside): the ray misses the solid. The
    // sign of F between crossings is not asked then: on a tangent ray F rounds to either sign
    // along the touch, and the whole chord would pass for inside
    if (n == 0) return;
    // Work in s on the chord clipped to [tMin, tMax]
    Real sLo = std::max(tq.sLo, (tMin - tq.tShift) / tq.tScale);
    Real sHi = std::min(tq.sHi, (tMax - tq.tShift) / tq.tScale);
    if (!(sLo <= sHi)) return;
    auto inside = [&](Real x) { return insideTorus(tq, major, minor, x); };
    auto toT = [&](Real x) {
        Real t = tq.tShift + x * tq.tScale;
        return std::min(std::max(t, tMin), tMax);
    };
    appendIntervalsFromCrossings(s, n, sLo, sHi, inside, toT, out);
}

}  // namespace blobtree
