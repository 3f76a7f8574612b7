// Superellipsoid, supertoroid and ratioquadric tests against an independent long double
// reference (it shares no code with superquadric.cpp). The ray's chord of the slightly
// enlarged box is split at the symmetry planes, so that every coordinate keeps its sign on a
// piece, and each piece is searched by subdivision with proven bounds: long double interval
// enclosures of F and of dF/dt over a cell, from the ranges of |x|, |y|, |z| on it, widened
// for the rounding of o + t d and of the arithmetic. A cell holds no root when the enclosure
// of F, or the mean-value form F(m) + dF/dt [a - m, b - m], excludes 0, and exactly one when
// F has opposite signs at its ends and the enclosure of dF/dt excludes 0; any other cell is
// halved, so no sign change between two samples goes unseen. The search ends with the first
// inside interval; its first root is refined by regula falsi to 1e-5 of the grazing margin.
//
// The grazing margin is the smallest |F| / |grad F| (long double) at the origin and, before
// the end of the first inside interval, at: the local extrema of F (golden-section search in
// a cell free of roots where dF/dt changes sign; a maximum of |F| between two crossings is the
// depth of a thin inside or outside interval); a cut where F has a kink; a cell still
// undecided at 1e-3 of the test's margin; a sample where the enclosure of F holds 0 (the ray
// is within the rounding of that point of the surface). Rays with a margin below
// grazingMargin() (256 u (|o| + scale)) are counted as grazing and not checked.
//
// 1e5 rays per shape (the reference costs about 40 us a ray).

#include <blobtree/fields/aabb.h>
#include <blobtree/raymarch/superquadric.h>

#include <catch2/catch.hpp>
#include <cfloat>
#include <functional>

#include "reference.h"
#include "shape_stats.h"

using namespace blobtree;
using namespace blobtree::test;
using LD = long double;

