// Tests of the analytic implicit shapes (fields/implicit.h).
//
// References are independent of the implementation: each shape's formula from the contract
// re-implemented in long double (64-bit significand), gradients by long-double central
// differences with one Richardson step. Seeds are fixed; INFO names the shape and trial.

#include <blobtree/fields/aabb.h>
#include <blobtree/fields/implicit.h>
#include <blobtree/fields/interval.h>
#include <blobtree/fields/math.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "support/fp_traps.h"
#include "support/random.h"

using namespace blobtree;
using LD = long double;

namespace {

constexpr LD kU = LD(std::numeric_limits<double>::epsilon()) / 2;  ///< double unit roundoff
constexpr LD kInfL = std::numeric_limits<LD>::infinity();

struct PointL {
    LD x, y, z;
};

PointL toL(const Vec3& p) { return {LD(p.x()), LD(p.y()), LD(p.z())}; }

LD ipowL(LD x, int n) {
    LD r = 1;
    for (int k = 0; k < n; ++k) r *= x;
    return r;
}

/// T * L with 0 * anything = 0 (error terms of vanishing quantities).
LD weighted(LD t, LD l) { return t == 0 ? 0 : t * l; }

/// |ln t| for t > 0, 0 for t = 0 (only used multiplied by t^a, which vanishes there).
LD absLog(LD t) { return t > 0 ? std::fabs(std::log(t)) : 0; }

std::string describe(const ImplicitShape& s) {
    std::ostringstream o;
    o.precision(17);
    o << shapeName(s.type);
    switch (s.type) {
        case ShapeType::Sphere:
            o << " c=" << s.center.transpose() << " r=" << s.radius;
            break;
        case ShapeType::Cube:
            o << " lo=" << s.lo.transpose() << " hi=" << s.hi.transpose();
            break;
        case ShapeType::Torus:
            o << " R=" << s.major << " r=" << s.minor;
            break;
        case ShapeType::Cylinder:
            o << " r=" << s.radius;
            break;
        case ShapeType::Quadric:
            o << " q=";
            for (Real c : s.coefficients) o << c << ",";
            break;
        case ShapeType::Superellipsoid:
            o << " e=" << s.exponents.transpose();
            break;
        case ShapeType::Supertoroid:
            o << " R=" << s.major << " r=" << s.minor << " e=" << s.exponents.transpose();
            break;
        case ShapeType::Ratioquadric:
            o << " pqr=" << s.exponents.transpose();
            break;
        case ShapeType::Polynomial:
            o << " terms=";
            for (const PolynomialTerm& t : s.terms)
                o << "[" << t.c << "," << t.i << "," << t.j << "," << t.k << "]";
            break;
        default:
            break;
    }
    return o.str();
}

// ---------------------------------------------------------------------------------------------
// Long-double references
// ---------------------------------------------------------------------------------------------

/// The b-norm of the superquadrics written as in the contract: (|x|^b + |y|^b)^(1/b).
LD superNormL(LD x, LD y, LD e2) {
    LD b = 2 / e2;
    return std::pow(std::pow(std::fabs(x), b) + std::pow(std::fabs(y), b), e2 / 2);
}

/// The ratioquadric pseudo-power g_p(u) = u / (p + (1 - p) u).
LD pseudoPowerL(LD u, LD p) { return u / (p + (1 - p) * u); }

/// F from the contract's formula, in long double.
LD refValue(const ImplicitShape& s, const PointL& p) {
    LD x = p.x, y = p.y, z = p.z;
    switch (s.type) {
        case ShapeType::Sphere: {
            LD dx = x - s.center.x(), dy = y - s.center.y(), dz = z - s.center.z();
            return dx * dx + dy * dy + dz * dz - LD(s.radius) * s.radius;
        }
        case ShapeType::Cube: {
            LD f = -kInfL;
            LD q[3] = {x, y, z};
            for (int i = 0; i < 3; ++i) {
                LD c = (LD(s.lo[i]) + s.hi[i]) / 2, h = (LD(s.hi[i]) - s.lo[i]) / 2;
                f = std::max(f, std::fabs(q[i] - c) - h);
            }
            return f;
        }
        case ShapeType::Torus: {
            LD t = s.major - std::sqrt(x * x + y * y);
            return t * t + z * z - LD(s.minor) * s.minor;
        }
        case ShapeType::Cylinder:
            return x * x + y * y - LD(s.radius) * s.radius;
        case ShapeType::Paraboloid:
            return x * x + y * y - z;
        case ShapeType::Hyperboloid:
            return x * x + y * y - z * z - 1;
        case ShapeType::Quadric: {
            const std::array<Real, 10>& c = s.coefficients;
            return c[0] * x * x + c[1] * y * y + c[2] * z * z + c[3] * x * y + c[4] * x * z +
                   c[5] * y * z + c[6] * x + c[7] * y + c[8] * z + c[9];
        }
        case ShapeType::Superellipsoid: {
            LD e1 = s.exponents[0], e2 = s.exponents[1];
            LD b = 2 / e2;
            LD sum = std::pow(std::fabs(x), b) + std::pow(std::fabs(y), b);
            return std::pow(sum, e2 / e1) + std::pow(std::fabs(z), 2 / e1) - 1;
        }
        case ShapeType::Supertoroid: {
            LD e1 = s.exponents[0], e2 = s.exponents[1];
            LD r = s.minor;
            LD n = superNormL(x, y, e2);
            return std::pow(std::fabs(n - s.major) / r, 2 / e1) +
                   std::pow(std::fabs(z) / r, 2 / e1) - 1;
        }
        case ShapeType::Ratioquadric:
            return pseudoPowerL(x * x, s.exponents[0]) + pseudoPowerL(y * y, s.exponents[1]) +
                   pseudoPowerL(z * z, s.exponents[2]) - 1;
        case ShapeType::Polynomial: {
            LD f = 0;
            for (const PolynomialTerm& t : s.terms)
                f += t.c * ipowL(x, t.i) * ipowL(y, t.j) * ipowL(z, t.k);
            return f;
        }
    }
    return 0;
}

/// A bound of the rounding error of a double evaluation of F at p: the first-order error of
/// the formula's operations, doubled. For sums of products it is gamma(ops) times the sum of
/// the magnitudes of the terms (Higham, Accuracy and Stability, 3.1), ops the longest chain of
/// roundings. Superquadric powers add the relative error of their base times the exponent, and
/// a |ln base| u for the exponent 2/e being a rounded double.
LD refErrorBound(const ImplicitShape& s, const PointL& p) {
    LD x = p.x, y = p.y, z = p.z;
    auto gammaL = [](int n) { return n * kU / (1 - n * kU); };
    switch (s.type) {
        case ShapeType::Sphere: {
            LD dx = x - s.center.x(), dy = y - s.center.y(), dz = z - s.center.z();
            return 2 * gammaL(7) * (dx * dx + dy * dy + dz * dz + LD(s.radius) * s.radius);
        }
        case ShapeType::Cube: {
            LD m = 0;
            LD q[3] = {x, y, z};
            for (int i = 0; i < 3; ++i)
                m = std::max({m, std::fabs(q[i] - s.lo[i]), std::fabs(q[i] - s.hi[i])});
            return 2 * gammaL(1) * m;
        }
        case ShapeType::Torus: {
            LD rho = std::sqrt(x * x + y * y), t = s.major - rho;
            // rho carries 2u of itself, so (R - rho)^2 carries 2 |R - rho| 2u rho more.
            return 2 * gammaL(6) * (t * t + 2 * std::fabs(t) * rho + z * z + LD(s.minor) * s.minor);
        }
        case ShapeType::Cylinder:
            return 2 * gammaL(4) * (x * x + y * y + LD(s.radius) * s.radius);
        case ShapeType::Paraboloid:
            return 2 * gammaL(3) * (x * x + y * y + std::fabs(z));
        case ShapeType::Hyperboloid:
            return 2 * gammaL(5) * (x * x + y * y + z * z + 1);
        case ShapeType::Quadric: {
            const std::array<Real, 10>& c = s.coefficients;
            LD m = std::fabs(c[0] * x * x) + std::fabs(c[1] * y * y) + std::fabs(c[2] * z * z) +
                   std::fabs(c[3] * x * y) + std::fabs(c[4] * x * z) + std::fabs(c[5] * y * z) +
                   std::fabs(c[6] * x) + std::fabs(c[7] * y) + std::fabs(c[8] * z) +
                   std::fabs(LD(c[9]));
            return 2 * gammaL(12) * m;
        }
        case ShapeType::Superellipsoid: {
            // F = n^a + |z|^a - 1 with the b-norm n accurate to (4 + 3/b) u when both x, y are
            // non-zero (exact otherwise); pow adds 2u; rn(2/e1) moves t^a by a u |ln t|.
            LD e1 = s.exponents[0], e2 = s.exponents[1];
            LD a = 2 / e1, b = 2 / e2;
            LD n = superNormL(x, y, e2), az = std::fabs(z);
            LD en = (x != 0 && y != 0) ? (4 + 3 / b) * kU : 0;
            LD t1 = std::pow(n, a), t2 = std::pow(az, a);
            LD e = weighted(t1, a * (en + kU * absLog(n)) + 2 * kU) +
                   weighted(t2, a * kU * absLog(az) + 2 * kU) + 2 * kU * (t1 + t2 + 1);
            return 2 * e;
        }
        case ShapeType::Supertoroid: {
            // U = |n - R| / r carries (en n + u |n - R|) / r + u U; U^a multiplies that by
            // a U^(a-1), plus 2u and a u |ln U|; the z term as for the superellipsoid.
            LD e1 = s.exponents[0], e2 = s.exponents[1];
            LD a = 2 / e1, b = 2 / e2, r = s.minor;
            LD n = superNormL(x, y, e2);
            LD en = (x != 0 && y != 0) ? (4 + 3 / b) * kU : 0;
            LD U = std::fabs(n - s.major) / r, W = std::fabs(z) / r;
            LD t1 = std::pow(U, a), t2 = std::pow(W, a);
            LD dU = (en * n + kU * std::fabs(n - s.major)) / r + kU * U;
            LD e1Term = dU == 0 ? 0 : a * std::pow(U, a - 1) * dU;
            LD e = e1Term + weighted(t1, a * kU * absLog(U) + 2 * kU) +
                   weighted(t2, a * kU * (absLog(W) + 2) + 2 * kU) + 2 * kU * (t1 + t2 + 1);
            return 2 * e;
        }
        case ShapeType::Ratioquadric: {
            // Each g_p(x^2) has relative error 5u (4 roundings and that of x^2, which g_p
            // passes on at most once since u g'(u) <= g(u)).
            LD g = pseudoPowerL(x * x, s.exponents[0]) + pseudoPowerL(y * y, s.exponents[1]) +
                   pseudoPowerL(z * z, s.exponents[2]);
            return 2 * (5 * kU * g + gammaL(3) * (g + 1));
        }
        case ShapeType::Polynomial: {
            int degree = 0;
            LD m = 0;
            for (const PolynomialTerm& t : s.terms) {
                degree = std::max({degree, t.i, t.j, t.k});
                m += std::fabs(t.c * ipowL(x, t.i) * ipowL(y, t.j) * ipowL(z, t.k));
            }
            int ops = 3 * degree + 3 + static_cast<int>(s.terms.size());
            return 2 * gammaL(ops) * m;
        }
    }
    return 0;
}

/// Distance from p to the set where F is not smooth (+inf where F is smooth everywhere):
/// cube: the gap between the largest and second largest of the six face terms
///       lo_i - p_i, p_i - hi_i (F switches face there);
/// torus: the z axis (rho = 0);
/// superellipsoid: the planes x = 0, y = 0, z = 0 (|t|^b is not smooth at 0 for most b);
/// supertoroid: those planes and the core circle n = major.
LD singularDistance(const ImplicitShape& s, const PointL& p) {
    switch (s.type) {
        case ShapeType::Cube: {
            LD q[3] = {p.x, p.y, p.z};
            std::vector<LD> t;
            for (int i = 0; i < 3; ++i) {
                t.push_back(LD(s.lo[i]) - q[i]);
                t.push_back(q[i] - LD(s.hi[i]));
            }
            std::sort(t.begin(), t.end());
            return (t[5] - t[4]) / 2;
        }
        case ShapeType::Torus:
            return std::sqrt(p.x * p.x + p.y * p.y);
        case ShapeType::Superellipsoid:
            return std::min({std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)});
        case ShapeType::Supertoroid: {
            LD n = superNormL(p.x, p.y, s.exponents[1]);
            // |n - R| measured in n; n is 1-Lipschitz in the max norm for b >= 1 and at most
            // 2^(1/b - 1)-Lipschitz otherwise, so divide by that constant.
            LD b = 2 / LD(s.exponents[1]);
            LD lip = b >= 1 ? LD(2) : std::pow(LD(2), 1 / b);
            return std::min(
                {std::fabs(p.x), std::fabs(p.y), std::fabs(p.z), std::fabs(n - s.major) / lip});
        }
        default:
            return kInfL;
    }
}

