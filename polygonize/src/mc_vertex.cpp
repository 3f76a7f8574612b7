#include "mc_vertex.h"

#include <blobtree/fields/roots.h>

#include <algorithm>
#include <cmath>

namespace blobtree::detail::mc {

namespace {

/// The root of g(t) = f(x0 + t d) - iso in the bracket [t0, t1] with g(t0) = g0 and g(t1) = g1
/// of opposite signs (or one 0), by refineRoot from @p start (the secant point if NaN) to
/// @p tolerance in t. @p gradient gets grad f at the returned point.
Real refineOnEdge(Evaluator& e, const Vec3& x0, const Vec3& d, Real t0, Real g0, Real t1, Real g1,
                  Real start, Real iso, Real tolerance, Vec3& gradient, std::size_t& iterations) {
    Real last = kUnknown;  // the point of the last evaluation, whose gradient is kept
    auto g = [&](Real t, Real& v, Real& dv) {
        v = e.valueAndGradient(x0 + t * d, gradient) - iso;
        dv = gradient.dot(d);
        last = t;
        ++iterations;
    };
    Real t = refineRoot(t0, t1, g0, g1, g, tolerance, start);
    if (t != last) e.valueAndGradient(x0 + t * d, gradient);  // an end of the bracket
    return t;
}

}  // namespace

Vec3 outwardNormal(const Vec3& gradient) {
    Real len = gradient.norm();
    if (!std::isfinite(len) || !(len > 0)) return Vec3::Zero();  // a NaN never compares
    return -gradient / len;
}

Real edgeRoot(Evaluator& e, const Vec3& x0, const Vec3& x1, Real g0, Real g1, Real iso,
              Real tolerance, Vec3& gradient, std::size_t& iterations) {
    return refineOnEdge(e, x0, x1 - x0, 0, g0, 1, g1, kUnknown, iso, tolerance, gradient,
                        iterations);
}

// -------------------------------------------------------------------------------------------
// EdgeBatch

void EdgeBatch::add(const Vec3& x0, const Vec3& x1, Real g0, Real g1, bool inside0) {
    Edge e;
    e.x0 = x0;
    e.d = x1 - x0;
    e.tIn = inside0 ? 0 : 1;
    e.tOut = inside0 ? 1 : 0;
    e.gIn = e.fIn = inside0 ? g0 : g1;
    e.gOut = e.fOut = inside0 ? g1 : g0;
    m_edges.push_back(e);
}

Vec3 EdgeBatch::polish(std::size_t k, Evaluator& ev, Real iso, Real tolerance, Vec3& gradient,
                       std::size_t& iterations) const {
    const Edge& e = m_edges[k];
    Real t = refineOnEdge(ev, e.x0, e.d, e.tIn, e.fIn, e.tOut, e.fOut, e.t, iso, tolerance,
                          gradient, iterations);
    return e.x0 + t * e.d;
}

template <typename Where, typename Use>
void EdgeBatch::evaluate(Evaluator& ev, Real iso, Where where, Use use) {
    const std::size_t m = m_active.size();
    if (m == 0) return;
    m_points.resize(m);
    m_values.resize(m);
    for (std::size_t i = 0; i < m; ++i) {
        Edge& e = m_edges[m_active[i]];
        m_points[i] = e.x0 + where(e) * e.d;
    }
    ev.values(m_points.data(), m, m_values.data());
    for (std::size_t i = 0; i < m; ++i) use(m_edges[m_active[i]], m_values[i] - iso);
}

void EdgeBatch::solve(Evaluator& ev, Real iso, Real tolerance, int maxIterations,
                      std::size_t& iterations) {
    const std::size_t n = m_edges.size();
    m_active.clear();
    // Ends without a sample (in blocks the bounds skipped) are evaluated first
    for (std::size_t k = 0; k < n; ++k) {
        Edge& e = m_edges[k];
        if (std::isnan(e.gIn) || std::isnan(e.gOut)) m_active.push_back(std::uint32_t(k));
    }
    evaluate(
        ev, iso, [&](Edge& e) { return std::isnan(e.gIn) ? e.tIn : e.tOut; },
        [&](Edge& e, Real g) {
            if (std::isnan(e.gIn))
                e.gIn = e.fIn = g;
            else
                e.gOut = e.fOut = g;
        });
    m_active.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
        // No previous point: the first step (infinite) never ends the search
        m_edges[k].t = kInfinity;
        m_active[k] = std::uint32_t(k);
    }
    // A step below tolerance^0.6 leaves an error of about step^1.7 < tolerance (the
    // method's order): the next point is then taken without evaluating it
    const Real acceptStep = std::pow(tolerance, Real(0.6));
    for (int it = 0; it < maxIterations && !m_active.empty(); ++it) {
        // Next point: the secant of the bracket (bisection if it is unusable)
        std::size_t w = 0;
        for (std::uint32_t k : m_active) {
            Edge& e = m_edges[k];
            Real lo = std::min(e.tIn, e.tOut), hi = std::max(e.tIn, e.tOut);
            // No secant between ends scaled down to equal values (both 0), or with an infinite
            // value (an inverse-square kernel on its skeleton): bisect
            const Real den = e.gOut - e.gIn;
            Real t = den != 0 && std::isfinite(den) ? e.tIn - e.gIn * (e.tOut - e.tIn) / den
                                                    : 0.5 * (lo + hi);
            if (std::isnan(t) || !(t > lo && t < hi)) t = 0.5 * (lo + hi);
            e.step = std::fabs(t - e.t);
            e.t = t;
            if (!(e.step < acceptStep)) m_active[w++] = k;
        }
        m_active.resize(w);
        iterations += m_active.size();
        evaluate(
            ev, iso, [](Edge& e) { return e.t; },
            [&](Edge& e, Real g) {
                // Keep the bracket; Anderson-Bjorck scaling of the end kept twice in a row
                int side = g > 0 ? 1 : -1;
                if (side == e.lastSide) {
                    Real replaced = side > 0 ? e.gIn : e.gOut;
                    Real m = 1 - g / replaced;
                    if (!(m > 0)) m = 0.5;
                    if (side > 0)
                        e.gOut *= m;
                    else
                        e.gIn *= m;
                }
                if (side > 0) {
                    e.tIn = e.t;
                    e.gIn = e.fIn = g;
                } else {
                    e.tOut = e.t;
                    e.gOut = e.fOut = g;
                }
                e.lastSide = side;
                e.done = g == 0 || e.step < tolerance || std::fabs(e.tIn - e.tOut) < tolerance;
            });
        w = 0;
        for (std::uint32_t k : m_active)
            if (!m_edges[k].done) m_active[w++] = k;
        m_active.resize(w);
    }
}