namespace {

constexpr LD kEpsL = LDBL_EPSILON;

/// x^e for x >= 0 as exp2l(e log2l x) (glibc's powl is several times slower); @p rel gets
/// a bound on the relative error, (|e log2 x| + 8) LDBL_EPSILON.
LD pw(LD x, LD e, LD* rel = nullptr) {
    if (rel) *rel = 0;
    if (x == 0) return e > 0 ? LD(0) : (e == 0 ? LD(1) : LD(INFINITY));
    if (std::isinf(x)) return e > 0 ? x : (e == 0 ? LD(1) : LD(0));
    LD l = e * log2l(x);
    if (rel) *rel = (fabsl(l) + 8) * kEpsL;
    return exp2l(l);
}

struct LVec {
    LD x, y, z;
};

// ---------------------------------------------------------------------------------------
// Interval arithmetic in long double. Results are widened for rounding by the callers
// (ipow by its own error bound, sums by a multiple of LDBL_EPSILON times the magnitude of
// their terms).

struct IL {
    LD lo = 0, hi = 0;
};

IL ient() { return {-LD(INFINITY), LD(INFINITY)}; }
bool ibad(const IL& a) { return std::isnan(a.lo) || std::isnan(a.hi); }
LD imag(const IL& a) { return std::max(fabsl(a.lo), fabsl(a.hi)); }
IL iadd(const IL& a, const IL& b) { return {a.lo + b.lo, a.hi + b.hi}; }
IL iwiden(const IL& a, LD w) { return {a.lo - w, a.hi + w}; }
/// a s; an exactly zero factor gives zero (a constant term has zero derivative).
IL iscale(const IL& a, LD s) {
    if (s == 0) return {0, 0};
    return s > 0 ? IL{a.lo * s, a.hi * s} : IL{a.hi * s, a.lo * s};
}
/// End product with 0 * inf = 0 (an infinite end stands for "unbounded"; 0 times any real is 0)
LD iend(LD x, LD y) { return x == 0 || y == 0 ? 0 : x * y; }
IL imul(const IL& a, const IL& b) {
    if ((a.lo == 0 && a.hi == 0) || (b.lo == 0 && b.hi == 0)) return {0, 0};
    LD p[4] = {iend(a.lo, b.lo), iend(a.lo, b.hi), iend(a.hi, b.lo), iend(a.hi, b.hi)};
    for (LD v : p)
        if (std::isnan(v)) return ient();
    LD lo = std::min({p[0], p[1], p[2], p[3]}), hi = std::max({p[0], p[1], p[2], p[3]});
    return {lo - fabsl(lo) * 2 * kEpsL, hi + fabsl(hi) * 2 * kEpsL};
}
/// x^e over a range of x >= 0 (monotone in x).
IL ipow(const IL& a, LD e) {
    LD rl = 0, rh = 0;
    LD l = pw(a.lo, e, &rl), h = pw(a.hi, e, &rh);
    IL r = e >= 0 ? IL{l * (1 - rl), h * (1 + rh)} : IL{h * (1 - rh), l * (1 + rl)};
    r.lo = std::max(r.lo, LD(0));
    return r;
}

// ---------------------------------------------------------------------------------------
// The shapes for the reference: F and grad F at a point, and enclosures of F and of dF/dt
// over a cell of the ray given the ranges a[i] of |x|, |y|, |z| on it and, since a cell lies
// between symmetry planes, the constants sd[i] = sign(x_i) d_i.

struct RefShape {
    std::function<LD(const LVec&)> F;
    std::function<LVec(const LVec&)> grad;
    std::function<IL(const IL*)> Fi;
    std::function<IL(const IL*, const LD*)> dFi;
    std::function<double(const Vec3&)> Fd;
    AABB box;
    std::vector<Vec3> planes;
};

LD sgnl(LD x) { return x < 0 ? -1 : 1; }

RefShape superellipsoidRef(double e1, double e2) {
    RefShape s;
    LD a1 = 2 / (LD)e1, a2 = 2 / (LD)e2, beta = (LD)e2 / (LD)e1;
    s.F = [=](const LVec& p) {
        return pw(pw(fabsl(p.x), a2) + pw(fabsl(p.y), a2), beta) + pw(fabsl(p.z), a1) - 1;
    };
    s.grad = [=](const LVec& p) {
        LD u = pw(fabsl(p.x), a2) + pw(fabsl(p.y), a2);
        LD h = beta * pw(u, beta - 1) * a2;
        return LVec{h * pw(fabsl(p.x), a2 - 1) * sgnl(p.x), h * pw(fabsl(p.y), a2 - 1) * sgnl(p.y),
                    a1 * pw(fabsl(p.z), a1 - 1) * sgnl(p.z)};
    };
    s.Fi = [=](const IL* a) {
        IL h = ipow(iadd(ipow(a[0], a2), ipow(a[1], a2)), beta), w = ipow(a[2], a1);
        IL f{h.lo + w.lo - 1, h.hi + w.hi - 1};
        return iwiden(f, 16 * kEpsL * (h.hi + w.hi + 1));
    };
    s.dFi = [=](const IL* a, const LD* sd) {
        IL gx = iscale(ipow(a[0], a2 - 1), a2 * sd[0]), gy = iscale(ipow(a[1], a2 - 1), a2 * sd[1]);
        IL b = iscale(ipow(iadd(ipow(a[0], a2), ipow(a[1], a2)), beta - 1), beta);
        IL dh = imul(b, iadd(gx, gy));
        IL dw = iscale(ipow(a[2], a1 - 1), a1 * sd[2]);
        IL r = iadd(dh, dw);
        if (ibad(r)) return ient();
        return iwiden(r, 16 * kEpsL * (imag(b) * (imag(gx) + imag(gy)) + imag(dw)));
    };
    double da1 = 2 / e1, da2 = 2 / e2, db = e2 / e1;
    s.Fd = [=](const Vec3& p) {
        return std::pow(std::pow(std::fabs(p.x()), da2) + std::pow(std::fabs(p.y()), da2), db) +
               std::pow(std::fabs(p.z()), da1) - 1;
    };
    s.box = AABB(Vec3::Constant(-1), Vec3::Constant(1));
    s.planes = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 1, 0), Vec3(1, -1, 0)};
    return s;
}

