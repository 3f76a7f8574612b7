#pragma once
/// @file skeletons.h
/// Skeletons of the skeletal primitives: distance, closest point, bounds and distance ranges.
/// Every skeleton provides
///   Real distanceSquared(const Vec3& p, Vec3& closest) const; // |p - q|^2, q the closest point
///   Real distance(const Vec3& p) const;
///   Vec3 closestPoint(const Vec3& p) const;
///   Vec3 distanceGradient(const Vec3& p) const;  // (p - q) / |p - q|, zero on the skeleton
///   AABB bounds() const;                         // of the skeleton itself
///   Interval distanceRange(const AABB& box) const; // [min, max] of the distance over the box,
///                                                  // conservative (contains the true range)
/// All lengths are in the units of the coordinates. Distances are computed as |p - q| from the
/// closest point q, never from differences of squared lengths, so they stay accurate close to
/// the skeleton. distanceRange contains both the exact distances and the distances as computed
/// by distance(), for every point of the box; for an empty or unbounded box it is [0, +inf].
/// On the medial axis (points with several closest points) closestPoint returns one of them,
/// deterministically, and distanceGradient the direction from it.
///
/// Every skeleton also describes its scene parameters and checks them:
///   template <typename Self, typename V> static void parameters(Self& s, V& v);
///       visits the parameters in the scene format's names and order, for the scene reader
///       (Self non-const: v fills them) and writer (Self const: v writes them):
///       v.point(name, p); v.points(name, {&p0, &p1, ...}) (a fixed number of points, one array);
///       v.pointList(name, vector, minCount); v.number(name, x)
///   void validate() const;   // throws InvalidArgument naming the offending parameter
///   void prepare();          // computes derived members from the parameters (after validate)
/// The list of skeletons, their enum and their scene names are in leaf_kinds.h.

#include <blobtree/fields/aabb.h>
#include <blobtree/fields/error.h>
#include <blobtree/fields/interval.h>
#include <blobtree/fields/leaf_kinds.h>
#include <blobtree/fields/math.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

namespace blobtree {

namespace detail {
/// Conservative distance range over a box for a 1-Lipschitz distance function @p dist:
/// [d(c) - h, d(c) + h] with c the box centre and h its half diagonal.
template <typename S>
Interval lipschitzDistanceRange(const S& s, const AABB& box) {
    Vec3 c = box.center();
    Real h = 0.5 * box.diagonal() * (1 + gamma(4));
    Real dc = s.distance(c);
    return Interval(std::max(Real(0), nextDown(dc - h)), nextUp(dc + h));
}
/// For convex skeletons: the distance is convex, so its maximum over a box is at a corner.
template <typename S>
Real maxDistanceAtCorners(const S& s, const AABB& box) {
    Real m = 0;
    for (int i = 0; i < 8; ++i) m = std::max(m, s.distance(box.corner(i)));
    return nextUp(m * (1 + gamma(8)));
}

/// Unit vectors b1, b2 with (b1, b2, n) a right-handed orthonormal basis, for a unit @p n;
/// continuous except where n.z changes sign. Duff et al., "Building an Orthonormal Basis,
/// Revisited", JCGT 6(1), 2017.
inline void orthonormalBasis(const Vec3& n, Vec3& b1, Vec3& b2) {
    Real sign = std::copysign(Real(1), n.z());
    Real a = -1 / (sign + n.z());
    Real b = n.x() * n.y() * a;
    b1 = Vec3(1 + sign * n.x() * n.x() * a, sign * b, -sign * n.x());
    b2 = Vec3(b, sign + n.y() * n.y() * a, -n.y());
}

/// |p - q| and q for the closest point q, from a skeleton's distanceSquared(p, q).
template <typename S>
Real distanceVia(const S& s, const Vec3& p) {
    Vec3 q;
    return std::sqrt(s.distanceSquared(p, q));
}
template <typename S>
Vec3 closestPointVia(const S& s, const Vec3& p) {
    Vec3 q;
    s.distanceSquared(p, q);
    return q;
}

/// Squared distance from @p p to the closed segment [a, b] and the closest point; a
/// zero-length segment is the point a. The closest point is the lerp (1 - t) a + t b, exact at
/// the end points.
inline Real segmentDistanceSquared(const Vec3& a, const Vec3& b, const Vec3& p, Vec3& closest) {
    Vec3 ab = b - a;
    Real len2 = ab.squaredNorm();
    Real t = len2 > 0 ? (p - a).dot(ab) / len2 : 0;
    t = std::min(std::max(t, Real(0)), Real(1));
    closest = (1 - t) * a + t * b;
    return (p - closest).squaredNorm();
}
}  // namespace detail

struct PointSkeleton {
    Vec3 center;

    template <typename Self, typename V>
    static void parameters(Self& s, V& v) {
        v.point("center", s.center);
    }
    void validate() const;
    void prepare() {}