/// Central differences of the long-double reference with one Richardson step:
/// (4 D(h/2) - D(h)) / 3 = F' + O(h^4), with step h[k] along axis k.
void fdGradient(const ImplicitShape& s, const PointL& p, const LD h[3], LD g[3]) {
    for (int k = 0; k < 3; ++k) {
        auto D = [&](LD step) {
            PointL a = p, b = p;
            LD* ca = k == 0 ? &a.x : (k == 1 ? &a.y : &a.z);
            LD* cb = k == 0 ? &b.x : (k == 1 ? &b.y : &b.z);
            LD base = *ca;
            LD up = base + step, down = base - step;
            *ca = up;
            *cb = down;
            return (refValue(s, a) - refValue(s, b)) / (up - down);
        };
        g[k] = (4 * D(h[k] / 2) - D(h[k])) / 3;
    }
}

/// Magnitude of the terms of the gradient (scale of its rounding error and of the
/// cancellation in the finite differences).
LD gradientMagnitude(const ImplicitShape& s, const PointL& p, const LD g[3]) {
    LD x = p.x, y = p.y, z = p.z;
    LD gn = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    switch (s.type) {
        case ShapeType::Quadric: {
            const std::array<Real, 10>& c = s.coefficients;
            LD ax = std::fabs(x), ay = std::fabs(y), az = std::fabs(z);
            return gn + 2 * std::fabs(c[0]) * ax + 2 * std::fabs(c[1]) * ay +
                   2 * std::fabs(c[2]) * az + std::fabs(c[3]) * (ax + ay) +
                   std::fabs(c[4]) * (ax + az) + std::fabs(c[5]) * (ay + az) + std::fabs(c[6]) +
                   std::fabs(c[7]) + std::fabs(c[8]);
        }
        case ShapeType::Polynomial: {
            LD m = gn;
            for (const PolynomialTerm& t : s.terms) {
                if (t.i > 0)
                    m += std::fabs(t.c * t.i * ipowL(x, t.i - 1) * ipowL(y, t.j) * ipowL(z, t.k));
                if (t.j > 0)
                    m += std::fabs(t.c * t.j * ipowL(x, t.i) * ipowL(y, t.j - 1) * ipowL(z, t.k));
                if (t.k > 0)
                    m += std::fabs(t.c * t.k * ipowL(x, t.i) * ipowL(y, t.j) * ipowL(z, t.k - 1));
            }
            return m;
        }
        case ShapeType::Torus: {
            LD rho = std::sqrt(x * x + y * y);
            return gn + 2 * (rho + std::fabs(LD(s.major)));
        }
        default:
            return gn;
    }
}

// ---------------------------------------------------------------------------------------------
// Shape catalogue and sampling
// ---------------------------------------------------------------------------------------------

struct Sample {
    ImplicitShape shape;
    Real scale;         ///< extent of the interesting region
    bool finiteBounds;  ///< bounds() is a finite box ({F <= 0} bounded and recognised as such)
};

