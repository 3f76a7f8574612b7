/// @file implicit.cpp
/// The analytic implicit shapes: values, analytic gradients, bounding boxes, interval ranges
/// and gradient bounds. Superquadrics follow Barr, "Superquadrics and Angle-Preserving
/// Transformations" (IEEE CG&A 1981); ratioquadrics follow Blanc & Schlick, "Ratioquadrics:
/// an alternative model for superquadrics" (The Visual Computer 12(8), 1996).
///
/// Every range() is computed with the operations of value() in the same order, each one
/// rounded outward, so it contains both the exact F and the F that value() computes at every
/// point of the box. Boxes may have infinite sides; interval ends are kept so that a lower end
/// is never +inf and an upper end never -inf, which rules out inf - inf.

#include <blobtree/fields/implicit.h>

#include "validation.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace blobtree {

namespace {

constexpr Real kMaxReal = std::numeric_limits<Real>::max();
constexpr Real kMinSubnormal = std::numeric_limits<Real>::denorm_min();

// ---------------------------------------------------------------------------------------------
// Interval helpers
// ---------------------------------------------------------------------------------------------

/// Axis @p i of @p box as an interval of reals: a lower side of +inf becomes the largest finite
/// Real, an upper side of -inf the smallest, and NaN sides become infinite. The result holds
/// every real point of the box.
Interval axisInterval(const AABB& box, int i) {
    Real lo = box.lo[i], hi = box.hi[i];
    if (std::isnan(lo)) lo = -kInfinity;
    if (std::isnan(hi)) hi = kInfinity;
    return Interval(std::min(lo, kMaxReal), std::max(hi, -kMaxReal));
}

/// True if the box holds no point (some lo > hi).
bool emptyBox(const AABB& box) {
    for (int i = 0; i < 3; ++i)
        if (box.lo[i] > box.hi[i]) return true;
    return false;
}

/// Replace NaN ends by the matching infinity (defensive: the helpers below never make them).
Interval guarded(Interval a) {
    if (std::isnan(a.lo)) a.lo = -kInfinity;
    if (std::isnan(a.hi)) a.hi = kInfinity;
    return a;
}

/// Product of interval ends with 0 * inf = 0 (the IEEE 1788 convention: infinite ends are
/// limits, not members).
Real mulEnd(Real a, Real b) { return (a == 0 || b == 0) ? 0 : a * b; }

/// Interval product, outward rounded, without the NaN of 0 * inf.
Interval mul(const Interval& a, const Interval& b) {
    Real p0 = mulEnd(a.lo, b.lo), p1 = mulEnd(a.lo, b.hi), p2 = mulEnd(a.hi, b.lo),
         p3 = mulEnd(a.hi, b.hi);
    return widen(std::min({p0, p1, p2, p3}), std::max({p0, p1, p2, p3}));
}

/// Widen @p a by a relative error @p rel and an absolute error @p absError, then by one ulp.
Interval widenRelative(const Interval& a, Real rel, Real absError) {
    Real lo = a.lo >= 0 ? a.lo * (1 - rel) : a.lo * (1 + rel);
    Real hi = a.hi >= 0 ? a.hi * (1 + rel) : a.hi * (1 - rel);
    return Interval(nextDown(lo - absError), nextUp(hi + absError));
}

/// x^e over the non-negative part of @p a, for a real exponent @p e (monotone in x). Covers the
/// error of std::pow (below one ulp, or one subnormal step for subnormal results).
Interval powNonNegative(const Interval& a, Real e) {
    if (e == 0) return Interval(1);
    Real l = std::max(a.lo, Real(0)), h = std::max(a.hi, Real(0));
    Interval r =
        e > 0 ? Interval(std::pow(l, e), std::pow(h, e)) : Interval(powZeroSafe(h, e), powZeroSafe(l, e));
    r = widenRelative(r, gamma(3), kMinSubnormal);
    r.lo = std::max(r.lo, Real(0));
    return r;
}

/// A real exponent as the evaluation uses it (a rounded double) and an interval holding the
/// exact exponent of the formula, so that ranges hold F with either.
struct Exponent {
    Real value;
    Interval exact;
};

/// The exponent num / den: exact if the remainder fma(q, den, -num) vanishes, otherwise within
/// half an ulp of the correctly rounded quotient.
Exponent quotientExponent(Real num, Real den) {
    Real q = num / den;
    if (std::fma(q, den, -num) == 0) return {q, Interval(q)};
    return {q, Interval(nextDown(q), nextUp(q))};
}

/// The exponent e - s, with its exact interval (a point when both e and the subtraction are
/// exact, checked with Knuth's TwoSum error term).
Exponent shiftedExponent(const Exponent& e, Real s) {
    Real d = e.value - s;
    Real bv = d - e.value;
    Real err = (e.value - (d - bv)) + (-s - bv);
    if (e.exact.isPoint() && err == 0) return {d, Interval(d)};
    return {d, widen(e.exact.lo - s, e.exact.hi - s)};
}

/// x^e over the non-negative part of @p a for every exponent e in @p e.exact. As
/// x^e = exp(e ln x) with e ln x bilinear, the extremes are at the four corners. Covers the
/// error of std::pow (below one ulp, or one subnormal step for subnormal results).
Interval powNonNegative(const Interval& a, const Exponent& e) {
    if (e.exact.isPoint()) return powNonNegative(a, e.value);
    Real l = std::max(a.lo, Real(0)), h = std::max(a.hi, Real(0));
    Real c[4] = {powZeroSafe(l, e.exact.lo), powZeroSafe(l, e.exact.hi), powZeroSafe(h, e.exact.lo),
                 powZeroSafe(h, e.exact.hi)};
    Interval r(std::min({c[0], c[1], c[2], c[3]}), std::max({c[0], c[1], c[2], c[3]}));
    r = widenRelative(r, gamma(3), kMinSubnormal);
    r.lo = std::max(r.lo, Real(0));
    return r;
}

/// Upper bound of the Euclidean norm of a vector whose components are bounded by @p g in
/// magnitude, enlarged by a relative @p slack for the rounding of the evaluated gradient.
Real normBound(const Vec3& g, Real slack) {
    Real s = g.x() * g.x() + g.y() * g.y() + g.z() * g.z();
    Real n = std::sqrt(s) * (1 + gamma(4)) * (1 + slack);
    if (std::isnan(n)) return kInfinity;
    return nextUp(n);
}

// ---------------------------------------------------------------------------------------------
// Scalar helpers
// ---------------------------------------------------------------------------------------------

/// c b1^p1 b2^p2 b3^p3 for c >= 0 and b1, b2, b3 > 0, without spurious overflow or underflow
/// of the factors: when the direct product is not a positive finite number it is recomputed
/// from logarithms. The result saturates at the largest finite Real, so gradients stay finite.
Real powProduct(Real c, Real b1, Real p1, Real b2, Real p2, Real b3 = 1, Real p3 = 0) {
    if (c == 0) return 0;
    Real r = c * std::pow(b1, p1) * std::pow(b2, p2) * std::pow(b3, p3);
    if (std::isfinite(r) && r > 0) return r;
    Real l = std::log(c) + p1 * std::log(b1) + p2 * std::log(b2) + p3 * std::log(b3);
    if (std::isnan(l)) return 0;
    return std::min(std::exp(l), kMaxReal);
}

/// The "b-norm" n = (|x|^b + |y|^b)^(1/b) of (|x|, |y|) for b > 0, in the factored form
/// n = m s with m = max(|x|, |y|), s = (1 + (q/m)^b)^(1/b) in [1, 2^(1/b)], q = min(|x|, |y|):
/// nothing overflows or underflows unless n itself does, and the factors stay accurate where
/// n is subnormal.
struct PNorm {
    Real m = 0;  ///< max(|x|, |y|)
    Real s = 1;  ///< n / m
    Real value() const { return m * s; }
    /// |x_i| / n as (|x_i| / m) / s, for |x_i| <= m, m > 0: at most 1.
    Real ratio(Real ax) const { return (ax / m) / s; }
};

/// @p invB is 1/b (e2/2, exact). The relative error of s, and of n where it is normal, is
/// below pNormError(b).
PNorm pNorm(Real ax, Real ay, Real b, Real invB) {
    PNorm n;
    n.m = std::max(ax, ay);
    if (n.m == 0 || std::isinf(n.m)) return n;
    Real q = std::min(ax, ay);
    n.s = std::pow(1 + std::pow(q / n.m, b), invB);
    return n;
}

/// Relative error bound of pNorm: to first order (3.5 + 2/b) u (q/m: u, amplified b times by
/// the power, pow: 2u; 1 + t: (b/2 + 2) u; the outer power divides that by b and adds 2u; the
/// product adds u), plus u / (e b) for b = 2/e2 itself being rounded (n moves by
/// |d ln n / d ln b| <= t |ln(q/m)| / (1 + t) <= 1 / (e b) relatively). Twice the sum covers the
/// second-order terms.
Real pNormError(Real b) { return (8 + 5 / b) * kMachineEpsilon; }

/// Interval of the b-norm over the box with |x| in @p ax and |y| in @p ay: n is increasing in
/// both arguments, so its range is spanned by the values at the smallest and largest
/// magnitudes, each computed with relative error pNormError (plus a subnormal step);
/// 3 pNormError covers the quotient.
Interval pNormRange(const Interval& ax, const Interval& ay, Real b, Real invB) {
    Interval n(pNorm(ax.lo, ay.lo, b, invB).value(), pNorm(ax.hi, ay.hi, b, invB).value());
    n = widenRelative(n, 3 * pNormError(b), 2 * kMinSubnormal);
    n.lo = std::max(n.lo, Real(0));
    return n;
}

/// Upper bound of r^e, e real, over the ratios r = |x| / n for |x| in @p ax and n in @p n
/// (r <= 1), holding also the ratios PNorm::ratio computes (within 2 pNormError + 3u).
Real ratioPowerBound(const Interval& ax, const Interval& n, const Exponent& e, Real b) {
    Real rel = 2 * pNormError(b) + gamma(3);
    Real lo = (n.hi > 0 && std::isfinite(n.hi)) ? ax.lo / n.hi * (1 - rel) - 4 * kMinSubnormal : 0;
    Real hi = n.lo > 0 ? std::min(Real(1), nextUp(ax.hi / n.lo * (1 + rel))) : 1;
    lo = std::max(Real(0), nextDown(lo));
    return powNonNegative(Interval(std::min(lo, hi), hi), e).hi;
}

/// Upper bound of a product of non-negative upper bounds, rounded up (0 * inf = 0: a factor
/// bounded by 0 is identically 0 where the gradient formulas use it).
Real mulUpper(Real a, Real b) { return nextUp(mulEnd(a, b)); }

/// The box [lo, hi] grown on each axis by @p rel times the largest magnitude of its ends, then
/// by one ulp.
AABB roundedOutward(const Vec3& lo, const Vec3& hi, Real rel) {
    AABB b;
    for (int i = 0; i < 3; ++i) {
        Real m = std::max(std::fabs(lo[i]), std::fabs(hi[i])) * rel;
        b.lo[i] = nextDown(lo[i] - m);
        b.hi[i] = nextUp(hi[i] + m);
    }
    return b;
}

// ---------------------------------------------------------------------------------------------
// Superellipsoid (Barr 1981): F = n^a + |z|^a - 1, a = 2/e1, n = pNorm(|x|, |y|, b), b = 2/e2;
// this equals (|x|^b + |y|^b)^(e2/e1) + |z|^a - 1 since (n^b)^(e2/e1) = n^(2/e1).
// ---------------------------------------------------------------------------------------------

/// The exponents of a superquadric: a = 2/e1, b = 2/e2, a - 1, b - 1 and 1/b = e2/2.
struct SuperParameters {
    Exponent a, b, am1, bm1;
    Real invB;
};

SuperParameters superParameters(const Vec3& exponents) {
    SuperParameters s;
    s.a = quotientExponent(2, exponents[0]);
    s.b = quotientExponent(2, exponents[1]);
    s.am1 = shiftedExponent(s.a, 1);
    s.bm1 = shiftedExponent(s.b, 1);
    s.invB = exponents[1] / 2;
    return s;
}

Real superellipsoidValue(const SuperParameters& s, const Vec3& p, PNorm& n) {
    n = pNorm(std::fabs(p.x()), std::fabs(p.y()), s.b.value, s.invB);
    return std::pow(n.value(), s.a.value) + std::pow(std::fabs(p.z()), s.a.value) - 1;
}

/// The factor dn/dx_i = sgn(x_i) (|x_i| / n)^(b - 1) of a gradient component, times
/// c base^pw base2^pw2: @p bm1 = b - 1. It is 0 where x_i = 0 or n = 0: there the b-norm has a
/// kink (b <= 1: one-sided derivatives +-1 or, for b < 1, +-inf) or is smooth with derivative
/// 0 (b > 1), and 0 is the symmetric choice in every case.
Real planarComponent(Real c, Real base, Real pw, Real base2, Real pw2, Real xi, const PNorm& n,
                     Real bm1) {
    if (xi == 0 || n.m == 0 || c == 0) return 0;
    return std::copysign(powProduct(c, base, pw, base2, pw2, n.ratio(std::fabs(xi)), bm1), xi);
}

/// The derivative c |t|^(a - 1) sgn(t) of c |t|^a / a, @p am1 = a - 1; 0 at t = 0, where the
/// one-sided derivatives are 0 (a > 1), +-c (a = 1) or +-inf (a < 1): 0 is their symmetric
/// choice, and a subgradient when |t|^a is convex.
Real axialComponent(Real c, Real t, Real am1) {
    if (t == 0 || c == 0) return 0;
    return std::copysign(powProduct(c, std::fabs(t), am1, 1, 0), t);
}

// ---------------------------------------------------------------------------------------------
// Supertoroid (Barr 1981): F = (|n - major| / minor)^a + (|z| / minor)^a - 1.
// ---------------------------------------------------------------------------------------------

Real supertoroidValue(const SuperParameters& s, Real major, Real minor, const Vec3& p, PNorm& n,
                      Real& u, Real& w) {
    n = pNorm(std::fabs(p.x()), std::fabs(p.y()), s.b.value, s.invB);
    u = std::fabs(n.value() - major) / minor;
    w = std::fabs(p.z()) / minor;
    return std::pow(u, s.a.value) + std::pow(w, s.a.value) - 1;
}

// ---------------------------------------------------------------------------------------------
// Ratioquadric (Blanc & Schlick 1996): F = g_p(x^2) + g_q(y^2) + g_r(z^2) - 1.
// ---------------------------------------------------------------------------------------------

/// Blanc & Schlick's pseudo-power g_p(u) = u / (p + (1 - p) u) for u >= 0, p in (0, 1];
/// written 1 / (p/u + 1 - p) for u > 1 so that u = inf gives 1 / (1 - p) (inf for p = 1).
/// Every operation adds positive terms, so the relative error is below gamma(4).
Real pseudoPower(Real u, Real p) {
    Real c = 1 - p;
    if (u <= 1) return u / (p + c * u);
    if (std::isinf(u)) return c > 0 ? 1 / c : kInfinity;
    return 1 / (p / u + c);
}

/// d/dx g_p(x^2) = 2 x p / (p + (1 - p) x^2)^2, evaluated as (2 x p / d) / d (d^2 may overflow
/// where the quotient does not).
Real pseudoPowerDerivative(Real x, Real p) {
    Real c = 1 - p;
    Real d = c > 0 ? p + c * (x * x) : p;
    return (2 * x * p / d) / d;
}

/// Range of g_p(x^2) over x in @p x: g_p is increasing, so its range is spanned by its values
/// at the ends of x^2, each within gamma(4); gamma(10) covers both and the quotient.
Interval pseudoPowerRange(const Interval& x, Real p) {
    Interval u = sqr(x);
    Interval g(pseudoPower(std::max(u.lo, Real(0)), p), pseudoPower(std::max(u.hi, Real(0)), p));
    g = widenRelative(g, gamma(10), kMinSubnormal);
    g.lo = std::max(g.lo, Real(0));
    return g;
}

/// Upper bound of |d/dx g_p(x^2)| = 2 |x| p / (p + (1 - p) x^2)^2 over x in @p x. As a function
/// of |x| it rises up to |x| = sqrt(p / (3 (1 - p))) and falls after, so its maximum over
/// [mig, mag] is at that point clamped to the interval (for p = 1 it is 2 |x|, increasing).
Real pseudoPowerDerivativeBound(const Interval& x, Real p) {
    Real lo = x.mig(), hi = x.mag();
    Real c = 1 - p;
    if (!(c > 0)) return nextUp(2 * hi);
    Real peak = std::sqrt(p / (3 * c));
    Real t = std::min(std::max(peak, lo), hi);
    // The maximum is flat at the peak, so the rounding of peak changes the value at second
    // order only; gamma(16) covers the evaluation here and at any point of the interval.
    return nextUp(std::fabs(pseudoPowerDerivative(t, p)) * (1 + gamma(16)));
}

// ---------------------------------------------------------------------------------------------
// Quadric: F = Ax^2 + By^2 + Cz^2 + Dxy + Exz + Fyz + Gx + Hy + Iz + J.
// ---------------------------------------------------------------------------------------------

/// A coefficient times a monomial value; a zero coefficient contributes exactly 0 (also where
/// the monomial overflows), as in the interval version.
Real term(Real c, Real v) { return c == 0 ? 0 : c * v; }

Real quadricValue(const std::array<Real, 10>& q, const Vec3& p) {
    Real x = p.x(), y = p.y(), z = p.z();
    return term(q[0], x * x) + term(q[1], y * y) + term(q[2], z * z) + term(q[3], x * y) +
           term(q[4], x * z) + term(q[5], y * z) + term(q[6], x) + term(q[7], y) + term(q[8], z) +
           q[9];
}

/// Sum of the magnitudes of the ten terms at |p| = @p m: bounds the rounding error of
/// quadricValue at any point with |p_i| <= m_i by gamma(16) times it.
Real quadricMagnitude(const std::array<Real, 10>& q, const Vec3& m) {
    Real x = m.x(), y = m.y(), z = m.z();
    return std::fabs(q[0]) * x * x + std::fabs(q[1]) * y * y + std::fabs(q[2]) * z * z +
           std::fabs(q[3]) * x * y + std::fabs(q[4]) * x * z + std::fabs(q[5]) * y * z +
           std::fabs(q[6]) * x + std::fabs(q[7]) * y + std::fabs(q[8]) * z + std::fabs(q[9]);
}

Vec3 quadricGradient(const std::array<Real, 10>& q, const Vec3& p) {
    Real x = p.x(), y = p.y(), z = p.z();
    return Vec3(2 * q[0] * x + q[3] * y + q[4] * z + q[6],
                2 * q[1] * y + q[3] * x + q[5] * z + q[7],
                2 * q[2] * z + q[4] * x + q[5] * y + q[8]);
}

/// Bounds of {F <= 0} for a quadric whose quadratic part Q is positive definite (an ellipsoid,
/// possibly empty or a point); AABB::entire() otherwise, and also when Q is too badly
/// conditioned (lambda_max / lambda_min > 1e6) for the eigen-decomposition to be trusted.
///
/// With c~ an approximate centre, d = p - c~, g = 2 Q c~ + b (the residual) and f0 = F(c~):
///   F(p) = f0 + g.d + d^T Q d,
/// an ellipsoid of centre c~ - Q^-1 g / 2 holding d^T Q d <= k, k = -f0 + g^T Q^-1 g / 4, whose
/// extent along axis i is sqrt(k (Q^-1)_ii). The box uses upper bounds of every quantity:
/// |g|^2 / (4 lambda_min) for g^T Q^-1 g / 4, |g| / (2 lambda_min) for the centre offset, the
/// rounding error of f0, and the rounding error e of F anywhere in the box (points where the
/// computed F is negative satisfy F <= e exactly, so the box is the one of {F <= e}).
AABB quadricBounds(const std::array<Real, 10>& q) {
    // Decompose the quadratic part
    Mat3 Q;
    Q << q[0], q[3] / 2, q[4] / 2, q[3] / 2, q[1], q[5] / 2, q[4] / 2, q[5] / 2, q[2];
    if (!allFinite(Q)) return AABB::entire();
    Eigen::SelfAdjointEigenSolver<Mat3> eigen(Q);
    if (eigen.info() != Eigen::Success) return AABB::entire();
    Vec3 lambda = eigen.eigenvalues();  // ascending
    if (!(lambda(0) > 0) || !(lambda(2) <= 1e6 * lambda(0))) return AABB::entire();
    Mat3 V = eigen.eigenvectors();
    // The eigenvalues are accurate to a few u lambda_max, so relatively to kappa u <= 1e-9.
    Real lambdaMin = lambda(0) * (1 - 1e-6);
    Vec3 inverseDiagonal = V.cwiseAbs2() * lambda.cwiseInverse() * (1 + 1e-6);  // (Q^-1)_ii

    // Approximate centre and its residual
    Vec3 b(q[6], q[7], q[8]);
    Vec3 Vtb = V.transpose() * b;
    Vec3 centre = -0.5 * (V * Vtb.cwiseQuotient(lambda));
    if (!allFinite(centre)) return AABB::entire();
    Vec3 residual = 2 * (Q * centre) + b;
    // Rounding of the residual: a few u times |2 Q| |c~| + |b|.
    Vec3 residualError = (2 * (Q.cwiseAbs() * centre.cwiseAbs()) + b.cwiseAbs()) * gamma(8);
    Real g = (residual.cwiseAbs() + residualError).norm() * (1 + gamma(4));
    Real f0 = quadricValue(q, centre);
    Real f0Error = gamma(16) * quadricMagnitude(q, centre.cwiseAbs());
    Real k = -f0 + f0Error + g * g / (4 * lambdaMin);
    Real offset = g / (2 * lambdaMin);

    // Extents, enlarged for the rounding of F inside the box (a fixed point: e grows with the
    // box, a few rounds settle it)
    Vec3 half = (std::max(k, Real(0)) * inverseDiagonal).cwiseSqrt() + Vec3::Constant(offset);
    for (int round = 0; round < 4; ++round) {
        Vec3 reach = centre.cwiseAbs() + 2 * half;
        Real e = gamma(16) * quadricMagnitude(q, reach);
        Vec3 next =
            ((std::max(k, Real(0)) + e) * inverseDiagonal).cwiseSqrt() + Vec3::Constant(offset);
        bool settled = (next.array() <= 2 * half.array()).all();
        half = next;
        if (settled) break;
        if (round == 3) return AABB::entire();
    }
    half *= 1 + gamma(8);
    if (!allFinite(half)) return AABB::entire();
    return roundedOutward(centre - half, centre + half, gamma(4));
}

// ---------------------------------------------------------------------------------------------
// Polynomial: F = sum c x^i y^j z^k, powers by repeated multiplication.
// ---------------------------------------------------------------------------------------------

/// Powers t^0..t^n of one value (Real or Interval) in a small inline buffer, with a heap
/// fallback for high degrees.
template <typename T>
class PowerTable {
  public:
    explicit PowerTable(int n) : size_(n + 1) {
        if (size_ > static_cast<int>(small_.size())) large_.resize(static_cast<size_t>(size_));
        data_ = size_ > static_cast<int>(small_.size()) ? large_.data() : small_.data();
    }
    PowerTable(const PowerTable&) = delete;
    PowerTable& operator=(const PowerTable&) = delete;
    T& operator[](int k) { return data_[k]; }
    const T& operator[](int k) const { return data_[k]; }