    Real distanceSquared(const Vec3& p, Vec3& closest) const {
        closest = center;
        return (p - center).squaredNorm();
    }
    Real distance(const Vec3& p) const { return (p - center).norm(); }
    Vec3 closestPoint(const Vec3&) const { return center; }
    Vec3 distanceGradient(const Vec3& p) const;
    AABB bounds() const { return AABB(center, center); }
    /// Exact up to rounding: [distance to the box, distance to its farthest corner].
    Interval distanceRange(const AABB& box) const;
};

/// The closed segment from a to b.
struct SegmentSkeleton {
    Vec3 a, b;

    template <typename Self, typename V>
    static void parameters(Self& s, V& v) {
        v.point("a", s.a);
        v.point("b", s.b);
    }
    /// Also refuses a segment shorter than 2^10 ulps of its coordinates.
    void validate() const;
    void prepare() {}

    Real distanceSquared(const Vec3& p, Vec3& closest) const {
        return detail::segmentDistanceSquared(a, b, p, closest);
    }
    Real distance(const Vec3& p) const { return detail::distanceVia(*this, p); }
    Vec3 closestPoint(const Vec3& p) const { return detail::closestPointVia(*this, p); }
    Vec3 distanceGradient(const Vec3& p) const;
    AABB bounds() const;
    Interval distanceRange(const AABB& box) const;
};

/// The filled triangle abc. Degenerate (collinear) triangles are handled as the union of their
/// edges.
struct TriangleSkeleton {
    Vec3 a, b, c;

    template <typename Self, typename V>
    static void parameters(Self& s, V& v) {
        v.points("vertices", {&s.a, &s.b, &s.c});
    }
    /// Also refuses collinear vertices (a height below 2^10 ulps of the coordinates).
    void validate() const;
    void prepare() {}

    /// Ericson, Real-Time Collision Detection (2005), 5.1.5 "Closest point on triangle to
    /// point": Voronoi regions of the vertices and edges tested by barycentric sign tests.
    /// In the face region the closest point is the projection onto the plane (no barycentric
    /// rounding in it). Divisions are guarded. A degenerate or near-degenerate triangle
    /// (sin^2 of the angle at a below 64 u, i.e. thinner than ~1e-7 of its size) is handled as
    /// its three edges, which is exact for a degenerate one and accurate to the sliver's width
    /// otherwise.
    Real distanceSquared(const Vec3& p, Vec3& closest) const {
        Vec3 ab = b - a, ac = c - a, ap = p - a;
        // A degenerate or near-degenerate triangle (sin^2 of the angle at a below 64 u, where
        // the cross product and the region tests are dominated by rounding) is its edges
        Vec3 n = ab.cross(ac);
        Real n2 = n.squaredNorm();
        if (!(n2 > 64 * kMachineEpsilon * (ab.squaredNorm() * ac.squaredNorm())))
            return boundaryDistanceSquared(p, closest);
        // Vertex region of a
        Real d1 = ab.dot(ap), d2 = ac.dot(ap);
        if (d1 <= 0 && d2 <= 0) {
            closest = a;
            return ap.squaredNorm();
        }
        // Vertex region of b
        Vec3 bp = p - b;
        Real d3 = ab.dot(bp), d4 = ac.dot(bp);
        if (d3 >= 0 && d4 <= d3) {
            closest = b;
            return bp.squaredNorm();
        }
        // Edge region of ab
        Real vc = d1 * d4 - d3 * d2;
        if (vc <= 0 && d1 >= 0 && d3 <= 0) {
            Real den = d1 - d3;
            Real t = den > 0 ? d1 / den : 0;
            closest = a + t * ab;
            return (p - closest).squaredNorm();
        }
        // Vertex region of c
        Vec3 cp = p - c;
        Real d5 = ab.dot(cp), d6 = ac.dot(cp);
        if (d6 >= 0 && d5 <= d6) {
            closest = c;
            return cp.squaredNorm();
        }
        // Edge region of ac
        Real vb = d5 * d2 - d1 * d6;
        if (vb <= 0 && d2 >= 0 && d6 <= 0) {
            Real den = d2 - d6;
            Real t = den > 0 ? d2 / den : 0;
            closest = a + t * ac;
            return (p - closest).squaredNorm();
        }
        // Edge region of bc
        Real va = d3 * d6 - d5 * d4;
        Real e43 = d4 - d3, e56 = d5 - d6;
        if (va <= 0 && e43 >= 0 && e56 >= 0) {
            Real den = e43 + e56;
            Real t = den > 0 ? e43 / den : 0;
            closest = b + t * (c - b);
            return (p - closest).squaredNorm();
        }
        // Face region: project p onto the plane. If rounding contradicts the region tests,
        // the nearest edge is correct up to rounding.
        if (va >= 0 && vb >= 0 && vc >= 0) {
            closest = p - (n.dot(ap) / n2) * n;
            return (p - closest).squaredNorm();
        }
        return boundaryDistanceSquared(p, closest);
    }
    Real distance(const Vec3& p) const { return detail::distanceVia(*this, p); }
    Vec3 closestPoint(const Vec3& p) const { return detail::closestPointVia(*this, p); }
    Vec3 distanceGradient(const Vec3& p) const;
    AABB bounds() const;
    /// [max(box-to-bounds distance, box-to-plane distance, Lipschitz bound), max over corners].
    Interval distanceRange(const AABB& box) const;
    /// Squared distance to the boundary (the three edges) and the closest boundary point.
    Real boundaryDistanceSquared(const Vec3& p, Vec3& closest) const;
};

/// A filled, simple, planar polygon (n >= 3 vertices, not necessarily convex).
/// The distance is |height above the plane| where p projects inside the polygon, else the
/// distance to the nearest edge.
struct PolygonSkeleton {
    std::vector<Vec3> vertices;
    Vec3 normal = Vec3::UnitZ();  ///< unit normal of the polygon's plane (set by make())
    Vec3 u = Vec3::UnitX(), v = Vec3::UnitY();  ///< orthonormal in-plane basis (set by make())
    bool convex = false;

