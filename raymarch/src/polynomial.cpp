#include <blobtree/raymarch/polynomial.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace blobtree {

namespace {

/// Degree after dropping exactly-zero leading coefficients.
int effectiveDegree(const Real* c, int n) {
    while (n > 0 && c[n] == 0) --n;
    return n;
}

/// p, p' and p'' by Horner's rule.
void evaluateWithSecondDerivative(const Real* c, int n, Real x, Real& p, Real& dp, Real& ddp) {
    p = c[n];
    dp = 0;
    ddp = 0;
    for (int i = n - 1; i >= 0; --i) {
        ddp = x * ddp + dp;
        dp = x * dp + p;
        p = x * p + c[i];
    }
    ddp *= 2;
}

/// Newton's method on p from x; returns the iterate with the smallest |p| (stops as soon as
/// |p| stops decreasing, i.e. at the rounding level).
Real polishNewton(const Real* c, int n, Real x, int maxIter) {
    Real p = 0, dp = 0;
    evaluatePolynomialAndDerivative(c, n, x, p, dp);
    Real best = x, bestAbs = std::fabs(p);
    for (int i = 0; i < maxIter && p != 0 && dp != 0; ++i) {
        Real xn = x - p / dp;
        if (xn == x || !std::isfinite(xn)) break;
        x = xn;
        evaluatePolynomialAndDerivative(c, n, x, p, dp);
        if (!(std::fabs(p) < bestAbs)) break;
        bestAbs = std::fabs(p);
        best = x;
    }
    return best;
}

/// Newton's method on p' from x: moves a near-double-root estimate to the nearby critical
/// point of p, where |p| is smallest.
Real polishCriticalPoint(const Real* c, int n, Real x, int maxIter) {
    for (int i = 0; i < maxIter; ++i) {
        Real p = 0, dp = 0, ddp = 0;
        evaluateWithSecondDerivative(c, n, x, p, dp, ddp);
        if (dp == 0 || ddp == 0) break;
        Real xn = x - dp / ddp;
        if (xn == x || !std::isfinite(xn)) break;
        x = xn;
    }
    return x;
}

/// True if p has a real root at x within rounding: p(x) is zero within its Horner bound, or p
/// changes sign across x +- 8 ulps.
bool hasRealRootAt(const Real* c, int n, Real x) {
    if (isNumericalRoot(c, n, x)) return true;
    Real h = 8 * kMachineEpsilon * std::fabs(x) + std::numeric_limits<Real>::denorm_min();
    Real lo = evaluatePolynomial(c, n, x - h), hi = evaluatePolynomial(c, n, x + h);
    return (lo < 0) != (hi < 0);
}

// ---------------------------------------------------------------------------------------
// A minimal complex type: plain formulas (std::complex's C99 multiplication, with its
// inf/NaN recovery, costs a library call per product).
struct Cplx {
    Real re = 0, im = 0;
};
inline Cplx operator+(Cplx a, Cplx b) { return {a.re + b.re, a.im + b.im}; }
inline Cplx operator-(Cplx a, Cplx b) { return {a.re - b.re, a.im - b.im}; }
inline Cplx operator*(Cplx a, Cplx b) {
    return {a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re};
}
inline Cplx operator*(Real s, Cplx a) { return {s * a.re, s * a.im}; }
inline Real cabs(Cplx a) { return std::hypot(a.re, a.im); }
/// a / b by Smith's algorithm (avoids overflow of |b|^2).
inline Cplx operator/(Cplx a, Cplx b) {
    if (std::fabs(b.re) >= std::fabs(b.im)) {
        Real r = b.im / b.re, den = b.re + r * b.im;
        return {(a.re + r * a.im) / den, (a.im - r * a.re) / den};
    }
    Real r = b.re / b.im, den = b.im + r * b.re;
    return {(a.re * r + a.im) / den, (a.im * r - a.re) / den};
}
/// Principal square root without cancellation.
inline Cplx csqrt(Cplx a) {
    if (a.re == 0 && a.im == 0) return {0, 0};
    Real m = cabs(a);
    if (a.re >= 0) {
        Real s = std::sqrt(0.5 * (m + a.re));
        return {s, a.im / (2 * s)};
    }
    Real s = std::sqrt(0.5 * (m - a.re));
    return {std::fabs(a.im) / (2 * s), std::copysign(s, a.im)};
}

/// Laguerre's iteration for a root of the real polynomial a[0..m] starting from x. Converged
/// when |p(x)| is below the running error bound of complex Horner evaluation, or when a step
/// no longer changes x. Every 10th step is shortened by a varying factor to break the rare
/// limit cycles.
bool laguerre(const Real* a, int m, Cplx& x) {
    static const Real kShorten[] = {0.5, 0.25, 0.75, 0.125, 0.375, 0.625, 0.875, 0.9};
    for (int iter = 1; iter <= 120; ++iter) {
        // Evaluate p, p' and p''/2 at x, with a running bound on the rounding error of p
        Cplx b{a[m], 0}, d{0, 0}, f{0, 0};
        Real ax = cabs(x);
        Real mu = std::fabs(a[m]);
        for (int j = m - 1; j >= 0; --j) {
            f = x * f + d;
            d = x * d + b;
            b = x * b + Cplx{a[j], 0};
            mu = ax * mu + cabs(b);
        }
        // Complex products round with relative error <= sqrt(2) gamma(2) (Brent, Percival &
        // Zimmermann 2007); 8u per Horner step is a safe multiple
        Real bound = 8 * kMachineEpsilon * mu;
        if (cabs(b) <= bound) return true;
        // Laguerre step: G = p'/p, H = G^2 - p''/p, dx = m / (G +- sqrt((m-1)(mH - G^2)))
        Cplx g = d / b;
        Cplx g2 = g * g;
        Cplx h = g2 - 2 * (f / b);
        Cplx sq = csqrt(Real(m - 1) * (Real(m) * h - g2));
        Cplx gp = g + sq, gm = g - sq;
        Real agp = cabs(gp), agm = cabs(gm);
        if (agp < agm) {
            gp = gm;
            agp = agm;
        }
        Cplx dx;
        if (agp > 0 && std::isfinite(agp)) {
            dx = Cplx{Real(m), 0} / gp;
        } else {
            // Degenerate step (p' = p'' = 0): move along a circle of growing angle
            dx = Cplx{(1 + ax) * std::cos(Real(iter)), (1 + ax) * std::sin(Real(iter))};
        }
        Cplx x1 = x - dx;
        if (x1.re == x.re && x1.im == x.im) return true;
        if (!std::isfinite(x1.re) || !std::isfinite(x1.im)) return false;
        if (iter % 10 == 0)
            x = x - kShorten[(iter / 10) % 8] * dx;
        else
            x = x1;
    }
    return false;
}

/// Divides a[0..m] by (x - r) in place (synthetic division); the quotient has degree m - 1.
void deflateLinear(Real* a, int m, Real r) {
    Real carry = a[m];
    for (int j = m - 1; j >= 0; --j) {
        Real t = a[j];
        a[j] = carry;
        carry = t + r * carry;
    }
    // a[0..m-1] now holds the quotient; the remainder (carry) is dropped
}

/// Divides a[0..m] by (x^2 + s x + t) in place; the quotient has degree m - 2.
void deflateQuadratic(Real* a, int m, Real s, Real t) {
    // Quotient q of degree m-2: a = q (x^2 + s x + t) + remainder
    SmallVector<Real, kPolynomialInlineDegree + 1> q;
    q.resize(m - 1);
    for (int k = m - 2; k >= 0; --k) {
        Real v = a[k + 2];
        if (k + 1 <= m - 2) v -= s * q[k + 1];
        if (k + 2 <= m - 2) v -= t * q[k + 2];
        q[k] = v;
    }
    for (int k = 0; k <= m - 2; ++k) a[k] = q[k];
}

}  // namespace