std::vector<Sample> catalogue() {
    std::mt19937_64 rng(2024);
    testing::Uniform u(0, 1);
    auto uni = [&](double a, double b) { return a + (b - a) * u(rng); };
    std::vector<Sample> c;
    auto add = [&](ImplicitShape s, Real scale, bool finite) { c.push_back({s, scale, finite}); };

    add(ImplicitShape::sphere(Vec3(0, 0, 0), 1), 1, true);
    add(ImplicitShape::sphere(Vec3(3, -2, 5), 0.7), 6, true);
    add(ImplicitShape::sphere(Vec3(uni(-10, 10), uni(-10, 10), uni(-10, 10)), uni(0.1, 5)), 15,
        true);
    add(ImplicitShape::cube(Vec3(-1, -1, -1), Vec3(1, 1, 1)), 1, true);
    add(ImplicitShape::cube(Vec3(-1, -2, -3), Vec3(1, 2, 3)), 3, true);
    add(ImplicitShape::cube(Vec3(uni(-5, 0), uni(-5, 0), uni(-5, 0)),
                            Vec3(uni(0.1, 5), uni(0.1, 5), uni(0.1, 5))),
        5, true);
    add(ImplicitShape::torus(1, 0.25), 1.25, true);
    add(ImplicitShape::torus(2, 1), 3, true);
    add(ImplicitShape::torus(1, 1.5), 2.5, true);  // spindle torus
    add(ImplicitShape::torus(uni(0.5, 5), uni(0.05, 1)), 6, true);
    add(ImplicitShape::cylinder(1), 2, false);
    add(ImplicitShape::cylinder(0.3), 2, false);
    add(ImplicitShape::paraboloid(), 2, false);
    add(ImplicitShape::hyperboloid(), 2, false);
    add(ImplicitShape::quadric({1, 1, 1, 0, 0, 0, 0, 0, 0, -1}), 1, true);
    add(ImplicitShape::quadric({1, 2, 3, 0.5, -0.25, 0.75, 1, -2, 0.5, -4}), 3, true);
    add(ImplicitShape::quadric({1, -1, 0.5, 2, 0, -1, 0.3, 0.1, -2, 0.7}), 2, false);  // indefinite
    add(ImplicitShape::quadric({1, -1, 0, 0, 0, 0, 0, 0, -1, 0}), 2, false);           // saddle
    for (Vec2 e : {Vec2(1, 1), Vec2(2, 2), Vec2(0.5, 0.5), Vec2(0.1, 0.1), Vec2(3, 3), Vec2(1, 3),
                   Vec2(3, 1), Vec2(0.3, 2.5), Vec2(0.2, 1), Vec2(2, 1),
                   Vec2(uni(0.1, 3), uni(0.1, 3)), Vec2(uni(0.1, 3), uni(0.1, 3))})
        add(ImplicitShape::superellipsoid(e.x(), e.y()), 1, true);
    add(ImplicitShape::supertoroid(1, 0.25, 1, 1), 1.25, true);
    add(ImplicitShape::supertoroid(1, 0.5, 0.5, 0.5), 1.5, true);
    add(ImplicitShape::supertoroid(2, 0.5, 3, 0.2), 2.5, true);
    add(ImplicitShape::supertoroid(1, 0.3, 0.2, 3), 1.3, true);
    add(ImplicitShape::supertoroid(1, 2, 1, 1), 3, true);  // minor > major
    add(ImplicitShape::supertoroid(2, 1, 2, 2), 3, true);
    add(ImplicitShape::supertoroid(uni(0.5, 3), uni(0.1, 1), uni(0.1, 3), uni(0.1, 3)), 4, true);
    add(ImplicitShape::ratioquadric(1, 1, 1), 1, true);
    add(ImplicitShape::ratioquadric(0.5, 0.5, 0.5), 1, true);
    add(ImplicitShape::ratioquadric(0.1, 0.9, 0.3), 1, true);
    add(ImplicitShape::ratioquadric(0.01, 1, 0.5), 1, true);
    add(ImplicitShape::ratioquadric(uni(0.01, 1), uni(0.01, 1), uni(0.01, 1)), 1, true);
    add(ImplicitShape::polynomial({{1, 2, 0, 0}, {1, 0, 2, 0}, {1, 0, 0, 2}, {-1, 0, 0, 0}}), 1,
        false);
    add(ImplicitShape::polynomial({{1, 3, 0, 0}, {-2, 0, 1, 1}, {4, 0, 0, 0}}), 2, false);
    // Kummer-like quartic (x^2 + y^2 + z^2)^2 - 3 (x^2 + y^2) - z^2 + 1 expanded.
    add(ImplicitShape::polynomial({{1, 4, 0, 0},
                                   {1, 0, 4, 0},
                                   {1, 0, 0, 4},
                                   {2, 2, 2, 0},
                                   {2, 2, 0, 2},
                                   {2, 0, 2, 2},
                                   {-3, 2, 0, 0},
                                   {-3, 0, 2, 0},
                                   {-1, 0, 0, 2},
                                   {1, 0, 0, 0}}),
        2, false);
    {
        std::vector<PolynomialTerm> t;
        for (int k = 0; k < 6; ++k)
            t.push_back({uni(-2, 2), int(uni(0, 4.99)), int(uni(0, 3.99)), int(uni(0, 2.99))});
        add(ImplicitShape::polynomial(t), 2, false);
    }
    add(ImplicitShape::polynomial({{1, 20, 0, 0}, {-1, 0, 17, 0}, {0.5, 0, 0, 1}}), 1,
        false);  // high degree
    return c;
}