  private:
    int size_;
    std::array<T, 16> small_{};
    std::vector<T> large_;
    T* data_ = nullptr;
};

/// Exponents are used clamped to >= 0 (a polynomial has no negative powers).
int exponentOf(int e) { return std::max(e, 0); }

void polynomialDegrees(const std::vector<PolynomialTerm>& terms, int& di, int& dj, int& dk) {
    di = dj = dk = 0;
    for (const PolynomialTerm& t : terms) {
        di = std::max(di, exponentOf(t.i));
        dj = std::max(dj, exponentOf(t.j));
        dk = std::max(dk, exponentOf(t.k));
    }
}

/// Fill @p table with t^0..t^n by repeated multiplication.
void fillPowers(PowerTable<Real>& table, Real t, int n) {
    table[0] = 1;
    for (int k = 1; k <= n; ++k) table[k] = table[k - 1] * t;
}

/// Fill @p table with ranges of t^0..t^n over @p t, holding the powers fillPowers computes.
void fillPowers(PowerTable<Interval>& table, const Interval& t, int n) {
    for (int k = 0; k <= n; ++k) table[k] = pow(t, k);
}

/// sum c x^i y^j z^k and, if @p gradient is not null, its gradient; each term as
/// ((c x^i) y^j) z^k, each derivative term as (((c i) x^(i-1)) y^j) z^k, with 0 * inf = 0
/// (a zero factor, or a power that underflowed, against one that overflowed) as in the ranges.
Real polynomialEvaluate(const std::vector<PolynomialTerm>& terms, const Vec3& p, Vec3* gradient) {
    int di, dj, dk;
    polynomialDegrees(terms, di, dj, dk);
    PowerTable<Real> xp(di), yp(dj), zp(dk);
    fillPowers(xp, p.x(), di);
    fillPowers(yp, p.y(), dj);
    fillPowers(zp, p.z(), dk);
    Real f = 0;
    Vec3 g = Vec3::Zero();
    for (const PolynomialTerm& t : terms) {
        int i = exponentOf(t.i), j = exponentOf(t.j), k = exponentOf(t.k);
        f += mulEnd(mulEnd(mulEnd(t.c, xp[i]), yp[j]), zp[k]);
        if (gradient) {
            if (i > 0) g.x() += mulEnd(mulEnd(mulEnd(t.c * i, xp[i - 1]), yp[j]), zp[k]);
            if (j > 0) g.y() += mulEnd(mulEnd(mulEnd(t.c * j, xp[i]), yp[j - 1]), zp[k]);
            if (k > 0) g.z() += mulEnd(mulEnd(mulEnd(t.c * k, xp[i]), yp[j]), zp[k - 1]);
        }
    }
    if (gradient) *gradient = g;
    return f;
}

/// Ranges of the polynomial and of its gradient components over a box.
Interval polynomialRange(const std::vector<PolynomialTerm>& terms, const Interval& X,
                         const Interval& Y, const Interval& Z, Interval* gradient) {
    int di, dj, dk;
    polynomialDegrees(terms, di, dj, dk);
    PowerTable<Interval> xp(di), yp(dj), zp(dk);
    fillPowers(xp, X, di);
    fillPowers(yp, Y, dj);
    fillPowers(zp, Z, dk);
    Interval f(0);
    Interval g[3] = {Interval(0), Interval(0), Interval(0)};
    for (const PolynomialTerm& t : terms) {
        int i = exponentOf(t.i), j = exponentOf(t.j), k = exponentOf(t.k);
        f += mul(mul(mul(Interval(t.c), xp[i]), yp[j]), zp[k]);
        if (gradient) {
            // c i is rounded in the evaluation: its interval holds the rounded product.
            if (i > 0)
                g[0] += mul(mul(mul(mul(Interval(t.c), Interval(i)), xp[i - 1]), yp[j]), zp[k]);
            if (j > 0)
                g[1] += mul(mul(mul(mul(Interval(t.c), Interval(j)), xp[i]), yp[j - 1]), zp[k]);
            if (k > 0)
                g[2] += mul(mul(mul(mul(Interval(t.c), Interval(k)), xp[i]), yp[j]), zp[k - 1]);
        }
    }
    if (gradient)
        for (int a = 0; a < 3; ++a) gradient[a] = guarded(g[a]);
    return guarded(f);
}

}  // namespace

