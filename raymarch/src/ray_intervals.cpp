#include <blobtree/raymarch/ray_intervals.h>

#include <algorithm>

namespace blobtree {

RayIntervals& RayIntervals::dropShorterThan(Real tolerance) {
    SmallVector<RayInterval, 4> kept;
    for (const RayInterval& iv : list_)
        if (!(iv.t1 - iv.t0 < tolerance)) kept.push_back(iv);
    list_ = kept;
    return *this;
}

RayIntervals& RayIntervals::clip(Real tMin, Real tMax) {
    SmallVector<RayInterval, 4> kept;
    for (const RayInterval& iv : list_) {
        Real t0 = std::max(iv.t0, tMin), t1 = std::min(iv.t1, tMax);
        if (t0 <= t1) kept.push_back(RayInterval{t0, t1});
    }
    list_ = kept;
    return *this;
}

RayIntervals intervalUnion(const RayIntervals& a, const RayIntervals& b) {
    // Merge by start, coalescing overlaps
    RayIntervals out;
    std::size_t i = 0, j = 0;
    while (i < a.size() || j < b.size()) {
        const RayInterval& next =
            (j >= b.size() || (i < a.size() && a[i].t0 <= b[j].t0)) ? a[i++] : b[j++];
        out.append(next.t0, next.t1);
    }
    return out;
}

RayIntervals intervalIntersection(const RayIntervals& a, const RayIntervals& b) {
    RayIntervals out;
    std::size_t i = 0, j = 0;
    while (i < a.size() && j < b.size()) {
        Real t0 = std::max(a[i].t0, b[j].t0), t1 = std::min(a[i].t1, b[j].t1);
        if (t0 <= t1) out.append(t0, t1);
        // Advance the interval that ends first
        if (a[i].t1 < b[j].t1)
            ++i;
        else
            ++j;
    }
    return out;
}

RayIntervals intervalDifference(const RayIntervals& a, const RayIntervals& b) {
    RayIntervals out;
    std::size_t j = 0;
    for (const RayInterval& iv : a) {
        Real start = iv.t0;
        bool alive = true;
        // Skip the intervals of b that end before this one starts
        while (j < b.size() && b[j].t1 < iv.t0) ++j;
        std::size_t k = j;
        while (alive && k < b.size() && b[k].t0 <= iv.t1) {
            // b[k] cuts [start, iv.t1]: keep the part before it
            if (b[k].t0 > start) out.append(start, b[k].t0);
            if (b[k].t1 >= iv.t1)
                alive = false;
            else
                start = std::max(start, b[k].t1);
            ++k;
        }
        if (alive) out.append(start, iv.t1);
    }
    return out;
}

}  // namespace blobtree
