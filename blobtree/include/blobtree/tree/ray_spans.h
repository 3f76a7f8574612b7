#pragma once
/// @file ray_spans.h
/// The field along a ray as a piecewise polynomial, for exact ray intersection.
///
/// Along the ray o + t d the squared distance to a point is quadratic in t; to a segment, a box,
/// a triangle or a convex polygon it is piecewise quadratic, with breakpoints where the closest
/// feature changes (where the projection onto the segment leaves [0, 1]; where the ray crosses
/// the box's planes; the walls of the polygon's Voronoi regions). Circles (d^2 holds
/// sqrt(x^2 + y^2)) and non-convex polygons (bisectors of non-adjacent edges are curved) are
/// not piecewise polynomial and take the generic path. So a
/// kernel that is a polynomial in d^2 (`poly`, `wyvill`) makes each primitive's contribution a
/// piecewise polynomial in t inside its support. The supports the ray crosses (found through the
/// program's BVHs) split the ray into spans with a fixed active set; on each span the field is
/// one polynomial, returned here in the local variable s = t - t0 for accuracy.

#include <blobtree/tree/program.h>

#include <cstdint>
#include <vector>

namespace blobtree {

/// f(t) - iso = sum c[i] (t - t0)^i on [t0, t1].
struct PolynomialSpan {
    static constexpr int kMaxDegree = 32;
    Real t0 = 0, t1 = 0;
    int degree = 0;
    Real c[kMaxDegree + 1] = {};
    int active = 0;  ///< primitives contributing on the span
};

/// True if the exact path applies: the program is a sum (through transforms) of point, segment,
/// box, triangle and convex polygon (at most 16 vertices) primitives with polynomial kernels,
/// and no other node.
bool isPiecewisePolynomial(const Program& program);

/// Spans of a ray, front to back. Holds per-thread scratch; reuse it across rays.
class RaySpans {
public:
    explicit RaySpans(const Program& program);

    /// Starts a ray over [tMin, tMax]. The program must satisfy isPiecewisePolynomial.
    void begin(const Vec3& o, const Vec3& d, Real tMin, Real tMax);
    /// The next span with at least one active primitive; false when the ray is done.
    bool next(PolynomialSpan& span);
    /// Supports the current ray crosses.
    std::size_t crossings() const { return m_entries.size(); }

private:
    struct Entry {
        Real te, tx;
        std::uint32_t group, member;
        Vec3 w0;  ///< d^2 = |w0 + t d|^2 on [te, tx]
        Vec3 d;
    };
    Program m_program;
    std::vector<Entry> m_entries;         ///< sorted by entry time te
    std::vector<std::uint32_t> m_active;  ///< entries whose support holds the current t
    std::size_t m_next = 0;               ///< next entry to enter
    Real m_t = 0;                         ///< start of the next span
};

}  // namespace blobtree