RefShape supertoroidRef(double R, double r, double e1, double e2) {
    RefShape s;
    LD a1 = 2 / (LD)e1, a2 = 2 / (LD)e2, LR = R, Lr = r;
    s.F = [=](const LVec& p) {
        LD sr = pw(pw(fabsl(p.x), a2) + pw(fabsl(p.y), a2), 1 / a2);
        return pw(fabsl(sr - LR) / Lr, a1) + pw(fabsl(p.z) / Lr, a1) - 1;
    };
    s.grad = [=](const LVec& p) {
        LD u = pw(fabsl(p.x), a2) + pw(fabsl(p.y), a2);
        LD sr = pw(u, 1 / a2);
        LD dq = a1 / Lr * pw(fabsl(sr - LR) / Lr, a1 - 1) * sgnl(sr - LR);
        LD ds = pw(u, 1 / a2 - 1);
        return LVec{dq * ds * pw(fabsl(p.x), a2 - 1) * sgnl(p.x),
                    dq * ds * pw(fabsl(p.y), a2 - 1) * sgnl(p.y),
                    a1 / Lr * pw(fabsl(p.z) / Lr, a1 - 1) * sgnl(p.z)};
    };
    // |s - R| / r over a range of s, and the sign of s - R
    auto radial = [=](const IL& sr) {
        IL q;
        if (sr.lo <= LR && LR <= sr.hi)
            q = {0, std::max(LR - sr.lo, sr.hi - LR)};
        else if (sr.lo > LR)
            q = {sr.lo - LR, sr.hi - LR};
        else
            q = {LR - sr.hi, LR - sr.lo};
        q = iscale(q, 1 / Lr);
        return iwiden(q, 4 * kEpsL * (sr.hi + LR) / Lr);
    };
    s.Fi = [=](const IL* a) {
        IL sr = ipow(iadd(ipow(a[0], a2), ipow(a[1], a2)), 1 / a2);
        IL q = radial(sr);
        q.lo = std::max(q.lo, LD(0));
        IL h = ipow(q, a1), w = ipow(iscale(a[2], 1 / Lr), a1);
        IL f{h.lo + w.lo - 1, h.hi + w.hi - 1};
        return iwiden(f, 16 * kEpsL * (h.hi + w.hi + 1));
    };
    s.dFi = [=](const IL* a, const LD* sd) {
        IL gx = iscale(ipow(a[0], a2 - 1), sd[0]), gy = iscale(ipow(a[1], a2 - 1), sd[1]);
        IL u = iadd(ipow(a[0], a2), ipow(a[1], a2));
        IL c = ipow(u, 1 / a2 - 1);
        IL ds = imul(c, iwiden(iadd(gx, gy), 4 * kEpsL * (imag(gx) + imag(gy))));
        IL sr = ipow(u, 1 / a2);
        IL sg = (sr.lo <= LR && LR <= sr.hi) ? IL{-1, 1} : (sr.lo > LR ? IL{1, 1} : IL{-1, -1});
        IL q = radial(sr);
        q.lo = std::max(q.lo, LD(0));
        IL dq = imul(iscale(ipow(q, a1 - 1), a1 / Lr), imul(sg, ds));
        IL dz = iscale(ipow(iscale(a[2], 1 / Lr), a1 - 1), a1 / Lr * sd[2]);
        IL res = iadd(dq, dz);
        if (ibad(res)) return ient();
        return iwiden(res, 16 * kEpsL * (imag(dq) + imag(dz)));
    };
    double da1 = 2 / e1, da2 = 2 / e2;
    s.Fd = [=](const Vec3& p) {
        double sr =
            std::pow(std::pow(std::fabs(p.x()), da2) + std::pow(std::fabs(p.y()), da2), 1 / da2);
        return std::pow(std::fabs(sr - R) / r, da1) + std::pow(std::fabs(p.z()) / r, da1) - 1;
    };
    s.box = AABB(Vec3(-(R + r), -(R + r), -r), Vec3(R + r, R + r, r));
    s.planes = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(1, 1, 0), Vec3(1, -1, 0)};
    return s;
}

RefShape ratioquadricRef(const Vec3& e) {
    RefShape s;
    LD p[3] = {e.x(), e.y(), e.z()};
    // g(u) = u / (p + (1 - p) u) increases in u, g'(u) = p / (p + (1 - p) u)^2 decreases
    auto g = [](LD u, LD pp) { return u / (pp + (1 - pp) * u); };
    auto dg = [](LD u, LD pp) { return pp / ((pp + (1 - pp) * u) * (pp + (1 - pp) * u)); };
    s.F = [=](const LVec& q) {
        return g(q.x * q.x, p[0]) + g(q.y * q.y, p[1]) + g(q.z * q.z, p[2]) - 1;
    };
    s.grad = [=](const LVec& q) {
        return LVec{dg(q.x * q.x, p[0]) * 2 * q.x, dg(q.y * q.y, p[1]) * 2 * q.y,
                    dg(q.z * q.z, p[2]) * 2 * q.z};
    };
    s.Fi = [=](const IL* a) {
        IL f{-1, -1};
        for (int i = 0; i < 3; ++i)
            f = iadd(f, IL{g(a[i].lo * a[i].lo, p[i]), g(a[i].hi * a[i].hi, p[i])});
        return iwiden(f, 16 * kEpsL * (f.hi + 2));
    };
    s.dFi = [=](const IL* a, const LD* sd) {
        IL r{0, 0};
        LD mag = 0;
        for (int i = 0; i < 3; ++i) {
            IL t = iscale(IL{2 * a[i].lo * dg(a[i].hi * a[i].hi, p[i]),
                             2 * a[i].hi * dg(a[i].lo * a[i].lo, p[i])},
                          sd[i]);
            r = iadd(r, t);
            mag += imag(t);
        }
        return iwiden(r, 16 * kEpsL * mag);
    };
    s.Fd = [=](const Vec3& q) { return (double)s.F(LVec{q.x(), q.y(), q.z()}); };
    s.box = AABB(Vec3::Constant(-1), Vec3::Constant(1));
    s.planes = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
    return s;
}

