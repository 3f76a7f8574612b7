#pragma once
/// @file ray_intervals.h
/// CSG on ray intervals (Roth, "Ray Casting for Modeling Solids", CGIP 18, 1982): a solid
/// along a ray is a sorted list of disjoint closed intervals [t0, t1]; union, intersection
/// and difference merge two lists in one sweep.

#include <blobtree/fields/math.h>
#include <blobtree/raymarch/small_vector.h>

#include <cmath>

namespace blobtree {

/// One closed interval [t0, t1] of ray parameters, t0 <= t1.
struct RayInterval {
    Real t0 = 0;
    Real t1 = 0;
    Real length() const { return t1 - t0; }
};

/// Sorted, disjoint closed intervals (inline storage for 4).
class RayIntervals {
  public:
    RayIntervals() = default;

    std::size_t size() const { return list_.size(); }
    bool empty() const { return list_.empty(); }
    const RayInterval& operator[](std::size_t i) const { return list_[i]; }
    const RayInterval* begin() const { return list_.begin(); }
    const RayInterval* end() const { return list_.end(); }
    void clear() { list_.clear(); }

    /// Appends [t0, t1] (t0 <= t1) at the end, where t0 must not precede the last interval's
    /// start; an interval that overlaps or touches the last one is merged with it.
    void append(Real t0, Real t1) {
        if (!(t0 <= t1)) return;
        if (!list_.empty() && t0 <= list_.back().t1) {
            if (t1 > list_.back().t1) list_.back().t1 = t1;
            return;
        }
        list_.push_back(RayInterval{t0, t1});
    }

    /// True if t lies in one of the closed intervals.
    bool contains(Real t) const {
        for (const RayInterval& iv : list_)
            if (iv.t0 <= t && t <= iv.t1) return true;
        return false;
    }

    /// Removes intervals with t1 - t0 < @p tolerance (the caller makes it scale-relative,
    /// e.g. a multiple of eps times the ray's distance to the scene).
    RayIntervals& dropShorterThan(Real tolerance);

    /// Restricts to [tMin, tMax].
    RayIntervals& clip(Real tMin, Real tMax);

  private:
    SmallVector<RayInterval, 4> list_;
};

/// Points in a or b.
RayIntervals intervalUnion(const RayIntervals& a, const RayIntervals& b);
/// Points in a and b.
RayIntervals intervalIntersection(const RayIntervals& a, const RayIntervals& b);
/// Closure of the points in a and not in b (an interval of a can split in two; the cut
/// ends are kept, the result stays closed).
RayIntervals intervalDifference(const RayIntervals& a, const RayIntervals& b);

/// A finite parameter inside [a, b] (either end may be infinite): the midpoint, or a point
/// one unit (or |end|) beyond the finite end.
inline Real finitePointIn(Real a, Real b) {
    bool fa = std::isfinite(a), fb = std::isfinite(b);
    if (fa && fb) return 0.5 * a + 0.5 * b;
    if (fa) return a + std::fmax(Real(1), std::fabs(a));
    if (fb) return b - std::fmax(Real(1), std::fabs(b));
    return 0;
}

/// Builds the inside intervals of [sLo, sHi] from sorted crossings @p s[0..n) (values
/// outside [sLo, sHi] are ignored) and a predicate @p inside(s) evaluated once in every
/// segment between consecutive crossings; zero-length segments are skipped (tangent double
/// roots), touching intervals merge. @p toT maps the crossing parameter to ray t
/// (monotone increasing). Appends to @p out.
template <typename Inside, typename ToT>
void appendIntervalsFromCrossings(const Real* s, int n, Real sLo, Real sHi, Inside&& inside,
                                  ToT&& toT, RayIntervals& out) {
    if (!(sLo <= sHi)) return;
    Real prev = sLo;
    auto segment = [&](Real next) {
        if (next > prev && inside(finitePointIn(prev, next))) out.append(toT(prev), toT(next));
        prev = next;
    };
    for (int i = 0; i < n; ++i)
        if (s[i] > sLo && s[i] < sHi) segment(s[i]);
    segment(sHi);
}

}  // namespace blobtree