bool acceptNearDoubleRoot(const Real* c, int n, Real x0, Real& x) {
    x = polishCriticalPoint(c, n, x0, 4);
    if (!std::isfinite(x)) return false;
    if (isNumericalRoot(c, n, x)) return true;
    x = x0;
    return isNumericalRoot(c, n, x0);
}

// ---------------------------------------------------------------------------------------
// Cubic and quartic

int solveCubic(const Real c[4], Real roots[3]) {
    if (c[3] == 0) {
        Real t0 = 0, t1 = 0;
        int n = solveQuadratic(c[2], c[1], c[0], t0, t1);
        if (n >= 1) roots[0] = t0;
        if (n == 2) roots[1] = t1;
        return n;
    }
    // Normalise and depress: x = y - a/3 gives y^3 + p y + q
    Real a = c[2] / c[3], b = c[1] / c[3], cc = c[0] / c[3];
    Real a3 = a / 3;
    Real p = b - a * a3;
    Real q = a3 * (2 * a3 * a3 - b) + cc;
    Real halfQ = 0.5 * q, thirdP = p / 3;
    Real disc = halfQ * halfQ + thirdP * thirdP * thirdP;
    int n = 0;
    if (disc > 0) {
        // One real root (Cardano): u^3 = -q/2 - sgn(q) sqrt(disc) avoids cancellation
        Real s = std::sqrt(disc);
        Real u = -std::copysign(std::cbrt(std::fabs(halfQ) + s), halfQ);
        Real v = u != 0 ? -thirdP / u : 0;
        roots[n++] = u + v - a3;
    } else if (p == 0) {
        // disc <= 0 and p = 0 imply q = 0: triple root
        roots[0] = roots[1] = roots[2] = -a3;
        n = 3;
    } else {
        // Three real roots (Viete): y = 2 r cos(phi), cos(3 phi) = -q / (2 r^3), p = -3 r^2
        Real r = std::sqrt(-thirdP);
        Real cos3 = std::clamp(-halfQ / (r * r * r), Real(-1), Real(1));
        Real theta = std::acos(cos3);
        for (int k = 0; k < 3; ++k) roots[n++] = 2 * r * std::cos((theta + 2 * kPi * k) / 3) - a3;
    }
    // Polish on the original cubic
    for (int i = 0; i < n; ++i) roots[i] = polishNewton(c, 3, roots[i], 4);
    std::sort(roots, roots + n);
    return n;
}

