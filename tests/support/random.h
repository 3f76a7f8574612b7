#pragma once
// Portable random numbers for the tests. The C++ standard fixes the output of std::mt19937_64
// for a given seed ([rand.eng.mers]: the 10000th draw of the default-seeded engine is
// 9981545732273789042), but not the algorithms of the distributions in <random>: with
// std::uniform_real_distribution and its relatives a seeded test draws different numbers on
// different standard libraries. These helpers map the engine's raw draws by fixed formulas, so
// a seed means the same numbers everywhere (the normal draws up to the last bits of the
// platform's log and cos).

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

namespace blobtree::testing {

using Rng = std::mt19937_64;

/// A vector of three draws f(i) (i the coordinate), made in the order z, y, x whatever the
/// compiler: the order in which it evaluates the arguments of Vec3(f(0), f(1), f(2)) is
/// unspecified, and GCC and clang differ.
template <typename Draw>
Eigen::Vector3d drawVec(Draw&& f) {
    double z = f(2);
    double y = f(1);
    double x = f(0);
    return Eigen::Vector3d(x, y, z);
}

/// Uniform in [0, 1): the top 53 bits of one draw times 2^-53.
inline double uniform01(Rng& rng) { return double(rng() >> 11) * 0x1p-53; }

/// Uniform in [lo, hi): lo + (hi - lo) uniform01, with a rounding onto hi moved just below it.
inline double uniform(Rng& rng, double lo, double hi) {
    double x = lo + (hi - lo) * uniform01(rng);
    return x < hi ? x : std::nextafter(hi, lo);
}

/// Uniform in {lo, ..., hi} (lo <= hi): draws below the largest multiple of the count
/// hi - lo + 1 are reduced modulo it, the others rejected.
inline int uniformInt(Rng& rng, int lo, int hi) {
    const std::uint64_t count = std::uint64_t(std::int64_t(hi) - std::int64_t(lo)) + 1;
    const std::uint64_t max = std::numeric_limits<std::uint64_t>::max();
    const std::uint64_t limit = max - max % count;  // a multiple of count
    std::uint64_t r = rng();
    while (r >= limit) r = rng();
    return int(std::int64_t(lo) + std::int64_t(r % count));
}

/// Standard normal by the Box-Muller transform of two uniform draws.
inline double normal(Rng& rng) {
    const double u1 = 1 - uniform01(rng);  // in (0, 1]
    const double u2 = uniform01(rng);
    return std::sqrt(-2 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

/// A functor drawing uniform numbers in [lo, hi) from an engine, in the role of
/// std::uniform_real_distribution: `Uniform u(-1, 1); x = u(rng);`.
struct Uniform {
    double lo, hi;
    Uniform(double a, double b) : lo(a), hi(b) {}
    double operator()(Rng& rng) const { return uniform(rng, lo, hi); }
};

/// A functor drawing standard normal numbers scaled by @p sigma about @p mean, in the role of
/// std::normal_distribution.
struct Normal {
    double mean = 0, sigma = 1;
    Normal() = default;
    Normal(double m, double s) : mean(m), sigma(s) {}
    double operator()(Rng& rng) const { return mean + sigma * normal(rng); }
};

}  // namespace blobtree::testing