// -------------------------------------------------------------------------------------------------
// Names and factories
// -------------------------------------------------------------------------------------------------

ImplicitShape ImplicitShape::sphere(const Vec3& center, Real radius) {
    ImplicitShape s;
    s.type = ShapeType::Sphere;
    s.center = center;
    s.radius = radius;
    return s;
}

ImplicitShape ImplicitShape::cube(const Vec3& lo, const Vec3& hi) {
    ImplicitShape s;
    s.type = ShapeType::Cube;
    s.lo = lo;
    s.hi = hi;
    return s;
}

ImplicitShape ImplicitShape::torus(Real major, Real minor) {
    ImplicitShape s;
    s.type = ShapeType::Torus;
    s.major = major;
    s.minor = minor;
    return s;
}

ImplicitShape ImplicitShape::cylinder(Real radius) {
    ImplicitShape s;
    s.type = ShapeType::Cylinder;
    s.radius = radius;
    return s;
}

ImplicitShape ImplicitShape::paraboloid() {
    ImplicitShape s;
    s.type = ShapeType::Paraboloid;
    return s;
}

ImplicitShape ImplicitShape::hyperboloid() {
    ImplicitShape s;
    s.type = ShapeType::Hyperboloid;
    return s;
}

ImplicitShape ImplicitShape::quadric(const std::array<Real, 10>& coefficients) {
    ImplicitShape s;
    s.type = ShapeType::Quadric;
    s.coefficients = coefficients;
    return s;
}

