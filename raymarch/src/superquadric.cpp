#include <blobtree/fields/interval.h>
#include <blobtree/raymarch/polynomial.h>
#include <blobtree/raymarch/slab.h>
#include <blobtree/raymarch/superquadric.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace blobtree {

namespace {

// ---------------------------------------------------------------------------------------
// Enclosures on a cell. Every function used below is monotone in |x|, |y|, |z| on a piece,
// so plain end-point evaluation encloses it; rounding is covered by widen().

struct Range {
    Real lo = 0, hi = 0;
};

inline Range entireRange() { return {-kInfinity, kInfinity}; }
inline bool isBad(const Range& r) { return std::isnan(r.lo) || std::isnan(r.hi); }
inline bool isZero(const Range& r) { return r.lo == 0 && r.hi == 0; }
inline Range add(const Range& a, const Range& b) { return {a.lo + b.lo, a.hi + b.hi}; }
/// Product; an exactly zero factor gives zero (a constant term has zero derivative even where
/// the other factor is unbounded).
inline Range mul(const Range& a, const Range& b) {
    if (isZero(a) || isZero(b)) return {0, 0};
    // An infinite end stands for "unbounded": 0 times it is 0, not NaN (interval.h)
    Real p[4] = {endpointProduct(a.lo, b.lo), endpointProduct(a.lo, b.hi),
                 endpointProduct(a.hi, b.lo), endpointProduct(a.hi, b.hi)};
    for (Real v : p)
        if (std::isnan(v)) return entireRange();
    return {std::min({p[0], p[1], p[2], p[3]}), std::max({p[0], p[1], p[2], p[3]})};
}
inline Range scale(const Range& a, Real s) {
    if (s == 0) return {0, 0};
    return s > 0 ? Range{a.lo * s, a.hi * s} : Range{a.hi * s, a.lo * s};
}
/// x^e for a range of non-negative x (monotone in x; e may be negative).
inline Range powRange(const Range& a, Real e) {
    Real l = powZeroSafe(a.lo, e), h = powZeroSafe(a.hi, e);
    return e >= 0 ? Range{l, h} : Range{h, l};
}
/// Widens by gamma(32) times @p mag (a bound on the magnitude of the summed terms).
inline Range widen(const Range& r, Real mag) {
    Real w = gamma(32) * mag;
    return {r.lo - w, r.hi + w};
}
inline Real sgn(Real x) { return std::copysign(Real(1), x); }

/// x^(e - 1) for x >= 0 given xe = x^e: xe / x where that quotient is a positive finite number
/// (one rounding more than pow; used only for derivatives, which guide safeguarded Newton steps
/// and first-order error estimates), else pow itself (x = 0, underflow, overflow).
inline Real powLess1(Real x, Real xe, Real e) {
    if (x > 0 && xe > 0) {
        Real r = xe / x;
        if (r > 0 && std::isfinite(r)) return r;
    }
    return powZeroSafe(x, e - 1);
}

/// x^e for x >= 0 with e fixed in advance. Where e is a multiple of 1/4 up to 64, by square
/// roots and multiplications: x^e = x^q s^r with q = floor(e), s = x^(1/4), r = 4 (e - q),
/// x^q by binary powering, x^(1/2) and x^(1/4) by sqrt. That is used only where its relative
/// error bound (counted at construction in units of u, as below) is at most kMaxUlps, a few
/// times std::pow's. The exponents 2 / e of typical superellipsoids (e = 2, 1, 0.5, 0.4, 0.25:
/// 1, 2, 4, 5, 8; e = 1.6, 0.8: 1.25, 2.5) all take the multiplications, at a tenth of pow's
/// cost. Other exponents up to kMaxLogExponent by exp2(e log2 x), two thirds of pow's
/// instructions. With log2 and exp2 within an ulp (2 u), y = e log2 x is within 3 u relative
/// and 2^y then within (3 |y| ln 2 + 2) u = (3 e |ln x| + 2) u relative: for x <= 1, as near
/// the surface (where every term of F is at most 1), that is below (3 / e_nat + 2) u ~ 3.1 u
/// of 1 in absolute terms (x^e e |ln x| <= 1 / e_nat, e_nat = 2.718...), as pow's own error
/// of 2 u is in those terms; for x <= 2 (the sum |x|^a2 + |y|^a2 in the box) below
/// (2.1 e + 2) u relative. Larger exponents use std::pow.
/// Error counts: a product adds the errors of its factors and one rounding; sqrt halves its
/// argument's error and adds a half (it is correctly rounded).
class FixedPow {
  public:
    static constexpr Real kMaxUlps = 8;
    static constexpr Real kMaxLogExponent = 16;

    explicit FixedPow(Real e) : m_e(e), m_viaLog(e > 0 && e <= kMaxLogExponent) {
        Real k = 4 * e;
        if (!(k >= 0 && k <= 256 && k == std::floor(k))) return;
        int ki = int(k);
        m_q = ki / 4;
        m_r = ki % 4;
        Real err = powerError(m_q);
        if (m_r != 0) {
            Real rootErr = m_r == 2 ? 0.5 : 0.75;    // sqrt x; sqrt(sqrt x)
            if (m_r == 3) rootErr = 0.5 + 0.75 + 1;  // sqrt x * sqrt(sqrt x)
            err = m_q == 0 ? rootErr : err + rootErr + 1;
        }
        m_fast = err <= kMaxUlps;
    }
    [[gnu::always_inline]] Real operator()(Real x) const {
        if (!m_fast) return general(x);
        Real y = power(x, m_q);
        if (m_r == 0) return y;
        Real h = std::sqrt(x);
        Real root = m_r == 2 ? h : std::sqrt(h);
        if (m_r == 3) root *= h;
        return m_q == 0 ? root : y * root;
    }

