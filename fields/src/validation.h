#pragma once
// Helpers of the leaf kinds' parameter checks (internal to fields).

#include <blobtree/fields/error.h>
#include <blobtree/fields/math.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

namespace blobtree::detail {

/// A number with 17 significant digits, as error messages quote it.
inline std::string formatNumber(Real v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
}

inline void requireFinite(const Vec3& v, const std::string& field) {
    if (!allFinite(v)) throw InvalidArgument(field, "must be finite");
}

inline void requirePositive(Real v, const std::string& field) {
    if (!std::isfinite(v) || !(v > 0))
        throw InvalidArgument(field, "must be finite and > 0, got " + formatNumber(v));
}

/// Smallest length a skeleton feature may have near coordinates of magnitude @p mag:
/// 2^10 ulps, below which the geometry collapses in float64.
inline Real minFeature(Real mag) {
    return 1024 * std::numeric_limits<Real>::epsilon() * std::max(mag, Real(1e-300));
}

inline std::string indexed(const char* field, std::size_t i) {
    return std::string(field) + "[" + std::to_string(i) + "]";
}

}  // namespace blobtree::detail