/// Points that exercise a shape: uniform over the region, log-uniform magnitudes, the axes,
/// the origin, far points (1e6) and points on the singular sets.
std::vector<Vec3> samplePoints(const Sample& s, std::mt19937_64& rng, int count) {
    testing::Uniform u(0, 1);
    auto uni = [&](double a, double b) { return a + (b - a) * u(rng); };
    Real L = s.scale;
    auto logCoordinate = [&]() { return (u(rng) < 0.5 ? -1 : 1) * L * std::pow(10.0, uni(-4, 2)); };
    std::vector<Vec3> pts;
    // Special points
    pts.push_back(Vec3::Zero());
    for (Real t : {0.5 * L, L, 1.5 * L, -0.75 * L}) {
        pts.push_back(Vec3(t, 0, 0));
        pts.push_back(Vec3(0, t, 0));
        pts.push_back(Vec3(0, 0, t));
        pts.push_back(Vec3(t, t, 0));
        pts.push_back(Vec3(0, t, t));
    }
    pts.push_back(Vec3(1e6, 0, 0));
    pts.push_back(Vec3(-1e6, 1e6, 1e6));
    pts.push_back(Vec3(3e5, -7e5, 2e5));
    for (int k = 0; k < 4; ++k) {
        Vec3 d = Vec3(uni(-1, 1), uni(-1, 1), uni(-1, 1)).normalized();
        pts.push_back(1e6 * d);
    }
    if (s.shape.type == ShapeType::Torus || s.shape.type == ShapeType::Supertoroid) {
        Real R = s.shape.major;
        pts.push_back(Vec3(R, 0, 0));
        pts.push_back(Vec3(0, -R, 0.1 * s.shape.minor));
        pts.push_back(Vec3(R, 0, s.shape.minor));
    }
    if (s.shape.type == ShapeType::Cube) {
        const Vec3 &lo = s.shape.lo, &hi = s.shape.hi;
        for (int i = 0; i < 8; ++i) pts.push_back(AABB(lo, hi).corner(i));
        pts.push_back(Vec3(hi.x(), hi.y(), 0.5 * (lo.z() + hi.z())));  // edge
        pts.push_back(0.5 * (lo + hi));                                // centre
    }
    // Random points
    while (static_cast<int>(pts.size()) < count) {
        double r = u(rng);
        if (r < 0.6) {
            pts.push_back(Vec3(uni(-2 * L, 2 * L), uni(-2 * L, 2 * L), uni(-2 * L, 2 * L)));
        } else if (r < 0.8) {
            pts.push_back(Vec3(logCoordinate(), logCoordinate(), logCoordinate()));
        } else if (r < 0.9) {
            // On a coordinate plane or axis
            Vec3 p(uni(-2 * L, 2 * L), uni(-2 * L, 2 * L), uni(-2 * L, 2 * L));
            int k = int(u(rng) * 3);
            p[k] = 0;
            if (u(rng) < 0.5) p[(k + 1) % 3] = 0;
            pts.push_back(p);
        } else {
            // Near the surface: bisection on the segment from the centre outwards
            Vec3 a = Vec3::Zero();
            if (s.shape.type == ShapeType::Sphere) a = s.shape.center;
            if (s.shape.type == ShapeType::Cube) a = 0.5 * (s.shape.lo + s.shape.hi);
            Vec3 b = a + 3 * L * Vec3(uni(-1, 1), uni(-1, 1), uni(-1, 1));
            Real fa = s.shape.value(a), fb = s.shape.value(b);
            if ((fa < 0) == (fb < 0)) continue;
            for (int it = 0; it < 80; ++it) {
                Vec3 m = 0.5 * (a + b);
                if ((s.shape.value(m) < 0) == (fa < 0))
                    a = m;
                else
                    b = m;
            }
            pts.push_back(u(rng) < 0.5 ? a : b);
        }
    }
    return pts;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------------

TEST_CASE("shape names and factories", "[implicit]") {
    CHECK(std::string(shapeName(ShapeType::Sphere)) == "sphere");
    CHECK(std::string(shapeName(ShapeType::Cube)) == "cube");
    CHECK(std::string(shapeName(ShapeType::Torus)) == "torus");
    CHECK(std::string(shapeName(ShapeType::Cylinder)) == "cylinder");
    CHECK(std::string(shapeName(ShapeType::Paraboloid)) == "paraboloid");
    CHECK(std::string(shapeName(ShapeType::Hyperboloid)) == "hyperboloid");
    CHECK(std::string(shapeName(ShapeType::Quadric)) == "quadric");
    CHECK(std::string(shapeName(ShapeType::Superellipsoid)) == "superellipsoid");
    CHECK(std::string(shapeName(ShapeType::Supertoroid)) == "supertoroid");
    CHECK(std::string(shapeName(ShapeType::Ratioquadric)) == "ratioquadric");
    CHECK(std::string(shapeName(ShapeType::Polynomial)) == "polynomial");

    ImplicitShape s = ImplicitShape::sphere(Vec3(1, 2, 3), 4);
    CHECK(s.type == ShapeType::Sphere);
    CHECK(s.center == Vec3(1, 2, 3));
    CHECK(s.radius == 4);
    s = ImplicitShape::cube(Vec3(-1, -2, -3), Vec3(4, 5, 6));
    CHECK(s.type == ShapeType::Cube);
    CHECK(s.lo == Vec3(-1, -2, -3));
    CHECK(s.hi == Vec3(4, 5, 6));
    s = ImplicitShape::torus(3, 0.5);
    CHECK((s.type == ShapeType::Torus && s.major == 3 && s.minor == 0.5));
    s = ImplicitShape::cylinder(2);
    CHECK((s.type == ShapeType::Cylinder && s.radius == 2));
    CHECK(ImplicitShape::paraboloid().type == ShapeType::Paraboloid);
    CHECK(ImplicitShape::hyperboloid().type == ShapeType::Hyperboloid);
    std::array<Real, 10> q{1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
    s = ImplicitShape::quadric(q);
    CHECK((s.type == ShapeType::Quadric && s.coefficients == q));
    s = ImplicitShape::superellipsoid(0.5, 2);
    CHECK((s.type == ShapeType::Superellipsoid && s.exponents[0] == 0.5 && s.exponents[1] == 2));
    s = ImplicitShape::supertoroid(2, 0.5, 0.3, 3);
    CHECK((s.type == ShapeType::Supertoroid && s.major == 2 && s.minor == 0.5 &&
           s.exponents[0] == 0.3 && s.exponents[1] == 3));
    s = ImplicitShape::ratioquadric(0.1, 0.2, 0.3);
    CHECK((s.type == ShapeType::Ratioquadric && s.exponents == Vec3(0.1, 0.2, 0.3)));
    s = ImplicitShape::polynomial({{2.5, 1, 2, 3}});
    REQUIRE(s.type == ShapeType::Polynomial);
    REQUIRE(s.terms.size() == 1);
    CHECK((s.terms[0].c == 2.5 && s.terms[0].i == 1 && s.terms[0].j == 2 && s.terms[0].k == 3));
}

TEST_CASE("hand-checked values and gradients", "[implicit]") {
    Vec3 g;
    // Sphere |p - c|^2 - r^2
    ImplicitShape s = ImplicitShape::sphere(Vec3(1, 2, 3), 2);
    CHECK(s.value(Vec3(1, 2, 3)) == -4);
    CHECK(s.valueAndGradient(Vec3(3, 2, 3), g) == 0);
    CHECK(g == Vec3(4, 0, 0));
    // Cube: max_i |p_i - c_i| - h_i
    s = ImplicitShape::cube(Vec3(-1, -2, -3), Vec3(1, 2, 3));
    CHECK(s.value(Vec3(0, 0, 0)) == -1);
    CHECK(s.value(Vec3(2, 0, 0)) == 1);
    CHECK(s.valueAndGradient(Vec3(0.5, 1.75, 0), g) == -0.25);
    CHECK(g == Vec3(0, 1, 0));
    CHECK(s.valueAndGradient(Vec3(0.5, -1.75, 0), g) == -0.25);
    CHECK(g == Vec3(0, -1, 0));
    CHECK(s.valueAndGradient(Vec3(2, 3, 4), g) == 1);  // corner: all three faces at distance 1
    CHECK(g == Vec3(1, 0, 0));
    // Torus (major - rho)^2 + z^2 - minor^2
    s = ImplicitShape::torus(1, 0.25);
    CHECK(s.value(Vec3(1, 0, 0)) == -0.0625);
    CHECK(s.value(Vec3(0, -1, 0)) == -0.0625);
    CHECK(s.valueAndGradient(Vec3(1.25, 0, 0), g) == 0);
    CHECK(g == Vec3(0.5, 0, 0));
    CHECK(s.valueAndGradient(Vec3(0, 0, 0), g) == 0.9375);
    CHECK(g == Vec3(0, 0, 0));
    CHECK(s.valueAndGradient(Vec3(0, 0, 0.5), g) == 1.1875);
    CHECK(g == Vec3(0, 0, 1));
    // Cylinder, paraboloid, hyperboloid
    s = ImplicitShape::cylinder(2);
    CHECK(s.value(Vec3(0, 0, 100)) == -4);
    CHECK(s.value(Vec3(2, 0, -7)) == 0);
    s = ImplicitShape::paraboloid();
    CHECK(s.value(Vec3(0, 0, 1)) == -1);
    CHECK(s.valueAndGradient(Vec3(1, 1, 2), g) == 0);
    CHECK(g == Vec3(2, 2, -1));
    s = ImplicitShape::hyperboloid();
    CHECK(s.value(Vec3(1, 0, 0)) == 0);
    CHECK(s.value(Vec3(0, 0, 0)) == -1);
    CHECK(s.valueAndGradient(Vec3(0, 0, 1), g) == -2);
    CHECK(g == Vec3(0, 0, -2));
    // Quadric x^2 + 2y^2 + 3z^2 + xy - 1
    s = ImplicitShape::quadric({1, 2, 3, 1, 0, 0, 0, 0, 0, -1});
    CHECK(s.valueAndGradient(Vec3(1, 1, 1), g) == 6);
    CHECK(g == Vec3(3, 5, 6));
    // Superellipsoid: e1 = e2 = 1 is the unit sphere x^2 + y^2 + z^2 - 1
    s = ImplicitShape::superellipsoid(1, 1);
    CHECK(s.value(Vec3(0.5, 0.5, 0.5)) == Approx(-0.25).epsilon(1e-15));
    CHECK(s.valueAndGradient(Vec3(0, 0.5, 0), g) == -0.75);
    CHECK(g.isApprox(Vec3(0, 1, 0), 1e-15));
    // e1 = e2 = 2: the octahedron |x| + |y| + |z| - 1, gradient the sign vector
    s = ImplicitShape::superellipsoid(2, 2);
    CHECK(s.valueAndGradient(Vec3(0.25, -0.25, 0.25), g) == Approx(-0.25).epsilon(1e-15));
    CHECK(g.isApprox(Vec3(1, -1, 1), 1e-15));
    // e1 = 1, e2 = 2: (|x| + |y|)^2 + z^2 - 1
    s = ImplicitShape::superellipsoid(1, 2);
    CHECK(s.value(Vec3(0.25, 0.25, 0.5)) == Approx(-0.5).epsilon(1e-15));
    // e1 = 2, e2 = 1: the double cone sqrt(x^2 + y^2) + |z| - 1
    s = ImplicitShape::superellipsoid(2, 1);
    CHECK(s.value(Vec3(0.6, 0.8, 0)) == Approx(0).margin(1e-15));
    CHECK(s.value(Vec3(0, 0, 0.75)) == -0.25);
    // Supertoroid: e1 = e2 = 1 is the torus divided by minor^2
    s = ImplicitShape::supertoroid(1, 0.25, 1, 1);
    CHECK(s.value(Vec3(1, 0, 0)) == -1);
    CHECK(s.value(Vec3(1.25, 0, 0)) == Approx(0).margin(1e-15));
    CHECK(s.value(Vec3(0, 0, 0)) == Approx(15).epsilon(1e-15));
    // e1 = e2 = 2: |(|x| + |y|) - major| + |z| - minor over minor
    s = ImplicitShape::supertoroid(2, 1, 2, 2);
    CHECK(s.value(Vec3(1, 1, 0.5)) == Approx(-0.5).epsilon(1e-15));
    CHECK(s.valueAndGradient(Vec3(1.5, -0.25, 0.25), g) == Approx(-0.5).epsilon(1e-15));
    CHECK(g.isApprox(Vec3(-1, 1, 1), 1e-15));
    // Ratioquadric: p = q = r = 1 is the unit sphere; p = 1/2 gives g(u) = 2u / (1 + u)
    s = ImplicitShape::ratioquadric(1, 1, 1);
    CHECK(s.value(Vec3(0.5, 0.5, 0.5)) == -0.25);
    s = ImplicitShape::ratioquadric(0.5, 0.5, 0.5);
    CHECK(s.value(Vec3(1, 0, 0)) == 0);
    CHECK(s.value(Vec3(0.5, 0, 0)) == Approx(-0.6).epsilon(1e-15));
    s = ImplicitShape::ratioquadric(0.25, 1, 1);
    {
        testing::FpTrapsPaused paused;  // 1e200 is beyond the trap-free range
        CHECK(s.value(Vec3(1e200, 0, 0)) == Approx(1.0 / 3).epsilon(1e-15));  // g(inf) = 1/(1-p)
    }
    // Polynomials, including odd powers of negative numbers
    s = ImplicitShape::polynomial({{1, 2, 0, 0}, {1, 0, 2, 0}, {1, 0, 0, 2}, {-1, 0, 0, 0}});
    CHECK(s.value(Vec3(0.5, 0.5, 0.5)) == -0.25);
    s = ImplicitShape::polynomial({{1, 3, 0, 0}, {-2, 0, 1, 1}, {4, 0, 0, 0}});
    CHECK(s.valueAndGradient(Vec3(-2, 1, 3), g) == -10);
    CHECK(g == Vec3(12, -6, -2));
    s = ImplicitShape::polynomial({{1, 21, 0, 0}});
    CHECK(s.value(Vec3(-1.5, 0, 0)) == -10460353203.0 / 2097152.0);  // -(3/2)^21, exact
}

TEST_CASE("values match the long-double formulas", "[implicit]") {
    std::mt19937_64 rng(11);
    std::vector<Sample> shapes = catalogue();
    for (size_t si = 0; si < shapes.size(); ++si) {
        const Sample& s = shapes[si];
        std::vector<Vec3> pts = samplePoints(s, rng, 2000);
        for (size_t trial = 0; trial < pts.size(); ++trial) {
            const Vec3& p = pts[trial];
            INFO(describe(s.shape) << " trial " << trial << " p=" << p.transpose());
            Real f = s.shape.value(p);
            LD ref = refValue(s.shape, toL(p));
            LD tol = refErrorBound(s.shape, toL(p));
            REQUIRE(std::isfinite(f));
            CHECK(std::fabs(f - ref) <= tol);
            Vec3 g;
            CHECK(s.shape.valueAndGradient(p, g) == f);
            CHECK(g.allFinite());
        }
    }
}

TEST_CASE("gradients match long-double finite differences where F is smooth", "[implicit]") {
    // Points closer to a singular set (see singularDistance) than 1e-3 of their scale are
    // skipped; elsewhere the step is 1e-4 of the distance to the singular set or of the length
    // over which the powers vary, so the Richardson truncation error is about (1e-4)^4
    // relatively. The tolerance is 1e-12 of the gradient's term magnitude (the double
    // evaluation is good to about 30 u there for the exponents used, 3e-15), plus the
    // cancellation error of the long-double differences.
    std::mt19937_64 rng(12);
    std::vector<Sample> shapes = catalogue();
    int checked = 0;
    for (size_t si = 0; si < shapes.size(); ++si) {
        const Sample& s = shapes[si];
        std::vector<Vec3> pts = samplePoints(s, rng, 1500);
        for (size_t trial = 0; trial < pts.size(); ++trial) {
            const Vec3& p = pts[trial];
            PointL pl = toL(p);
            LD scale = std::max(LD(s.scale), LD(p.cwiseAbs().maxCoeff()));
            LD d = singularDistance(s.shape, pl);
            if (d < 1e-3L * scale) continue;
            // Step: 1e-4 of the distance to the singular set, or of the length over which the
            // coordinate's powers vary (|p_k| / degree for polynomials).
            int degree = 2;
            for (const PolynomialTerm& t : s.shape.terms)
                degree = std::max({degree, t.i, t.j, t.k});
            LD h[3];
            for (int k = 0; k < 3; ++k)
                h[k] = 1e-4L * std::min(d, std::max(LD(std::fabs(p[k])), 0.1L * s.scale)) /
                       (degree / 2);
            LD fd[3];
            fdGradient(s.shape, pl, h, fd);
            Vec3 g;
            s.shape.valueAndGradient(p, g);
            // Cancellation error of the differences: 16 long-double ulps of F's term magnitude
            // over the step.
            LD termMagnitude = refErrorBound(s.shape, pl) / kU;
            LD epsL = std::numeric_limits<LD>::epsilon();
            LD gm = gradientMagnitude(s.shape, pl, fd);
            INFO(describe(s.shape)
                 << " trial " << trial << " p=" << p.transpose() << " g=" << g.transpose()
                 << " fd=" << (double)fd[0] << " " << (double)fd[1] << " " << (double)fd[2]);
            for (int k = 0; k < 3; ++k) {
                LD fdError = 16 * epsL * termMagnitude / h[k];
                LD err = std::fabs(g[k] - fd[k]);
                CHECK(err <= 1e-12L * gm + fdError);
            }
            ++checked;
        }
    }
    CHECK(checked > 20000);
}

namespace {

/// The expected box of {F <= 0} for the bounded shapes, from the shape's parameters; for a
/// quadric, the ellipsoid's box computed in long double from its coefficients.
bool expectedBox(const ImplicitShape& s, Eigen::Matrix<LD, 3, 1>& lo, Eigen::Matrix<LD, 3, 1>& hi) {
    using V = Eigen::Matrix<LD, 3, 1>;
    switch (s.type) {
        case ShapeType::Sphere:
            lo = s.center.cast<LD>() - V::Constant(s.radius);
            hi = s.center.cast<LD>() + V::Constant(s.radius);
            return true;
        case ShapeType::Cube:
            lo = s.lo.cast<LD>();
            hi = s.hi.cast<LD>();
            return true;
        case ShapeType::Torus:
        case ShapeType::Supertoroid: {
            LD m = LD(s.major) + s.minor;
            lo = V(-m, -m, -LD(s.minor));
            hi = V(m, m, LD(s.minor));
            return true;
        }
        case ShapeType::Superellipsoid:
        case ShapeType::Ratioquadric:
            lo = V::Constant(-1);
            hi = V::Constant(1);
            return true;
        case ShapeType::Quadric: {
            const std::array<Real, 10>& c = s.coefficients;
            Eigen::Matrix<LD, 3, 3> Q;
            Q << c[0], LD(c[3]) / 2, LD(c[4]) / 2, LD(c[3]) / 2, c[1], LD(c[5]) / 2, LD(c[4]) / 2,
                LD(c[5]) / 2, c[2];
            // Positive definite: leading minors (Sylvester)
            LD m1 = Q(0, 0), m2 = Q(0, 0) * Q(1, 1) - Q(0, 1) * Q(1, 0), m3 = Q.determinant();
            if (!(m1 > 0 && m2 > 0 && m3 > 0)) return false;
            Eigen::Matrix<LD, 3, 3> Qi = Q.inverse();
            V b(c[6], c[7], c[8]);
            V centre = -Qi * b / 2;
            LD k = -refValue(s, {centre.x(), centre.y(), centre.z()});
            V h;
            for (int i = 0; i < 3; ++i) h[i] = std::sqrt(std::max(k, LD(0)) * Qi(i, i));
            lo = centre - h;
            hi = centre + h;
            return true;
        }
        default:
            return false;
    }
}

/// A random ellipsoid (p - c)^T Q (p - c) - k as quadric coefficients, Q with eigenvalues in
/// [1, kappa] times a random scale, rotated at random.
ImplicitShape randomEllipsoid(std::mt19937_64& rng, Real kappa) {
    testing::Uniform u(0, 1);
    Mat3 R =
        Eigen::Quaternion<Real>(
            Eigen::Vector4d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5).normalized())
            .toRotationMatrix();
    Real scale = std::pow(10.0, 2 * u(rng) - 1);
    Vec3 lambda(scale, scale * std::pow(kappa, u(rng)), scale * kappa);
    Mat3 Q = R * lambda.asDiagonal() * R.transpose();
    Vec3 c(20 * u(rng) - 10, 20 * u(rng) - 10, 20 * u(rng) - 10);
    Real k = std::pow(10.0, 3 * u(rng) - 2);
    Vec3 b = -2 * Q * c;
    Real J = c.dot(Q * c) - k;
    return ImplicitShape::quadric(
        {Q(0, 0), Q(1, 1), Q(2, 2), 2 * Q(0, 1), 2 * Q(0, 2), 2 * Q(1, 2), b.x(), b.y(), b.z(), J});
}

/// The largest double t in [0, T) with F(a + t d) < 0, by bisection between an inside and an
/// outside parameter (the point just inside the surface as F computes it).
bool lastInside(const ImplicitShape& s, const Vec3& a, const Vec3& d, Real T, Vec3& out) {
    if (!(s.value(a) < 0) || !(s.value(a + T * d) > 0)) return false;
    Real t0 = 0, t1 = T;
    for (int it = 0; it < 2000 && nextUp(t0) < t1; ++it) {
        Real tm = 0.5 * (t0 + t1);
        if (tm <= t0 || tm >= t1) break;
        if (s.value(a + tm * d) < 0)
            t0 = tm;
        else
            t1 = tm;
    }
    out = a + t0 * d;
    return s.value(out) < 0;
}

/// A random box around @p c: each half-width 0 (one time in ten) or L 10^U(-15, 0.5).
AABB randomBox(const Vec3& c, Real L, std::mt19937_64& rng) {
    testing::Uniform u(0, 1);
    Vec3 h;
    for (int k = 0; k < 3; ++k) h[k] = u(rng) < 0.1 ? 0 : L * std::pow(10.0, 15.5 * u(rng) - 15);
    return AABB(c - h, c + h);
}

/// Points of a finite box: corners, centre, random points and the points of the singular sets
/// nearest the centre, clamped into the box.
std::vector<Vec3> boxPoints(const ImplicitShape& s, const AABB& box, std::mt19937_64& rng,
                            int random) {
    testing::Uniform u(0, 1);
    std::vector<Vec3> pts;
    for (int i = 0; i < 8; ++i) pts.push_back(box.corner(i));
    Vec3 c = box.center();
    pts.push_back(c);
    auto clamp = [&](const Vec3& p) { return p.cwiseMax(box.lo).cwiseMin(box.hi); };
    pts.push_back(clamp(Vec3::Zero()));
    pts.push_back(clamp(Vec3(0, 0, c.z())));
    pts.push_back(clamp(Vec3(c.x(), 0, c.z())));
    pts.push_back(clamp(Vec3(0, c.y(), c.z())));
    pts.push_back(clamp(Vec3(c.x(), c.y(), 0)));
    if (s.type == ShapeType::Torus || s.type == ShapeType::Supertoroid) {
        Real rho = std::hypot(c.x(), c.y());
        if (rho > 0)
            pts.push_back(clamp(Vec3(s.major * c.x() / rho, s.major * c.y() / rho, c.z())));
        pts.push_back(clamp(Vec3(s.major, 0, c.z())));
        pts.push_back(clamp(Vec3(0, s.major, c.z())));
    }
    for (int k = 0; k < random; ++k)
        pts.push_back(box.lo + (box.hi - box.lo).cwiseProduct(Vec3(u(rng), u(rng), u(rng))));
    return pts;
}

bool containsL(const Interval& r, LD v) { return LD(r.lo) <= v && v <= LD(r.hi); }

LD gradientNorm(const Vec3& g) {
    LD x = g.x(), y = g.y(), z = g.z();
    return std::sqrt(x * x + y * y + z * z);
}

/// F is convex for these shapes, so a gradient must satisfy F(q) >= F(p) + g.(q - p).
bool convex(const ImplicitShape& s) {
    switch (s.type) {
        case ShapeType::Sphere:
        case ShapeType::Cube:
        case ShapeType::Cylinder:
        case ShapeType::Paraboloid:
            return true;
        case ShapeType::Superellipsoid:
            return s.exponents[0] <= 2 && s.exponents[1] <= 2;
        default:
            return false;
    }
}

}  // namespace

TEST_CASE("values and gradients at singular and extreme points are finite", "[implicit]") {
    std::mt19937_64 rng(13);
    testing::Uniform u(-1, 1);
    std::vector<Sample> shapes = catalogue();
    const Real tiny = std::numeric_limits<Real>::denorm_min();
    for (size_t si = 0; si < shapes.size(); ++si) {
        const ImplicitShape& s = shapes[si].shape;
        std::vector<Vec3> pts = {Vec3(0, 0, 0),
                                 Vec3(0, 0, 0.5),
                                 Vec3(0.5, 0, 0),
                                 Vec3(0, -0.5, 0),
                                 Vec3(0.5, 0, 0.5),
                                 Vec3(0, 0.5, -0.5),
                                 Vec3(1e-300, 0, 0.5),
                                 Vec3(0, 1e-310, 0.3),
                                 Vec3(tiny, tiny, tiny),
                                 Vec3(1e-300, 0.5, 1e-300),
                                 Vec3(-1e-200, 1e-200, 0),
                                 Vec3(1, 1e-320, 0),
                                 Vec3(1e6, 0, 0),
                                 Vec3(0, 0, -1e6)};
        if (s.type == ShapeType::Torus || s.type == ShapeType::Supertoroid) {
            pts.push_back(Vec3(s.major, 0, 0));
            pts.push_back(Vec3(0, s.major, 0.25 * s.minor));
            pts.push_back(Vec3(-s.major, 0, 0));
        }
        if (s.type == ShapeType::Cube) {
            for (int i = 0; i < 8; ++i) pts.push_back(AABB(s.lo, s.hi).corner(i));
            pts.push_back(0.5 * (s.lo + s.hi));
            pts.push_back(Vec3(s.hi.x(), s.lo.y(), 0.5 * (s.lo.z() + s.hi.z())));
        }
        // Beyond the range where quadratic forms of mixed sign (hyperboloid, quadric,
        // polynomial) can be evaluated in double, only the others are checked.
        bool mixedSign = s.type == ShapeType::Hyperboloid || s.type == ShapeType::Quadric ||
                         s.type == ShapeType::Polynomial;
        // Points up to 1e6 are within the range where evaluation raises no floating-point
        // exception; the ones beyond check the documented behaviour with the traps paused.
        const size_t inTrapRange = pts.size();
        if (!mixedSign) {
            pts.push_back(Vec3(1e300, 0, 0));
            pts.push_back(Vec3(1e300, -1e300, 1e300));
            pts.push_back(Vec3(0, 1e200, 0));
        }
        for (size_t trial = 0; trial < pts.size(); ++trial) {
            const Vec3& p = pts[trial];
            INFO(describe(s) << " point " << trial << " p=" << p.transpose());
            std::optional<testing::FpTrapsPaused> paused;
            if (trial >= inTrapRange) paused.emplace();
            Vec3 g;
            Real f = s.valueAndGradient(p, g);
            CHECK(!std::isnan(f));
            CHECK(f == s.value(p));
            CHECK(g.allFinite());
            if (convex(s) && std::fabs(f) < 1e100) {
                // A (sub)gradient of a convex F: F(q) >= F(p) + g.(q - p), up to rounding.
                for (int k = 0; k < 20; ++k) {
                    Vec3 q = p + 0.5 * Vec3(u(rng), u(rng), u(rng));
                    LD lin = LD(f) + LD(g.x()) * (q.x() - p.x()) + LD(g.y()) * (q.y() - p.y()) +
                             LD(g.z()) * (q.z() - p.z());
                    LD fq = refValue(s, toL(q));
                    CHECK(fq >= lin - 1e-12L * (1 + std::fabs(fq) + std::fabs(lin)));
                }
            }
        }
    }
    // Specific conventions
    Vec3 g;
    ImplicitShape torus = ImplicitShape::torus(2, 0.5);
    torus.valueAndGradient(Vec3(0, 0, 0.75), g);
    CHECK(g == Vec3(0, 0, 1.5));  // the centre of the limiting gradients on the axis
    ImplicitShape cusp = ImplicitShape::superellipsoid(3, 3);
    cusp.valueAndGradient(Vec3(0, 0.5, 0.5), g);
    CHECK(g.x() == 0);
    CHECK(g.y() > 0);
    cusp.valueAndGradient(Vec3(1e-300, 0.5, 0.5), g);  // |x|^(2/3 - 1): huge but finite
    CHECK(g.x() > 1e90);
    CHECK(std::isfinite(g.x()));
    cusp.valueAndGradient(Vec3(tiny, 0.5, -tiny), g);
    CHECK(g.allFinite());
    CHECK(g.x() > 0);
    CHECK(g.z() < 0);
    ImplicitShape cube = ImplicitShape::cube(Vec3(-1, -1, -1), Vec3(1, 1, 1));
    cube.valueAndGradient(Vec3(1, 1, 0), g);  // edge: the first active face
    CHECK(g == Vec3(1, 0, 0));
    cube.valueAndGradient(Vec3(0, 0, 0), g);  // centre: the + side of the first axis
    CHECK(g == Vec3(1, 0, 0));
}

TEST_CASE("bounds hold every point where F < 0", "[implicit]") {
    std::mt19937_64 rng(14);
    testing::Uniform u(0, 1);
    std::vector<Sample> shapes = catalogue();
    std::vector<ImplicitShape> ellipsoids;
    for (int k = 0; k < 20; ++k) ellipsoids.push_back(randomEllipsoid(rng, k < 10 ? 10 : 1e4));
    for (const ImplicitShape& e : ellipsoids) shapes.push_back({e, 10, true});
    for (size_t si = 0; si < shapes.size(); ++si) {
        const ImplicitShape& s = shapes[si].shape;
        INFO(describe(s));
        AABB b = s.bounds();
        Eigen::Matrix<LD, 3, 1> elo, ehi;
        if (!shapes[si].finiteBounds) {
            CHECK(b.lo == Vec3::Constant(-kInfinity));
            CHECK(b.hi == Vec3::Constant(kInfinity));
            continue;
        }
        REQUIRE(expectedBox(s, elo, ehi));
        REQUIRE(b.isFinite());
        // The box holds the exact one and exceeds it by little (rounding margins only).
        LD extent = (ehi - elo).maxCoeff(),
           reach = std::max(elo.cwiseAbs().maxCoeff(), ehi.cwiseAbs().maxCoeff());
        LD slack = (s.type == ShapeType::Quadric ? 1e-5L : 1e-12L) * (extent + reach);
        for (int k = 0; k < 3; ++k) {
            CHECK(LD(b.lo[k]) <= elo[k]);
            CHECK(LD(b.hi[k]) >= ehi[k]);
            CHECK(LD(b.lo[k]) >= elo[k] - slack);
            CHECK(LD(b.hi[k]) <= ehi[k] + slack);
        }
        // Random points of the expected box grown by 20%, kept where F < 0.
        Vec3 lo = elo.cast<Real>(), hi = ehi.cast<Real>();
        Vec3 grow = 0.2 * (hi - lo);
        int inside = 0;
        for (int trial = 0; trial < 20000; ++trial) {
            Vec3 p = (lo - grow) + (hi - lo + 2 * grow).cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
            if (!(s.value(p) < 0)) continue;
            ++inside;
            INFO("trial " << trial << " p=" << p.transpose());
            CHECK(b.contains(p));
        }
        // Points just inside the surface, on rays from inside points towards the box faces
        // (axis directions reach the extreme points) and in random directions.
        std::vector<Vec3> seeds;
        Vec3 c = 0.5 * (lo + hi);
        if (s.type == ShapeType::Torus || s.type == ShapeType::Supertoroid)
            seeds = {Vec3(s.major, 0, 0), Vec3(-s.major, 0, 0), Vec3(0, s.major, 0),
                     Vec3(0, -s.major, 0)};
        else
            seeds = {c};
        int surface = 0;
        for (const Vec3& a : seeds) {
            std::vector<Vec3> dirs;
            for (int k = 0; k < 3; ++k) {
                dirs.push_back(Vec3::Unit(k));
                dirs.push_back(-Vec3::Unit(k));
            }
            for (int k = 0; k < 40; ++k)
                dirs.push_back(Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5).normalized());
            for (size_t k = 0; k < dirs.size(); ++k) {
                Vec3 p;
                if (!lastInside(s, a, dirs[k], 3 * Real(extent + reach), p)) continue;
                ++surface;
                INFO("ray " << k << " p=" << p.transpose());
                CHECK(b.contains(p));
            }
        }
        CHECK(inside > 0);
        CHECK(surface >= 20);
    }
    // Quadrics that are not ellipsoids, or too badly conditioned, are unbounded boxes.
    for (const std::array<Real, 10>& q : {std::array<Real, 10>{-1, -1, -1, 0, 0, 0, 0, 0, 0, 1},
                                          std::array<Real, 10>{1, 1, 0, 0, 0, 0, 0, 0, 0, -1},
                                          std::array<Real, 10>{1, 1, 1e-9, 0, 0, 0, 0, 0, 0, -1}}) {
        AABB b = ImplicitShape::quadric(q).bounds();
        CHECK(b.lo == Vec3::Constant(-kInfinity));
        CHECK(b.hi == Vec3::Constant(kInfinity));
    }
}

