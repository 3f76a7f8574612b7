#pragma once
// Marching cubes, vertex placement (not installed): the roots of f - iso on grid edges (one at
// a time, or all edges of a block in lock step so that the field is evaluated in batches), the
// centre vertex of a loop without a chord triangulation, and the vertex normal.

#include <blobtree/fields/aabb.h>
#include <blobtree/tree/program.h>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace blobtree::detail::mc {

/// f - iso at an end that was not sampled.
constexpr Real kUnknown = std::numeric_limits<Real>::quiet_NaN();

/// -gradient / |gradient|, or 0 where the gradient is zero or not finite.
Vec3 outwardNormal(const Vec3& gradient);

/// The root of f - iso on the edge x0 -> x1 from the values g0 and g1 of f - iso at its ends
/// (opposite signs, or one 0), by refineRoot from their linear interpolation, to @p tolerance
/// in the edge parameter. Returns the edge parameter t in [0, 1]; @p gradient gets grad f at
/// x0 + t (x1 - x0).
Real edgeRoot(Evaluator& e, const Vec3& x0, const Vec3& x1, Real g0, Real g1, Real iso,
              Real tolerance, Vec3& gradient, std::size_t& iterations);

/// Root search on many edges at once, so that the field is evaluated in batches (the
/// vectorised path of the evaluator): bracketed regula falsi with the Anderson-Bjorck
/// modification (Anderson & Bjorck, BIT 13, 1973), superlinear, in lock step over the edges.
/// Each edge keeps a bracket [inside end, outside end] in t in [0, 1] with the grid points'
/// signs (inside: g > 0); an edge is done when its step or its bracket is below the tolerance,
/// or g == 0.
class EdgeBatch {
  public:
    void clear() { m_edges.clear(); }
    /// Adds the edge x0 -> x1 with f - iso = g0, g1 at its ends (kUnknown where not sampled);
    /// x0 is inside iff @p inside0.
    void add(const Vec3& x0, const Vec3& x1, Real g0, Real g1, bool inside0);
    std::size_t size() const { return m_edges.size(); }
    Vec3 point(std::size_t k) const { return m_edges[k].x0 + m_edges[k].t * m_edges[k].d; }
    /// Finishes edge @p k by refineRoot from its point, in its bracket, to @p tolerance in t;
    /// @p gradient gets grad f at the returned point.
    Vec3 polish(std::size_t k, Evaluator& ev, Real iso, Real tolerance, Vec3& gradient,
                std::size_t& iterations) const;
    /// Whether the Newton step from edge @p k's point, given f - iso and the gradient there,
    /// would change t by less than @p tolerance. Compared without dividing: the gradient may be
    /// orthogonal to the edge (zero at a critical point), and then no step is small.
    bool newtonStepBelow(std::size_t k, Real g, const Vec3& gradient, Real tolerance) const {
        return std::fabs(g) < tolerance * std::fabs(gradient.dot(m_edges[k].d));
    }
    /// Runs the lock-step search on every edge added since clear().
    void solve(Evaluator& ev, Real iso, Real tolerance, int maxIterations, std::size_t& iterations);

  private:
    struct Edge {
        Vec3 x0, d;
        Real tIn, tOut;
        Real gIn, gOut;  ///< f - iso at the bracket's ends, Anderson-Bjorck scaled
        Real fIn, fOut;  ///< f - iso at the bracket's ends
        Real t = 0.5, step = 1;
        int lastSide = 0;
        bool done = false;
    };

    /// Evaluates f - iso at the active edges' points @p where, handing each value to @p use.
    template <typename Where, typename Use>
    void evaluate(Evaluator& ev, Real iso, Where where, Use use);

    std::vector<Edge> m_edges;
    std::vector<std::uint32_t> m_active;
    std::vector<Vec3> m_points;
    std::vector<Real> m_values;
};

/// A point of {f = iso} for the centre of a loop that has no triangulation by chords: the
/// loop's centroid moved along the loop's area normal (sum of p_i x p_i+1) to the nearest sign
/// change of f - iso inside the cell (16 samples each way, then edgeRoot on that step); the
/// centroid itself if the line meets none.
Vec3 centreVertex(Evaluator& e, const Vec3* pos, int n, const AABB& cell, Real iso, Real tolerance,
                  std::size_t& iterations);

}  // namespace blobtree::detail::mc