ImplicitShape ImplicitShape::superellipsoid(Real e1, Real e2) {
    ImplicitShape s;
    s.type = ShapeType::Superellipsoid;
    s.exponents = Vec3(e1, e2, 1);
    return s;
}

ImplicitShape ImplicitShape::supertoroid(Real major, Real minor, Real e1, Real e2) {
    ImplicitShape s;
    s.type = ShapeType::Supertoroid;
    s.major = major;
    s.minor = minor;
    s.exponents = Vec3(e1, e2, 1);
    return s;
}

ImplicitShape ImplicitShape::ratioquadric(Real p, Real q, Real r) {
    ImplicitShape s;
    s.type = ShapeType::Ratioquadric;
    s.exponents = Vec3(p, q, r);
    return s;
}

ImplicitShape ImplicitShape::polynomial(std::vector<PolynomialTerm> terms) {
    ImplicitShape s;
    s.type = ShapeType::Polynomial;
    s.terms = std::move(terms);
    return s;
}

// -------------------------------------------------------------------------------------------------
// Values and gradients
// -------------------------------------------------------------------------------------------------

Real ImplicitShape::value(const Vec3& p) const {
    switch (type) {
        case ShapeType::Sphere: {
            Real dx = p.x() - center.x(), dy = p.y() - center.y(), dz = p.z() - center.z();
            return dx * dx + dy * dy + dz * dz - radius * radius;
        }
        case ShapeType::Cube: {
            // |p_i - c_i| - h_i = max(lo_i - p_i, p_i - hi_i) exactly in real arithmetic; this
            // form rounds once per axis and is negative exactly inside (lo, hi).
            Real f = -kInfinity;
            for (int i = 0; i < 3; ++i) f = std::max({f, lo[i] - p[i], p[i] - hi[i]});
            return f;
        }
        case ShapeType::Torus: {
            Real rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
            Real t = major - rho;
            return t * t + p.z() * p.z() - minor * minor;
        }
        case ShapeType::Cylinder:
            return p.x() * p.x() + p.y() * p.y() - radius * radius;
        case ShapeType::Paraboloid:
            return p.x() * p.x() + p.y() * p.y() - p.z();
        case ShapeType::Hyperboloid:
            return p.x() * p.x() + p.y() * p.y() - p.z() * p.z() - 1;
        case ShapeType::Quadric:
            return quadricValue(coefficients, p);
        case ShapeType::Superellipsoid: {
            PNorm n;
            return superellipsoidValue(superParameters(exponents), p, n);
        }
        case ShapeType::Supertoroid: {
            PNorm n;
            Real u, w;
            return supertoroidValue(superParameters(exponents), major, std::fabs(minor), p, n, u,
                                    w);
        }
        case ShapeType::Ratioquadric:
            return pseudoPower(p.x() * p.x(), exponents[0]) +
                   pseudoPower(p.y() * p.y(), exponents[1]) +
                   pseudoPower(p.z() * p.z(), exponents[2]) - 1;
        case ShapeType::Polynomial:
            return polynomialEvaluate(terms, p, nullptr);
    }
    return kInfinity;
}

