#pragma once
/// @file tree.h
/// The BlobTree: an immutable expression tree of skeletal primitives, implicit shapes and
/// operators. A Tree is a cheap value handle; subtrees are shared, never copied, so one subtree
/// used under several transforms is an instance (and compiles to one shared sub-program).
///
/// Field convention: the surface is {f = iso}, the solid {f > iso}. A skeletal primitive has the
/// field s K(d(p) / R); an implicit shape the field iso - F(p).

#include <blobtree/fields/error.h>
#include <blobtree/fields/implicit.h>
#include <blobtree/fields/kernels.h>
#include <blobtree/fields/math.h>
#include <blobtree/fields/skeletons.h>
#include <blobtree/tree/particles.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace blobtree {

enum class NodeType : std::uint8_t {
    Primitive,
    Implicit,
    Particles,
    Sum,
    Max,
    Min,
    Difference,
    Transform
};

/// Scene name of an operator or leaf kind ("sum", "max", "min", "difference", "transform";
/// leaves: "primitive", "implicit", "particles").
const char* nodeTypeName(NodeType t);

/// A skeletal primitive: field strength * K(d(p) / radius).
struct Primitive {
    Skeleton skeleton;
    Real radius = 1;    ///< support radius R > 0 (of a compact kernel)
    Real strength = 1;  ///< s, finite and non-zero; negative carves
    KernelSpec kernel;

    SkeletonType skeletonType() const { return static_cast<SkeletonType>(skeleton.index()); }
};

/// A transform node: the child's field seen through worldFromChild, f(p) = f_child(M^-1 p).
struct TransformData {
    Affine worldFromChild;
    Affine childFromWorld;
};

class Tree;

struct Node {
    NodeType type = NodeType::Sum;
    std::variant<std::monostate, Primitive, ImplicitShape, TransformData,
                 std::shared_ptr<const ParticleSet>>
        data;
    std::vector<Tree> children;
    std::string name;  ///< optional label (the definition name of a shared subtree)

    Node() = default;
    Node(const Node&) = delete;
    Node& operator=(const Node&) = delete;
    /// Destroys deep chains iteratively (no recursion on the tree's depth).
    ~Node();

    const Primitive& primitive() const { return std::get<Primitive>(data); }
    const ImplicitShape& shape() const { return std::get<ImplicitShape>(data); }
    const TransformData& transform() const { return std::get<TransformData>(data); }
    const ParticleSet& particles() const {
        return *std::get<std::shared_ptr<const ParticleSet>>(data);
    }
};

/// Immutable value handle to a node. Copying a Tree shares the node.
class Tree {
public:
    Tree() = default;
    explicit Tree(std::shared_ptr<const Node> node) : m_node(std::move(node)) {}

    bool valid() const { return m_node != nullptr; }
    const Node& node() const { return *m_node; }
    NodeType type() const { return m_node->type; }
    const std::vector<Tree>& children() const { return m_node->children; }
    /// Identity of the shared node (equal for copies of the same Tree).
    const Node* id() const { return m_node.get(); }
    const std::shared_ptr<const Node>& ptr() const { return m_node; }

    /// This tree under a transform (world from this tree's space).
    Tree transformed(const Affine& worldFromChild) const;
    Tree translated(const Vec3& t) const;
    /// Rotated by @p degrees about @p axis through the origin.
    Tree rotated(const Vec3& axis, Real degrees) const;
    Tree scaled(Real s) const;
    Tree scaled(const Vec3& s) const;
    /// The same node with a label (a new node sharing the children and data).
    Tree named(const std::string& name) const;

private:
    std::shared_ptr<const Node> m_node;
};

// Skeletal primitives. Each throws InvalidArgument for R <= 0, zero or non-finite strength,
// invalid kernel parameters or a degenerate skeleton.
Tree point(const Vec3& center, Real radius, Real strength = 1,
           const KernelSpec& kernel = KernelSpec::wyvill());
Tree segment(const Vec3& a, const Vec3& b, Real radius, Real strength = 1,
             const KernelSpec& kernel = KernelSpec::wyvill());
Tree triangle(const Vec3& a, const Vec3& b, const Vec3& c, Real radius, Real strength = 1,
              const KernelSpec& kernel = KernelSpec::wyvill());
Tree polygon(std::vector<Vec3> vertices, Real radius, Real strength = 1,
             const KernelSpec& kernel = KernelSpec::wyvill());
Tree circle(const Vec3& center, const Vec3& normal, Real circleRadius, Real radius,
            Real strength = 1, const KernelSpec& kernel = KernelSpec::wyvill());
Tree box(const Vec3& lo, const Vec3& hi, Real radius, Real strength = 1,
         const KernelSpec& kernel = KernelSpec::wyvill());
/// Any primitive from its parts (validated).
Tree primitive(const Primitive& p);

