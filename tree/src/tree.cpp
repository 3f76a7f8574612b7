#include <blobtree/tree/tree.h>

#include "program_data.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <unordered_map>

namespace blobtree {

namespace detail {

std::string formatReal17(Real v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
}

}  // namespace detail

namespace {

using detail::formatReal17;
std::string fmt(Real v) { return formatReal17(v); }

void validateCommon(Real radius, Real strength, const KernelSpec& kernel) {
    if (!std::isfinite(radius)) throw InvalidArgument("radius", "must be finite");
    if (!(radius > 0)) throw InvalidArgument("radius", "must be > 0, got " + fmt(radius));
    if (!std::isfinite(strength)) throw InvalidArgument("strength", "must be finite");
    if (strength == 0) throw InvalidArgument("strength", "must be non-zero");
    validateKernel(kernel);
}

Tree makeNode(NodeType type, decltype(Node::data) data, std::vector<Tree> children) {
    auto n = std::make_shared<Node>();
    n->type = type;
    n->data = std::move(data);
    n->children = std::move(children);
    return Tree(std::move(n));
}

Tree makePrimitive(Primitive p) { return makeNode(NodeType::Primitive, std::move(p), {}); }

}  // namespace

// ---------------------------------------------------------------------------------------------
// Node and Tree

Node::~Node() {
    // Move the children of nodes that die with this one onto an explicit stack, so that
    // destroying a deep chain does not recurse.
    if (children.empty()) return;
    std::vector<std::shared_ptr<const Node>> stack;
    for (Tree& c : children) stack.push_back(c.ptr());
    children.clear();
    while (!stack.empty()) {
        std::shared_ptr<const Node> n = std::move(stack.back());
        stack.pop_back();
        if (n.use_count() == 1) {
            // We hold the last reference: take its children before it is destroyed.
            Node& owned = const_cast<Node&>(*n);
            for (Tree& c : owned.children) stack.push_back(c.ptr());
            owned.children.clear();
        }
    }
}

const char* nodeTypeName(NodeType t) {
    switch (t) {
        case NodeType::Primitive: return "primitive";
        case NodeType::Implicit: return "implicit";
        case NodeType::Particles: return "particles";
        case NodeType::Sum: return "sum";
        case NodeType::Max: return "max";
        case NodeType::Min: return "min";
        case NodeType::Difference: return "difference";
        case NodeType::Transform: return "transform";
    }
    return "?";
}

std::string kindName(const Node& n) {
    if (n.type == NodeType::Primitive) return skeletonName(n.primitive().skeletonType());
    if (n.type == NodeType::Implicit) return shapeName(n.shape().type);
    return nodeTypeName(n.type);
}

Tree Tree::transformed(const Affine& m) const { return transform(*this, m); }
Tree Tree::translated(const Vec3& t) const { return transform(*this, Affine::translation(t)); }
Tree Tree::rotated(const Vec3& axis, Real degrees) const {
    if (!allFinite(axis) || axis.norm() == 0) throw InvalidArgument("axis", "must be non-zero");
    return transform(*this, Affine::rotation(axis, degrees));
}
Tree Tree::scaled(Real s) const { return transform(*this, Affine::scaling(Vec3::Constant(s))); }
Tree Tree::scaled(const Vec3& s) const { return transform(*this, Affine::scaling(s)); }
Tree Tree::named(const std::string& name) const {
    auto n = std::make_shared<Node>();
    n->type = m_node->type;
    n->data = m_node->data;
    n->children = m_node->children;
    n->name = name;
    return Tree(std::move(n));
}

// ---------------------------------------------------------------------------------------------
// Validation

void validateKernel(const KernelSpec& k) {
    switch (k.type) {
        case KernelType::Poly:
            if (k.exponent < 1 || k.exponent > 16)
                throw InvalidArgument("exponent", "must be an integer in [1, 16], got " +
                                                      std::to_string(k.exponent));
            break;
        case KernelType::Blinn:
            if (!std::isfinite(k.blobbiness) || !(k.blobbiness > 0))
                throw InvalidArgument("blobbiness", "must be finite and > 0, got " +
                                                        fmt(k.blobbiness));
            break;
        default: break;
    }
}

void validateAffine(const Affine& m, const std::string& field) {
    if (!allFinite(m.A) || !allFinite(m.b)) throw InvalidArgument(field, "must be finite");
    Real n = m.A.cwiseAbs().maxCoeff();
    Real det = m.A.determinant();
    if (!(n > 0) || !(std::fabs(det) > 1e-12 * n * n * n))
        throw InvalidArgument(field, "is singular (determinant " + fmt(det) + ")");
}

void validateShape(const ImplicitShape& s) { s.validate(); }

// ---------------------------------------------------------------------------------------------
// Builders

Tree primitive(const Primitive& p) {
    validateCommon(p.radius, p.strength, p.kernel);
    Primitive q = p;
    std::visit(
        [](auto& s) {
            s.validate();
            s.prepare();
        },
        q.skeleton);
    return makePrimitive(std::move(q));
}

Tree point(const Vec3& center, Real radius, Real strength, const KernelSpec& kernel) {
    return primitive(Primitive{PointSkeleton{center}, radius, strength, kernel});
}
Tree segment(const Vec3& a, const Vec3& b, Real radius, Real strength, const KernelSpec& kernel) {
    return primitive(Primitive{SegmentSkeleton{a, b}, radius, strength, kernel});
}
Tree triangle(const Vec3& a, const Vec3& b, const Vec3& c, Real radius, Real strength,
              const KernelSpec& kernel) {
    return primitive(Primitive{TriangleSkeleton{a, b, c}, radius, strength, kernel});
}
Tree polygon(std::vector<Vec3> vertices, Real radius, Real strength, const KernelSpec& kernel) {
    PolygonSkeleton s;
    s.vertices = std::move(vertices);
    return primitive(Primitive{std::move(s), radius, strength, kernel});
}
Tree circle(const Vec3& center, const Vec3& normal, Real circleRadius, Real radius,
            Real strength, const KernelSpec& kernel) {
    CircleSkeleton c;
    c.center = center;
    c.normal = normal;
    c.radius = circleRadius;
    return primitive(Primitive{c, radius, strength, kernel});
}
Tree box(const Vec3& lo, const Vec3& hi, Real radius, Real strength, const KernelSpec& kernel) {
    return primitive(Primitive{BoxSkeleton{lo, hi}, radius, strength, kernel});
}

Tree implicit(const ImplicitShape& shape) {
    validateShape(shape);
    return makeNode(NodeType::Implicit, shape, {});
}

namespace {
Tree nary(NodeType type, std::vector<Tree> children) {
    if (children.empty())
        throw InvalidArgument("children", std::string(nodeTypeName(type)) +
                                              " needs at least one child");
    for (std::size_t i = 0; i < children.size(); ++i)
        if (!children[i].valid())
            throw InvalidArgument("children[" + std::to_string(i) + "]", "is an empty tree");
    return makeNode(type, std::monostate{}, std::move(children));
}
}  // namespace

Tree sum(std::vector<Tree> children) { return nary(NodeType::Sum, std::move(children)); }
Tree max(std::vector<Tree> children) { return nary(NodeType::Max, std::move(children)); }
Tree min(std::vector<Tree> children) { return nary(NodeType::Min, std::move(children)); }
Tree difference(const Tree& a, const Tree& b) {
    return nary(NodeType::Difference, {a, b});
}
Tree transform(const Tree& child, const Affine& worldFromChild) {
    if (!child.valid()) throw InvalidArgument("child", "is an empty tree");
    validateAffine(worldFromChild, "matrix");
    TransformData t{worldFromChild, worldFromChild.inverse()};
    return makeNode(NodeType::Transform, t, {child});
}

// ---------------------------------------------------------------------------------------------
// Structure queries (iterative)

namespace {

/// Unique nodes in post-order (children before parents), without recursion.
std::vector<const Node*> postOrder(const Tree& tree) {
    std::vector<const Node*> order;
    std::unordered_map<const Node*, char> state;  // 1: on stack, 2: done
    std::vector<std::pair<const Node*, std::size_t>> stack;
    stack.emplace_back(tree.id(), 0);
    state[tree.id()] = 1;
    while (!stack.empty()) {
        auto& [n, next] = stack.back();
        if (next < n->children.size()) {
            const Node* c = n->children[next++].id();
            if (!state.count(c)) {
                state[c] = 1;
                stack.emplace_back(c, 0);
            }
        } else {
            state[n] = 2;
            order.push_back(n);
            stack.pop_back();
        }
    }
    return order;
}

AABB primitiveSupport(const Primitive& p, Real threshold) {
    Kernel k = Kernel::resolve(p.kernel, p.strength, threshold);
    if (k.aCut <= 0) return AABB();
    AABB b = std::visit([](const auto& s) { return s.bounds(); }, p.skeleton);
    return b.inflated(nextUp(p.radius * k.aCut * (1 + gamma(2))));
}

/// Box outside which a particle set's field is 0: the centres inflated by the largest support.
AABB particleSupport(const ParticleSet& ps, Real threshold) {
    if (ps.size() == 0) return AABB();
    Kernel k =
        Kernel::resolve(ps.input.kernel, ps.uniformStrength() ? ps.input.strength : 1, threshold);
    if (k.aCut <= 0) return AABB();
    return ps.centres.inflated(nextUp(ps.maxRadius * k.aCut * (1 + gamma(2))));
}

}  // namespace

TreeInfo describe(const Tree& tree) {
    TreeInfo info;
    std::vector<const Node*> order = postOrder(tree);
    std::unordered_map<const Node*, std::uint64_t> mult, depth, parents;
    for (const Node* n : order) {
        std::uint64_t d = 0;
        for (const Tree& c : n->children) {
            d = std::max(d, depth[c.id()]);
            ++parents[c.id()];
        }
        depth[n] = d + 1;
    }
    // Multiplicity (number of root-to-node paths), parents before children, saturating.
    const std::uint64_t kMax = std::numeric_limits<std::uint64_t>::max();
    mult[tree.id()] = 1;
    std::vector<std::pair<std::string, std::uint64_t>> counts;
    std::unordered_map<std::string, std::size_t> index;
    for (auto it = order.rbegin(); it != order.rend(); ++it) {
        const Node* n = *it;
        std::uint64_t m = mult[n];
        for (const Tree& c : n->children) {
            std::uint64_t& mc = mult[c.id()];
            mc = (kMax - mc < m) ? kMax : mc + m;
        }
        std::string k = kindName(*n);
        auto f = index.find(k);
        if (f == index.end()) {
            index[k] = counts.size();
            counts.emplace_back(k, m);
        } else {
            std::uint64_t& c = counts[f->second].second;
            c = (kMax - c < m) ? kMax : c + m;
        }
        info.expandedNodes = (kMax - info.expandedNodes < m) ? kMax : info.expandedNodes + m;
        if (n->type == NodeType::Particles) {
            std::uint64_t np = n->particles().size();
            std::uint64_t add = (np != 0 && m > kMax / np) ? kMax : m * np;
            info.particles = (kMax - info.particles < add) ? kMax : info.particles + add;
        }
        if (parents[n] > 1) ++info.sharedNodes;
    }
    std::sort(counts.begin(), counts.end());
    info.counts = std::move(counts);
    info.uniqueNodes = order.size();
    info.depth = depth[tree.id()];
    return info;
}

AABB solidBounds(const Tree& tree, Real level, const FieldParams& params) {
    // Each node is bounded for two levels: `level` (passed through max/min/difference/transform)
    // and 0 (what a sum asks of its children).
    Real tau = params.threshold();
    std::vector<const Node*> order = postOrder(tree);
    struct Two {
        AABB atLevel, atZero;
    };
    std::unordered_map<const Node*, Two> b;
    auto boundAt = [&](const Node* n, Real lv, const Two* kids, std::size_t nk) -> AABB {
        (void)nk;
        switch (n->type) {
            case NodeType::Primitive:
                if (lv < 0) return AABB::entire();
                return n->primitive().strength > 0 ? primitiveSupport(n->primitive(), tau) : AABB();
            case NodeType::Implicit:
                return lv >= params.iso ? n->shape().bounds() : AABB::entire();
            case NodeType::Particles:
                if (lv < 0) return AABB::entire();
                return particleSupport(n->particles(), tau);
            default: break;
        }
        return AABB();
    };
    for (const Node* n : order) {
        Two t;
        if (n->type == NodeType::Primitive || n->type == NodeType::Implicit ||
            n->type == NodeType::Particles) {
            t.atLevel = boundAt(n, level, nullptr, 0);
            t.atZero = boundAt(n, 0, nullptr, 0);
        } else {
            auto pick = [&](const Tree& c, bool zero) -> const AABB& {
                const Two& ct = b.at(c.id());
                return zero ? ct.atZero : ct.atLevel;
            };
            for (int which = 0; which < 2; ++which) {
                bool zero = which == 1;
                Real lv = zero ? 0 : level;
                AABB r;
                switch (n->type) {
                    case NodeType::Sum:
                        if (lv < 0) {
                            r = AABB::entire();
                        } else {
                            for (const Tree& c : n->children) r.extend(b.at(c.id()).atZero);
                        }
                        break;
                    case NodeType::Max:
                        for (const Tree& c : n->children) r.extend(pick(c, zero));
                        break;
                    case NodeType::Min:
                        r = AABB::entire();
                        for (const Tree& c : n->children) r = r.intersection(pick(c, zero));
                        if (r.empty()) r = AABB();
                        break;
                    case NodeType::Difference: r = pick(n->children[0], zero); break;
                    case NodeType::Transform:
                        r = pick(n->children[0], zero).transformed(n->transform().worldFromChild);
                        break;
                    default: break;
                }
                (zero ? t.atZero : t.atLevel) = r;
            }
        }
        b[n] = t;
    }
    return b.at(tree.id()).atLevel;
}

AABB zeroSupport(const Tree& tree, const FieldParams& params) {
    Real tau = params.threshold();
    std::vector<const Node*> order = postOrder(tree);
    std::unordered_map<const Node*, AABB> b;
    for (const Node* n : order) {
        AABB r;
        switch (n->type) {
            case NodeType::Primitive: r = primitiveSupport(n->primitive(), tau); break;
            case NodeType::Particles: r = particleSupport(n->particles(), tau); break;
            case NodeType::Implicit:
            case NodeType::Difference: r = AABB::entire(); break;
            case NodeType::Sum:
            case NodeType::Max:
            case NodeType::Min:
                for (const Tree& c : n->children) r.extend(b.at(c.id()));
                break;
            case NodeType::Transform:
                r = b.at(n->children[0].id()).transformed(n->transform().worldFromChild);
                break;
        }
        b[n] = r;
    }
    return b.at(tree.id());
}

// ---------------------------------------------------------------------------------------------
// Reference evaluation

Real primitiveField(const Primitive& prim, const Vec3& p, Real threshold, Vec3* g) {
    Kernel k = Kernel::resolve(prim.kernel, prim.strength, threshold);
    Vec3 q;
    Real d2 = std::visit([&](const auto& s) { return s.distanceSquared(p, q); }, prim.skeleton);
    Real invR2 = 1 / (prim.radius * prim.radius);
    Real u = d2 * invR2;
    if (!(u < k.aCut * k.aCut)) {
        if (g) g->setZero();
        return 0;
    }
    Real dKdu;
    Real v = k.valueDerivativeSq(u, dKdu);
    // On the skeleton (u = 0) the gradient is 0 (and dK/du may be infinite there).
    if (g) *g = u > 0 ? Vec3((prim.strength * dKdu * 2 * invR2) * (p - q)) : Vec3::Zero();
    return prim.strength * v;
}

ReferenceEvaluator::ReferenceEvaluator(const Tree& tree, const FieldParams& params)
    : m_tree(tree), m_params(params) {}

Real ReferenceEvaluator::value(const Vec3& p) const { return eval(m_tree.node(), p, nullptr); }

Real ReferenceEvaluator::valueAndGradient(const Vec3& p, Vec3& gradient) const {
    return eval(m_tree.node(), p, &gradient);
}

Real ReferenceEvaluator::eval(const Node& n, const Vec3& p, Vec3* g) const {
    switch (n.type) {
        case NodeType::Primitive: return primitiveField(n.primitive(), p, m_params.threshold(), g);
        case NodeType::Particles: {
            // Brute force: every particle as a point primitive, summed in index order
            const ParticleSet& ps = n.particles();
            Real s = 0;
            if (g) g->setZero();
            for (std::size_t j = 0; j < ps.size(); ++j) {
                Primitive prim{PointSkeleton{ps.position(j)}, ps.radiusOf(j), ps.strengthOf(j),
                               ps.input.kernel};
                Vec3 gj;
                s += primitiveField(prim, p, m_params.threshold(), g ? &gj : nullptr);
                if (g) *g += gj;
            }
            return s;
        }
        case NodeType::Implicit: {
            if (!g) return m_params.iso - n.shape().value(p);
            Vec3 gf;
            Real F = n.shape().valueAndGradient(p, gf);
            *g = -gf;
            return m_params.iso - F;
        }
        case NodeType::Sum: {
            Real s = 0;
            if (g) g->setZero();
            for (const Tree& c : n.children) {
                Vec3 gc;
                s += eval(c.node(), p, g ? &gc : nullptr);
                if (g) *g += gc;
            }
            return s;
        }
        case NodeType::Max:
        case NodeType::Min: {
            bool isMax = n.type == NodeType::Max;
            Real best = 0;
            Vec3 gbest = Vec3::Zero();
            for (std::size_t i = 0; i < n.children.size(); ++i) {
                Vec3 gc;
                Real v = eval(n.children[i].node(), p, g ? &gc : nullptr);
                if (i == 0 || (isMax ? v > best : v < best)) {
                    best = v;
                    if (g) gbest = gc;
                }
            }
            if (g) *g = gbest;
            return best;
        }
        case NodeType::Difference: {
            Vec3 ga, gb;
            Real a = eval(n.children[0].node(), p, g ? &ga : nullptr);
            Real b = 2 * m_params.iso - eval(n.children[1].node(), p, g ? &gb : nullptr);
            if (b < a) {
                if (g) *g = -gb;
                return b;
            }
            if (g) *g = ga;
            return a;
        }
        case NodeType::Transform: {
            const TransformData& t = n.transform();
            Vec3 q = t.childFromWorld.apply(p);
            if (!g) return eval(n.children[0].node(), q, nullptr);
            Vec3 gc;
            Real v = eval(n.children[0].node(), q, &gc);
            *g = t.childFromWorld.A.transpose() * gc;
            return v;
        }
    }
    return 0;
}

}  // namespace blobtree