int solveQuartic(const Real c[5], Real roots[4]) {
    if (c[4] == 0) return solveCubic(c, roots);
    // Normalise and depress: x = y - a/4 gives y^4 + p y^2 + q y + r
    Real a = c[3] / c[4], b = c[2] / c[4], cc = c[1] / c[4], d = c[0] / c[4];
    Real a4 = 0.25 * a, a4sq = a4 * a4;
    Real p = b - 6 * a4sq;
    Real q = cc - 2 * b * a4 + 8 * a4sq * a4;
    Real r = d - cc * a4 + b * a4sq - 3 * a4sq * a4sq;

    Real ys[4];
    int ny = 0;
    Real candidates[2];  // double-root candidates of pairs found complex
    int nc = 0;
    // Roots of y^2 + B y + C; a pair with negative discriminant is kept as a candidate
    auto quadratic = [&](Real B, Real C) {
        Real disc = differenceOfProducts(B, B, 4, C);
        if (disc >= 0) {
            Real t0 = 0, t1 = 0;
            solveQuadratic(1, B, C, t0, t1);
            ys[ny++] = t0;
            ys[ny++] = t1;
        } else {
            candidates[nc++] = -0.5 * B;
        }
    };

    bool biquadratic = (q == 0);
    if (!biquadratic) {
        // Resolvent cubic m^3 + p m^2 + (p^2/4 - r) m - q^2/8: its largest root m > 0 makes
        // (y^2 + p/2 + m)^2 = 2m (y - q/(4m))^2
        Real res[4] = {-0.125 * q * q, 0.25 * p * p - r, p, 1};
        Real ms[3];
        int nm = solveCubic(res, ms);
        Real m = nm > 0 ? ms[nm - 1] : 0;
        if (m > 0 && std::isfinite(m)) {
            Real s = std::sqrt(2 * m);
            Real k = q / (2 * s);
            // y^2 - s y + (p/2 + m + k) = 0 and y^2 + s y + (p/2 + m - k) = 0
            quadratic(-s, 0.5 * p + m + k);
            quadratic(s, 0.5 * p + m - k);
        } else {
            biquadratic = true;
        }
    }
    if (biquadratic) {
        // y^4 + p y^2 + r: z = y^2 solves z^2 + p z + r
        Real z0 = 0, z1 = 0;
        Real disc = differenceOfProducts(p, p, 4, r);
        if (disc >= 0 && solveQuadratic(1, p, r, z0, z1) == 2) {
            for (Real z : {z0, z1}) {
                if (z >= 0) {
                    Real y = std::sqrt(z);
                    ys[ny++] = -y;
                    ys[ny++] = y;
                } else {
                    candidates[nc++] = 0;  // y = +-i sqrt(-z) is nearest the real axis at 0
                }
            }
        } else if (disc < 0) {
            // z complex: y^2 = z has roots near the real axis only if |z| is small
            candidates[nc++] = 0;
        }
    }

    // Undo the shift and polish every root on the original quartic
    int n = 0;
    for (int i = 0; i < ny; ++i) {
        Real x = ys[i] - a4;
        if (std::isfinite(x)) roots[n++] = polishNewton(c, 4, x, 6);
    }
    for (int i = 0; i < nc && n + 2 <= 4; ++i) {
        Real x = 0;
        if (acceptNearDoubleRoot(c, 4, candidates[i] - a4, x)) {
            roots[n++] = x;
            roots[n++] = x;
        }
    }
    std::sort(roots, roots + n);
    return n;
}