Real ImplicitShape::valueAndGradient(const Vec3& p, Vec3& gradient) const {
    switch (type) {
        case ShapeType::Sphere:
            gradient = 2 * (p - center);
            return value(p);
        case ShapeType::Cube: {
            // Gradient of the active face: the first axis reaching the max; on the centre
            // plane of that axis the +side (a one-sided gradient; on edges and corners the
            // normal of one of the meeting faces, a subgradient of the convex F).
            Real f = -kInfinity;
            int axis = 0;
            Real sign = 1;
            for (int i = 0; i < 3; ++i) {
                Real below = lo[i] - p[i], above = p[i] - hi[i];
                Real t = std::max(below, above);
                if (t > f) {
                    f = t;
                    axis = i;
                    sign = above >= below ? 1 : -1;
                }
            }
            gradient = Vec3::Zero();
            gradient[axis] = sign;
            return value(p);
        }
        case ShapeType::Torus: {
            // grad = 2 (rho - major) (x, y) / rho + (0, 0, 2 z). On the axis (rho = 0) the
            // limits of the xy part fill a circle of radius 2 major; its centre, 0, is used.
            Real f = value(p);
            Real rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
            if (!std::isfinite(rho)) rho = std::hypot(p.x(), p.y());
            gradient = Vec3(0, 0, 2 * p.z());
            if (rho > 0) {
                Real s = 2 * (rho - major);
                gradient.x() = s * (p.x() / rho);
                gradient.y() = s * (p.y() / rho);
            }
            return f;
        }
        case ShapeType::Cylinder:
            gradient = Vec3(2 * p.x(), 2 * p.y(), 0);
            return value(p);
        case ShapeType::Paraboloid:
            gradient = Vec3(2 * p.x(), 2 * p.y(), -1);
            return value(p);
        case ShapeType::Hyperboloid:
            gradient = Vec3(2 * p.x(), 2 * p.y(), -2 * p.z());
            return value(p);
        case ShapeType::Quadric:
            gradient = quadricGradient(coefficients, p);
            return value(p);
        case ShapeType::Superellipsoid: {
            // dF/dx = a n^(a-1) dn/dx, dn/dx = sgn(x) (|x| / n)^(b-1); dF/dz = a |z|^(a-1) sgn z.
            // n^(a-1) is taken as m^(a-1) s^(a-1), accurate also where n is subnormal.
            SuperParameters s = superParameters(exponents);
            PNorm n;
            Real f = superellipsoidValue(s, p, n);
            Real a = s.a.value, am1 = s.am1.value, bm1 = s.bm1.value;
            gradient.x() = planarComponent(a, n.m, am1, n.s, am1, p.x(), n, bm1);
            gradient.y() = planarComponent(a, n.m, am1, n.s, am1, p.y(), n, bm1);
            gradient.z() = axialComponent(a, p.z(), am1);
            return f;
        }
        case ShapeType::Supertoroid: {
            // u = |n - major| / minor: dF/dx = (a / minor) u^(a-1) sgn(n - major) dn/dx,
            // dF/dz = (a / minor) w^(a-1) sgn z. On the core circle (u = 0) the n-part is 0.
            SuperParameters s = superParameters(exponents);
            Real r = std::fabs(minor);
            PNorm n;
            Real u, w;
            Real f = supertoroidValue(s, major, r, p, n, u, w);
            Real c = s.a.value / r, am1 = s.am1.value, bm1 = s.bm1.value;
            // planarComponent carries sgn(x_i); the n-derivative adds sgn(n - major).
            Real sign = n.value() < major ? -1 : 1;
            if (u == 0) {
                gradient.x() = gradient.y() = 0;
            } else {
                gradient.x() = sign * planarComponent(c, u, am1, 1, 0, p.x(), n, bm1);
                gradient.y() = sign * planarComponent(c, u, am1, 1, 0, p.y(), n, bm1);
            }
            gradient.z() = axialComponent(c, p.z() / r, am1);
            return f;
        }
        case ShapeType::Ratioquadric:
            gradient = Vec3(pseudoPowerDerivative(p.x(), exponents[0]),
                            pseudoPowerDerivative(p.y(), exponents[1]),
                            pseudoPowerDerivative(p.z(), exponents[2]));
            return value(p);
        case ShapeType::Polynomial:
            return polynomialEvaluate(terms, p, &gradient);
    }
    gradient = Vec3::Zero();
    return kInfinity;
}