  private:
    /// Exponents off the multiplications
    Real general(Real x) const {
        // 0^e as pow gives it, without the division by zero of log2(0) or pow(0, e < 0)
        if (x == 0) return m_e > 0 ? 0 : (m_e == 0 ? 1 : kInfinity);
        return m_viaLog ? std::exp2(m_e * std::log2(x)) : std::pow(x, m_e);
    }
    /// x^n by binary powering (x^0 = 1)
    static Real power(Real x, int n) {
        Real result = 1, base = x;
        bool any = false;
        while (n > 0) {
            if (n & 1) {
                result = any ? result * base : base;
                any = true;
            }
            n >>= 1;
            if (n > 0) base *= base;
        }
        return result;
    }
    /// The error bound of power(x, n) for an exact x, in units of u
    static Real powerError(int n) {
        Real result = 0, base = 0;
        bool any = false;
        while (n > 0) {
            if (n & 1) {
                result = any ? result + base + 1 : base;
                any = true;
            }
            n >>= 1;
            if (n > 0) base = 2 * base + 1;
        }
        return result;
    }

    Real m_e;
    bool m_viaLog;  ///< not m_fast: exp2(e log2 x)
    int m_q = 0, m_r = 0;
    bool m_fast = false;
};

/// Ranges of |x|, |y|, |z| over a cell and at its two ends, and the signs of x, y, z on its
/// piece.
struct Cell {
    Range a[3];
    Range end[2][3];
    Real sign[3] = {1, 1, 1};
};

inline Real magnitude(const Range& r) { return std::max(std::fabs(r.lo), std::fabs(r.hi)); }

/// Ranges of |x| / N and |y| / N over a cell, N = (|x|^p + |y|^p)^(1/p). On a piece the ratio
/// |y| / |x| is monotone in s (a ratio of linear functions of constant sign), so its range
/// comes from the cell's ends; |x| / N = (1 + (|y| / |x|)^p)^(-1/p) and |y| / N likewise.
/// These factors of the gradient of N vary only as fast as the direction of (x, y), where
/// |x|^(p-1) and N^(1-p) separately vary much faster.
inline void normRatios(const Cell& c, Real p, Range& rx, Range& ry) {
    // Range of |y| / |x| at an end (its ranges of |x| and |y| cover rounding)
    auto ratio = [](const Range& x, const Range& y) {
        return Range{y.lo / x.hi, x.lo > 0 ? y.hi / x.lo : kInfinity};
    };
    Range q0 = ratio(c.end[0][0], c.end[0][1]), q1 = ratio(c.end[1][0], c.end[1][1]);
    Real qlo = std::min(q0.lo, q1.lo), qhi = std::max(q0.hi, q1.hi);
    // x or y may pass through 0 on the cell (a cut rounded to the wrong side)
    if (c.a[0].lo == 0) qhi = kInfinity;
    if (c.a[1].lo == 0) qlo = 0;
    if (std::isnan(qlo) || std::isnan(qhi)) {
        rx = ry = Range{0, 1};
        return;
    }
    auto f = [p](Real q) { return std::pow(1 + std::pow(q, p), -1 / p); };  // decreasing
    rx = Range{f(qhi), f(qlo)};
    auto inverse = [](Real q) { return q == 0 ? kInfinity : 1 / q; };  // q >= 0
    ry = Range{f(inverse(qlo)), f(inverse(qhi))};
    // Rounding of pow and of the divisions
    Real w = gamma(8);
    rx = Range{rx.lo * (1 - w), std::min(Real(1), rx.hi * (1 + w))};
    ry = Range{ry.lo * (1 - w), std::min(Real(1), ry.hi * (1 + w))};
}

/// Range of |x|^p + |y|^p over a cell.
inline Range planarPowerSum(const Cell& c, Real p) {
    return add(powRange(c.a[0], p), powRange(c.a[1], p));
}

/// Ranges of (|x| / N)^(p-1) sx dx and (|y| / N)^(p-1) sy dy over a cell: the terms of the
/// derivative of N along d (N as in normRatios; sx, sy the signs of x, y on the cell's piece).
inline void normDerivativeTerms(const Cell& c, Real p, const Vec3& d, Range& gx, Range& gy) {
    Range rx, ry;
    normRatios(c, p, rx, ry);
    gx = scale(powRange(rx, p - 1), c.sign[0] * d.x());
    gy = scale(powRange(ry, p - 1), c.sign[1] * d.y());
}

// ---------------------------------------------------------------------------------------
// The three shapes: value, value and derivative along d, and enclosures.

struct SuperellipsoidF {
    Real a1, a2, beta;  // 2/e1, 2/e2, e2/e1
    FixedPow pow1, pow2, powBeta;

    SuperellipsoidF(Real e1, Real e2)
        : a1(2 / e1), a2(2 / e2), beta(e2 / e1), pow1(a1), pow2(a2), powBeta(beta) {}
    AABB box() const { return AABB(Vec3::Constant(-1), Vec3::Constant(1)); }
    static constexpr bool kMayBeConvex = true;
    /// F is convex for e1, e2 <= 2: N = (|x|^a2 + |y|^a2)^(1/a2) is a norm for a2 >= 1, and
    /// F = N^a1 + |z|^a1 - 1 is a sum of convex functions for a1 >= 1.
    bool convex() const { return a1 >= 1 && a2 >= 1; }
    static constexpr bool kMayBeConcave = true;
    /// F is concave wherever x, y and z keep their signs for e1 >= e2 >= 2: |x|^a2 and
    /// |y|^a2 are concave in (|x|, |y|) for a2 <= 1, so is their sum S, and S^beta for
    /// beta = a1 / a2 <= 1 (concave and nondecreasing of concave), and |z|^a1 for a1 <= 1.
    bool concave() const { return a1 <= 1 && a2 <= 1 && beta <= 1; }
    int planes(Vec3* n) const {
        n[0] = Vec3(1, 0, 0);
        n[1] = Vec3(0, 1, 0);
        n[2] = Vec3(0, 0, 1);
        n[3] = Vec3(1, -1, 0);
        n[4] = Vec3(1, 1, 0);
        return 5;
    }
    Real value(const Vec3& p) const {
        Real u = pow2(std::fabs(p.x())), v = pow2(std::fabs(p.y()));
        return powBeta(u + v) + pow1(std::fabs(p.z())) - 1;
    }
    void valueAndDerivative(const Vec3& p, const Vec3& d, Real& f, Real& df) const {
        Vec3 g;
        f = valueAndGradient(p, g);
        df = g.dot(d);
    }
    /// F and its gradient: dF/dx = a1 (h / S) (|x|^a2 / |x|) sgn x with S = |x|^a2 + |y|^a2,
    /// h = S^beta (d S^beta / dx = beta S^(beta-1) a2 |x|^(a2-1) sgn x), likewise y, and
    /// dF/dz = a1 |z|^(a1-1) sgn z.
    Real valueAndGradient(const Vec3& p, Vec3& g) const {
        Real ax = std::fabs(p.x()), ay = std::fabs(p.y()), az = std::fabs(p.z());
        Real u = pow2(ax), v = pow2(ay);
        Real h = powBeta(u + v), w = pow1(az);
        Real c = a1 * powLess1(u + v, h, beta);
        g = Vec3(c * powLess1(ax, u, a2) * sgn(p.x()), c * powLess1(ay, v, a2) * sgn(p.y()),
                 a1 * powLess1(az, w, a1) * sgn(p.z()));
        return h + w - 1;
    }
    Range valueRange(const Cell& c) const {
        Range h = powRange(planarPowerSum(c, a2), beta), w = powRange(c.a[2], a1);
        Range f{h.lo + w.lo - 1, h.hi + w.hi - 1};
        return widen(f, h.hi + w.hi + 1);
    }
    /// dF/ds = a1 N^(a1-1) ((|x|/N)^(a2-1) sx dx + (|y|/N)^(a2-1) sy dy) + a1 |z|^(a1-1) sz dz
    /// with N = (|x|^a2 + |y|^a2)^(1/a2) (so that h = N^a1), s the signs on the piece.
    Range derivativeRange(const Cell& c, const Vec3& d) const {
        Range gx, gy;
        normDerivativeTerms(c, a2, d, gx, gy);
        Range n = powRange(planarPowerSum(c, a2), 1 / a2);
        Range f = scale(powRange(n, a1 - 1), a1);
        Range dh = mul(f, add(gx, gy));
        Range dw = scale(powRange(c.a[2], a1 - 1), a1 * c.sign[2] * d.z());
        Range r = add(dh, dw);
        if (isBad(r)) return entireRange();
        return widen(r, magnitude(f) * (magnitude(gx) + magnitude(gy)) + magnitude(dw));
    }
};

struct SupertoroidF {
    Real major, minor, a1, a2;  // 2/e1, 2/e2