struct SqReference {
    std::vector<LD> roots;
    LD margin = 1e300;
};

/// Reference crossings with t in [tLo, inf), up to the end of the first inside interval
/// (long double), and the grazing margin. @p rho is the test's grazing margin: the
/// reference resolves the ray down to 10^-3 rho.
SqReference sqReference(const Ray& ray, const RefShape& sh, double tLo, double rho) {
    SqReference ref;
    const LD o[3] = {ray.o.x(), ray.o.y(), ray.o.z()};
    const LD d[3] = {ray.d.x(), ray.d.y(), ray.d.z()};
    auto at = [&](LD t) { return LVec{o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]}; };
    auto F = [&](LD t) { return sh.F(at(t)); };
    // |F| / |grad F|. On a symmetry plane where a term of F has a cusp (an exponent below 1)
    // the gradient's component across the plane is infinite; F has a minimum across the
    // plane there, and the surface is approached along it: that component is left out.
    auto dist = [&](LD t) {
        LVec p = at(t);
        LVec gr = sh.grad(p);
        LD g2 = 0;
        for (LD c : {gr.x, gr.y, gr.z})
            if (std::isfinite(c)) g2 += c * c;
        LD f = fabsl(sh.F(p));
        return g2 > 0 ? f / sqrtl(g2) : (f == 0 ? LD(0) : LD(1e300));
    };
    ref.margin = dist(tLo);
    if (!std::isfinite((double)ref.margin)) ref.margin = 0;
    // Chord of the box (slightly enlarged: F > 0 at its ends)
    LD lo = tLo, hi = 1e300L;
    for (int i = 0; i < 3; ++i) {
        LD bl = sh.box.lo[i] * (1 + 1e-9L), bh = sh.box.hi[i] * (1 + 1e-9L);
        if (d[i] == 0) {
            if (o[i] < bl || o[i] > bh) return ref;
            continue;
        }
        LD a = (bl - o[i]) / d[i], b = (bh - o[i]) / d[i];
        if (a > b) std::swap(a, b);
        lo = std::max(lo, a);
        hi = std::min(hi, b);
    }
    if (!(lo < hi)) return ref;
    // Pieces between the symmetry planes: on each, every coordinate keeps its sign
    std::vector<LD> cuts{lo, hi};
    for (const Vec3& n : sh.planes) {
        LD nd = (LD)n.x() * d[0] + (LD)n.y() * d[1] + (LD)n.z() * d[2];
        LD no = (LD)n.x() * o[0] + (LD)n.y() * o[1] + (LD)n.z() * o[2];
        if (nd != 0) {
            LD t = -no / nd;
            if (t > lo && t < hi) cuts.push_back(t);
        }
    }
    std::sort(cuts.begin(), cuts.end());
    LD dLen = sqrtl(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    LD wMin = 1e-3L * rho / dLen;
    // Ranges of |x|, |y|, |z| over t in [a, b], widened by the rounding of o + t d
    auto ranges = [&](LD a, LD b, IL* r) {
        for (int i = 0; i < 3; ++i) {
            LD xa = o[i] + a * d[i], xb = o[i] + b * d[i];
            LD slack = 4 * kEpsL * (fabsl(o[i]) + std::max(fabsl(a), fabsl(b)) * fabsl(d[i]));
            LD l = (xa * xb <= 0) ? 0 : std::min(fabsl(xa), fabsl(xb));
            r[i] = IL{std::max(LD(0), l - slack), std::max(fabsl(xa), fabsl(xb)) + slack};
        }
    };
    // Root of a sign change on [a, b] where F is monotone, to 10^-5 rho along the ray:
    // regula falsi with the Anderson-Bjoerck weights, bisection when the bracket shrinks slowly
    auto refine = [&](LD a, LD b, LD fa, LD fb) {
        LD tol = 1e-5L * rho / dLen;
        int side = 0, slow = 0;
        LD width = b - a;
        for (int it = 0; it < 300 && b - a > tol; ++it) {
            LD m = slow >= 3 ? 0.5L * (a + b) : a - fa * (b - a) / (fb - fa);
            if (!(m > a && m < b)) m = 0.5L * (a + b);
            if (!(m > a && m < b)) break;
            LD fm = F(m);
            if (fm == 0) return m;
            if ((fm < 0) == (fa < 0)) {
                if (side == -1) {
                    LD w = 1 - fm / fa;
                    fb *= w > 0 ? w : 0.5L;
                }
                a = m;
                fa = fm;
                side = -1;
            } else {
                if (side == 1) {
                    LD w = 1 - fm / fb;
                    fa *= w > 0 ? w : 0.5L;
                }
                b = m;
                fb = fm;
                side = 1;
            }
            if (b - a <= 0.5L * width) {
                width = b - a;
                slow = 0;
            } else {
                ++slow;
            }
        }
        LD m = a - fa * (b - a) / (fb - fa);
        return (m > a && m < b) ? m : 0.5L * (a + b);
    };
    auto dF = [&](LD t) {
        LVec gr = sh.grad(at(t));
        return gr.x * d[0] + gr.y * d[1] + gr.z * d[2];
    };
    // A local extremum of F on a cell where F has the sign sigma and dF/dt changes sign, into
    // the margin (golden section): a minimum of |F| (a near-tangency) or a maximum (the depth
    // of a thin inside or outside interval between two crossings)
    auto extremum = [&](LD a, LD b, LD sigma) {
        LD pa = sigma * dF(a), pb = sigma * dF(b);
        if ((pa < 0) == (pb < 0)) return;
        LD dir = pa < 0 ? 1 : -1;  // minimise dir |F|
        auto phi = [&](LD t) { return dir * sigma * F(t); };
        const LD g = 0.6180339887498948482L;
        LD x1 = b - g * (b - a), x2 = a + g * (b - a);
        LD f1 = phi(x1), f2 = phi(x2);
        for (int it = 0; it < 40 && x2 > x1; ++it) {
            if (f1 < f2) {
                b = x2;
                x2 = x1;
                f2 = f1;
                x1 = b - g * (b - a);
                f1 = phi(x1);
            } else {
                a = x1;
                x1 = x2;
                f1 = f2;
                x2 = a + g * (b - a);
                f2 = phi(x2);
            }
        }
        ref.margin = std::min(ref.margin, dist(0.5L * (x1 + x2)));
    };
    // A cell proven free of roots with |F| >= lb on it: if the ray may come within 2 rho of
    // the surface there and F may have an extremum inside, locate it (|F| > 1e-2 is far from
    // the surface for these shapes of size 1)
    auto noRoot = [&](LD a, LD b, LD sigma, LD lb, const IL* r, const LD* sd, const IL* dr) {
        if (lb > 1e-2L) return;
        // |grad F| <= G on the cell
        LD G = 0;
        for (int i = 0; i < 3; ++i) {
            LD e[3] = {0, 0, 0};
            e[i] = 1;
            G += imag(sh.dFi(r, e));
        }
        if (lb >= 2 * rho * G) return;
        IL dd = dr ? *dr : sh.dFi(r, sd);
        if (dd.lo > 0 || dd.hi < 0) return;  // monotone: no extremum inside
        extremum(a, b, sigma);
    };
    struct Cell {
        LD a, b, fa, fb;
    };
    std::vector<Cell> stack;
    LD sdPrev[3] = {0, 0, 0};
    // F at a sample point as the midpoint of its enclosure. Where the enclosure holds 0 the
    // sign is not known: the ray is within the rounding of the point of the surface there, and
    // the point goes into the margin
    auto sample = [&](LD t) {
        IL r[3];
        ranges(t, t, r);
        IL f = sh.Fi(r);
        if (!(f.lo > 0 || f.hi < 0)) ref.margin = std::min(ref.margin, dist(t));
        return f;
    };
    auto mid = [](const IL& f) { return 0.5L * (f.lo + f.hi); };
    // Records the root of a cell with a sign change; true once the reference is complete, at
    // the ray's first exit from the shape (after an entry only the exit's existence matters,
    // and the cell's midpoint stands for it)
    auto addRoot = [&](const Cell& c) {
        if (c.fa < 0 && !ref.roots.empty()) {
            ref.roots.push_back(0.5L * (c.a + c.b));
            return true;
        }
        ref.roots.push_back(refine(c.a, c.b, c.fa, c.fb));
        return c.fa < 0;
    };
    LD fB = mid(sample(cuts[0]));
    for (std::size_t k = 0; k + 1 < cuts.size(); ++k) {
        LD A = cuts[k], B = cuts[k + 1];
        LD fA = fB;
        fB = mid(sample(B));
        if (!(B > A)) continue;
        LD sd[3];
        LVec pm = at(0.5L * (A + B));
        LD pmv[3] = {pm.x, pm.y, pm.z};
        for (int i = 0; i < 3; ++i) sd[i] = (pmv[i] < 0 ? -1 : 1) * d[i];
        if (k > 0) {
            // F may have a kink on a symmetry plane: an extremum at the cut if the one-sided
            // derivatives may differ in sign
            IL r[3];
            ranges(A, A, r);
            IL dl = sh.dFi(r, sdPrev), dr = sh.dFi(r, sd);
            bool down = dl.hi < 0 && dr.hi<0, up = dl.lo> 0 && dr.lo > 0;
            if (!down && !up) ref.margin = std::min(ref.margin, dist(A));
        }
        std::copy(sd, sd + 3, sdPrev);
        stack.clear();
        stack.push_back({A, B, fA, fB});
        while (!stack.empty()) {
            // A grazing ray is not checked, and resolving it further can take as many cells as
            // its length over the width where the enclosures decide: along a generator of the
            // cone that e1 = 2 makes (F constant on it), 10^7 cells
            if (ref.margin < rho) return ref;
            Cell c = stack.back();
            stack.pop_back();
            bool same = (c.fa < 0) == (c.fb < 0);
            IL r[3];
            ranges(c.a, c.b, r);
            IL fr = sh.Fi(r);
            if (fr.lo > 0 || fr.hi < 0) {
                noRoot(c.a, c.b, fr.lo > 0 ? 1 : -1, fr.lo > 0 ? fr.lo : -fr.hi, r, sd, nullptr);
                continue;
            }
            IL dr = sh.dFi(r, sd);
            bool mono = dr.lo > 0 || dr.hi < 0;
            if (same && mono) continue;  // no root
            if (!same && mono) {
                // Exactly one root (the signs at the ends are known, or the ray is grazing)
                if (addRoot(c)) return ref;
                continue;
            }
            LD m = 0.5L * (c.a + c.b);
            IL fm{0, 0};
            bool haveFm = false;
            if (same && std::isfinite(dr.lo) && std::isfinite(dr.hi)) {
                // Mean-value form: F(t) in F(m) + dF/dt [a - m, b - m]
                fm = sample(m);
                haveFm = true;
                LD spread = std::max(-dr.lo, dr.hi) * std::max(m - c.a, c.b - m) * (1 + 8 * kEpsL);
                if (fm.lo - spread > 0 || fm.hi + spread < 0) {
                    bool pos = fm.lo - spread > 0;
                    noRoot(c.a, c.b, pos ? 1 : -1, pos ? fm.lo - spread : -(fm.hi + spread), r, sd,
                           &dr);
                    continue;
                }
            }
            if (!(c.b - c.a > wMin) || !(m > c.a && m < c.b)) {
                // Unresolved at 10^-3 rho: the ray is that close to the surface here
                ref.margin = std::min({ref.margin, dist(c.a), dist(m), dist(c.b)});
                if (same) continue;
                if (addRoot(c)) return ref;
                continue;
            }
            if (!haveFm) fm = sample(m);
            LD fmv = mid(fm);
            stack.push_back({m, c.b, fmv, c.fb});
            stack.push_back({c.a, m, c.fa, fmv});
        }
    }
    return ref;
}