// -------------------------------------------------------------------------------------------------
// Bounds
// -------------------------------------------------------------------------------------------------

AABB ImplicitShape::bounds() const {
    switch (type) {
        case ShapeType::Sphere: {
            // |p - c|^2 - r^2 < 0 as computed implies |p - c| < r (1 + 3u) per axis.
            Real r = std::fabs(radius);
            return roundedOutward(center - Vec3::Constant(r), center + Vec3::Constant(r), gamma(8));
        }
        case ShapeType::Cube:
            // The computed F is negative exactly inside (lo, hi).
            if ((lo.array() > hi.array()).any()) return AABB();
            return roundedOutward(lo, hi, 0);
        case ShapeType::Torus: {
            // (major - rho)^2 + z^2 <= minor^2 gives rho <= major + |minor| and |z| <= |minor|.
            Real r = std::fabs(minor), s = major + r;
            if (s < 0) return AABB();
            return roundedOutward(Vec3(-s, -s, -r), Vec3(s, s, r), gamma(8));
        }
        case ShapeType::Cylinder:
        case ShapeType::Paraboloid:
        case ShapeType::Hyperboloid:
        case ShapeType::Polynomial:
            return AABB::entire();
        case ShapeType::Quadric:
            return quadricBounds(coefficients);
        case ShapeType::Superellipsoid: {
            // n^a < 1 gives max(|x|, |y|) <= n < 1, and |z|^a < 1 gives |z| < 1. The computed F
            // is negative only if pow(n, a) < 1, i.e. n < (1 + 2u)^(1/a) ~ 1 + e1 u, with n
            // within pNormError of the exact b-norm.
            SuperParameters s = superParameters(exponents);
            Real rel = 2 * (exponents[0] * kMachineEpsilon + pNormError(s.b.value)) + gamma(4);
            return roundedOutward(Vec3::Constant(-1), Vec3::Constant(1), rel);
        }
        case ShapeType::Supertoroid: {
            // F <= 0 needs |n - major| <= minor and |z| <= minor, so max(|x|, |y|) <= n <=
            // major + minor. Rounding as for the superellipsoid, relative to major + minor.
            SuperParameters s = superParameters(exponents);
            Real r = std::fabs(minor), m = major + r;
            if (m < 0) return AABB();
            Real rel = 2 * (exponents[0] * kMachineEpsilon + pNormError(s.b.value)) + gamma(8);
            return roundedOutward(Vec3(-m, -m, -r), Vec3(m, m, r), rel);
        }
        case ShapeType::Ratioquadric:
            // Each g is >= 0 and increasing with g(1) = 1, so F <= 0 needs x^2, y^2, z^2 <= 1.
            return roundedOutward(Vec3::Constant(-1), Vec3::Constant(1), gamma(16));
    }
    return AABB::entire();
}

