#pragma once
/// @file math.h
/// Scalar and vector types, rounding-error bounds and small numerical helpers.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace blobtree {

/// The floating-point type of every computation.
using Real = double;
using Vec3 = Eigen::Matrix<Real, 3, 1>;
using Vec2 = Eigen::Matrix<Real, 2, 1>;
using Mat3 = Eigen::Matrix<Real, 3, 3>;
using Mat4 = Eigen::Matrix<Real, 4, 4>;

constexpr Real kInfinity = std::numeric_limits<Real>::infinity();
constexpr Real kMachineEpsilon = std::numeric_limits<Real>::epsilon() * 0.5;  ///< unit roundoff u
constexpr Real kPi = 3.14159265358979323846264338327950288;

/// Higham's gamma_n = n u / (1 - n u): bound on the relative error of n rounded operations.
constexpr Real gamma(int n) { return (n * kMachineEpsilon) / (1 - n * kMachineEpsilon); }

/// Whether every coefficient of @p v is finite. Unlike Eigen's allFinite(), which subtracts each
/// coefficient from itself, this compares nothing and computes nothing, so it raises no
/// floating-point exception on an infinity or a NaN.
template <typename Derived>
bool allFinite(const Eigen::DenseBase<Derived>& v) {
    for (Eigen::Index j = 0; j < v.cols(); ++j)
        for (Eigen::Index i = 0; i < v.rows(); ++i)
            if (!std::isfinite(v.derived().coeff(i, j))) return false;
    return true;
}

/// std::pow(x, e) for x >= 0, except that 0 to a negative power is +inf without the
/// division-by-zero exception std::pow raises for it.
inline Real powZeroSafe(Real x, Real e) { return x == 0 && e < 0 ? kInfinity : std::pow(x, e); }

template <typename T>
constexpr T sqr(T x) {
    return x * x;
}

/// The next representable number above @p x (std::nextafter(x, inf), inlined: interval
/// arithmetic calls it twice per operation). NaN and +inf are returned unchanged; -0 and +0
/// both step to the smallest subnormal.
inline Real nextUp(Real x) {
    if (!(x < kInfinity)) return x;
    if (x == 0) return std::numeric_limits<Real>::denorm_min();
    std::uint64_t u;
    std::memcpy(&u, &x, sizeof u);
    u = x > 0 ? u + 1 : u - 1;
    std::memcpy(&x, &u, sizeof u);
    return x;
}
/// The next representable number below @p x (std::nextafter(x, -inf)).
inline Real nextDown(Real x) { return -nextUp(-x); }

/// x^n for an integer n >= 0 by repeated multiplication: n - 1 roundings.
inline Real powInt(Real x, int n) {
    Real r = 1;
    for (int i = 0; i < n; ++i) r *= x;
    return r;
}

/// a*b - c*d with one rounding error's worth of accuracy (Kahan's algorithm with FMA).
inline Real differenceOfProducts(Real a, Real b, Real c, Real d) {
    Real cd = c * d;
    Real err = std::fma(-c, d, cd);
    Real dop = std::fma(a, b, -cd);
    return dop + err;
}

/// Real roots of a t^2 + b t + c = 0, sorted, without catastrophic cancellation
/// (q = -(b + sgn(b) sqrt(disc)) / 2, roots q/a and c/q). Degenerate a = 0 is handled as linear.
/// @return the number of real roots (0, 1 or 2); a double root is reported twice.
inline int solveQuadratic(Real a, Real b, Real c, Real& t0, Real& t1) {
    if (a == 0) {
        if (b == 0) return 0;
        t0 = t1 = -c / b;
        return 1;
    }
    Real disc = differenceOfProducts(b, b, 4 * a, c);
    if (disc < 0) return 0;
    Real root = std::sqrt(disc);
    Real q = (b < 0) ? -0.5 * (b - root) : -0.5 * (b + root);
    if (q == 0) {  // b == 0 and disc == 0, so c == 0: double root at 0
        t0 = t1 = 0;
        return 2;
    }
    t0 = q / a;
    t1 = c / q;
    if (t0 > t1) std::swap(t0, t1);
    return 2;
}

/// Affine map p -> A p + b.
struct Affine {
    Mat3 A = Mat3::Identity();
    Vec3 b = Vec3::Zero();

    Vec3 apply(const Vec3& p) const { return A * p + b; }
    Vec3 applyLinear(const Vec3& v) const { return A * v; }
    Affine operator*(const Affine& o) const { return Affine{A * o.A, A * o.b + b}; }
    Affine inverse() const {
        Mat3 inv = A.inverse();
        return Affine{inv, -(inv * b)};
    }
    static Affine identity() { return Affine{}; }
    static Affine translation(const Vec3& t) { return Affine{Mat3::Identity(), t}; }
    static Affine scaling(const Vec3& s) { return Affine{Mat3(s.asDiagonal()), Vec3::Zero()}; }
    /// Rotation by @p degrees about @p axis (right-handed).
    static Affine rotation(const Vec3& axis, Real degrees) {
        Mat3 r = Eigen::AngleAxis<Real>(degrees * kPi / 180, axis.normalized()).toRotationMatrix();
        return Affine{r, Vec3::Zero()};
    }
};

/// Largest singular value of a 3x3 matrix: the Lipschitz constant of p -> A p.
Real spectralNorm(const Mat3& A);

}  // namespace blobtree