template <typename Make, typename Test>
ShapeStats runSq(const char* name, int seed, int nRays, Make&& make, Test&& test) {
    ShapeStats st;
    st.name = name;
    for (int trial = 0; trial < nRays; ++trial) {
        Rng g(seed, trial);
        double scale = 1;
        std::vector<double> params;
        RefShape sh = make(g, scale, params);
        // An inside point by rejection in the box
        Vec3 pIn = Vec3::Zero();
        bool haveInside = false;
        for (int k = 0; k < 30 && !haveInside; ++k) {
            Vec3 c = g.inBox(sh.box.lo, sh.box.hi);
            if (sh.Fd(c) < -1e-3) {
                pIn = c;
                haveInside = true;
            }
        }
        bool inside = haveInside && g.chance(0.2);
        Ray ray = makeTestRay(g, Vec3::Zero(), scale, sh.box.hi / scale, inside, pIn);
        SqReference ref = sqReference(ray, sh, 0, grazingMargin(ray.o.norm(), scale));
        if (!inside && !ref.roots.empty() && g.chance(0.3)) {
            // Adversarial: tangent at the reference hit, offset along the normal
            LD t = ref.roots[0];
            Vec3 p = ray.o + (double)t * ray.d;
            LVec gr = sh.grad(LVec{p.x(), p.y(), p.z()});
            // Normalised in long double: the gradient may exceed the double range
            LD len = sqrtl(gr.x * gr.x + gr.y * gr.y + gr.z * gr.z);
            bool unit = std::isfinite(len) && len > 0;
            Vec3 n = unit ? Vec3((double)(gr.x / len), (double)(gr.y / len), (double)(gr.z / len))
                          : Vec3::Zero();
            if (unit) {
                Vec3 tangent = n.cross(g.unitVector()).normalized();
                p += (g.chance(0.5) ? 1 : -1) * std::pow(10.0, g.uniform(-15, -2)) * scale * n;
                ray.o = p - scale * std::pow(10.0, g.uniform(0.01, 6)) * tangent;
                ray.d = tangent * (g.chance(0.5) ? 1.0 : std::pow(10.0, g.uniform(-3, 3)));
                ref = sqReference(ray, sh, 0, grazingMargin(ray.o.norm(), scale));
            }
        }
        ShapeHit hit;
        bool got = test(ray, params, hit);
        ++st.rays;
        double on = ray.o.norm();
        if (got && !(std::isfinite(hit.t) && hit.p.allFinite())) ++st.nonFinite;
        if ((double)ref.margin < grazingMargin(on, scale)) {
            ++st.grazing;
            continue;
        }
        bool refHit = false;
        LD tRef = 0;
        for (LD t : ref.roots)
            if (t > 0) {
                refHit = true;
                tRef = t;
                break;
            }
        st.refHits += refHit;
        auto desc = [&] {
            std::ostringstream os;
            os.precision(17);
            os << "trial " << trial << " o=" << ray.o.transpose() << " d=" << ray.d.transpose()
               << " params";
            for (double x : params) os << " " << x;
            os << " tRef=" << (double)tRef << " t=" << (got ? hit.t : -1.0)
               << " margin/u(|o|+s)=" << (double)ref.margin / (kU * (on + scale));
            return os.str();
        };
        if (got != refHit) {
            (got ? st.falseHits : st.missed)++;
            st.fail(desc());
            continue;
        }
        if (!got) continue;
        LVec p{(LD)ray.o.x() + tRef * (LD)ray.d.x(), (LD)ray.o.y() + tRef * (LD)ray.d.y(),
               (LD)ray.o.z() + tRef * (LD)ray.d.z()};
        LVec gr = sh.grad(p);
        LD gn = sqrtl(gr.x * gr.x + gr.y * gr.y + gr.z * gr.z);
        LD dLen = ray.d.norm();
        LD cosT = fabsl(gr.x * ray.d.x() + gr.y * ray.d.y() + gr.z * ray.d.z()) / (gn * dLen);
        LD tErr = fabsl((LD)hit.t - tRef) * dLen * cosT / (kU * (on + scale));
        st.maxTError = std::max(st.maxTError, (double)tErr);
        LVec ph{hit.p.x(), hit.p.y(), hit.p.z()};
        LVec gh = sh.grad(ph);
        LD dist =
            fabsl(sh.F(ph)) / sqrtl(gh.x * gh.x + gh.y * gh.y + gh.z * gh.z) / (kU * (on + scale));
        st.maxDistError = std::max(st.maxDistError, (double)dist);
        if ((double)tErr > 256 || (double)dist > 256) st.fail("accuracy: " + desc());
    }
    return st;
}

}  // namespace