TEST_CASE("range holds F over random boxes", "[implicit]") {
    std::mt19937_64 rng(15);
    std::vector<Sample> shapes = catalogue();
    for (size_t si = 0; si < shapes.size(); ++si) {
        const Sample& s = shapes[si];
        std::vector<Vec3> centres = samplePoints(s, rng, 120);
        for (size_t trial = 0; trial < centres.size(); ++trial) {
            AABB box = randomBox(centres[trial], s.scale, rng);
            Interval r = s.shape.range(box);
            INFO(describe(s.shape)
                 << " box " << trial << " lo=" << box.lo.transpose() << " hi=" << box.hi.transpose()
                 << " range=[" << r.lo << ", " << r.hi << "]");
            REQUIRE(std::isfinite(r.lo));
            REQUIRE(std::isfinite(r.hi));
            for (const Vec3& p : boxPoints(s.shape, box, rng, 20)) {
                INFO("p=" << p.transpose());
                CHECK(r.contains(s.shape.value(p)));
                CHECK(containsL(r, refValue(s.shape, toL(p))));
            }
            // On a point box the range is a rounding-error interval around F: its width is
            // within 32 times the first-order error bound (the margins of the range are
            // deliberately conservative: up to 3 times 2 times first order, on both sides).
            // Near the singular sets the first-order bound does not apply (t^a with a < 1 at
            // t ~ 0), so those points are skipped.
            Vec3 c = centres[trial];
            LD scale = std::max(LD(s.scale), LD(c.cwiseAbs().maxCoeff()));
            Interval rp = s.shape.range(AABB(c, c));
            CHECK(rp.contains(s.shape.value(c)));
            CHECK(containsL(rp, refValue(s.shape, toL(c))));
            if (singularDistance(s.shape, toL(c)) > 1e-3L * scale) {
                LD bound = refErrorBound(s.shape, toL(c));
                CHECK(LD(rp.width()) <= 32 * bound + 1e-300L);
            }
        }
    }
}

