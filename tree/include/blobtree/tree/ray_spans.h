#pragma once
/// @file ray_spans.h
/// The field along a ray as a piecewise polynomial, for exact ray intersection.
///
/// Along the ray o + t d the squared distance to a point is quadratic in t; to a segment, a box,
/// a triangle or a polygon it is piecewise quadratic, with breakpoints where the closest
/// feature changes (where the projection onto the segment leaves [0, 1]; where the ray crosses
/// the box's planes; for a convex polygon, the walls of its Voronoi regions, which are planes).
/// A non-convex polygon's distance is the height over its plane where the point projects
/// inside it, else the least of its edges' distances. Which one applies changes where the ray
/// crosses the planes through the edges along the normal; the bisectors of non-adjacent edges
/// are curved, but along the ray each edge's squared distance is piecewise quadratic, so their
/// lower envelope is too, with breakpoints where two of them cross (found by a sweep along the
/// ray). Circles (d^2 holds sqrt(x^2 + y^2)) are not piecewise polynomial and take the generic
/// path. So a kernel that is a polynomial in d^2 (`poly`, `wyvill`) makes each primitive's
/// contribution a piecewise polynomial in t inside its support. The supports the ray crosses (found through the
/// program's BVHs) split the ray into spans with a fixed active set; on each span the field is
/// one polynomial, returned here in the local variable s = t - tc for accuracy.

#include <blobtree/tree/program.h>

#include <cstdint>
#include <vector>

namespace blobtree {

/// f(t) - iso = sum c[i] (t - tc)^i on [t0, t1], expanded about the span's midpoint tc: there
/// each primitive's u = d^2 / R^2 is a quadratic whose terms stay below 1 + (its range on the
/// span), where an expansion about an end lets them grow to several times that, and a kernel of
/// degree k raises that growth to the power k in the coefficients' rounding.
struct PolynomialSpan {
    static constexpr int kMaxDegree = 32;
    Real t0 = 0, t1 = 0;
    Real tc = 0;  ///< the expansion's centre
    int degree = 0;
    Real c[kMaxDegree + 1] = {};
    int active = 0;  ///< primitives contributing on the span
    /// sum |strength| sum_i |k_i| U^i over the active primitives, with U = A h^2 + |B| h + C for
    /// each one's u = A s^2 + B s + C, h half the span's length and sum k_i u^i its kernel: the
    /// polynomial in absolute values that bounds every term of the coefficients' construction
    /// and of their evaluation on the span.
    Real magnitude = 0;
    /// Bound on the rounding of the coefficients and of a Horner evaluation anywhere on the
    /// span, against the field at the points w0 + t d the pieces hold: per primitive, A, B, C
    /// carry 5 roundings each, raised to powers below the degree, the construction 4 per
    /// degree-2 step; then the strengths, the sum over the active set and the evaluation.
    Real errorBound() const { return gamma(8 * degree + 2 * active + 8) * magnitude; }
};

/// The exact ray path's allow-list: the skeletons whose squared distance along a ray is
/// piecewise quadratic, with their pieces in RaySpans (polygons convex or not, of any number of
/// vertices). A skeleton that is not on it takes the generic, bracketed path; the circle does
/// (its d^2 involves sqrt(x^2 + y^2)).
constexpr SkeletonSet kExactRaySkeletons =
    SkeletonSet::of(SkeletonType::Point, SkeletonType::Segment, SkeletonType::Triangle,
                    SkeletonType::Polygon, SkeletonType::Box);

/// True if the exact path applies: the program is a sum (through transforms) of primitives
/// whose skeletons are in @p exact (itself limited to kExactRaySkeletons) with polynomial
/// kernels, and no other node.
bool isPiecewisePolynomial(const Program& program, SkeletonSet exact = kExactRaySkeletons);

/// Spans of a ray, front to back. Holds per-thread scratch; reuse it across rays.
///
/// The supports are found lazily: BVH nodes wait in a queue ordered by the parameter where the
/// ray enters their box, and a node is opened only when a span could reach it. A span is
/// returned once no unopened node can start before its end, so a caller that stops at the
/// first root never gathers the supports behind it.
class RaySpans {
public:
    explicit RaySpans(const Program& program);