    SupertoroidF(Real R, Real r, Real e1, Real e2) : major(R), minor(r), a1(2 / e1), a2(2 / e2) {}
    static constexpr bool kMayBeConvex = false;  // the hole
    static constexpr bool kMayBeConcave = false;
    AABB box() const {
        Real ext = major + minor;
        return AABB(Vec3(-ext, -ext, -minor), Vec3(ext, ext, minor));
    }
    int planes(Vec3* n) const {
        n[0] = Vec3(1, 0, 0);
        n[1] = Vec3(0, 1, 0);
        n[2] = Vec3(0, 0, 1);
        n[3] = Vec3(1, -1, 0);
        n[4] = Vec3(1, 1, 0);
        return 5;
    }
    Real value(const Vec3& p) const {
        Real s = std::pow(std::pow(std::fabs(p.x()), a2) + std::pow(std::fabs(p.y()), a2), 1 / a2);
        return std::pow(std::fabs(s - major) / minor, a1) + std::pow(std::fabs(p.z()) / minor, a1) -
               1;
    }
    void valueAndDerivative(const Vec3& p, const Vec3& d, Real& f, Real& df) const {
        Real ax = std::fabs(p.x()), ay = std::fabs(p.y()), az = std::fabs(p.z());
        Real ux = std::pow(ax, a2), uy = std::pow(ay, a2);
        Real uv = ux + uy;
        Real s = std::pow(uv, 1 / a2);
        Real q = std::fabs(s - major) / minor, zr = az / minor;
        Real fq = std::pow(q, a1), fz = std::pow(zr, a1);
        f = fq + fz - 1;
        Real ds = powLess1(uv, s, 1 / a2) * (powLess1(ax, ux, a2) * sgn(p.x()) * d.x() +
                                             powLess1(ay, uy, a2) * sgn(p.y()) * d.y());
        df =
            a1 / minor *
            (powLess1(q, fq, a1) * sgn(s - major) * ds + powLess1(zr, fz, a1) * sgn(p.z()) * d.z());
    }
    /// Range of |s - R| / r for a range of s.
    Range radialRange(const Range& s) const {
        Range q;
        if (s.lo <= major && major <= s.hi)
            q = {0, std::max(major - s.lo, s.hi - major)};
        else if (s.lo > major)
            q = {s.lo - major, s.hi - major};
        else
            q = {major - s.hi, major - s.lo};
        return scale(q, 1 / minor);
    }
    /// Range of s = (|x|^a2 + |y|^a2)^(1/a2) over a cell, widened for rounding, clamped to s >= 0.
    Range planarRadius(const Cell& c) const {
        Range s = widen(powRange(planarPowerSum(c, a2), 1 / a2), major + minor);
        s.lo = std::max(Real(0), s.lo);
        return s;
    }
    Range valueRange(const Cell& c) const {
        Range q = powRange(radialRange(planarRadius(c)), a1);
        Range w = powRange(scale(c.a[2], 1 / minor), a1);
        Range f{q.lo + w.lo - 1, q.hi + w.hi - 1};
        return widen(f, q.hi + w.hi + 1);
    }
    /// dF/ds = a1 / r ((|s - R| / r)^(a1-1) sign(s - R) ds + (|z| / r)^(a1-1) sz dz) with
    /// ds = (|x|/s)^(a2-1) sx dx + (|y|/s)^(a2-1) sy dy (s the signs on the piece).
    Range derivativeRange(const Cell& c, const Vec3& d) const {
        Range gx, gy;
        normDerivativeTerms(c, a2, d, gx, gy);
        Range ds = widen(add(gx, gy), magnitude(gx) + magnitude(gy));
        Range s = planarRadius(c);
        Range sign = (s.lo <= major && major <= s.hi)
                         ? Range{-1, 1}
                         : (s.lo > major ? Range{1, 1} : Range{-1, -1});
        Range q = radialRange(s);
        Range dq = mul(scale(powRange(q, a1 - 1), a1 / minor), mul(sign, ds));
        Range dz =
            scale(powRange(scale(c.a[2], 1 / minor), a1 - 1), a1 / minor * c.sign[2] * d.z());
        Range r = add(dq, dz);
        if (isBad(r)) return entireRange();
        return widen(r, magnitude(dq) + magnitude(dz));
    }
};

struct RatioquadricF {
    Real p[3];