// -------------------------------------------------------------------------------------------------
// Ranges
// -------------------------------------------------------------------------------------------------

Interval ImplicitShape::range(const AABB& box) const {
    if (emptyBox(box)) return Interval::entire();
    Interval X = axisInterval(box, 0), Y = axisInterval(box, 1), Z = axisInterval(box, 2);
    Interval f;
    switch (type) {
        case ShapeType::Sphere:
            f = sqr(X - Interval(center.x())) + sqr(Y - Interval(center.y())) +
                sqr(Z - Interval(center.z())) - sqr(Interval(radius));
            break;
        case ShapeType::Cube: {
            Interval axes[3] = {X, Y, Z};
            f = Interval(-kInfinity);
            for (int i = 0; i < 3; ++i)
                f = max(f, max(Interval(lo[i]) - axes[i], axes[i] - Interval(hi[i])));
            break;
        }
        case ShapeType::Torus: {
            Interval rho = sqrt(sqr(X) + sqr(Y));
            f = sqr(Interval(major) - rho) + sqr(Z) - sqr(Interval(minor));
            break;
        }
        case ShapeType::Cylinder:
            f = sqr(X) + sqr(Y) - sqr(Interval(radius));
            break;
        case ShapeType::Paraboloid:
            f = sqr(X) + sqr(Y) - Z;
            break;
        case ShapeType::Hyperboloid:
            f = sqr(X) + sqr(Y) - sqr(Z) - Interval(1);
            break;
        case ShapeType::Quadric: {
            const std::array<Real, 10>& q = coefficients;
            f = mul(Interval(q[0]), sqr(X)) + mul(Interval(q[1]), sqr(Y)) +
                mul(Interval(q[2]), sqr(Z)) + mul(Interval(q[3]), mul(X, Y)) +
                mul(Interval(q[4]), mul(X, Z)) + mul(Interval(q[5]), mul(Y, Z)) +
                mul(Interval(q[6]), X) + mul(Interval(q[7]), Y) + mul(Interval(q[8]), Z) +
                Interval(q[9]);
            break;
        }
        case ShapeType::Superellipsoid: {
            SuperParameters s = superParameters(exponents);
            Interval n = pNormRange(abs(X), abs(Y), s.b.value, s.invB);
            f = powNonNegative(n, s.a) + powNonNegative(abs(Z), s.a) - Interval(1);
            break;
        }
        case ShapeType::Supertoroid: {
            SuperParameters s = superParameters(exponents);
            Interval r(std::fabs(minor));
            Interval n = pNormRange(abs(X), abs(Y), s.b.value, s.invB);
            Interval u = abs(n - Interval(major)) / r;
            Interval w = abs(Z) / r;
            f = powNonNegative(u, s.a) + powNonNegative(w, s.a) - Interval(1);
            break;
        }
        case ShapeType::Ratioquadric:
            f = pseudoPowerRange(X, exponents[0]) + pseudoPowerRange(Y, exponents[1]) +
                pseudoPowerRange(Z, exponents[2]) - Interval(1);
            break;
        case ShapeType::Polynomial:
            f = polynomialRange(terms, X, Y, Z, nullptr);
            break;
    }
    return guarded(f);
}

// -------------------------------------------------------------------------------------------------
// Gradient bounds
// -------------------------------------------------------------------------------------------------

