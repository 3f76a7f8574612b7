#pragma once
/// @file csg_scene.h
/// Exact ray tracing of CSG over analytic implicit shapes (Roth 1982), as ray tracers trace
/// solids: each implicit leaf's exact ray test gives the intervals of the ray inside it
/// (shape_intervals.h); union (max), intersection (min) and difference merge the lists; the
/// first interval end after tMin is the hit, and its normal is the exact gradient of the leaf
/// the end comes from (negated for a subtrahend), mapped to world space by the inverse
/// transpose of the leaf's transforms.
///
/// What it covers: the top of a tree made of implicit leaves under max, min, difference and
/// transform nodes, with shared subtrees (refs) traced once per use through their transforms
/// (instancing: the ray goes into the subtree's space, t is unchanged). Where such a top
/// meets a subtree of another kind (skeletal primitives, a sum), that subtree is a blob leaf:
/// compiled on its own and traced by BlobIntersector (its exact polynomial path where it
/// applies, the generic bracketing otherwise), its crossings turned into intervals. So a mixed
/// tree's hit is exact wherever each side is.
///
/// Culling: every node has a box holding its solid (a leaf's bounds, the union or
/// intersection of its children's, a difference's first child's, a transform's child's box
/// mapped out), widened by a relative 1e-7 so that no crossing lies on it. A ray that misses
/// a node's box skips the node; a ray that crosses it is clipped to it, so an unbounded leaf
/// (cylinder, paraboloid, quadric) is solved only within the box of the CSG it is in. The
/// children of a union sit in a bounding volume hierarchy: a ray tests only the copies whose
/// boxes it crosses. Interval ends that come from clipping (not from a surface) are marked and
/// never reported.
///
/// A CsgScene is immutable: build it once and share it across threads; a CsgTracer holds
/// one thread's scratch.

#include <blobtree/fields/bvh.h>
#include <blobtree/raymarch/ray.h>
#include <blobtree/raymarch/slab.h>
#include <blobtree/tree/program.h>

#include <cstdint>
#include <memory>
#include <vector>

namespace blobtree {

struct IntersectOptions;
struct BlobHit;
class BlobIntersector;
namespace detail {
struct CsgScratch;
}

/// The CSG plan of a program's tree: a DAG of nodes (a shared subtree is one node).
class CsgScene {
  public:
    /// The plan of @p program, or null if its tree is not traced this way (Program::tree()
    /// is invalid: the root is not an implicit shape, or a max, min, difference or transform
    /// over one), or its CSG nesting is deeper than kMaxDepth, or a blob subtree in it is
    /// refused by compile() with the default CompileOptions (the other paths take it then).
    static std::shared_ptr<const CsgScene> build(const Program& program);

    /// Deepest nesting of CSG and transform nodes traced this way (after chains of the same
    /// operator are flattened and chains of transforms composed).
    static constexpr int kMaxDepth = 256;

    enum class Kind : std::uint8_t { Shape, Blob, Union, Intersection, Difference, Transform };

    struct Node {
        Kind kind = Kind::Shape;
        bool bounded = false;  ///< box is finite (else the node is not culled)
        bool empty = false;    ///< the node's solid is known to be empty
        /// The ray is tested against box before the node is traced (bounded nodes, except
        /// spheres, cubes and tori, whose own tests reject as early, and transforms, whose
        /// child's box is tighter).
        bool cull = false;
        AABB box;              ///< holds the solid, widened; in the node's input coordinates
        std::uint32_t first = 0, count = 0;  ///< children: childList[first, first + count)
        /// Shape: index into shapes; Blob: into blobs; Transform: into transforms; Union:
        /// into bvhs, or kNoBvh.
        std::uint32_t payload = 0;
    };
    struct Transform {
        Affine localFromParent;
        Mat3 normalMap;    ///< localFromParent.A^T: maps a local gradient out
        Real worldNorm;    ///< Frobenius norm of the parent-from-local matrix (>= its 2-norm)
    };
    /// The children of a union in a BVH: the bounded ones over their boxes (item i is child
    /// node children[i]); the unbounded ones apart, always visited.
    struct UnionBvh {
        Bvh tree;
        std::vector<std::uint32_t> children;
        std::vector<std::uint32_t> unbounded;
    };
    static constexpr std::uint32_t kNoBvh = 0xffffffffu;

    const Program& program() const { return m_program; }
    std::uint32_t root() const { return m_root; }
    const std::vector<Node>& nodes() const { return m_nodes; }
    const std::vector<std::uint32_t>& childList() const { return m_children; }
    const std::vector<ImplicitShape>& shapes() const { return m_shapes; }
    const std::vector<Program>& blobs() const { return m_blobs; }
    const std::vector<Transform>& transforms() const { return m_transforms; }
    const std::vector<UnionBvh>& bvhs() const { return m_bvhs; }

    explicit CsgScene(const Program& program) : m_program(program) {}

  private:
    friend class CsgBuilder;
    Program m_program;
    std::uint32_t m_root = 0;
    std::vector<Node> m_nodes;
    std::vector<std::uint32_t> m_children;
    std::vector<ImplicitShape> m_shapes;
    std::vector<Program> m_blobs;
    std::vector<Transform> m_transforms;
    std::vector<UnionBvh> m_bvhs;
};

/// Traces rays through a CsgScene; holds one thread's scratch (and one BlobIntersector per
/// blob leaf). Not thread-safe itself.
class CsgTracer {
  public:
    /// @p clip: the box every traced ray is clipped to by the caller (intersectAABB of the
    /// ray's [tMin, tMax] with it gives [lo, hi]), or null if rays are not clipped.
    CsgTracer(std::shared_ptr<const CsgScene> scene, const IntersectOptions& options,
              const AABB* clip = nullptr);
    ~CsgTracer();

    /// The same values as BlobIntersector's modes.
    enum class Query { Closest, Any, All };
    /// The ray's crossings with tMin < t < tMax, the intervals computed on [lo, hi] (the ray's
    /// part inside the scene's bounds, within [tMin, tMax]). Closest and Any fill @p hit (Any
    /// without its normal); All appends every crossing, front to back, to @p all.
    /// @p slab is the ray's slab data (the caller's clip test made it).
    bool trace(const Ray& ray, const RaySlabData& slab, Real lo, Real hi, Real tMin, Real tMax,
               Query query, std::vector<BlobHit>* all, BlobHit* hit);

    /// Exact ray tests of implicit leaves performed so far.
    std::size_t shapeTests() const { return m_shapeTests; }
    /// Field evaluations of the blob leaves' intersectors so far.
    std::size_t blobEvaluations() const;
    void resetStats();

  private:
    std::shared_ptr<const CsgScene> m_scene;
    std::unique_ptr<detail::CsgScratch> m_s;
    std::vector<std::unique_ptr<BlobIntersector>> m_blobs;
    std::vector<Evaluator> m_blobEval;
    Real m_scale = 1, m_tolerance = 1e-12;
    std::size_t m_shapeTests = 0;
    /// The root's box holds the box the caller clipped [lo, hi] to: testing it would give
    /// [lo, hi] unchanged, so it is skipped.
    bool m_rootClipped = false;
    /// The shape node of a plan that is one shape, at the root or under the root's transform
    /// (traced without the walk); 0x7fffffff otherwise.
    std::uint32_t m_leaf = 0x7fffffffu;
    /// That shape has a first-hit search (shapeHasFirstEnd) for Closest and Any queries.
    bool m_leafFirstEnd = false;
};

}  // namespace blobtree