/// runSq on the superellipsoid traced by intersectSuperellipsoid, its exponents drawn by
/// @p pick(g, e1, e2).
template <typename Pick>
ShapeStats runSuperellipsoid(const char* name, int seed, int n, Pick&& pick) {
    return runSq(
        name, seed, n,
        [&](Rng& g, double& scale, std::vector<double>& params) {
            double e1 = 0, e2 = 0;
            pick(g, e1, e2);
            params = {e1, e2};
            scale = 1;
            return superellipsoidRef(e1, e2);
        },
        [](const Ray& r, const std::vector<double>& p, ShapeHit& h) {
            return intersectSuperellipsoid(r, p[0], p[1], 0, kInfinity, h);
        });
}

TEST_CASE("Superellipsoid against a long double interval reference", "[raymarch][superquadric]") {
    const int n = 100000;
    ShapeStats st = runSuperellipsoid("superellipsoid", 71, n, [](Rng& g, double& e1, double& e2) {
        e1 = g.logUniform(0.25, 2.5);
        e2 = g.logUniform(0.25, 2.5);
    });
    checkShapeStats(st, n / 10);
}

// Exponents whose powers 2 / e1, 2 / e2 and e2 / e1 are multiples of 1/4 (the exponents users
// type: e = 2, 1, 0.5, 0.25 ...), which superquadric.cpp evaluates by multiplications and square
// roots instead of pow; 4 and 8 make a non-convex star (2 / e = 0.5, 0.25).
TEST_CASE("Superellipsoid with exponents evaluated by multiplications",
          "[raymarch][superquadric]") {
    const int n = 50000;
    const double es[] = {0.25, 0.4, 0.5, 0.8, 1, 1.6, 2, 4, 8};
    ShapeStats st =
        runSuperellipsoid("superellipsoid k/4", 74, n, [&](Rng& g, double& e1, double& e2) {
            e1 = es[g.integer(0, 8)];
            e2 = es[g.integer(0, 8)];
        });
    checkShapeStats(st, n / 10);
}