// ---------------------------------------------------------------------------------------
// Laguerre

int complexRootsLaguerre(const Real* c, int n, Real* re, Real* im) {
    n = effectiveDegree(c, n);
    if (n <= 0) return 0;
    SmallVector<Real, kPolynomialInlineDegree + 1> a;
    a.resize(n + 1);
    for (int i = 0; i <= n; ++i) a[i] = c[i];
    int count = 0;
    int m = n;
    // Exact zero roots
    while (m > 0 && a[0] == 0) {
        re[count] = 0;
        im[count++] = 0;
        for (int i = 0; i < m; ++i) a[i] = a[i + 1];
        --m;
    }
    while (m > 2) {
        // Find a root of the deflated polynomial, starting from 0 (smallest roots first,
        // which keeps forward deflation stable)
        Cplx z{0, 0};
        laguerre(a.data(), m, z);
        // Real if a real root of the deflated polynomial lies near Re z (Newton
        // from Re z, then a sign change or a zero within rounding), or if the imaginary part
        // is negligible. Laguerre stops once |p(z)| reaches the rounding level, which leaves
        // an imaginary part up to the root's own uncertainty near a simple real root. The
        // linear factor deflated is that verified real root, never Re z itself.
        // The window also covers that uncertainty, 16 (Horner bound) / |p'| at Re z.
        Real x = polishNewton(a.data(), m, z.re, 8);
        Real pv = 0, dpv = 0;
        evaluatePolynomialAndDerivative(a.data(), m, z.re, pv, dpv);
        Real uncertainty =
            dpv != 0
                ? 16 * evaluatePolynomialWithBound(a.data(), m, z.re).errorBound / std::fabs(dpv)
                : 0;
        Real window =
            std::max(2 * std::fabs(z.im), uncertainty) + 8 * kMachineEpsilon * std::fabs(z.re);
        bool real = std::fabs(x - z.re) <= window && hasRealRootAt(a.data(), m, x);
        if (!real && std::fabs(z.im) <= 8 * kMachineEpsilon * std::fabs(z.re)) {
            real = true;
            x = z.re;
        }
        if (real) {
            re[count] = x;
            im[count++] = 0;
            deflateLinear(a.data(), m, x);
            m -= 1;
        } else {
            re[count] = z.re;
            im[count++] = std::fabs(z.im);
            re[count] = z.re;
            im[count++] = -std::fabs(z.im);
            deflateQuadratic(a.data(), m, -2 * z.re, z.re * z.re + z.im * z.im);
            m -= 2;
        }
    }
    if (m == 2) {
        Real disc = differenceOfProducts(a[1], a[1], 4 * a[2], a[0]);
        if (disc >= 0) {
            Real t0 = 0, t1 = 0;
            solveQuadratic(a[2], a[1], a[0], t0, t1);
            re[count] = t0;
            im[count++] = 0;
            re[count] = t1;
            im[count++] = 0;
        } else {
            Real xr = -a[1] / (2 * a[2]), xi = std::sqrt(-disc) / (2 * std::fabs(a[2]));
            re[count] = xr;
            im[count++] = xi;
            re[count] = xr;
            im[count++] = -xi;
        }
    } else if (m == 1) {
        re[count] = -a[0] / a[1];
        im[count++] = 0;
    }

    // Polish every root on the original polynomial; keep the polished value only if it
    // improves |p| and does not jump to another root's neighbourhood
    for (int i = 0; i < count; ++i) {
        Real minDist = kInfinity;
        for (int j = 0; j < count; ++j)
            if (j != i) minDist = std::min(minDist, std::hypot(re[j] - re[i], im[j] - im[i]));
        if (im[i] == 0) {
            Real x = polishNewton(c, n, re[i], 8);
            if (std::fabs(x - re[i]) < 0.25 * minDist) re[i] = x;
        } else if (im[i] > 0) {
            Cplx z{re[i], im[i]};
            if (laguerre(c, n, z) && std::hypot(z.re - re[i], z.im - im[i]) < 0.25 * minDist &&
                z.im != 0) {
                // Keep the conjugate (stored next) consistent
                re[i] = z.re;
                im[i] = std::fabs(z.im);
                if (i + 1 < count && im[i + 1] < 0) {
                    re[i + 1] = re[i];
                    im[i + 1] = -im[i];
                }
            }
        }
    }
    return count;
}