    explicit RatioquadricF(const Vec3& e) : p{e.x(), e.y(), e.z()} {}
    static constexpr bool kMayBeConvex = false;  // g_p(x^2) saturates for p < 1
    static constexpr bool kMayBeConcave = false;
    AABB box() const { return AABB(Vec3::Constant(-1), Vec3::Constant(1)); }
    int planes(Vec3* n) const {
        n[0] = Vec3(1, 0, 0);
        n[1] = Vec3(0, 1, 0);
        n[2] = Vec3(0, 0, 1);
        return 3;
    }
    static Real g(Real u, Real pp) { return u / (pp + (1 - pp) * u); }
    static Real dg(Real u, Real pp) { return pp / sqr(pp + (1 - pp) * u); }
    Real value(const Vec3& x) const {
        return g(x.x() * x.x(), p[0]) + g(x.y() * x.y(), p[1]) + g(x.z() * x.z(), p[2]) - 1;
    }
    void valueAndDerivative(const Vec3& x, const Vec3& d, Real& f, Real& df) const {
        f = -1;
        df = 0;
        for (int i = 0; i < 3; ++i) {
            Real u = x[i] * x[i];
            f += g(u, p[i]);
            df += dg(u, p[i]) * 2 * x[i] * d[i];
        }
    }
    Range valueRange(const Cell& c) const {
        Range f{-1, -1};
        for (int i = 0; i < 3; ++i) {
            Real ulo = sqr(c.a[i].lo), uhi = sqr(c.a[i].hi);
            f = add(f, Range{g(ulo, p[i]), g(uhi, p[i])});
        }
        return widen(f, f.hi + 2);
    }
    Range derivativeRange(const Cell& c, const Vec3& d) const {
        Range r{0, 0};
        Real mag = 0;
        for (int i = 0; i < 3; ++i) {
            Real ulo = sqr(c.a[i].lo), uhi = sqr(c.a[i].hi);
            // g' decreases in u, 2|x| increases: both non-negative
            Range term = scale(Range{dg(uhi, p[i]) * 2 * c.a[i].lo, dg(ulo, p[i]) * 2 * c.a[i].hi},
                               c.sign[i] * d[i]);
            r = add(r, term);
            mag += magnitude(term);
        }
        if (isBad(r)) return entireRange();
        return widen(r, mag);
    }
};

// ---------------------------------------------------------------------------------------
// The crossing engine

/// Cells examined per chord before the remaining ones are treated as narrow.
constexpr int kCellBudget = 4096;

/// The part of the ray inside the shape's box, with the origin moved to the box entry.
struct Chord {
    Vec3 o = Vec3::Zero();
    Vec3 d = Vec3::Zero();
    Real tEnter = 0;        ///< t of the shifted origin
    Real sLo = 0, sHi = 0;  ///< [tMin, tMax] clipped to the box, in s = t - tEnter
    Real diag = 0;
    /// Width below which a cell is not split: 16 u diag / |d|, the grazing width
    Real minWidth = 0;
    bool startsOnBox = false;  ///< sLo is the box entry (not clipped by tMin)
    bool endsOnBox = false;    ///< sHi is the box exit (not clipped by tMax)
    bool valid = false;
};

template <typename Shape>
Chord makeChord(const Ray& ray, const Shape& shape, Real tMin, Real tMax) {
    Chord ch;
    AABB box = shape.box();
    Real b0 = 0, b1 = 0;
    if (!intersectAABB(ray, box, -kInfinity, kInfinity, b0, b1)) return ch;
    if (!std::isfinite(b0) || !std::isfinite(b1)) return ch;
    Real lo = std::max(b0, tMin), hi = std::min(b1, tMax);
    if (!(lo <= hi)) return ch;
    ch.o = ray.o + b0 * ray.d;
    ch.d = ray.d;
    ch.tEnter = b0;
    ch.sLo = lo - b0;
    ch.sHi = hi - b0;
    ch.diag = box.diagonal();
    ch.minWidth = 16 * kMachineEpsilon * ch.diag / ray.d.norm();
    ch.startsOnBox = lo == b0;
    ch.endsOnBox = hi == b1;
    ch.valid = true;
    return ch;
}

/// Ranges of |x|, |y|, |z| over the points o + s d, s in [a, b], widened by the rounding of
/// the computed end points (a = b gives a point).
inline void coordinateRanges(const Vec3& o, const Vec3& d, Real a, Real b, Cell& cell) {
    Vec3 pa = o + a * d, pb = o + b * d;
    Real sm = std::max(std::fabs(a), std::fabs(b));
    for (int i = 0; i < 3; ++i) {
        Real slack = 2 * kMachineEpsilon * (std::fabs(o[i]) + sm * std::fabs(d[i]));
        Real xa = std::fabs(pa[i]), xb = std::fabs(pb[i]);
        Real lo = (pa[i] * pb[i] <= 0) ? 0 : std::min(xa, xb);
        cell.a[i] = Range{std::max(Real(0), lo - slack), std::max(xa, xb) + slack};
        cell.end[0][i] = Range{std::max(Real(0), xa - slack), xa + slack};
        cell.end[1][i] = Range{std::max(Real(0), xb - slack), xb + slack};
    }
}

/// A root of a convex f between a point x outside the solid (fx = f(x) > 0, dfx = f'(x)) and a
/// point m inside it (fm = f(m) < 0), by Newton's method from x: the tangent lies below a convex
/// f, so every iterate stays on x's side of the root and approaches it monotonically, without
/// the bisections a two-sided bracket needs. Stops when f is no longer positive (the root, within
/// the rounding of f) or the step no longer moves x. A step that would not land strictly between
/// x and m (rounding where f' is tiny), or more than 12 steps (Newton converges only linearly
/// near a double root, a ray that barely enters the solid), hand the bracket to refineRoot.
template <typename FD>
Real convexRoot(Real x, Real fx, Real dfx, Real m, Real fm, FD&& fd) {
    for (int it = 0; it < 12 && fx > 0; ++it) {
        if (dfx == 0) break;
        Real next = x - fx / dfx;
        if (next == x) return x;
        if (!((next - x) * (m - next) > 0)) break;
        x = next;
        fd(x, fx, dfx);
    }
    if (!(fx > 0)) return x;
    return refineRoot(x, m, fx, fm, fd, 0);
}

/// The part of a chord inside a shape whose F is convex, found without the general engine.
/// Along the ray f(s) = F(o + s d) is then convex, so {f < 0} is one open interval: the chord
/// holds at most two crossings, and no split at the symmetry planes is needed (they only make
/// the terms of F monotone for the enclosures of the general engine).
/// - The chord's ends L, R give f and f'. As in the general engine, a negative F at the box
///   entry (exit) is that point rounded into the solid: the ray crosses the surface there.
/// - A sign change between L and R is one crossing (convexRoot from the end outside).
/// - With f >= 0 at both ends, the tangents at the two ends bound f from below. Where they meet,
///   at s*, their common value v* is the least value that bound allows on [L, R]: v* above the
///   rounding of f and f' proves the ray misses the solid. Otherwise f(s*) < 0 is a point inside,
///   with one crossing on each side; else s* replaces the end on its side of the minimum (by the
///   sign of f'(s*)) and the tangents are drawn again (Kelley's cutting planes, in one
///   dimension; a midpoint where the bracket has not halved in three steps). f' >= 0 at the left
///   end (f nondecreasing from there), or f' <= 0 at the right one, also proves a miss. The
///   search ends as a miss when [L, R] narrows to the grazing width of the general engine
///   (minWidth: the ray passes within rounding of a tangency).
/// The result: in[0] < in[1] (or in[0] == in[1] only where both are crossings), with startIn
/// (endIn) set when the chord starts (ends) inside, in[0] = L (in[1] = R) then; an entry
/// crossing is in[0] > L, or in[0] = L on the box entry. With @p firstOnly the exit is not
/// refined once the entry crossing passes @p accept and lies before a point found inside
/// (in[1] is then NaN, and in[1] > in[0] is known).
struct ConvexSpan {
    enum class Status { Fallback, Empty, Span } status = Status::Empty;
    Real in[2] = {0, 0};
    bool startIn = false, endIn = false;
};

template <typename Shape, typename Accept>
ConvexSpan convexSpan(const Chord& ch, const Shape& shape, Real minWidth, bool firstOnly,
                      Accept&& accept) {
    const Vec3& o = ch.o;
    const Vec3& d = ch.d;
    bool finite = true;
    auto fd = [&](Real x, Real& f, Real& df) {
        shape.valueAndDerivative(o + x * d, d, f, df);
        if (!std::isfinite(f) || !std::isfinite(df)) finite = false;
    };
    ConvexSpan span;
    const Real L = ch.sLo, R = ch.sHi;
    Real fl = 0, dl = 0, fr = 0, dr = 0;
    fd(L, fl, dl);
    fd(R, fr, dr);
    if (!finite) {
        span.status = ConvexSpan::Status::Fallback;
        return span;
    }
    span.startIn = fl < 0;
    span.endIn = fr < 0;
    const Real nan = std::numeric_limits<Real>::quiet_NaN();
    if (span.startIn || span.endIn) {
        span.status = ConvexSpan::Status::Span;
        span.in[0] = span.startIn ? L : convexRoot(L, fl, dl, R, fr, fd);
        bool entryTaken = firstOnly && !span.startIn && accept(span.in[0]);
        span.in[1] = span.endIn ? R : (entryTaken ? nan : convexRoot(R, fr, dr, L, fl, fd));
    } else {
        Real l = L, r = R;
        Real width = r - l;
        int sinceHalving = 0;
        for (int it = 0; it < 200; ++it) {
            if (!(dl < 0 && dr > 0) || !(r - l > minWidth)) break;
            // The tangents at l and r meet at l + x
            Real x = (fl - fr + dr * (r - l)) / (dr - dl);
            Real vStar = fl + dl * x;
            // Rounding of f (its terms are at most f + 2 in magnitude) and of f' (relative)
            Real err =
                gamma(32) * (fl + fr + 4) + gamma(16) * (std::fabs(dl) + std::fabs(dr)) * (r - l);
            if (vStar > err) break;
            Real m = l + x;
            if (!(m > l && m < r) || sinceHalving >= 3) m = 0.5 * (l + r);
            Real fm = 0, dm = 0;
            fd(m, fm, dm);
            if (!finite) break;
            if (fm < 0) {
                span.status = ConvexSpan::Status::Span;
                span.in[0] = convexRoot(l, fl, dl, m, fm, fd);
                // (in[0] < m makes in[1] >= m > in[0] without computing it)
                bool entryTaken = firstOnly && span.in[0] < m && accept(span.in[0]);
                span.in[1] = entryTaken ? nan : convexRoot(r, fr, dr, m, fm, fd);
                break;
            }
            if (dm < 0) {
                l = m;
                fl = fm;
                dl = dm;
            } else if (dm > 0) {
                r = m;
                fr = fm;
                dr = dm;
            } else {
                break;  // the minimum, f >= 0 there
            }
            if (r - l <= 0.5 * width) {
                width = r - l;
                sinceHalving = 0;
            } else {
                ++sinceHalving;
            }
        }
    }
    if (!finite) span.status = ConvexSpan::Status::Fallback;
    return span;
}

/// The crossings s (ascending) of a chord of a shape whose F is concave wherever x, y and z
/// keep their signs (concave()), found without the general engine. The chord is cut at the
/// planes x = 0, y = 0, z = 0 only; on each piece f(s) = F(o + s d) is concave, so {f >= 0}
/// (the outside) is one interval and the piece holds at most two crossings:
/// - f < 0 at one end and f >= 0 at the other: one crossing (refineRoot on the piece, from the
///   Newton step at the end inside, which for a concave f lands between that end and the root).
/// - f >= 0 at both ends: f >= 0 on the piece (a concave f lies above its chord), none.
/// - f < 0 at both ends: the tangents at the ends bound f from above (Kelley's cutting planes
///   as in convexSpan, mirrored). Where they meet, their common value v* is the largest value
///   that bound allows: v* below minus the rounding of f and f' proves the piece is inside.
///   Otherwise f(s*) >= 0 is a point outside, with one crossing on each side; else s* replaces
///   the end on its side of the maximum (by the sign of f'(s*)) and the tangents are drawn
///   again (a midpoint where the bracket has not halved in three steps). f' <= 0 at the left
///   end, or f' >= 0 at the right one, also proves the piece inside. The search ends without a
///   crossing when the piece narrows to the grazing width (minWidth) of the general engine.
/// An end of a piece at a cut has no tangent (there f' is infinite for an exponent below 1, or
/// its sign is that of the neighbouring piece); nor has an end whose coordinates do not all
/// have the piece's signs (rounding next to a plane). A missing tangent bounds nothing: with
/// one tangent the bound is that line's value at the other end, with none the piece is halved.
/// As in the general engine, a negative F at the box entry (exit) is a crossing there.
/// With @p firstOnly the pieces after the first whose crossings pass @p accept are skipped.
/// @return false (and @p out undefined) where a value or an interior point's derivative is
/// not finite, or an interior point falls on the wrong side of a plane: the general engine
/// takes the chord then.
template <typename Shape, typename Accept>
bool concaveCrossings(const Chord& ch, const Shape& shape, bool firstOnly, Accept&& accept,
                      RayCrossings& out) {
    const Vec3& o = ch.o;
    const Vec3& d = ch.d;
    auto FD = [&](Real s, Real& f, Real& df) { shape.valueAndDerivative(o + s * d, d, f, df); };
    // f and f' at s; true if f' is a tangent's slope on the piece of signs @p sign
    auto sample = [&](Real s, const Real* sign, Real& f, Real& df) {
        Vec3 p = o + s * d;
        shape.valueAndDerivative(p, d, f, df);
        if (!std::isfinite(df)) return false;
        for (int i = 0; i < 3; ++i)
            if (!(p[i] * sign[i] > 0)) return false;
        return true;
    };
    Real cuts[5];
    int nc = 0;
    cuts[nc++] = ch.sLo;
    for (int i = 0; i < 3; ++i) {
        if (d[i] == 0) continue;
        Real s = -o[i] / d[i];
        if (s > ch.sLo && s < ch.sHi) cuts[nc++] = s;
    }
    cuts[nc++] = ch.sHi;
    for (int i = 1; i < nc; ++i)
        for (int j = i; j > 0 && cuts[j] < cuts[j - 1]; --j) std::swap(cuts[j], cuts[j - 1]);
    Real fc[5];
    for (int k = 0; k < nc; ++k) fc[k] = shape.value(o + cuts[k] * d);
    for (int k = 0; k < nc; ++k)
        if (!std::isfinite(fc[k])) return false;
    out.clear();
    if (ch.startsOnBox && fc[0] < 0) out.push_back(ch.sLo);
    auto accepted = [&] {
        for (Real s : out)
            if (accept(s)) return true;
        return false;
    };
    for (int k = 0; k + 1 < nc && !(firstOnly && accepted()); ++k) {
        Real l = cuts[k], r = cuts[k + 1];
        if (!(r > l)) continue;
        Real fl = fc[k], fr = fc[k + 1];
        bool inL = fl < 0, inR = fr < 0;
        if (!inL && !inR) continue;
        Vec3 pm = o + (0.5 * l + 0.5 * r) * d;
        Real sign[3];
        for (int i = 0; i < 3; ++i) sign[i] = pm[i] >= 0 ? 1 : -1;
        // Tangents at the chord's ends only (see above)
        Real dl = 0, dr = 0;
        bool tl = k == 0 && sample(l, sign, fl, dl);
        bool tr = k + 2 == nc && sample(r, sign, fr, dr);
        if (inL != inR) {
            Real start = std::numeric_limits<Real>::quiet_NaN();
            if (inL && tl && dl > 0) start = l - fl / dl;
            if (inR && tr && dr < 0) start = r - fr / dr;
            out.push_back(refineRoot(l, r, fl, fr, FD, 0, start));
            continue;
        }
        Real width = r - l;
        int sinceHalving = 0;
        for (int it = 0; it < 200; ++it) {
            if (!(r - l > ch.minWidth) || (tl && !(dl > 0)) || (tr && !(dr < 0))) break;
            Real m = 0.5 * (l + r), vStar = kInfinity, slopes = 0;
            if (tl && tr) {
                // The tangents at l and r meet at l + x
                Real x = (fr - fl - dr * (r - l)) / (dl - dr);
                vStar = fl + dl * x;
                if (l + x > l && l + x < r && sinceHalving < 3) m = l + x;
                slopes = dl - dr;
            } else if (tl) {
                vStar = fl + dl * (r - l);
                slopes = dl;
            } else if (tr) {
                vStar = fr - dr * (r - l);
                slopes = -dr;
            }
            // Rounding of f (its terms are at most |f| + 2 in magnitude) and of f' (relative)
            Real err =
                gamma(32) * (std::fabs(fl) + std::fabs(fr) + 4) + gamma(16) * slopes * (r - l);
            if (vStar < -err) break;
            Real fm = 0, dm = 0;
            bool tm = sample(m, sign, fm, dm);
            if (!std::isfinite(fm)) return false;
            if (fm >= 0) {
                out.push_back(refineRoot(l, m, fl, fm, FD, 0));
                out.push_back(refineRoot(m, r, fm, fr, FD, 0));
                break;
            }
            if (!tm) return false;
            if (dm > 0) {
                l = m;
                fl = fm;
                dl = dm;
                tl = true;
            } else if (dm < 0) {
                r = m;
                fr = fm;
                dr = dm;
                tr = true;
            } else {
                break;  // the maximum, f < 0 there
            }
            if (r - l <= 0.5 * width) {
                width = r - l;
                sinceHalving = 0;
            } else {
                ++sinceHalving;
            }
        }
    }
    if (!(firstOnly && accepted()) && ch.endsOnBox && fc[nc - 1] < 0) out.push_back(ch.sHi);
    return true;
}

/// Crossings s (ascending) of the chord. With @p firstOnly, stops at the first crossing whose
/// t lies in the open (tMin, tMax).
template <typename Shape>
void chordCrossings(const Chord& ch, const Shape& shape, bool firstOnly, Real tMin, Real tMax,
                    RayCrossings& out) {
    const Vec3& o = ch.o;
    const Vec3& d = ch.d;
    // Records a crossing; true when the search is over
    auto report = [&](Real s) {
        Real t = ch.tEnter + s;
        if (!firstOnly) {
            out.push_back(s);
            return false;
        }
        if (t > tMin && t < tMax) {
            out.push_back(s);
            return true;
        }
        return false;
    };
    const Real minWidth = ch.minWidth;
    if constexpr (Shape::kMayBeConvex) {
        if (shape.convex()) {
            auto accept = [&](Real x) {
                Real t = ch.tEnter + x;
                return t > tMin && t < tMax;
            };
            ConvexSpan span = convexSpan(ch, shape, minWidth, firstOnly, accept);
            if (span.status == ConvexSpan::Status::Empty) return;
            if (span.status == ConvexSpan::Status::Span) {
                // Crossings: the entry unless the chord starts inside off the box, the exit unless
                // it ends inside off the box
                if ((!span.startIn || ch.startsOnBox) && report(span.in[0])) return;
                if ((!span.endIn || ch.endsOnBox) && !std::isnan(span.in[1])) report(span.in[1]);
                return;
            }
        }
    }
    if constexpr (Shape::kMayBeConcave) {
        if (shape.concave()) {
            auto accept = [&](Real x) {
                Real t = ch.tEnter + x;
                return t > tMin && t < tMax;
            };
            RayCrossings found;
            if (concaveCrossings(ch, shape, firstOnly, accept, found)) {
                for (Real x : found)
                    if (report(x)) return;
                return;
            }
        }
    }
    // Split the chord at the symmetry planes
    Real cuts[8];
    int nc = 0;
    cuts[nc++] = ch.sLo;
    Vec3 normals[5];
    int np = shape.planes(normals);
    for (int i = 0; i < np; ++i) {
        Real nd = normals[i].dot(d);
        if (nd == 0) continue;
        Real s = -normals[i].dot(o) / nd;
        if (s > ch.sLo && s < ch.sHi) cuts[nc++] = s;
    }
    cuts[nc++] = ch.sHi;
    // Insertion sort (at most 7 values)
    for (int i = 1; i < nc; ++i)
        for (int j = i; j > 0 && cuts[j] < cuts[j - 1]; --j) std::swap(cuts[j], cuts[j - 1]);
    auto F = [&](Real s) { return shape.value(o + s * d); };
    auto FD = [&](Real s, Real& f, Real& df) { shape.valueAndDerivative(o + s * d, d, f, df); };

    // F >= 0 on the box's boundary. A negative F at the box entry (exit) is the rounding of
    // the entry (exit) point into the solid: the ray crosses the surface there, within that
    // rounding.
    if (ch.startsOnBox && F(ch.sLo) < 0 && report(ch.sLo)) return;

    struct Item {
        Real a, b, fa, fb;
    };
    SmallVector<Item, 64> stack;
    // Work budget per chord: a ray that runs along a nearly flat part of the surface (F within
    // rounding of 0 over a long stretch) would otherwise split every cell down to minWidth.
    // Past the budget, cells are treated as narrow: sign changes are still refined
    int budget = kCellBudget;
    for (int k = 0; k + 1 < nc; ++k) {
        Real a0 = cuts[k], b0 = cuts[k + 1];
        if (!(b0 > a0)) continue;
        // Signs of the coordinates on this piece
        Cell cell;
        Vec3 pm = o + (0.5 * a0 + 0.5 * b0) * d;
        for (int i = 0; i < 3; ++i) cell.sign[i] = pm[i] >= 0 ? 1 : -1;
        Cell mid = cell;
        stack.clear();
        stack.push_back({a0, b0, F(a0), F(b0)});
        while (!stack.empty()) {
            Item it = stack.back();
            stack.pop_back();
            coordinateRanges(o, d, it.a, it.b, cell);
            Range fr = shape.valueRange(cell);
            if (fr.lo > 0 || fr.hi < 0) continue;  // no root in the cell
            bool inA = it.fa < 0, inB = it.fb < 0;
            Range dr = shape.derivativeRange(cell, d);
            bool monotone = dr.lo > 0 || dr.hi < 0;
            bool narrow =
                !(it.b - it.a > minWidth) || !(0.5 * (it.a + it.b) > it.a) || --budget < 0;
            if (inA == inB && (monotone || narrow)) continue;
            if (inA != inB && (monotone || narrow)) {
                // One root (or an unresolvable cluster): refine it
                if (report(refineRoot(it.a, it.b, it.fa, it.fb, FD, 0))) return;
                continue;
            }
            Real m = 0.5 * (it.a + it.b);
            if (inA == inB && std::isfinite(dr.lo) && std::isfinite(dr.hi)) {
                // Mean-value form: F(s) in F(m) + dF/ds [a - m, b - m]. Its width shrinks
                // like the cell's square near a critical point of F, where the end-point
                // enclosure above only shrinks like the cell: it discards the neighbours of a
                // near-tangency (a ray grazing a nearly flat part of the surface) that the
                // derivative test keeps.
                coordinateRanges(o, d, m, m, mid);
                Range fm = shape.valueRange(mid);
                Real h = std::max(m - it.a, it.b - m);
                Real spread = std::max(-dr.lo, dr.hi) * h * (1 + 4 * kMachineEpsilon);
                if (fm.lo - spread > 0 || fm.hi + spread < 0) continue;
            }
            // Halve; the left half is processed first so crossings come out ascending
            Real fm = F(m);
            stack.push_back({m, it.b, fm, it.fb});
            stack.push_back({it.a, m, it.fa, fm});
        }
    }
    if (ch.endsOnBox && F(ch.sHi) < 0) report(ch.sHi);
}

template <typename Shape>
bool intersectShapeT(const Ray& ray, const Shape& shape, Real tMin, Real tMax, ShapeHit& hit) {
    Chord ch = makeChord(ray, shape, tMin, tMax);
    if (!ch.valid) return false;
    RayCrossings s;
    chordCrossings(ch, shape, true, tMin, tMax, s);
    if (s.empty()) return false;
    Real sHit = s[0];
    hit.t = ch.tEnter + sHit;
    hit.p = ch.o + sHit * ch.d;
    // Rounding of the shifted origin and of the point, and the root's error through |dF/ds|
    Real f = 0, df = 0;
    shape.valueAndDerivative(hit.p, ch.d, f, df);
    Real ds = (std::isfinite(df) && df != 0) ? gamma(32) / std::fabs(df) : 0;
    hit.pError = gamma(4) * (ray.o.cwiseAbs() + (std::fabs(ch.tEnter) * ray.d).cwiseAbs()) +
                 gamma(3) * hit.p.cwiseAbs() + (ds + gamma(2) * std::fabs(sHit)) * ch.d.cwiseAbs();
    return true;
}

template <typename Shape>
void crossingsT(const Ray& ray, const Shape& shape, Real tMin, Real tMax, RayCrossings& out) {
    out.clear();
    Chord ch = makeChord(ray, shape, tMin, tMax);
    if (!ch.valid) return;
    RayCrossings s;
    chordCrossings(ch, shape, false, tMin, tMax, s);
    for (Real x : s) out.push_back(ch.tEnter + x);
}

template <typename Shape>
void intervalsT(const Ray& ray, const Shape& shape, Real tMin, Real tMax, RayIntervals& out) {
    Chord ch = makeChord(ray, shape, tMin, tMax);
    if (!ch.valid) return;
    auto toT = [&](Real x) { return std::min(std::max(ch.tEnter + x, tMin), tMax); };
    if constexpr (Shape::kMayBeConvex) {
        if (shape.convex()) {
            ConvexSpan span = convexSpan(ch, shape, ch.minWidth, false, [](Real) { return false; });
            if (span.status == ConvexSpan::Status::Empty) return;
            if (span.status == ConvexSpan::Status::Span) {
                if (span.in[1] > span.in[0]) out.append(toT(span.in[0]), toT(span.in[1]));
                return;
            }
        }
    }
    RayCrossings s;
    chordCrossings(ch, shape, false, tMin, tMax, s);
    auto inside = [&](Real x) { return shape.value(ch.o + x * ch.d) < 0; };
    appendIntervalsFromCrossings(s.data(), static_cast<int>(s.size()), ch.sLo, ch.sHi, inside, toT,
                                 out);
}

/// The first end of intervalsT's interval, for a convex F, that the windows accept (see
/// superellipsoidFirstEnd); the exit is not refined when the entry is accepted.
template <typename Shape>
int firstEndT(const Ray& ray, const Shape& shape, Real tMin, Real tMax, const EndWindows& w,
              Real& t, bool& entering) {
    if (!shape.convex()) return -1;
    Chord ch = makeChord(ray, shape, tMin, tMax);
    if (!ch.valid) return 0;
    auto toT = [&](Real x) { return std::min(std::max(ch.tEnter + x, tMin), tMax); };
    auto entryTaken = [&](Real x) {
        Real t0 = toT(x);
        return t0 > w.entryLo && t0 < w.entryHi;
    };
    ConvexSpan span = convexSpan(ch, shape, ch.minWidth, true, entryTaken);
    if (span.status == ConvexSpan::Status::Fallback) return -1;
    if (span.status == ConvexSpan::Status::Empty) return 0;
    // in[1] is NaN only when in[1] > in[0] is known (convexSpan)
    if (!std::isnan(span.in[1]) && !(span.in[1] > span.in[0])) return 0;
    Real t0 = toT(span.in[0]);
    if (t0 > w.entryLo) {
        if (!(t0 < w.entryHi)) return 0;
        t = t0;
        entering = true;
        return 1;
    }
    Real t1 = toT(span.in[1]);
    if (!(t1 > w.exitLo && t1 < w.exitHi)) return 0;
    t = t1;
    entering = false;
    return 1;
}

}  // namespace

