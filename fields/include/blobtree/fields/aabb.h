#pragma once
/// @file aabb.h
/// Axis-aligned boxes.

#include <blobtree/fields/interval.h>
#include <blobtree/fields/math.h>

#include <algorithm>

namespace blobtree {

/// Axis-aligned box [lo, hi]; the default box is empty (lo = +inf, hi = -inf).
struct AABB {
    Vec3 lo = Vec3::Constant(kInfinity);
    Vec3 hi = Vec3::Constant(-kInfinity);

    AABB() = default;
    AABB(const Vec3& l, const Vec3& h) : lo(l), hi(h) {}

    static AABB entire() { return AABB(Vec3::Constant(-kInfinity), Vec3::Constant(kInfinity)); }
    static AABB around(const Vec3& c, Real r) {
        return AABB(c - Vec3::Constant(r), c + Vec3::Constant(r));
    }

    bool empty() const { return !(lo.x() <= hi.x() && lo.y() <= hi.y() && lo.z() <= hi.z()); }
    bool isFinite() const { return !empty() && allFinite(lo) && allFinite(hi); }
    void extend(const Vec3& p) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    void extend(const AABB& b) {
        if (b.empty()) return;
        lo = lo.cwiseMin(b.lo);
        hi = hi.cwiseMax(b.hi);
    }
    bool contains(const Vec3& p) const {
        return lo.x() <= p.x() && p.x() <= hi.x() && lo.y() <= p.y() && p.y() <= hi.y() &&
               lo.z() <= p.z() && p.z() <= hi.z();
    }
    /// True if the closed boxes share at least one point.
    bool overlaps(const AABB& b) const {
        return lo.x() <= b.hi.x() && b.lo.x() <= hi.x() && lo.y() <= b.hi.y() &&
               b.lo.y() <= hi.y() && lo.z() <= b.hi.z() && b.lo.z() <= hi.z();
    }
    /// True if @p b lies inside this box.
    bool containsBox(const AABB& b) const { return contains(b.lo) && contains(b.hi); }
    AABB intersection(const AABB& b) const { return AABB(lo.cwiseMax(b.lo), hi.cwiseMin(b.hi)); }
    AABB inflated(Real r) const { return AABB(lo - Vec3::Constant(r), hi + Vec3::Constant(r)); }
    Vec3 center() const { return 0.5 * (lo + hi); }
    Vec3 extent() const { return hi - lo; }
    Real diagonal() const { return empty() ? 0 : (hi - lo).norm(); }
    /// Corner i (bit 0: x, bit 1: y, bit 2: z; set bit = hi).
    Vec3 corner(int i) const {
        return Vec3(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
    }
    Interval axis(int i) const { return Interval(lo[i], hi[i]); }
    /// Distance from @p p to the box (0 inside).
    Real distanceTo(const Vec3& p) const {
        Vec3 d = (lo - p).cwiseMax(p - hi).cwiseMax(Vec3::Zero());
        return d.norm();
    }
    /// Largest distance from @p p to a point of the box.
    Real farthestDistance(const Vec3& p) const {
        Vec3 d = (p - lo).cwiseAbs().cwiseMax((hi - p).cwiseAbs());
        return d.norm();
    }
    /// The box of the image of this box under @p m (bounds all 8 transformed corners).
    AABB transformed(const Affine& m) const;
};

}  // namespace blobtree