int realRootsLaguerre(const Real* c, int n, Real* roots) {
    n = effectiveDegree(c, n);
    if (n <= 0) return 0;
    SmallVector<Real, kPolynomialInlineDegree + 1> re, im;
    re.resize(n);
    im.resize(n);
    int nz = complexRootsLaguerre(c, n, re.data(), im.data());
    int count = 0;
    for (int i = 0; i < nz; ++i) {
        if (im[i] == 0) {
            // Deflation can turn a near-real complex pair into two real roots of the deflated
            // polynomial: keep a real root only if the original p vanishes there within
            // rounding or changes sign across it
            if (hasRealRootAt(c, n, re[i])) roots[count++] = re[i];
        } else if (im[i] > 0) {
            // A complex pair is a real double root only if p vanishes at its real part
            // within rounding; its imaginary part alone decides nothing
            Real x = 0;
            if (acceptNearDoubleRoot(c, n, re[i], x)) {
                roots[count++] = x;
                roots[count++] = x;
            }
        }
    }
    std::sort(roots, roots + count);
    return count;
}

// ---------------------------------------------------------------------------------------
// Sturm sequences

Real cauchyRootBound(const Real* c, int n) {
    n = effectiveDegree(c, n);
    Real m = 0;
    for (int i = 0; i < n; ++i) m = std::max(m, std::fabs(c[i] / c[n]));
    return 1 + m;
}