    /// Starts a ray over [tMin, tMax]. The program must satisfy isPiecewisePolynomial.
    void begin(const Vec3& o, const Vec3& d, Real tMin, Real tMax);
    /// The next span with at least one active primitive; false when the ray is done.
    bool next(PolynomialSpan& span);
    /// BVH nodes of the current ray opened so far.
    std::size_t nodesOpened() const { return m_opened; }

private:
    struct Entry {
        Real te, tx;
        std::uint32_t group, member;
        Vec3 w0;  ///< d^2 = |w0 + t d|^2 on [te, tx]
        Vec3 d;
    };
    struct Node {
        Real tNear;
        std::uint32_t group, node;
    };
    struct GroupRay {
        Vec3 o, d, invD;
        /// Bit i set where d_i is 0 or so small that 1 / d_i would overflow: the ray runs
        /// inside the planes of slab i.
        unsigned parallel = 0;
    };
    /// d^2 = |w + t dp|^2 on [lo, hi]: one piece of a primitive's squared distance.
    struct Piece {
        Vec3 w, dp;
        Real lo, hi;
    };
    /// An edge of a non-convex polygon along one stretch of the ray outside its projection.
    struct PolygonEdge {
        std::uint32_t index;  ///< from vertex index to index + 1
        Vec3 wPerp, dPerp;    ///< distance to the edge's line: |wPerp + t dPerp|
        Real we, de, l2;      ///< the projection onto the edge is (we + t de) / l2 of its length
    };
    /// One edge's closest feature on an interval, as a quadratic in s = t - tRef.
    struct EdgeQuadratic {
        Vec3 w, dp;       ///< d^2 = |w + t dp|^2
        Real a, b, c;     ///< d^2 = a s^2 + b s + c
        std::int64_t key; ///< the feature: 2 v for vertex v, 2 i + 1 for the interior of edge i
    };
    static bool laterNode(const Node& a, const Node& b) { return a.tNear > b.tNear; }
    void consider(std::uint32_t group, std::uint32_t member);
    /// The pieces of a non-convex polygon's squared distance along o + t d on [tMin, tMax]
    /// that can come within the support (d^2 < r2), into m_pieces.
    void nonConvexPolygonPieces(const PolygonSkeleton& poly, const Vec3& o, const Vec3& d, Real tMin,
                                Real tMax, Real r2);
    /// The lower envelope of the edges in m_polyEdges on [lo, hi], outside the projection.
    void edgeEnvelopePieces(const PolygonSkeleton& poly, const Vec3& o, const Vec3& d, Real lo, Real hi,
                            Real r2);
    /// Appends a piece to m_pieces, extending the last one if it is the same feature's.
    void emitPiece(std::int64_t key, const Vec3& w, const Vec3& dp, Real lo, Real hi);
    void pushNode(const Node& n);
    void pushPending(std::uint32_t entry);
    std::uint32_t popPending();
    void open();  ///< opens the nearest queued node
    /// Descends from @p nd (popped) as open() does; kParallel: the group's ray is parallel to
    /// some slab.
    template <bool kParallel>
    void descend(Node nd);
    Real pendingEntry() const;

    /// A kernel as sum c[i] u^i, i < n (Kernel::polynomialCoefficients).
    struct KernelPolynomial {
        int n = 0;
        Real c[17] = {};
    };

    Program m_program;
    std::vector<KernelPolynomial> m_kernelPolys;  ///< every group's kernels, group by group
    std::vector<std::uint32_t> m_kernelBase;      ///< each group's first in m_kernelPolys
    Real m_tMin = 0, m_tMax = 0;
    std::vector<GroupRay> m_rays;         ///< the ray in each group's frame
    std::vector<Entry> m_entries;         ///< every piece found so far
    std::vector<std::uint32_t> m_pending; ///< min-heap on te of entries not entered yet
    std::vector<Node> m_nodes;            ///< min-heap on tNear of unopened nodes
    std::vector<std::uint32_t> m_active;  ///< entries whose support holds the current t
    std::size_t m_opened = 0;
    Real m_t = 0;                         ///< start of the next span
    // Scratch for polygons, reused across rays (sized by the largest polygon met)
    std::vector<Real> m_cuts;                  ///< breakpoints along the ray
    std::vector<Vec3> m_edgeOut;               ///< a convex polygon's outward edge normals
    std::vector<Real> m_edgeCuts;              ///< breakpoints of the edges' features
    std::vector<Vec2> m_polyPlane;             ///< vertices in the polygon's plane frame
    std::vector<PolygonEdge> m_polyEdges;      ///< edges that can reach the support
    std::vector<EdgeQuadratic> m_quadratics;   ///< their features on one interval
    std::vector<Piece> m_pieces;               ///< pieces of one polygon
    std::int64_t m_lastKey = -2;               ///< feature of m_pieces.back()
};

}  // namespace blobtree