    /// Builds the plane frame from the vertices (Newell's normal). The caller validates first.
    /// The normal follows the vertex order counter-clockwise (right-hand rule), u x v = normal,
    /// and @c convex is true if every turn is to the same side.
    static PolygonSkeleton make(std::vector<Vec3> vertices);

    template <typename Self, typename V>
    static void parameters(Self& s, V& v) {
        v.pointList("vertices", s.vertices, 3);
    }
    /// Refuses fewer than 3 or more than 4096 vertices, zero area, vertices off the plane,
    /// repeated vertices and crossing edges (not simple).
    void validate() const;
    /// The plane frame and convexity, as make().
    void prepare() { *this = make(std::move(vertices)); }

    Real distanceSquared(const Vec3& p, Vec3& closest) const;
    Real distance(const Vec3& p) const { return detail::distanceVia(*this, p); }
    Vec3 closestPoint(const Vec3& p) const { return detail::closestPointVia(*this, p); }
    Vec3 distanceGradient(const Vec3& p) const;
    AABB bounds() const;
    /// Corner maximum if convex, Lipschitz bound otherwise; lower end from the bounds and the
    /// Lipschitz bound.
    Interval distanceRange(const AABB& box) const;
    /// True if @p p projects into the polygon (crossing-number test in the (u, v) plane).
    bool projectsInside(const Vec3& p) const;
};

/// The circle curve of radius @c radius about @c center in the plane normal to @c normal.
struct CircleSkeleton {
    Vec3 center;
    Vec3 normal = Vec3::UnitZ();  ///< unit
    Real radius = 1;

    template <typename Self, typename V>
    static void parameters(Self& s, V& v) {
        v.point("center", s.center);
        v.point("normal", s.normal);
        v.number("circle_radius", s.radius);
    }
    void validate() const;
    /// Normalises the normal, leaving an already unit one bit for bit as given.
    void prepare();

    /// On the axis every point of the circle is closest; the one returned is
    /// center + radius * b1, b1 from detail::orthonormalBasis(normal).
    Real distanceSquared(const Vec3& p, Vec3& closest) const {
        // Split p - center into height along the normal and in-plane part. Near the axis the
        // first subtraction leaves a normal component of rounding size that would tilt the
        // direction; a second Gram-Schmidt pass removes it ("twice is enough").
        Vec3 w = p - center;
        Vec3 inPlane = w - normal.dot(w) * normal;
        inPlane -= normal.dot(inPlane) * normal;
        Real r = inPlane.norm();
        Vec3 dir;
        if (r > 0) {
            dir = inPlane / r;
        } else {
            Vec3 b2;
            detail::orthonormalBasis(normal, dir, b2);
        }
        closest = center + radius * dir;
        return (p - closest).squaredNorm();
    }
    Real distance(const Vec3& p) const { return detail::distanceVia(*this, p); }
    Vec3 closestPoint(const Vec3& p) const { return detail::closestPointVia(*this, p); }
    Vec3 distanceGradient(const Vec3& p) const;
    /// Exact box of the circle (half extent radius * sqrt(1 - n_i^2) on axis i), rounded out.
    AABB bounds() const;
    Interval distanceRange(const AABB& box) const;
};

/// The solid box [lo, hi] (distance 0 inside).
struct BoxSkeleton {
    Vec3 lo, hi;

    template <typename Self, typename V>
    static void parameters(Self& s, V& v) {
        v.point("min", s.lo);
        v.point("max", s.hi);
    }
    void validate() const;
    void prepare() {}