Real rootMagnitudeBound(const Real* c, int n) {
    n = effectiveDegree(c, n);
    // Fujiwara. q^(1/k) carries the rounding of 1/k times ln q (below 1e-13 relative over the
    // double range) besides pow's own: the 1e-10 enlargement covers both.
    Real f = 0;
    for (int k = 1; k <= n; ++k) {
        Real q = std::fabs(c[n - k] / c[n]);
        if (k == n) q *= 0.5;
        if (q > 0) f = std::max(f, k == 1 ? q : std::pow(q, Real(1) / k));
    }
    return std::min(cauchyRootBound(c, n), 2 * f * (1 + 1e-10));
}

namespace {

/// A Sturm sequence p0 = p, p1 = p', p_{k+1} = -rem(p_{k-1}, p_k) (Sturm 1829), built and
/// evaluated in the scalar type S (long double, or __float128: GCC's quadruple precision, kept
/// out of the installed headers). The number of distinct real roots in (a, b] is
/// V(a) - V(b), V the number of sign changes. Remainder coefficients below their own
/// rounding-error estimate are treated as zero, so the sequence ends at the numerical gcd
/// (multiple roots count once).
template <typename S>
class SturmSequence {
  public:
    SturmSequence(const Real* c, int n);

    /// Number of sign changes of the sequence at x (zeros skipped; x may be +-inf).
    int signChanges(Real x) const;
    int size() const { return static_cast<int>(degree_.size()); }