TEST_CASE("gradientBound bounds |grad F| over random boxes", "[implicit]") {
    std::mt19937_64 rng(16);
    std::vector<Sample> shapes = catalogue();
    for (size_t si = 0; si < shapes.size(); ++si) {
        const Sample& s = shapes[si];
        std::vector<Vec3> centres = samplePoints(s, rng, 120);
        const Vec3& e = s.shape.exponents;
        bool superquadric =
            s.shape.type == ShapeType::Superellipsoid || s.shape.type == ShapeType::Supertoroid;
        // Superquadrics with exponents above 2 have unbounded gradients near their axes.
        bool finiteGradient = !superquadric || (e[0] <= 2 && e[1] <= 2);
        for (size_t trial = 0; trial < centres.size(); ++trial) {
            AABB box = randomBox(centres[trial], s.scale, rng);
            Real bound = s.shape.gradientBound(box);
            INFO(describe(s.shape) << " box " << trial << " lo=" << box.lo.transpose()
                                   << " hi=" << box.hi.transpose() << " bound=" << bound);
            REQUIRE(!std::isnan(bound));
            if (finiteGradient) CHECK(std::isfinite(bound));
            for (const Vec3& p : boxPoints(s.shape, box, rng, 20)) {
                Vec3 g;
                s.shape.valueAndGradient(p, g);
                INFO("p=" << p.transpose() << " g=" << g.transpose());
                CHECK(gradientNorm(g) <= LD(bound));
            }
            // On a point box away from the singular sets the bound is |grad F| up to its
            // rounding margins (first-order error bounds amplified by the exponents, up to 20
            // here; worst seen 4e-13 of the gradient's term magnitude).
            Vec3 c = centres[trial];
            LD scale = std::max(LD(s.scale), LD(c.cwiseAbs().maxCoeff()));
            Vec3 gc;
            s.shape.valueAndGradient(c, gc);
            CHECK(gradientNorm(gc) <= LD(s.shape.gradientBound(AABB(c, c))));
            if (singularDistance(s.shape, toL(c)) > 1e-3L * scale) {
                Vec3 g;
                s.shape.valueAndGradient(c, g);
                LD b = s.shape.gradientBound(AABB(c, c));
                LD gl[3] = {g.x(), g.y(), g.z()};
                LD gn = gradientNorm(g), gm = gradientMagnitude(s.shape, toL(c), gl);
                CHECK(b <= gn + 1e-11L * gm + 1e-300L);
            }
        }
    }
}