/// An implicit shape leaf (field iso - F). Throws InvalidArgument for invalid parameters.
Tree implicit(const ImplicitShape& shape);

/// A particle set leaf (particles.h) over the shared arrays of @p input. Throws
/// InvalidArgument naming the array and index of the first bad entry ("positions[12]",
/// "radius[3]", "strength[7]": not finite, a radius <= 0, a strength of 0), for arrays of the
/// wrong size, an invalid kernel, and for blinn and inverse_square sets with per-particle
/// strengths or weights (their cut-off depends on the strength: give such sets one strength).
/// SPH weights need a compact kernel. The weights are computed here, in parallel.
Tree particles(ParticleInput input);
/// The same over copies of @p positions, every particle with support radius @p radius and
/// strength @p strength.
Tree particles(std::vector<Vec3> positions, Real radius, Real strength = 1,
               const KernelSpec& kernel = KernelSpec::wyvill(),
               ParticleWeights weights = ParticleWeights::None);

// Operators. sum/max/min need at least one child; difference is min(f_a, 2 iso - f_b).
Tree sum(std::vector<Tree> children);
Tree max(std::vector<Tree> children);
Tree min(std::vector<Tree> children);
Tree difference(const Tree& a, const Tree& b);
/// f(p) = f_child(worldFromChild^-1 p). Throws InvalidArgument if singular or non-finite.
Tree transform(const Tree& child, const Affine& worldFromChild);

inline Tree operator+(const Tree& a, const Tree& b) { return sum({a, b}); }
inline Tree operator|(const Tree& a, const Tree& b) { return max({a, b}); }
inline Tree operator&(const Tree& a, const Tree& b) { return min({a, b}); }
inline Tree operator-(const Tree& a, const Tree& b) { return difference(a, b); }

/// Validation rules shared with the scene loader.
void validateKernel(const KernelSpec& k);                 ///< throws InvalidArgument
void validateShape(const ImplicitShape& s);               ///< throws InvalidArgument
void validateAffine(const Affine& m, const std::string& field);  ///< throws InvalidArgument

/// Scene-level field parameters.
struct FieldParams {
    Real iso = 0.5;      ///< the surface is {f = iso}
    Real cutoff = 1e-6;  ///< non-compact kernels are cut where |s| K < cutoff * |iso|
    /// The absolute cut threshold tau = cutoff * |iso| (cutoff itself if iso = 0).
    Real threshold() const { return cutoff * (iso != 0 ? std::fabs(iso) : Real(1)); }
};

/// Counts and extents of a tree, computed without recursion.
struct TreeInfo {
    /// Per kind ("point", ..., "sphere", ..., "sum", "max", "min", "difference", "transform"):
    /// the number of occurrences in the expanded tree (an instanced subtree counts once per use).
    std::vector<std::pair<std::string, std::uint64_t>> counts;
    std::uint64_t uniqueNodes = 0;    ///< distinct nodes (shared subtrees counted once)
    std::uint64_t expandedNodes = 0;  ///< nodes of the fully expanded tree
    std::uint64_t sharedNodes = 0;    ///< distinct nodes with more than one parent
    std::uint64_t depth = 0;          ///< longest root-to-leaf path (a single leaf has depth 1)
    std::uint64_t particles = 0;      ///< particles in the expanded tree's particle sets
};
TreeInfo describe(const Tree& tree);

/// Name of a node's kind for TreeInfo::counts and the scene format ("point", "sphere", "sum"...).
std::string kindName(const Node& n);

/// Box outside which f <= level (AABB::entire() when no finite box is known): the bounds of the
/// solid {f > iso} for level = iso. For level >= 0 a primitive's support bounds it.
AABB solidBounds(const Tree& tree, Real level, const FieldParams& params);

/// Box outside which f == 0 exactly (the union of the primitives' supports, transformed), or
/// AABB::entire() if the tree has an implicit leaf or a difference (whose fields are not 0
/// far away).
AABB zeroSupport(const Tree& tree, const FieldParams& params);

/// Plain recursive evaluation of the tree, node by node: the reference for tests and the
/// baseline of the benchmarks. Recursion depth is the tree's depth: not for deep chains.
class ReferenceEvaluator {
public:
    ReferenceEvaluator(const Tree& tree, const FieldParams& params = {});
    Real value(const Vec3& p) const;
    Real valueAndGradient(const Vec3& p, Vec3& gradient) const;

private:
    Real eval(const Node& n, const Vec3& p, Vec3* g) const;
    Tree m_tree;
    FieldParams m_params;
};

/// Field of one primitive at @p p, with gradient if @p g is not null (cut kernels resolved
/// with @p threshold).
Real primitiveField(const Primitive& prim, const Vec3& p, Real threshold, Vec3* g);

}  // namespace blobtree