  private:
    SmallVector<S, (kPolynomialInlineDegree + 1) * (kPolynomialInlineDegree + 2) / 2> coef_;
    SmallVector<int, kPolynomialInlineDegree + 2> offset_, degree_;
};

template <typename SR>
inline SR sabs(SR x) {
    return x < 0 ? -x : x;
}
template <typename SR>
inline bool sfinite(SR x) {
    return x == x && sabs(x) <= SR(1e300) * SR(1e300);
}
/// Unit roundoff of the Sturm scalar.
inline long double sepsilon(long double) { return std::numeric_limits<long double>::epsilon(); }
inline __float128 sepsilon(__float128) { return __float128(std::ldexp(1.0, -112)); }

template <typename SR>
SturmSequence<SR>::SturmSequence(const Real* c, int n) {
    n = effectiveDegree(c, n);
    // Magnitude arrays estimate, per coefficient, the size of the terms that were summed to
    // form it: a remainder coefficient below its rounding-error estimate is zero
    SmallVector<SR, (kPolynomialInlineDegree + 1) * (kPolynomialInlineDegree + 2) / 2> mag;
    auto push = [&](const SR* p, const SR* pm, int deg) {
        SR s = 0;
        for (int i = 0; i <= deg; ++i) s = (sabs(p[i]) > s ? sabs(p[i]) : s);
        if (s == 0 || !sfinite(s)) s = 1;
        offset_.push_back(static_cast<int>(coef_.size()));
        degree_.push_back(deg);
        for (int i = 0; i <= deg; ++i) {
            coef_.push_back(p[i] / s);
            mag.push_back(pm[i] / s);
        }
    };
    SmallVector<SR, kPolynomialInlineDegree + 1> p, pm;
    p.resize(n + 1);
    pm.resize(n + 1);
    for (int i = 0; i <= n; ++i) {
        p[i] = c[i];
        pm[i] = sabs(c[i]);
    }
    push(p.data(), pm.data(), n);
    if (n == 0) return;
    for (int i = 1; i <= n; ++i) {
        p[i - 1] = i * c[i];
        pm[i - 1] = sabs(p[i - 1]);
    }
    push(p.data(), pm.data(), n - 1);

    SmallVector<SR, kPolynomialInlineDegree + 1> r, rm;
    const SR tol = 16 * (n + 1) * sepsilon(SR(0));
    while (true) {
        int k = size();
        int du = degree_[k - 2], dv = degree_[k - 1];
        if (dv == 0) break;
        const SR* u = &coef_[offset_[k - 2]];
        const SR* v = &coef_[offset_[k - 1]];
        const SR* um = &mag[offset_[k - 2]];
        const SR* vm = &mag[offset_[k - 1]];
        // Long division u = q v + rem, tracking term magnitudes
        r.resize(du + 1);
        rm.resize(du + 1);
        for (int j = 0; j <= du; ++j) {
            r[j] = u[j];
            rm[j] = um[j];
        }
        for (int i = du - dv; i >= 0; --i) {
            SR qi = r[dv + i] / v[dv];
            SR aq = sabs(qi);
            for (int j = dv + i - 1; j >= i; --j) {
                r[j] -= qi * v[j - i];
                rm[j] += aq * (sabs(v[j - i]) + vm[j - i]);
            }
        }
        // The remainder has degree < dv; drop leading coefficients that are rounding noise
        int dr = dv - 1;
        while (dr >= 0 && sabs(r[dr]) <= tol * rm[dr]) --dr;
        if (dr < 0) break;  // v divides u numerically: v is the gcd, the sequence ends
        for (int j = 0; j <= dr; ++j) r[j] = -r[j];
        push(r.data(), rm.data(), dr);
        if (dr == 0) break;
    }
}

template <typename SR>
int SturmSequence<SR>::signChanges(Real x) const {
    int changes = 0;
    int lastSign = 0;
    for (int k = 0; k < size(); ++k) {
        const SR* p = &coef_[offset_[k]];
        SR v;
        if (std::isinf(x)) {
            // Sign of the leading term at +-infinity
            v = p[degree_[k]];
            if (x < 0 && (degree_[k] & 1)) v = -v;
        } else {
            v = p[degree_[k]];
            for (int i = degree_[k] - 1; i >= 0; --i) v = v * x + p[i];
        }
        int s = v > 0 ? 1 : (v < 0 ? -1 : 0);
        if (s == 0) continue;
        if (lastSign != 0 && s != lastSign) ++changes;
        lastSign = s;
    }
    return changes;
}

/// Split point of (a, b]: geometric mean when both ends have the same sign and differ by
/// more than a factor 4 (so that roots spread over many orders of magnitude are isolated in
/// few steps), arithmetic mean otherwise.
Real splitPoint(Real a, Real b) {
    if (a > 0 && b > 4 * a) return std::sqrt(a) * std::sqrt(b);
    if (b < 0 && a < 4 * b) return -std::sqrt(-a) * std::sqrt(-b);
    return 0.5 * a + 0.5 * b;
}

bool tooNarrow(Real a, Real b) {
    Real m = splitPoint(a, b);
    return !(m > a && m < b) ||
           (b - a) <= 4 * kMachineEpsilon * std::max(std::fabs(a), std::fabs(b));
}

template <typename Sequence>
int realRootsSturmT(const Real* c, int n, Real lo, Real hi, Real* roots) {
    n = effectiveDegree(c, n);
    if (n <= 0 || !(lo < hi)) return 0;
    int count = 0;
    // Exact zero roots: factor out x^k
    int k = 0;
    while (k < n && c[k] == 0) ++k;
    const Real* cc = c + k;
    int m = n - k;
    bool zeroRoot = k > 0 && lo < 0 && 0 <= hi;
    if (m == 0) {
        if (zeroRoot) roots[count++] = 0;
        return count;
    }
    Sequence seq(cc, m);
    // All roots satisfy L <= |x| <= B
    Real B = rootMagnitudeBound(cc, m) * (1 + 8 * kMachineEpsilon);
    Real maxLow = 0;
    for (int i = 1; i <= m; ++i) maxLow = std::max(maxLow, std::fabs(cc[i]));
    Real L = std::fabs(cc[0]) / (std::fabs(cc[0]) + maxLow) * (1 - 8 * kMachineEpsilon);

    // Isolation. Sign changes of p between the evaluation points are roots whatever the
    // counts say (the intermediate value theorem holds for the computed signs of p); the
    // counts decide where to keep splitting: an interval whose count exceeds what its sign
    // change accounts for may hold a pair of roots, and a root without a sign change (a
    // multiple root) is reported only if p vanishes there within its Horner error bound.
    struct Range {
        Real a, b, fa, fb;
        int va, vb;
    };
    SmallVector<Range, 64> stack;
    auto refine = [&](Real a0, Real b0, Real fa, Real fb) {
        if (fb == 0) return b0;
        // Shrink a bracket spanning orders of magnitude geometrically by the sign of p,
        // then refine to the resolution of doubles
        while ((a0 > 0 && b0 > 4 * a0) || (b0 < 0 && a0 < 4 * b0)) {
            Real mid = splitPoint(a0, b0);
            Real fm = evaluatePolynomial(cc, m, mid);
            if (fm == 0) return mid;
            if ((fm < 0) == (fa < 0)) {
                a0 = mid;
                fa = fm;
            } else {
                b0 = mid;
                fb = fm;
            }
        }
        return refineRoot(
            a0, b0, fa, fb,
            [&](Real t, Real& f, Real& df) { evaluatePolynomialAndDerivative(cc, m, t, f, df); },
            0);
    };
    // Roots come out ascending; one that is numerically the same root as the previous (p is
    // zero within rounding between them: noise-level sign changes near a multiple root) is
    // merged with it
    auto addRoot = [&](Real x) {
        if (count > 0 && isNumericalRoot(cc, m, 0.5 * (roots[count - 1] + x))) return;
        if (count < n) roots[count++] = x;
    };
    auto isolate = [&](Real a, Real b) {
        if (!(a < b)) return;
        stack.clear();
        stack.push_back({a, b, evaluatePolynomial(cc, m, a), evaluatePolynomial(cc, m, b),
                         seq.signChanges(a), seq.signChanges(b)});
        while (!stack.empty()) {
            Range rg = stack.back();
            stack.pop_back();
            int cnt = rg.va - rg.vb;
            bool signChange = (rg.fa < 0) != (rg.fb < 0);
            if (signChange && cnt <= 1) {
                addRoot(refine(rg.a, rg.b, rg.fa, rg.fb));
                continue;
            }
            if (!signChange && cnt <= 0) continue;
            if (tooNarrow(rg.a, rg.b)) {
                Real x = 0.5 * (rg.a + rg.b);
                if (signChange) {
                    addRoot(refine(rg.a, rg.b, rg.fa, rg.fb));
                } else if (isNumericalRoot(cc, m, x)) {
                    // A multiple root (counted once by the sequence)
                    addRoot(x);
                }
                continue;
            }
            Real mid = splitPoint(rg.a, rg.b);
            Real fm = evaluatePolynomial(cc, m, mid);
            int vm = seq.signChanges(mid);
            // Push the right half first so that roots come out in ascending order
            stack.push_back({mid, rg.b, fm, rg.fb, vm, rg.vb});
            stack.push_back({rg.a, mid, rg.fa, fm, rg.va, vm});
        }
    };
    // Negative roots in [-B, -L], positive roots in [L, B]
    isolate(std::max(lo, -B), std::min(hi, -L));
    if (zeroRoot && count < n) roots[count++] = 0;
    isolate(std::max(lo, L * (1 - 8 * kMachineEpsilon)), std::min(hi, B));
    std::sort(roots, roots + count);
    return count;
}

}  // namespace

int realRootsSturm(const Real* c, int n, Real lo, Real hi, Real* roots, SturmPrecision precision) {
    if (precision == SturmPrecision::Extended)
        return realRootsSturmT<SturmSequence<long double>>(c, n, lo, hi, roots);
    return realRootsSturmT<SturmSequence<__float128>>(c, n, lo, hi, roots);
}

}  // namespace blobtree
