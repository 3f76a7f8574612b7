#pragma once
/// @file polynomial.h
/// Real roots of univariate real polynomials: Horner's rule with an error bound, closed-form
/// cubic and quartic, Laguerre's method with deflation and polishing, and Sturm sequences.
/// Plain Horner evaluation and the bracketed root refiner (refineRoot) are in
/// blobtree/fields/roots.h.
///
/// A polynomial of degree n is the coefficient array c[0..n] with p(x) = sum_i c[i] x^i
/// (lowest degree first). Root lists are sorted ascending.

#include <blobtree/fields/math.h>
#include <blobtree/fields/roots.h>
#include <blobtree/raymarch/small_vector.h>

#include <cmath>

namespace blobtree {

/// Degree up to which the root finders work without heap allocation.
constexpr int kPolynomialInlineDegree = 24;

/// A value computed by Horner's rule and a bound on its rounding error.
struct HornerValue {
    Real value = 0;
    Real errorBound = 0;  ///< |computed - exact p(x)| <= errorBound (x taken as exact)
};

/// p(x) by Horner's rule with Higham's running error bound (N. J. Higham, "Accuracy and
/// Stability of Numerical Algorithms", 2nd ed., 2002, Algorithm 5.1).
inline HornerValue evaluatePolynomialWithBound(const Real* c, int n, Real x) {
    Real y = c[n];
    Real mu = 0.5 * std::fabs(y);
    Real ax = std::fabs(x);
    for (int i = n - 1; i >= 0; --i) {
        y = x * y + c[i];
        mu = ax * mu + std::fabs(y);
    }
    // The bound is u (2 mu - |y|); a factor (1 + 4u) covers the rounding of mu itself
    return HornerValue{y, kMachineEpsilon * (1 + 4 * kMachineEpsilon) * (2 * mu - std::fabs(y))};
}

/// Real roots of c[0] + c[1] x + c[2] x^2 + c[3] x^3 (Cardano's formula for one real root,
/// Viète's trigonometric form for three), each polished by Newton's method on the cubic.
/// Degenerate leading coefficients fall back to lower degree.
/// @return the number of real roots, with a double root reported twice.
int solveCubic(const Real c[4], Real roots[3]);

/// Real roots of the quartic c[0..4] by Ferrari's method: the depressed quartic is split
/// into two quadratics through the largest root of its resolvent cubic. Every root is then
/// polished by Newton's method on the original quartic. A pair that the closed form reports
/// as complex with a tiny imaginary part is reported as a real double root only if the
/// quartic vanishes there within its Horner error bound (see isNumericalRoot), so
/// near-tangent complex pairs are not turned into false hits.
/// @return the number of real roots (0..4), sorted.
int solveQuartic(const Real c[5], Real roots[4]);

/// True if @p x is a root of p within rounding: |p(x)| <= 2 * (Horner error bound at x).
inline bool isNumericalRoot(const Real* c, int n, Real x) {
    HornerValue h = evaluatePolynomialWithBound(c, n, x);
    return std::fabs(h.value) <= 2 * h.errorBound;
}

/// Decides the double-root candidate @p x0 (the real part of a pair a solver found complex, of
/// p = c[0..n]): x is moved to the nearby critical point of p (Newton's method on p', four
/// steps), and the pair is a real double root there only if p vanishes within rounding
/// (isNumericalRoot), at x or else at x0. @return true with the double root in @p x.
bool acceptNearDoubleRoot(const Real* c, int n, Real x0, Real& x);

/// Real roots by Laguerre's method (E. Laguerre 1880; global convergence for real-rooted
/// polynomials, cubic near simple roots; see Kahan 1967 and Press et al., Numerical Recipes,
/// ch. 9.5 for the method; this is an independent implementation). Each root is found from
/// the deflated polynomial, starting at 0 (smallest roots first, for stable forward
/// deflation), and polished on the ORIGINAL polynomial. Iterations stop when |p(x)| falls
/// below the running Horner error bound (complex arithmetic), not at a fixed tolerance such
/// as the float-era EPSS = 1e-7. A converged z counts as real only if a real root of the
/// deflated polynomial is verified next to Re z (Newton from Re z, then a sign change or a
/// zero within rounding, within max(2 |Im z|, the root's rounding uncertainty)); that root,
/// not Re z, is deflated as a linear factor, otherwise z and its conjugate as a real
/// quadratic factor. At the end a complex pair x +- iy is reported as a real double root
/// only if p vanishes at x within its Horner error bound (no test on the size of y, unlike
/// the |Im| <= 2e-6 |Re| of Numerical Recipes in C, which turns near-tangent complex pairs
/// into false double roots in double), and every real root must be a root of the original
/// p within rounding or a sign change of it.
/// @param roots room for n values. @return the number of real roots (with multiplicity).
int realRootsLaguerre(const Real* c, int n, Real* roots);

/// All n complex roots (re[i], im[i]) by Laguerre's method with deflation and polishing;
/// conjugate pairs are adjacent. @return the number of roots found (n unless the iteration
/// failed, which has not been observed).
int complexRootsLaguerre(const Real* c, int n, Real* re, Real* im);

/// Cauchy's bound: every root satisfies |x| <= 1 + max_i |c[i] / c[n]|.
Real cauchyRootBound(const Real* c, int n);

/// A bound on the roots' magnitude: the smaller of Cauchy's and Fujiwara's (1916),
/// |x| <= 2 max(|c[n-1] / c[n]|, |c[n-2] / c[n]|^(1/2), ..., |c[0] / (2 c[n])|^(1/n)), enlarged
/// by 1e-10 relative for the rounding of the roots. Fujiwara's is within a factor 2 of the largest root, where Cauchy's
/// grows like its n-th power (roots near 1e5 give 1e50 at degree 10).
Real rootMagnitudeBound(const Real* c, int n);

/// Precision of the Sturm sequence's coefficients and evaluation. The remainders of
/// polynomials with roots spread over many orders of magnitude lose digits: on degree 2-10
/// polynomials with roots in 1e-8..1e8 the counts lost 7% of the separated roots in double
/// and 0.1% in long double, none in quadruple precision (software arithmetic, several times
/// slower). Long double is enough for well-scaled low-degree polynomials such as the torus
/// quartic after its origin shift.
enum class SturmPrecision {
    Extended,  ///< long double (64-bit significand on x86-64)
    Quad       ///< quadruple precision (113-bit significand; GCC's __float128)
};

/// Distinct real roots in (lo, hi] by Sturm sequence isolation (bisection on root counts,
/// geometric splits across orders of magnitude; the sequence p0 = p, p1 = p',
/// p_{k+1} = -rem(p_{k-1}, p_k) (Sturm 1829) is built and evaluated in @p precision, remainder
/// coefficients below their own rounding-error estimate are zero, so it ends at the numerical
/// gcd) and refinement to float64 accuracy by refineRoot on p itself. A sign change of p
/// between two evaluation points is always a root (even where rounding made a count wrong);
/// counts only decide where to keep splitting, and a root that p does not cross (a multiple
/// root) is reported only if p vanishes there within its Horner error bound; roots with p zero
/// within rounding between them are merged. lo and hi may be infinite.
/// @param roots room for n values. @return the number of roots.
int realRootsSturm(const Real* c, int n, Real lo, Real hi, Real* roots,
                   SturmPrecision precision = SturmPrecision::Quad);

}  // namespace blobtree