// Exponents e1 >= e2 >= 2, where F is concave on each octant and superquadric.cpp traces the
// chord by tangents per octant instead of the general engine: random ones, the bench's star
// [2.5, 2.5] and e2 = 2 (|x|^a2 with a2 = 1: a kink, not an infinite slope, at x = 0).
TEST_CASE("Superellipsoid with concave exponents against a long double reference",
          "[raymarch][superquadric]") {
    const int n = 50000;
    ShapeStats st =
        runSuperellipsoid("superellipsoid concave", 75, n, [](Rng& g, double& e1, double& e2) {
            e2 = g.chance(0.2) ? 2.0 : g.logUniform(2, 8);
            e1 = g.chance(0.2) ? e2 : g.logUniform(e2, 8);
            if (g.chance(0.2)) e1 = e2 = 2.5;
        });
    checkShapeStats(st, n / 10);
}

// F and grad F by the ray tests' arithmetic (the normal at a hit) against the long double
// reference, at points in and around the box, exponents random and of the multiplication path.
TEST_CASE("Superellipsoid value and gradient against long double", "[raymarch][superquadric]") {
    const double es[] = {0.25, 0.4, 0.5, 0.8, 1, 1.6, 2, 4, 8};
    Rng g(75, 0);
    int checked = 0, declined = 0;
    double worstF = 0, worstG = 0;
    for (int trial = 0; trial < 200000; ++trial) {
        double e1 = g.chance(0.5) ? es[g.integer(0, 8)] : g.logUniform(0.1, 10);
        double e2 = g.chance(0.5) ? es[g.integer(0, 8)] : g.logUniform(0.1, 10);
        Vec3 p = g.inBox(Vec3::Constant(-1.5), Vec3::Constant(1.5));
        if (g.chance(0.1)) p[g.integer(0, 2)] = 0;  // on a symmetry plane
        RefShape ref = superellipsoidRef(e1, e2);
        double f = 0;
        Vec3 grad;
        if (!superellipsoidValueAndGradient(p, e1, e2, f, grad)) {
            ++declined;
            continue;
        }
        ++checked;
        LVec lp{p.x(), p.y(), p.z()};
        LD fRef = ref.F(lp);
        LVec gRef = ref.grad(lp);
        LD gn = sqrtl(gRef.x * gRef.x + gRef.y * gRef.y + gRef.z * gRef.z);
        // F relative to the magnitude of its terms (F + 2 bounds them); the gradient relative
        // to its norm, where the reference is finite
        LD errF = fabsl((LD)f - fRef) / (fabsl(fRef) + 2);
        REQUIRE(std::isfinite((double)gn));
        LD errG = sqrtl(sqr((LD)grad.x() - gRef.x) + sqr((LD)grad.y() - gRef.y) +
                        sqr((LD)grad.z() - gRef.z)) /
                  gn;
        worstF = std::max(worstF, (double)errF);
        worstG = std::max(worstG, (double)errG);
        INFO("e " << e1 << " " << e2 << " p " << p.transpose() << " errF " << (double)errF
                  << " errG " << (double)errG);
        // Rounding of |x|^a2 + |y|^a2 (at most 9 u) is amplified beta times by the outer power,
        // and a power's own error is at most 8 u (FixedPow::kMaxUlps)
        double bound = (64 + 16 * (e2 / e1) + 16 * (2 / e1)) * kU;
        REQUIRE(errF < bound);
        REQUIRE(errG < bound);
    }
    WARN("superellipsoid gradient: " << checked << " checked, " << declined << " declined; worst F "
                                     << worstF / kU << " u, gradient " << worstG / kU << " u");
    CHECK(checked > 150000);
}

