#pragma once
/// @file reference.h
/// Shared helpers of the raymarch tests and benchmarks: __float128 arithmetic, a
/// per-trial-seeded random ray generator, and a reference real-root finder for polynomials
/// with __float128 coefficients (derivative bracketing: the roots of p' split the range into
/// pieces where p is monotone, and each piece with a sign change holds exactly one root).
/// None of this calls the code under test.

#include <blobtree/raymarch/ray.h>
#include <quadmath.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace blobtree::test {

using Q = __float128;

inline Q qabs(Q x) { return x < 0 ? -x : x; }
inline Q qsqrt(Q x) { return sqrtq(x); }
inline Q qmax(Q a, Q b) { return a > b ? a : b; }
inline Q qmin(Q a, Q b) { return a < b ? a : b; }

struct QVec {
    Q x = 0, y = 0, z = 0;
    QVec() = default;
    QVec(Q a, Q b, Q c) : x(a), y(b), z(c) {}
    explicit QVec(const Vec3& v) : x(v.x()), y(v.y()), z(v.z()) {}
    Q operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
    Vec3 toVec3() const { return Vec3((double)x, (double)y, (double)z); }
};
inline QVec operator+(const QVec& a, const QVec& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline QVec operator-(const QVec& a, const QVec& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline QVec operator*(Q s, const QVec& a) { return {s * a.x, s * a.y, s * a.z}; }
inline Q dot(const QVec& a, const QVec& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Q norm(const QVec& a) { return qsqrt(dot(a, a)); }

constexpr double kU = kMachineEpsilon;  ///< unit roundoff of double

// ---------------------------------------------------------------------------------------
// Random numbers: SplitMix64, seeded per trial so that any failing trial can be re-run alone.

class Rng {
  public:
    Rng(std::uint64_t seed, std::uint64_t trial)
        : state_(seed * 0x9E3779B97F4A7C15ull + trial * 0xBF58476D1CE4E5B9ull + 1) {}
    std::uint64_t next() {
        std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    /// Uniform in [0, 1).
    double uniform() { return (next() >> 11) * 0x1.0p-53; }
    double uniform(double a, double b) { return a + (b - a) * uniform(); }
    double logUniform(double lo, double hi) {
        return std::exp(uniform(std::log(lo), std::log(hi)));
    }
    bool chance(double p) { return uniform() < p; }
    int integer(int lo, int hi) { return lo + static_cast<int>(uniform() * (hi - lo + 1)); }
    Vec3 unitVector() {
        while (true) {
            Vec3 v(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
            double n2 = v.squaredNorm();
            if (n2 > 1e-4 && n2 <= 1) return v / std::sqrt(n2);
        }
    }
    Vec3 inBox(const Vec3& lo, const Vec3& hi) {
        return Vec3(uniform(lo.x(), hi.x()), uniform(lo.y(), hi.y()), uniform(lo.z(), hi.z()));
    }

  private:
    std::uint64_t state_;
};

/// A test ray for a shape of size @p scale around @p center:
/// - with probability pInside the origin is @p insidePoint (drawn by the caller), the
///   direction random;
/// - otherwise the origin is at distance scale * 10^U(0.01, 6) from the centre, and the
///   direction is aimed at a random point of the box center +- aim * scale (60%) or random;
/// - half the directions are unit, half scaled by 10^U(-3, 3).
inline Ray makeTestRay(Rng& g, const Vec3& center, double scale, const Vec3& aim, bool useInside,
                       const Vec3& insidePoint) {
    Ray r;
    if (useInside) {
        r.o = insidePoint;
        r.d = g.unitVector();
    } else {
        r.o = center + scale * std::pow(10.0, g.uniform(0.01, 6)) * g.unitVector();
        if (g.chance(0.6)) {
            Vec3 target =
                center + scale * Vec3(g.uniform(-aim.x(), aim.x()), g.uniform(-aim.y(), aim.y()),
                                      g.uniform(-aim.z(), aim.z()));
            r.d = (target - r.o).normalized();
        } else {
            r.d = g.unitVector();
        }
    }
    if (g.chance(0.5)) r.d *= std::pow(10.0, g.uniform(-3, 3));
    return r;
}

// ---------------------------------------------------------------------------------------
// Polynomials with __float128 coefficients (lowest degree first)

using QPoly = std::vector<Q>;

inline int degreeQ(const QPoly& c) {
    int n = static_cast<int>(c.size()) - 1;
    while (n > 0 && c[n] == 0) --n;
    return n;
}
inline Q evalQ(const QPoly& c, Q x) {
    Q y = 0;
    for (int i = static_cast<int>(c.size()) - 1; i >= 0; --i) y = y * x + c[i];
    return y;
}
inline QPoly derivQ(const QPoly& c) {
    QPoly d;
    for (std::size_t i = 1; i < c.size(); ++i) d.push_back(Q(double(i)) * c[i]);
    if (d.empty()) d.push_back(0);
    return d;
}
inline QPoly mulQ(const QPoly& a, const QPoly& b) {
    QPoly r(a.size() + b.size() - 1, 0);
    for (std::size_t i = 0; i < a.size(); ++i)
        for (std::size_t j = 0; j < b.size(); ++j) r[i + j] += a[i] * b[j];
    return r;
}
inline QPoly addQ(const QPoly& a, const QPoly& b) {
    QPoly r(std::max(a.size(), b.size()), 0);
    for (std::size_t i = 0; i < a.size(); ++i) r[i] += a[i];
    for (std::size_t i = 0; i < b.size(); ++i) r[i] += b[i];
    return r;
}

/// Root of the monotone p on [a, b] with p(a) p(b) < 0: Newton with bisection fallback.
inline Q monotoneRootQ(const QPoly& c, const QPoly& dc, Q a, Q b, Q fa) {
    Q x = a / 2 + b / 2;
    for (int it = 0; it < 400; ++it) {
        Q fx = evalQ(c, x);
        if (fx == 0) return x;
        if ((fx < 0) == (fa < 0)) {
            a = x;
            fa = fx;
        } else {
            b = x;
        }
        if (!(b - a > 1e-33 * qmax(qabs(a), qabs(b)))) return a / 2 + b / 2;
        Q dfx = evalQ(dc, x);
        Q xn = dfx != 0 ? x - fx / dfx : a / 2 + b / 2;
        if (!(xn > a && xn < b)) xn = a / 2 + b / 2;
        if (qabs(xn - x) <= 1e-33 * qabs(x)) return xn;
        x = xn;
    }
    return x;
}

/// Real roots of p in [lo, hi] (finite), ascending, by derivative bracketing. Exact zeros
/// at critical points (double roots) are reported once.
inline std::vector<Q> refRootsQ(const QPoly& cIn, Q lo, Q hi) {
    QPoly c(cIn.begin(), cIn.begin() + degreeQ(cIn) + 1);
    std::vector<Q> roots;
    int n = degreeQ(c);
    if (n == 0) return roots;
    if (n == 1) {
        Q r = -c[0] / c[1];
        if (r >= lo && r <= hi) roots.push_back(r);
        return roots;
    }
    QPoly dc = derivQ(c);
    std::vector<Q> crit = refRootsQ(dc, lo, hi);
    std::vector<Q> pts;
    pts.push_back(lo);
    for (Q x : crit)
        if (x > lo && x < hi) pts.push_back(x);
    pts.push_back(hi);
    for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
        Q a = pts[i], b = pts[i + 1];
        Q fa = evalQ(c, a), fb = evalQ(c, b);
        if (fa == 0) {
            if (roots.empty() || roots.back() != a) roots.push_back(a);
            continue;
        }
        if (fb == 0) continue;  // reported as the next piece's left end
        if ((fa < 0) != (fb < 0)) roots.push_back(monotoneRootQ(c, dc, a, b, fa));
    }
    if (evalQ(c, hi) == 0 && (roots.empty() || roots.back() != hi)) roots.push_back(hi);
    return roots;
}

/// The first root above 0 in @p roots, stored in @p t (left alone if there is none).
inline bool firstPositive(const std::vector<Q>& roots, Q& t) {
    for (Q r : roots)
        if (r > 0) {
            t = r;
            return true;
        }
    return false;
}

/// Cauchy's bound in __float128.
inline Q cauchyBoundQ(const QPoly& c) {
    int n = degreeQ(c);
    Q m = 0;
    for (int i = 0; i < n; ++i) m = qmax(m, qabs(c[i] / c[n]));
    return 1 + m;
}

/// The polynomial of a line o + t d substituted into a linear form a + b.p (degree 1 in t).
inline QPoly linearQ(Q o, Q d) { return QPoly{o, d}; }

/// Printable double.
inline double D(Q x) { return static_cast<double>(x); }

}  // namespace blobtree::test