bool superellipsoidIsConvex(Real e1, Real e2) { return SuperellipsoidF(e1, e2).convex(); }

int superellipsoidFirstEnd(const Ray& ray, Real e1, Real e2, Real tMin, Real tMax,
                           const EndWindows& windows, Real& t, bool& entering) {
    return firstEndT(ray, SuperellipsoidF(e1, e2), tMin, tMax, windows, t, entering);
}

bool intersectSuperellipsoid(const Ray& ray, Real e1, Real e2, Real tMin, Real tMax,
                             ShapeHit& hit) {
    return intersectShapeT(ray, SuperellipsoidF(e1, e2), tMin, tMax, hit);
}
void superellipsoidCrossings(const Ray& ray, Real e1, Real e2, Real tMin, Real tMax,
                             RayCrossings& out) {
    crossingsT(ray, SuperellipsoidF(e1, e2), tMin, tMax, out);
}
void superellipsoidIntervals(const Ray& ray, Real e1, Real e2, Real tMin, Real tMax,
                             RayIntervals& out) {
    intervalsT(ray, SuperellipsoidF(e1, e2), tMin, tMax, out);
}
bool superellipsoidValueAndGradient(const Vec3& p, Real e1, Real e2, Real& f, Vec3& g) {
    f = SuperellipsoidF(e1, e2).valueAndGradient(p, g);
    return std::isfinite(f) && allFinite(g) && g.squaredNorm() > 0;
}