// -------------------------------------------------------------------------------------------

Vec3 centreVertex(Evaluator& e, const Vec3* pos, int n, const AABB& cell, Real iso, Real tolerance,
                  std::size_t& iterations) {
    Vec3 c = Vec3::Zero(), area = Vec3::Zero();
    for (int k = 0; k < n; ++k) c += pos[k];
    c /= Real(n);
    for (int k = 0; k < n; ++k) area += (pos[k] - c).cross(pos[(k + 1) % n] - c);
    Real len = area.norm();
    Real gc = e.value(c) - iso;
    ++iterations;
    if (!(len > 0) || gc == 0) return c;
    Vec3 u = area / len;
    // The part of the line c + s u inside the cell
    Real sLo = -kInfinity, sHi = kInfinity;
    for (int a = 0; a < 3; ++a) {
        if (u[a] == 0) continue;
        Real s0 = (cell.lo[a] - c[a]) / u[a], s1 = (cell.hi[a] - c[a]) / u[a];
        sLo = std::max(sLo, std::min(s0, s1));
        sHi = std::min(sHi, std::max(s0, s1));
    }
    if (!(sLo <= 0 && 0 <= sHi)) return c;
    const bool in0 = gc > 0;
    const int kSteps = 16;
    for (int k = 1; k <= kSteps; ++k) {
        for (Real end : {sHi, sLo}) {
            Real s = end * Real(k) / kSteps, sPrev = end * Real(k - 1) / kSteps;
            if (s == sPrev) continue;
            Real g = e.value(c + s * u) - iso;
            ++iterations;
            if ((g > 0) == in0) continue;
            // Bracket [sPrev, s] (sPrev on c's side): refine as along an edge
            Vec3 x0 = c + sPrev * u, x1 = c + s * u;
            Real g0 = e.value(x0) - iso;
            Vec3 grad;
            Real t = edgeRoot(e, x0, x1, g0, g, iso, tolerance, grad, iterations);
            Vec3 p = x0 + t * (x1 - x0);
            return cell.contains(p) ? p : c;
        }
    }
    return c;
}

}  // namespace blobtree::detail::mc