    Real distanceSquared(const Vec3& p, Vec3& closest) const {
        closest = p.cwiseMax(lo).cwiseMin(hi);
        return (p - closest).squaredNorm();
    }
    Real distance(const Vec3& p) const { return (p - closestPoint(p)).norm(); }
    Vec3 closestPoint(const Vec3& p) const { return p.cwiseMax(lo).cwiseMin(hi); }
    Vec3 distanceGradient(const Vec3& p) const;
    AABB bounds() const { return AABB(lo, hi); }
    /// [box-box distance, max over the corners of the query box].
    Interval distanceRange(const AABB& box) const;
};

// ---------------------------------------------------------------------------------------------
// The kinds as types, generated from BLOBTREE_SKELETON_KINDS

/// The skeleton struct of a SkeletonType.
template <SkeletonType T>
struct SkeletonOf;
#define BLOBTREE_SKELETON_OF_(E, S, N) \
    template <>                        \
    struct SkeletonOf<SkeletonType::E> { using type = S; };
BLOBTREE_SKELETON_KINDS(BLOBTREE_SKELETON_OF_)
#undef BLOBTREE_SKELETON_OF_

namespace detail {
template <std::size_t... I>
std::variant<typename SkeletonOf<static_cast<SkeletonType>(I)>::type...> skeletonVariant(
    std::index_sequence<I...>);
template <typename S, typename Variant>
struct VariantIndex;
template <typename S, typename... T>
struct VariantIndex<S, std::variant<T...>> {
    static constexpr std::size_t index() {
        std::size_t i = 0;
        bool found = false;
        ((found = found || std::is_same_v<S, T>, i += found ? 0 : 1), ...);
        return i;
    }
};
[[noreturn]] inline void unknownKind() { std::abort(); }
}  // namespace detail

/// Any skeleton; its index is its SkeletonType.
using Skeleton = decltype(detail::skeletonVariant(std::make_index_sequence<kSkeletonTypeCount>{}));

/// The SkeletonType of a skeleton struct.
template <typename S>
constexpr SkeletonType skeletonTypeOf = static_cast<SkeletonType>(detail::VariantIndex<S, Skeleton>::index());

/// The one dispatch over skeleton types: f(KindTag<S>{}) for the struct S of @p t.
template <typename F>
decltype(auto) visitSkeletonType(SkeletonType t, F&& f) {
    switch (t) {
#define BLOBTREE_VISIT_SKELETON_(E, S, N) \
    case SkeletonType::E: return f(KindTag<S>{});
        BLOBTREE_SKELETON_KINDS(BLOBTREE_VISIT_SKELETON_)
#undef BLOBTREE_VISIT_SKELETON_
    }
    detail::unknownKind();
}

/// A set of skeleton types.
class SkeletonSet {
public:
    constexpr SkeletonSet() = default;
    template <typename... T>
    static constexpr SkeletonSet of(T... types) {
        SkeletonSet s;
        ((s.m_bits |= bit(types)), ...);
        return s;
    }
    /// Every skeleton type.
    static constexpr SkeletonSet all() {
        SkeletonSet s;
        s.m_bits = kSkeletonTypeCount == 64 ? ~std::uint64_t(0)
                                            : (std::uint64_t(1) << kSkeletonTypeCount) - 1;
        return s;
    }
    constexpr bool contains(SkeletonType t) const { return (m_bits & bit(t)) != 0; }
    constexpr SkeletonSet without(SkeletonType t) const {
        SkeletonSet s = *this;
        s.m_bits &= ~bit(t);
        return s;
    }
    constexpr SkeletonSet intersection(SkeletonSet o) const {
        SkeletonSet s = *this;
        s.m_bits &= o.m_bits;
        return s;
    }
    constexpr bool operator==(SkeletonSet o) const { return m_bits == o.m_bits; }

private:
    static_assert(kSkeletonTypeCount <= 64);
    static constexpr std::uint64_t bit(SkeletonType t) {
        return std::uint64_t(1) << static_cast<unsigned>(t);
    }
    std::uint64_t m_bits = 0;
};

/// Bytes a skeleton holds on the heap beyond its own size (a polygon's vertices).
template <typename S>
std::size_t heapBytes(const S&) {
    return 0;
}
inline std::size_t heapBytes(const PolygonSkeleton& p) { return p.vertices.size() * sizeof(Vec3); }

/// Calls f(KindTag<S>{}) for every skeleton struct S, in SkeletonType order.
template <typename F>
void forEachSkeletonType(F&& f) {
#define BLOBTREE_EACH_SKELETON_(E, S, N) f(KindTag<S>{});
    BLOBTREE_SKELETON_KINDS(BLOBTREE_EACH_SKELETON_)
#undef BLOBTREE_EACH_SKELETON_
}

}  // namespace blobtree