bool intersectSupertoroid(const Ray& ray, Real major, Real minor, Real e1, Real e2, Real tMin,
                          Real tMax, ShapeHit& hit) {
    return intersectShapeT(ray, SupertoroidF(major, minor, e1, e2), tMin, tMax, hit);
}
void supertoroidCrossings(const Ray& ray, Real major, Real minor, Real e1, Real e2, Real tMin,
                          Real tMax, RayCrossings& out) {
    crossingsT(ray, SupertoroidF(major, minor, e1, e2), tMin, tMax, out);
}
void supertoroidIntervals(const Ray& ray, Real major, Real minor, Real e1, Real e2, Real tMin,
                          Real tMax, RayIntervals& out) {
    intervalsT(ray, SupertoroidF(major, minor, e1, e2), tMin, tMax, out);
}

bool intersectRatioquadric(const Ray& ray, const Vec3& exponents, Real tMin, Real tMax,
                           ShapeHit& hit) {
    return intersectShapeT(ray, RatioquadricF(exponents), tMin, tMax, hit);
}
void ratioquadricCrossings(const Ray& ray, const Vec3& exponents, Real tMin, Real tMax,
                           RayCrossings& out) {
    crossingsT(ray, RatioquadricF(exponents), tMin, tMax, out);
}
void ratioquadricIntervals(const Ray& ray, const Vec3& exponents, Real tMin, Real tMax,
                           RayIntervals& out) {
    intervalsT(ray, RatioquadricF(exponents), tMin, tMax, out);
}

}  // namespace blobtree