TEST_CASE("range and gradientBound on boxes with infinite sides", "[implicit]") {
    std::mt19937_64 rng(17);
    testing::Uniform u(0, 1);
    std::vector<Sample> shapes = catalogue();
    for (size_t si = 0; si < shapes.size(); ++si) {
        const Sample& s = shapes[si];
        for (int trial = 0; trial < 40; ++trial) {
            // Each side finite (a random coordinate) or infinite; at least one infinite.
            AABB box;
            bool anyInfinite = false;
            for (int k = 0; k < 3; ++k) {
                Real a = s.scale * (4 * u(rng) - 2), w = s.scale * std::pow(10.0, 3 * u(rng) - 2);
                box.lo[k] = u(rng) < 0.4 ? -kInfinity : a;
                box.hi[k] = u(rng) < 0.4 ? kInfinity : a + w;
                anyInfinite |= !std::isfinite(box.lo[k]) || !std::isfinite(box.hi[k]);
            }
            if (!anyInfinite) box.hi[trial % 3] = kInfinity;
            if (trial == 0) box = AABB::entire();
            Interval r = s.shape.range(box);
            Real gb = s.shape.gradientBound(box);
            INFO(describe(s.shape)
                 << " box " << trial << " lo=" << box.lo.transpose() << " hi=" << box.hi.transpose()
                 << " range=[" << r.lo << ", " << r.hi << "] gradientBound=" << gb);
            REQUIRE(!std::isnan(r.lo));
            REQUIRE(!std::isnan(r.hi));
            REQUIRE(!std::isnan(gb));
            CHECK(r.lo <= r.hi);
            // Finite points of the box, up to 1e6 beyond its finite sides.
            for (int k = 0; k < 100; ++k) {
                Vec3 p;
                for (int a = 0; a < 3; ++a) {
                    Real lo = box.lo[a], hi = box.hi[a];
                    Real far = s.scale * std::pow(10.0, 9 * u(rng) - 3);
                    if (std::isfinite(lo) && std::isfinite(hi))
                        p[a] = lo + (hi - lo) * u(rng);
                    else if (std::isfinite(lo))
                        p[a] = lo + far;
                    else if (std::isfinite(hi))
                        p[a] = hi - far;
                    else
                        p[a] = (u(rng) < 0.5 ? -1 : 1) * far;
                }
                Vec3 g;
                Real f = s.shape.valueAndGradient(p, g);
                INFO("p=" << p.transpose());
                CHECK(r.contains(f));
                CHECK(containsL(r, refValue(s.shape, toL(p))));
                CHECK(gradientNorm(g) <= LD(gb));
            }
        }
    }
    // Known answers on the whole space
    AABB all = AABB::entire();
    ImplicitShape sphere = ImplicitShape::sphere(Vec3(1, 2, 3), 2);
    CHECK(sphere.range(all).hi == kInfinity);
    CHECK(sphere.range(all).lo <= -4);
    CHECK(sphere.range(all).lo >= -4.000001);
    CHECK(sphere.gradientBound(all) == kInfinity);
    CHECK(ImplicitShape::cube(Vec3(-1, -1, -1), Vec3(1, 1, 1)).gradientBound(all) == 1);
    // The ratioquadric is bounded for p, q, r < 1: g_p < 1 / (1 - p), and so is its gradient.
    ImplicitShape ratio = ImplicitShape::ratioquadric(0.5, 0.5, 0.5);
    Interval rr = ratio.range(all);
    CHECK(rr.lo >= -1.000001);
    CHECK(rr.lo <= -1);
    CHECK(rr.hi >= 5);
    CHECK(rr.hi <= 5.000001);
    CHECK(std::isfinite(ratio.gradientBound(all)));
}
