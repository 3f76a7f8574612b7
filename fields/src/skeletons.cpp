#include <blobtree/fields/skeletons.h>

#include "validation.h"

#include <algorithm>
#include <cmath>

namespace blobtree {

namespace {

/// (p - q) / |p - q|, or zero if p = q.
Vec3 unitOrZero(const Vec3& p, const Vec3& q) {
    Vec3 d = p - q;
    Real n = d.norm();
    return n > 0 ? Vec3(d / n) : Vec3::Zero();
}

Real maxAbs(const Vec3& p) { return p.cwiseAbs().maxCoeff(); }
Real maxAbs(const AABB& b) { return std::max(maxAbs(b.lo), maxAbs(b.hi)); }

/// Absolute rounding slack of a distance computed through a closest point, for coordinates of
/// magnitude at most @p m: the closest point and the difference p - q are each off by a few
/// ulps of m.
Real distanceSlack(Real m) { return 64 * kMachineEpsilon * m; }

/// Distance between two boxes (0 if they overlap), rounded down.
Real boxBoxDistance(const AABB& a, const AABB& b) {
    Vec3 gap = (a.lo - b.hi).cwiseMax(b.lo - a.hi).cwiseMax(Vec3::Zero());
    return gap.norm() * (1 - gamma(5));
}

/// [lo, hi] widened by @p slack and one ulp, clamped at 0.
Interval outward(Real lo, Real hi, Real slack) {
    return Interval(std::max(Real(0), nextDown(lo - slack)), nextUp(hi + slack));
}

/// Distance range from the Lipschitz bound and a lower bound from the skeleton's box;
/// @p hiBound is a further upper bound (kInfinity if none). For a skeleton whose coordinates
/// are at most @p skeletonMag in magnitude.
template <typename S>
Interval combinedRange(const S& s, const AABB& box, const AABB& skeletonBounds,
                       Real skeletonMag, Real loBound, Real hiBound) {
    Interval lip = detail::lipschitzDistanceRange(s, box);
    Real lo = std::max({lip.lo, boxBoxDistance(box, skeletonBounds), loBound});
    Real hi = std::min(lip.hi, hiBound);
    return outward(lo, hi, distanceSlack(std::max(maxAbs(box), skeletonMag)));
}

}  // namespace

// Point --------------------------------------------------------------------------------------

Vec3 PointSkeleton::distanceGradient(const Vec3& p) const { return unitOrZero(p, center); }

Interval PointSkeleton::distanceRange(const AABB& box) const {
    if (!box.isFinite()) return Interval(0, kInfinity);
    // Both are norms of vectors of rounded differences: relative error below gamma(4)
    Real lo = box.distanceTo(center) * (1 - gamma(6));
    Real hi = box.farthestDistance(center) * (1 + gamma(6));
    return Interval(std::max(Real(0), nextDown(lo)), nextUp(hi));
}

// Segment ------------------------------------------------------------------------------------

Vec3 SegmentSkeleton::distanceGradient(const Vec3& p) const {
    return unitOrZero(p, closestPoint(p));
}

AABB SegmentSkeleton::bounds() const { return AABB(a.cwiseMin(b), a.cwiseMax(b)); }

Interval SegmentSkeleton::distanceRange(const AABB& box) const {
    if (!box.isFinite()) return Interval(0, kInfinity);
    // The distance to a convex set is convex: its maximum over the box is at a corner
    return combinedRange(*this, box, bounds(), std::max(maxAbs(a), maxAbs(b)), 0,
                         detail::maxDistanceAtCorners(*this, box));
}

// Triangle -----------------------------------------------------------------------------------

Real TriangleSkeleton::boundaryDistanceSquared(const Vec3& p, Vec3& closest) const {
    Vec3 q;
    Real best = detail::segmentDistanceSquared(a, b, p, closest);
    Real d = detail::segmentDistanceSquared(b, c, p, q);
    if (d < best) {
        best = d;
        closest = q;
    }
    d = detail::segmentDistanceSquared(c, a, p, q);
    if (d < best) {
        best = d;
        closest = q;
    }
    return best;
}

Vec3 TriangleSkeleton::distanceGradient(const Vec3& p) const {
    return unitOrZero(p, closestPoint(p));
}

AABB TriangleSkeleton::bounds() const {
    return AABB(a.cwiseMin(b).cwiseMin(c), a.cwiseMax(b).cwiseMax(c));
}

Interval TriangleSkeleton::distanceRange(const AABB& box) const {
    if (!box.isFinite()) return Interval(0, kInfinity);
    Real mag = std::max({maxAbs(a), maxAbs(b), maxAbs(c)});
    // Lower bound from the plane: the triangle lies in it, so d(x) >= |n.(x - a)| / |n|, and
    // over the box n.(x - a) lies in n.(centre - a) -/+ sum_i |n_i| h_i (h: half extent).
    // Only for triangles whose normal is well conditioned (sin of the angle at a above 1e-4);
    // the rounding of n, of order u |ab| |ac| per component, is charged to err.
    Real planeLo = 0;
    Vec3 ab = b - a, ac = c - a;
    Vec3 n = ab.cross(ac);
    Real nn = n.norm(), scale = ab.norm() * ac.norm();
    if (nn > 1e-4 * scale) {
        Vec3 ca = box.center() - a;
        Vec3 h = 0.5 * box.extent();
        Real height = std::fabs(n.dot(ca)) / nn;
        Real spread = n.cwiseAbs().dot(h) / nn;
        Real err = (16 * kMachineEpsilon + 8 * kMachineEpsilon * scale / nn) *
                   (ca.cwiseAbs().sum() + h.sum());
        planeLo = height - spread - err;
    }
    return combinedRange(*this, box, bounds(), mag, planeLo,
                         detail::maxDistanceAtCorners(*this, box));
}

// Polygon ------------------------------------------------------------------------------------

PolygonSkeleton PolygonSkeleton::make(std::vector<Vec3> vertices) {
    PolygonSkeleton s;
    s.vertices = std::move(vertices);
    const std::vector<Vec3>& vs = s.vertices;
    std::size_t n = vs.size();
    // Newell's normal in its vector-area form: twice the vector area is the sum over the edges
    // of (v_i - o) x (v_j - o); relative to the first vertex o to avoid cancellation far from
    // the origin
    Vec3 o = vs.empty() ? Vec3::Zero() : vs[0];
    Vec3 area = Vec3::Zero();
    for (std::size_t i = 0; i < n; ++i) {
        Vec3 p = vs[i] - o, q = vs[(i + 1) % n] - o;
        area += p.cross(q);
    }
    Real len = area.norm();
    s.normal = len > 0 ? Vec3(area / len) : Vec3::UnitZ();
    detail::orthonormalBasis(s.normal, s.u, s.v);
    // Convex if every turn (in the (u, v) plane, counter-clockwise by construction) is to
    // the left; the caller has checked that the polygon is simple
    bool convex = n >= 3;
    for (std::size_t i = 0; i < n && convex; ++i) {
        Vec3 e0 = vs[(i + 1) % n] - vs[i], e1 = vs[(i + 2) % n] - vs[(i + 1) % n];
        Real turn = differenceOfProducts(s.u.dot(e0), s.v.dot(e1), s.v.dot(e0), s.u.dot(e1));
        if (turn < 0) convex = false;
    }
    s.convex = convex;
    return s;
}

bool PolygonSkeleton::projectsInside(const Vec3& p) const {
    // Crossing-number test (Shimrat 1962, as in Haines, "Point in Polygon Strategies",
    // Graphics Gems IV) in the plane coordinates relative to the first vertex
    std::size_t n = vertices.size();
    if (n < 3) return false;
    const Vec3& o = vertices[0];
    Vec3 rp = p - o;
    Real x = u.dot(rp), y = v.dot(rp);
    bool inside = false;
    Vec3 rj = vertices[n - 1] - o;
    Real xj = u.dot(rj), yj = v.dot(rj);
    for (std::size_t i = 0; i < n; ++i) {
        Vec3 ri = vertices[i] - o;
        Real xi = u.dot(ri), yi = v.dot(ri);
        if ((yi > y) != (yj > y)) {
            // x of the edge at height y; yj != yi here
            Real xs = xi + (xj - xi) * ((y - yi) / (yj - yi));
            if (x < xs) inside = !inside;
        }
        xj = xi;
        yj = yi;
    }
    return inside;
}

Real PolygonSkeleton::distanceSquared(const Vec3& p, Vec3& closest) const {
    std::size_t n = vertices.size();
    if (n == 0) {
        closest = p;
        return kInfinity;
    }
    // Inside the projection: straight down to the plane
    if (projectsInside(p)) {
        Real h = normal.dot(p - vertices[0]);
        closest = p - h * normal;
        return h * h;
    }
    // Outside: the nearest edge
    Real best = kInfinity;
    Vec3 q;
    for (std::size_t i = 0; i < n; ++i) {
        Real d = detail::segmentDistanceSquared(vertices[i], vertices[(i + 1) % n], p, q);
        if (d < best) {
            best = d;
            closest = q;
        }
    }
    return best;
}

Vec3 PolygonSkeleton::distanceGradient(const Vec3& p) const {
    return unitOrZero(p, closestPoint(p));
}

AABB PolygonSkeleton::bounds() const {
    AABB b;
    for (const Vec3& p : vertices) b.extend(p);
    return b;
}

Interval PolygonSkeleton::distanceRange(const AABB& box) const {
    if (!box.isFinite() || vertices.empty()) return Interval(0, kInfinity);
    Real mag = 0;
    for (const Vec3& p : vertices) mag = std::max(mag, maxAbs(p));
    Real hi = convex ? detail::maxDistanceAtCorners(*this, box) : kInfinity;
    return combinedRange(*this, box, bounds(), mag, 0, hi);
}

// Circle -------------------------------------------------------------------------------------

Vec3 CircleSkeleton::distanceGradient(const Vec3& p) const {
    return unitOrZero(p, closestPoint(p));
}

AABB CircleSkeleton::bounds() const {
    // Half extent on axis i: radius sqrt(1 - n_i^2) = radius sqrt(n_j^2 + n_k^2) / |n|
    Real nn = normal.norm();
    Vec3 e;
    for (int i = 0; i < 3; ++i) {
        Real s = std::sqrt(sqr(normal[(i + 1) % 3]) + sqr(normal[(i + 2) % 3])) / nn;
        e[i] = std::min(Real(1), s) * radius * (1 + gamma(8));
    }
    // Points of the circle computed as centre + radius * direction are off by a few ulps
    Vec3 slack = Vec3::Constant(gamma(8) * (maxAbs(center) + radius));
    return AABB(center - e - slack, center + e + slack);
}

Interval CircleSkeleton::distanceRange(const AABB& box) const {
    if (!box.isFinite()) return Interval(0, kInfinity);
    // Every circle point q has |q - c| = r, so | |x - c| - r | <= d(x) <= sqrt(|x - c|^2 + r^2)
    Real nearC = box.distanceTo(center) * (1 - gamma(6));
    Real farC = box.farthestDistance(center) * (1 + gamma(6));
    Real lo = std::max(nearC - radius, radius - farC);
    Real hi = std::sqrt(farC * farC + radius * radius) * (1 + gamma(4));
    return combinedRange(*this, box, bounds(), maxAbs(center) + radius, lo, hi);
}

// Box ----------------------------------------------------------------------------------------

Vec3 BoxSkeleton::distanceGradient(const Vec3& p) const {
    return unitOrZero(p, closestPoint(p));
}

Interval BoxSkeleton::distanceRange(const AABB& box) const {
    if (!box.isFinite()) return Interval(0, kInfinity);
    // Box-box distance below, corners above (the distance to a convex set is convex); both
    // are norms of vectors of rounded differences
    Real dMin = boxBoxDistance(box, bounds());
    Real dMax = detail::maxDistanceAtCorners(*this, box);
    return Interval(std::max(Real(0), nextDown(dMin)), dMax);
}

// ---------------------------------------------------------------------------------------------
// Parameter checks

namespace {

/// 2D segment intersection test for the simple-polygon check (closed segments).
bool segmentsIntersect2(const Vec2& p1, const Vec2& p2, const Vec2& q1, const Vec2& q2) {
    auto orient = [](const Vec2& a, const Vec2& b, const Vec2& c) {
        Real v = differenceOfProducts(b.x() - a.x(), c.y() - a.y(), b.y() - a.y(), c.x() - a.x());
        return (v > 0) - (v < 0);
    };
    auto onSeg = [](const Vec2& a, const Vec2& b, const Vec2& c) {
        return std::min(a.x(), b.x()) <= c.x() && c.x() <= std::max(a.x(), b.x()) &&
               std::min(a.y(), b.y()) <= c.y() && c.y() <= std::max(a.y(), b.y());
    };
    // Segments whose boxes are apart do not meet, whatever the orientations' rounding says:
    // collinear disjoint edges (the two ends of a U's top, once rotated) give noise-level
    // orientations of either sign
    if (std::max(p1.x(), p2.x()) < std::min(q1.x(), q2.x()) ||
        std::max(q1.x(), q2.x()) < std::min(p1.x(), p2.x()) ||
        std::max(p1.y(), p2.y()) < std::min(q1.y(), q2.y()) ||
        std::max(q1.y(), q2.y()) < std::min(p1.y(), p2.y()))
        return false;
    int o1 = orient(p1, p2, q1), o2 = orient(p1, p2, q2), o3 = orient(q1, q2, p1),
        o4 = orient(q1, q2, p2);
    if (o1 != o2 && o3 != o4) return true;
    if (o1 == 0 && onSeg(p1, p2, q1)) return true;
    if (o2 == 0 && onSeg(p1, p2, q2)) return true;
    if (o3 == 0 && onSeg(q1, q2, p1)) return true;
    if (o4 == 0 && onSeg(q1, q2, p2)) return true;
    return false;
}

}  // namespace

using detail::formatNumber;
using detail::indexed;
using detail::minFeature;
using detail::requireFinite;

void PointSkeleton::validate() const { requireFinite(center, "center"); }

void SegmentSkeleton::validate() const {
    requireFinite(a, "a");
    requireFinite(b, "b");
    Real mag = std::max(a.cwiseAbs().maxCoeff(), b.cwiseAbs().maxCoeff());
    if ((b - a).norm() <= minFeature(mag)) throw InvalidArgument("b", "segment has zero length");
}

void TriangleSkeleton::validate() const {
    requireFinite(a, "vertices[0]");
    requireFinite(b, "vertices[1]");
    requireFinite(c, "vertices[2]");
    Vec3 e0 = b - a, e1 = c - a, e2 = c - b;
    Real longest = std::max({e0.norm(), e1.norm(), e2.norm()});
    Real mag = std::max({a.cwiseAbs().maxCoeff(), b.cwiseAbs().maxCoeff(), c.cwiseAbs().maxCoeff()});
    // Degenerate if the smallest height is below the representable feature size.
    Real area2 = e0.cross(e1).norm();
    if (!(longest > minFeature(mag)) || !(area2 / longest > minFeature(std::max(mag, longest))))
        throw InvalidArgument("vertices", "triangle is degenerate (collinear vertices)");
}

void PolygonSkeleton::validate() const {
    const std::vector<Vec3>& vs = vertices;
    std::size_t n = vs.size();
    if (n < 3) throw InvalidArgument("vertices", "a polygon needs at least 3 vertices");
    Real mag = 0, size = 0;
    for (std::size_t i = 0; i < n; ++i) {
        requireFinite(vs[i], indexed("vertices", i));
        mag = std::max(mag, vs[i].cwiseAbs().maxCoeff());
    }
    for (std::size_t i = 0; i < n; ++i) size = std::max(size, (vs[i] - vs[0]).norm());
    // Newell's normal gives twice the area vector.
    Vec3 nw = Vec3::Zero();
    for (std::size_t i = 0; i < n; ++i) nw += vs[i].cross(vs[(i + 1) % n]);
    Real area2 = nw.norm();
    if (!(size > minFeature(mag)) || !(area2 / size > minFeature(std::max(mag, size))))
        throw InvalidArgument("vertices", "polygon is degenerate (zero area)");
    Vec3 nrm = nw / area2;
    for (std::size_t i = 0; i < n; ++i) {
        Real h = std::fabs(nrm.dot(vs[i] - vs[0]));
        if (h > 1e-9 * size + minFeature(mag))
            throw InvalidArgument(indexed("vertices", i),
                                  "is not coplanar with the others (off by " + formatNumber(h) + ")");
    }
    for (std::size_t i = 0; i < n; ++i) {
        if ((vs[(i + 1) % n] - vs[i]).norm() <= minFeature(mag))
            throw InvalidArgument(indexed("vertices", (i + 1) % n), "repeats the previous vertex");
    }
    if (n > 4096) throw InvalidArgument("vertices", "a polygon may have at most 4096 vertices");
    // Simple: no two non-adjacent edges meet (in the plane's 2D frame).
    Vec3 bu = (std::fabs(nrm.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(nrm).normalized();
    Vec3 bw = nrm.cross(bu);
    std::vector<Vec2> q(n);
    for (std::size_t i = 0; i < n; ++i) q[i] = Vec2(bu.dot(vs[i] - vs[0]), bw.dot(vs[i] - vs[0]));
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 1; j < n; ++j) {
            if (j == i + 1 || (i == 0 && j == n - 1)) continue;
            if (segmentsIntersect2(q[i], q[(i + 1) % n], q[j], q[(j + 1) % n]))
                throw InvalidArgument("vertices", "polygon is not simple (edges " +
                                                      std::to_string(i) + " and " +
                                                      std::to_string(j) + " cross)");
        }
}

void CircleSkeleton::validate() const {
    requireFinite(center, "center");
    requireFinite(normal, "normal");
    if (!(normal.norm() > 0)) throw InvalidArgument("normal", "must be non-zero");
    if (!std::isfinite(radius) || !(radius > 0))
        throw InvalidArgument("circle_radius", "must be finite and > 0, got " + formatNumber(radius));
}

void CircleSkeleton::prepare() {
    if (std::fabs(normal.squaredNorm() - 1) > 8 * kMachineEpsilon) normal.normalize();
}

void BoxSkeleton::validate() const {
    requireFinite(lo, "min");
    requireFinite(hi, "max");
    if (!(lo.array() <= hi.array()).all()) throw InvalidArgument("max", "must be >= min on every axis");
}

}  // namespace blobtree