TEST_CASE("Supertoroid against a long double interval reference", "[raymarch][superquadric]") {
    const int n = 100000;
    ShapeStats st = runSq(
        "supertoroid", 72, n,
        [](Rng& g, double& scale, std::vector<double>& params) {
            double R = 1, r = g.uniform(0.1, 0.7), e1 = g.logUniform(0.3, 2.5),
                   e2 = g.logUniform(0.3, 2.5);
            params = {R, r, e1, e2};
            scale = R + r;
            return supertoroidRef(R, r, e1, e2);
        },
        [](const Ray& r, const std::vector<double>& p, ShapeHit& h) {
            return intersectSupertoroid(r, p[0], p[1], p[2], p[3], 0, kInfinity, h);
        });
    checkShapeStats(st, n / 10);
}

TEST_CASE("Ratioquadric against a long double interval reference", "[raymarch][superquadric]") {
    const int n = 100000;
    ShapeStats st = runSq(
        "ratioquadric", 73, n,
        [](Rng& g, double& scale, std::vector<double>& params) {
            Vec3 e(g.uniform(0.05, 1), g.uniform(0.05, 1), g.uniform(0.05, 1));
            params = {e.x(), e.y(), e.z()};
            scale = 1;
            return ratioquadricRef(e);
        },
        [](const Ray& r, const std::vector<double>& p, ShapeHit& h) {
            return intersectRatioquadric(r, Vec3(p[0], p[1], p[2]), 0, kInfinity, h);
        });
    checkShapeStats(st, n / 10);
}