Real ImplicitShape::gradientBound(const AABB& box) const {
    if (emptyBox(box)) return kInfinity;
    Interval X = axisInterval(box, 0), Y = axisInterval(box, 1), Z = axisInterval(box, 2);
    switch (type) {
        case ShapeType::Sphere:
            return normBound(
                2 * Vec3((X - Interval(center.x())).mag(), (Y - Interval(center.y())).mag(),
                         (Z - Interval(center.z())).mag()),
                0);
        case ShapeType::Cube:
            return 1;
        case ShapeType::Torus: {
            // |grad| = 2 sqrt((rho - major)^2 + z^2); the evaluated xy part is
            // 2 (rho - major) (x, y) / rho with |(x, y) / rho| <= 1 + 2u.
            Interval rho = sqrt(sqr(X) + sqr(Y));
            Real t = (rho - Interval(major)).mag();
            return normBound(Vec3(2 * t, 0, 2 * Z.mag()), gamma(4));
        }
        case ShapeType::Cylinder:
            return normBound(Vec3(2 * X.mag(), 2 * Y.mag(), 0), 0);
        case ShapeType::Paraboloid:
            return normBound(Vec3(2 * X.mag(), 2 * Y.mag(), 1), 0);
        case ShapeType::Hyperboloid:
            return normBound(Vec3(2 * X.mag(), 2 * Y.mag(), 2 * Z.mag()), 0);
        case ShapeType::Quadric: {
            // The components as quadricGradient evaluates them, outward rounded.
            const std::array<Real, 10>& q = coefficients;
            Interval gx = mul(Interval(2 * q[0]), X) + mul(Interval(q[3]), Y) +
                          mul(Interval(q[4]), Z) + Interval(q[6]);
            Interval gy = mul(Interval(2 * q[1]), Y) + mul(Interval(q[3]), X) +
                          mul(Interval(q[5]), Z) + Interval(q[7]);
            Interval gz = mul(Interval(2 * q[2]), Z) + mul(Interval(q[4]), X) +
                          mul(Interval(q[5]), Y) + Interval(q[8]);
            return normBound(Vec3(guarded(gx).mag(), guarded(gy).mag(), guarded(gz).mag()), 0);
        }
        case ShapeType::Superellipsoid: {
            // |dF/dx| = a n^(a-1) (|x| / n)^(b-1), bounded factor by factor; every factor's
            // interval holds its evaluated value, so only the products need the slack.
            SuperParameters s = superParameters(exponents);
            Interval ax = abs(X), ay = abs(Y), az = abs(Z);
            Interval n = pNormRange(ax, ay, s.b.value, s.invB);
            Real np = mulUpper(s.a.exact.hi, powNonNegative(n, s.am1).hi);
            Real gx = mulUpper(np, ratioPowerBound(ax, n, s.bm1, s.b.value));
            Real gy = mulUpper(np, ratioPowerBound(ay, n, s.bm1, s.b.value));
            Real gz = mulUpper(s.a.exact.hi, powNonNegative(az, s.am1).hi);
            return normBound(Vec3(gx, gy, gz), gamma(8));
        }
        case ShapeType::Supertoroid: {
            SuperParameters s = superParameters(exponents);
            Interval r(std::fabs(minor));
            Interval ax = abs(X), ay = abs(Y), az = abs(Z);
            Interval n = pNormRange(ax, ay, s.b.value, s.invB);
            Interval u = abs(n - Interval(major)) / r;
            Interval w = az / r;
            Real c = (Interval(s.a.exact.hi) / r).hi;
            Real up = mulUpper(c, powNonNegative(u, s.am1).hi);
            Real gx = mulUpper(up, ratioPowerBound(ax, n, s.bm1, s.b.value));
            Real gy = mulUpper(up, ratioPowerBound(ay, n, s.bm1, s.b.value));
            Real gz = mulUpper(c, powNonNegative(w, s.am1).hi);
            return normBound(Vec3(gx, gy, gz), gamma(8));
        }
        case ShapeType::Ratioquadric:
            return normBound(Vec3(pseudoPowerDerivativeBound(X, exponents[0]),
                                  pseudoPowerDerivativeBound(Y, exponents[1]),
                                  pseudoPowerDerivativeBound(Z, exponents[2])),
                             0);
        case ShapeType::Polynomial: {
            Interval g[3];
            polynomialRange(terms, X, Y, Z, g);
            return normBound(Vec3(g[0].mag(), g[1].mag(), g[2].mag()), 0);
        }
    }
    return kInfinity;
}

using detail::formatNumber;
using detail::requireFinite;

void ImplicitShape::validate() const {
    const ImplicitShape& s = *this;
    auto exponentIn = [](Real v, Real low, Real high, bool openLo, const std::string& field) {
        bool ok = std::isfinite(v) && (openLo ? v > low : v >= low) && v <= high;
        if (!ok)
            throw InvalidArgument(field, "must be in " + std::string(openLo ? "(" : "[") +
                                             formatNumber(low) + ", " + formatNumber(high) + "], got " + formatNumber(v));
    };
    switch (s.type) {
        case ShapeType::Sphere:
            requireFinite(s.center, "center");
            detail::requirePositive(s.radius, "radius");
            break;
        case ShapeType::Cube:
            requireFinite(s.lo, "min");
            requireFinite(s.hi, "max");
            if (!(s.lo.array() < s.hi.array()).all())
                throw InvalidArgument("max", "must exceed min on every axis");
            break;
        case ShapeType::Torus:
            detail::requirePositive(s.major, "major");
            detail::requirePositive(s.minor, "minor");
            break;
        case ShapeType::Cylinder: detail::requirePositive(s.radius, "radius"); break;
        case ShapeType::Paraboloid:
        case ShapeType::Hyperboloid: break;
        case ShapeType::Quadric: {
            bool any = false;
            for (int i = 0; i < 10; ++i) {
                if (!std::isfinite(s.coefficients[i]))
                    throw InvalidArgument("coefficients[" + std::to_string(i) + "]",
                                          "must be finite");
                if (i < 9 && s.coefficients[i] != 0) any = true;
            }
            if (!any) throw InvalidArgument("coefficients", "are constant (no surface)");
            break;
        }
        case ShapeType::Superellipsoid:
            for (int i = 0; i < 2; ++i)
                exponentIn(s.exponents[i], 0.01, 100, false,
                           "exponents[" + std::to_string(i) + "]");
            break;
        case ShapeType::Supertoroid:
            detail::requirePositive(s.major, "major");
            detail::requirePositive(s.minor, "minor");
            for (int i = 0; i < 2; ++i)
                exponentIn(s.exponents[i], 0.01, 100, false,
                           "exponents[" + std::to_string(i) + "]");
            break;
        case ShapeType::Ratioquadric:
            for (int i = 0; i < 3; ++i)
                exponentIn(s.exponents[i], 0, 1, true, "exponents[" + std::to_string(i) + "]");
            break;
        case ShapeType::Polynomial: {
            if (s.terms.empty()) throw InvalidArgument("terms", "must not be empty");
            bool nonConstant = false;
            for (std::size_t i = 0; i < s.terms.size(); ++i) {
                const PolynomialTerm& t = s.terms[i];
                std::string f = "terms[" + std::to_string(i) + "]";
                if (!std::isfinite(t.c)) throw InvalidArgument(f, "coefficient must be finite");
                if (t.i < 0 || t.j < 0 || t.k < 0)
                    throw InvalidArgument(f, "powers must be non-negative integers");
                if (t.i + t.j + t.k > 64)
                    throw InvalidArgument(f, "total degree must be at most 64");
                if (t.c != 0 && t.i + t.j + t.k > 0) nonConstant = true;
            }
            if (!nonConstant) throw InvalidArgument("terms", "are constant (no surface)");
            break;
        }
    }
}

}  // namespace blobtree
