#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/raymarch/csg_scene.h>
#include <blobtree/raymarch/shape_intervals.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace blobtree {

// ---------------------------------------------------------------------------------------------
// Building the plan

namespace {

/// Thrown inside the builder when the CSG nesting exceeds CsgScene::kMaxDepth.
struct TooDeep {};

bool isCsgOperator(NodeType t) {
    return t == NodeType::Max || t == NodeType::Min || t == NodeType::Difference ||
           t == NodeType::Transform;
}

}  // namespace

class CsgBuilder {
  public:
    explicit CsgBuilder(CsgScene& s) : m_s(s) {}

    std::uint32_t build(const Tree& t, int depth) {
        if (depth > CsgScene::kMaxDepth) throw TooDeep{};
        auto found = m_memo.find(t.id());
        if (found != m_memo.end()) return found->second;
        std::uint32_t index = 0;
        const Node& n = t.node();
        if (n.type == NodeType::Implicit) {
            index = shapeNode(n.shape());
        } else if (!isCsgOperator(n.type) || !hasImplicit(t)) {
            index = blobNode(t);
        } else if (n.type == NodeType::Transform) {
            // Compose a chain of transforms into one
            Affine worldFromChild = n.transform().worldFromChild;
            Tree child = n.children[0];
            while (child.type() == NodeType::Transform) {
                worldFromChild = worldFromChild * child.node().transform().worldFromChild;
                child = child.children()[0];
            }
            std::uint32_t c = build(child, depth + 1);
            index = transformNode(worldFromChild, c);
        } else {
            CsgScene::Kind kind = n.type == NodeType::Max   ? CsgScene::Kind::Union
                                  : n.type == NodeType::Min ? CsgScene::Kind::Intersection
                                                            : CsgScene::Kind::Difference;
            std::vector<std::uint32_t> kids;
            flatten(t, n.type, depth, kids, true);
            index = operatorNode(kind, kids);
        }
        m_memo.emplace(t.id(), index);
        return index;
    }

  private:
    /// True if the tree has an implicit leaf reachable through max, min, difference and
    /// transform nodes only (the part this path traces).
    bool hasImplicit(const Tree& t) {
        auto found = m_hasImplicit.find(t.id());
        if (found != m_hasImplicit.end()) return found->second;
        bool result = false;
        if (t.type() == NodeType::Implicit) {
            result = true;
        } else if (isCsgOperator(t.type())) {
            // Iterative over the CSG part (it may be a deep chain)
            std::vector<const Node*> stack{&t.node()};
            std::unordered_map<const Node*, bool> seen;
            while (!stack.empty() && !result) {
                const Node* n = stack.back();
                stack.pop_back();
                if (!seen.emplace(n, true).second) continue;
                for (const Tree& c : n->children) {
                    if (c.type() == NodeType::Implicit) {
                        result = true;
                        break;
                    }
                    if (isCsgOperator(c.type())) stack.push_back(&c.node());
                }
            }
        }
        m_hasImplicit.emplace(t.id(), result);
        return result;
    }

    /// Children of an n-ary max or min, or the operands of a difference, with nested nodes of
    /// the same operator merged in: max(max(a, b), c) = max(a, b, c), and a left-nested
    /// difference (a - b) - c = a - (b, c).
    void flatten(const Tree& t, NodeType op, int depth, std::vector<std::uint32_t>& kids,
                 bool top) {
        if (depth > CsgScene::kMaxDepth) throw TooDeep{};
        const std::vector<Tree>& children = t.children();
        for (std::size_t i = 0; i < children.size(); ++i) {
            const Tree& c = children[i];
            bool merge = c.type() == op && hasImplicit(c) &&
                         (op != NodeType::Difference || (i == 0 && top));
            if (merge)
                flatten(c, op, depth + 1, kids, op == NodeType::Difference);
            else
                kids.push_back(build(c, depth + 1));
        }
    }

    std::uint32_t add(const CsgScene::Node& node) {
        m_s.m_nodes.push_back(node);
        return std::uint32_t(m_s.m_nodes.size() - 1);
    }

    static void setBox(CsgScene::Node& node, const AABB& box) {
        node.empty = box.empty();
        node.bounded = box.isFinite();
        node.box = node.bounded ? widenedClip(box) : (node.empty ? AABB() : AABB::entire());
        node.cull = node.bounded;
    }

    std::uint32_t shapeNode(const ImplicitShape& shape) {
        CsgScene::Node node;
        node.kind = CsgScene::Kind::Shape;
        node.payload = std::uint32_t(m_s.m_shapes.size());
        m_s.m_shapes.push_back(shape);
        setBox(node, shape.bounds());
        // Their own tests reject as early: a sphere's and a cube's are as cheap as the box's,
        // a torus's tests its bounding sphere, its slab |z| <= r and its hole first
        if (shape.type == ShapeType::Sphere || shape.type == ShapeType::Cube ||
            shape.type == ShapeType::Torus)
            node.cull = false;
        return add(node);
    }

    std::uint32_t blobNode(const Tree& t) {
        CsgScene::Node node;
        node.kind = CsgScene::Kind::Blob;
        node.payload = std::uint32_t(m_s.m_blobs.size());
        m_s.m_blobs.push_back(compile(t, m_s.m_program.params()));
        const Program& p = m_s.m_blobs.back();
        setBox(node, p.bounds());
        return add(node);
    }

    std::uint32_t transformNode(const Affine& worldFromChild, std::uint32_t child) {
        CsgScene::Node node;
        node.kind = CsgScene::Kind::Transform;
        node.payload = std::uint32_t(m_s.m_transforms.size());
        CsgScene::Transform tr;
        tr.localFromParent = worldFromChild.inverse();
        tr.normalMap = tr.localFromParent.A.transpose();
        tr.worldNorm = worldFromChild.A.norm();
        m_s.m_transforms.push_back(tr);
        const CsgScene::Node& c = m_s.m_nodes[child];
        AABB box = c.empty ? AABB() : c.bounded ? c.box.transformed(worldFromChild) : AABB::entire();
        setBox(node, box);
        node.cull = false;
        node.first = std::uint32_t(m_s.m_children.size());
        node.count = 1;
        m_s.m_children.push_back(child);
        return add(node);
    }

    std::uint32_t operatorNode(CsgScene::Kind kind, const std::vector<std::uint32_t>& kids) {
        CsgScene::Node node;
        node.kind = kind;
        node.payload = CsgScene::kNoBvh;
        AABB box;
        if (kind == CsgScene::Kind::Union) {
            bool unbounded = false;
            for (std::uint32_t k : kids) {
                const CsgScene::Node& c = m_s.m_nodes[k];
                if (c.empty) continue;
                if (!c.bounded) unbounded = true;
                else box.extend(c.box);
            }
            if (unbounded) box = AABB::entire();
        } else if (kind == CsgScene::Kind::Intersection) {
            box = AABB::entire();
            for (std::uint32_t k : kids) {
                const CsgScene::Node& c = m_s.m_nodes[k];
                box = c.empty ? AABB() : box.intersection(c.box);
            }
        } else {
            const CsgScene::Node& a = m_s.m_nodes[kids[0]];
            box = a.empty ? AABB() : a.box;
        }
        setBox(node, box);
        node.first = std::uint32_t(m_s.m_children.size());
        node.count = std::uint32_t(kids.size());
        m_s.m_children.insert(m_s.m_children.end(), kids.begin(), kids.end());
        if (kind == CsgScene::Kind::Union && kids.size() >= 4) node.payload = unionBvh(kids);
        return add(node);
    }

    /// A BVH over the bounded children (two per leaf); the unbounded ones apart.
    std::uint32_t unionBvh(const std::vector<std::uint32_t>& kids) {
        CsgScene::UnionBvh bvh;
        std::vector<AABB> boxes;
        for (std::uint32_t k : kids) {
            const CsgScene::Node& c = m_s.m_nodes[k];
            if (c.empty) continue;
            if (c.bounded) {
                bvh.children.push_back(k);
                boxes.push_back(c.box);
            } else {
                bvh.unbounded.push_back(k);
            }
        }
        bvh.tree.build(boxes, 2);
        m_s.m_bvhs.push_back(std::move(bvh));
        return std::uint32_t(m_s.m_bvhs.size() - 1);
    }

    CsgScene& m_s;
    std::unordered_map<const Node*, std::uint32_t> m_memo;
    std::unordered_map<const Node*, bool> m_hasImplicit;
};

std::shared_ptr<const CsgScene> CsgScene::build(const Program& program) {
    if (!program.valid() || !program.tree().valid()) return nullptr;
    auto scene = std::make_shared<CsgScene>(program);
    CsgBuilder builder(*scene);
    try {
        scene->m_root = builder.build(program.tree(), 0);
        // The root a blob leaf: no implicit shape is reachable through max, min, difference
        // and transform nodes (they lie under sums, e.g. max(sum(sphere, point), point)).
        // The program's own paths trace it; a plan would trace it as a blob leaf, the same
        // program again, whose intersector would build this plan again without end.
        if (scene->m_nodes[scene->m_root].kind == Kind::Blob) return nullptr;
    } catch (const TooDeep&) {
        return nullptr;
    } catch (const InvalidArgument&) {
        // A blob subtree the default compile options refuse (too large) though the program
        // was compiled with larger limits: the program's own paths trace it
        return nullptr;
    }
    return scene;
}

// ---------------------------------------------------------------------------------------------
// Tracing

namespace {

/// Which surface an interval end lies on: an index into the ray's surface references, with
/// kFlip set where the end is a subtrahend's surface seen from the other side, or kNone for
/// an end made by clipping the ray (no surface).
constexpr std::uint32_t kFlip = 0x80000000u;
constexpr std::uint32_t kNone = 0x7fffffffu;
/// The parent of the world frame.
constexpr std::uint32_t kWorldFrame = 0xffffffffu;

inline std::uint32_t flipped(std::uint32_t tag) { return tag == kNone ? kNone : tag ^ kFlip; }

struct TaggedInterval {
    Real t0, t1;
    std::uint32_t s0, s1;
};
/// A list's storage is kept between rays (see CsgScratch::lists).
using TaggedList = std::vector<TaggedInterval>;

/// The earlier of two starts (or the later of two ends) when they are equal: prefer the one
/// on a surface.
inline std::uint32_t tieTag(std::uint32_t a, std::uint32_t b) { return a != kNone ? a : b; }

/// a union b into out (all sorted and disjoint; touching intervals merge).
void unionOf(const TaggedList& a, const TaggedList& b, TaggedList& out) {
    out.clear();
    std::size_t i = 0, j = 0;
    while (i < a.size() || j < b.size()) {
        TaggedInterval next;
        if (j >= b.size() || (i < a.size() && a[i].t0 < b[j].t0)) {
            next = a[i++];
        } else if (i >= a.size() || b[j].t0 < a[i].t0) {
            next = b[j++];
        } else {  // equal starts
            next = a[i].t1 >= b[j].t1 ? a[i] : b[j];
            next.s0 = tieTag(a[i].s0, b[j].s0);
            if (a[i].t1 == b[j].t1) next.s1 = tieTag(a[i].s1, b[j].s1);
            ++i;
            ++j;
        }
        if (!out.empty() && next.t0 <= out.back().t1) {
            TaggedInterval& last = out.back();
            if (next.t1 > last.t1) {
                last.t1 = next.t1;
                last.s1 = next.s1;
            } else if (next.t1 == last.t1) {
                last.s1 = tieTag(last.s1, next.s1);
            }
        } else {
            out.push_back(next);
        }
    }
}

/// a intersection b into out; zero-length pieces are dropped.
void intersectionOf(const TaggedList& a, const TaggedList& b, TaggedList& out) {
    out.clear();
    std::size_t i = 0, j = 0;
    while (i < a.size() && j < b.size()) {
        const TaggedInterval& x = a[i];
        const TaggedInterval& y = b[j];
        TaggedInterval r;
        if (x.t0 > y.t0) {
            r.t0 = x.t0;
            r.s0 = x.s0;
        } else if (y.t0 > x.t0) {
            r.t0 = y.t0;
            r.s0 = y.s0;
        } else {
            r.t0 = x.t0;
            r.s0 = tieTag(x.s0, y.s0);
        }
        if (x.t1 < y.t1) {
            r.t1 = x.t1;
            r.s1 = x.s1;
        } else if (y.t1 < x.t1) {
            r.t1 = y.t1;
            r.s1 = y.s1;
        } else {
            r.t1 = x.t1;
            r.s1 = tieTag(x.s1, y.s1);
        }
        if (r.t0 < r.t1) out.push_back(r);
        if (x.t1 < y.t1) ++i;
        else if (y.t1 < x.t1) ++j;
        else {
            ++i;
            ++j;
        }
    }
}

/// a minus b into out: the cut ends are b's surfaces, flipped; zero-length pieces dropped.
void differenceOf(const TaggedList& a, const TaggedList& b, TaggedList& out) {
    out.clear();
    std::size_t j = 0;
    for (const TaggedInterval& x : a) {
        Real cur = x.t0;
        std::uint32_t curTag = x.s0;
        while (j < b.size() && b[j].t1 < cur) ++j;
        std::size_t k = j;
        for (; k < b.size() && b[k].t0 <= x.t1; ++k) {
            const TaggedInterval& y = b[k];
            if (y.t0 > cur) out.push_back(TaggedInterval{cur, y.t0, curTag, flipped(y.s0)});
            if (y.t1 > cur) {
                cur = std::max(cur, y.t1);
                curTag = flipped(y.s1);
            }
            if (y.t1 > x.t1) break;
        }
        if (cur < x.t1) out.push_back(TaggedInterval{cur, x.t1, curTag, x.s1});
    }
}

/// A leaf's interval ends made by clipping its range [lo, hi] (not on a surface): those at or
/// before `lo`, or at or after `hi`. The shape tests map their own parameter back to t, so such
/// an end may be a few ulps off lo or hi; no surface lies that close to them (tMin, tMax
/// excluded; the clip and the node boxes are widened by 1e-7).
struct ClipEnds {
    Real lo, hi;
    ClipEnds(Real rangeLo, Real rangeHi) {
        const Real w = std::isfinite(rangeHi - rangeLo) ? rangeHi - rangeLo : Real(0);
        const Real tol = 64 * kMachineEpsilon * (std::fabs(rangeLo) + w);
        lo = rangeLo + tol;
        hi = std::isfinite(rangeHi) ? rangeHi - tol : rangeHi;
    }
    bool surfaceStart(Real t0) const { return !(t0 <= lo); }
    bool surfaceEnd(Real t1) const { return !(t1 >= hi); }
};

}  // namespace

/// One ray's scratch: its frames (the ray in each transformed space it entered), the surfaces
/// its intervals' ends refer to, the hits of blob leaves, and the interval lists of the walk.
struct detail::CsgScratch {
    struct Frame {
        Ray ray;
        RaySlabData slab;   ///< for box tests, made on the first one (see slabOf)
        bool slabMade = false;
        /// The frame this one was entered from and the transform between them (kNone for the
        /// world frame): the normal map of a hit is composed from them only when asked.
        std::uint32_t parent = kWorldFrame, transform = 0;
    };
    struct Surface {
        std::uint32_t frame;
        std::uint32_t shape;  ///< index into shapes, or kNone for a blob hit
        std::uint32_t blobHit;
    };
    std::vector<Frame> frames;
    std::vector<Surface> surfaces;
    std::vector<BlobHit> blobHits;
    std::vector<BlobHit> hitScratch;
    RayIntervals plain;
    /// The walk's lists, reused from ray to ray: the result in lists[0]; a node at depth d
    /// (the root at 0) merges its children's lists in lists[2d + 1] and lists[2d + 2].
    std::vector<TaggedList> lists;
};

namespace {

/// Nesting depth below node @p ni (0 for a leaf), memoised in @p memo (kNone: not yet known).
std::uint32_t heightOf(const CsgScene& scene, std::uint32_t ni, std::vector<std::uint32_t>& memo) {
    if (memo[ni] != kNone) return memo[ni];
    const CsgScene::Node& n = scene.nodes()[ni];
    std::uint32_t h = 0;
    if (n.kind != CsgScene::Kind::Shape && n.kind != CsgScene::Kind::Blob)
        for (std::uint32_t i = 0; i < n.count; ++i)
            h = std::max(h, 1 + heightOf(scene, scene.childList()[n.first + i], memo));
    return memo[ni] = h;
}

}  // namespace

CsgTracer::CsgTracer(std::shared_ptr<const CsgScene> scene, const IntersectOptions& options,
                     const AABB* clip)
    : m_scene(std::move(scene)), m_s(std::make_unique<detail::CsgScratch>()) {
    m_scale = m_scene->program().scale();
    m_tolerance = options.tolerance;
    for (const Program& p : m_scene->blobs()) {
        m_blobs.push_back(std::make_unique<BlobIntersector>(p, options));
        m_blobEval.emplace_back(p);
    }
    std::vector<std::uint32_t> memo(m_scene->nodes().size(), kNone);
    m_s->lists.resize(2 * std::size_t(heightOf(*m_scene, m_scene->root(), memo)) + 3);
    m_s->frames.resize(1);
    const CsgScene::Node& root = m_scene->nodes()[m_scene->root()];
    // [lo, hi] comes from the slab test of a box inside the root's: every plane of the root's
    // box gives a t no later (near planes) or no earlier (far planes) than the clip's plane,
    // the rounding being monotone, so the root's slab test would return [lo, hi] unchanged
    m_rootClipped = clip && !clip->empty() && root.cull &&
                    (root.box.lo.array() <= clip->lo.array()).all() &&
                    (clip->hi.array() <= root.box.hi.array()).all();
    // A shape at the root, or under a transform at the root
    if (root.kind == CsgScene::Kind::Shape)
        m_leaf = m_scene->root();
    else if (root.kind == CsgScene::Kind::Transform &&
             m_scene->nodes()[m_scene->childList()[root.first]].kind == CsgScene::Kind::Shape)
        m_leaf = m_scene->childList()[root.first];
    m_leafFirstEnd =
        m_leaf != kNone && shapeHasFirstEnd(m_scene->shapes()[m_scene->nodes()[m_leaf].payload]);
}

CsgTracer::~CsgTracer() = default;

std::size_t CsgTracer::blobEvaluations() const {
    std::size_t n = 0;
    for (const auto& b : m_blobs) n += b->stats().evaluations;
    return n;
}

void CsgTracer::resetStats() {
    m_shapeTests = 0;
    for (auto& b : m_blobs) b->resetStats();
}

namespace {

// eval() is inlined into the operators' loops of inner(): a leaf child costs no call of the
// operators' code (2-3% of the render's instructions on the bench scenes)
#if defined(__GNUC__)
#define BLOBTREE_CSG_INLINE __attribute__((always_inline)) inline
#define BLOBTREE_CSG_NOINLINE __attribute__((noinline))
#else
#define BLOBTREE_CSG_INLINE inline
#define BLOBTREE_CSG_NOINLINE
#endif

/// The recursive walk of the plan for one ray (depth bounded by CsgScene::kMaxDepth).
struct CsgWalker {
    const CsgScene& scene;
    detail::CsgScratch& s;
    std::vector<std::unique_ptr<BlobIntersector>>& blobs;
    std::vector<Evaluator>& blobEval;
    std::size_t& shapeTests;

    /// The slab data of a frame's ray (three divisions), made when a box is first tested.
    const RaySlabData& slabOf(std::uint32_t frame) {
        auto& f = s.frames[frame];
        if (!f.slabMade) {
            f.slab = RaySlabData(f.ray);
            f.slabMade = true;
        }
        return f.slab;
    }

    /// Sets @p f to the frame of transform node @p n entered from frame @p parent, whose ray is
    /// @p from: the ray in the child's space.
    void setFrame(detail::CsgScratch::Frame& f, const CsgScene::Node& n, const Ray& from,
                  std::uint32_t parent) {
        const CsgScene::Transform& tr = scene.transforms()[n.payload];
        f.ray = Ray(tr.localFromParent.apply(from.o), tr.localFromParent.applyLinear(from.d));
        f.slabMade = false;
        f.parent = parent;
        f.transform = n.payload;
    }

    /// Enters transform node @p n from @p frame: a new frame.
    std::uint32_t enter(const CsgScene::Node& n, std::uint32_t frame) {
        s.frames.emplace_back();
        setFrame(s.frames.back(), n, s.frames[frame].ray, frame);
        return std::uint32_t(s.frames.size() - 1);
    }

    std::uint32_t surface(std::uint32_t frame, std::uint32_t shape, std::uint32_t blobHit) {
        s.surfaces.push_back({frame, shape, blobHit});
        return std::uint32_t(s.surfaces.size() - 1);
    }

    /// The intervals of node @p ni at @p depth in [lo, hi] of the ray of @p frame, into @p out.
    /// @p inBox: [lo, hi] is already clipped to the node's box.
    BLOBTREE_CSG_INLINE void eval(std::uint32_t ni, std::uint32_t frame, std::uint32_t depth,
                                  Real lo, Real hi, TaggedList& out, bool inBox = false) {
        out.clear();
        const CsgScene::Node& n = scene.nodes()[ni];
        if (n.empty || !(lo <= hi)) return;
        if (n.cull && !inBox) {
            const auto& f = s.frames[frame];
            Real b0 = 0, b1 = 0;
            if (!intersectAABB(f.ray, slabOf(frame), n.box, lo, hi, b0, b1)) return;
            lo = b0;
            hi = b1;
        }
        // Leaves here (this part is inlined into the operators' loops), the rest in inner()
        if (n.kind == CsgScene::Kind::Shape)
            shape(n, frame, lo, hi, out);
        else
            inner(n, frame, depth, lo, hi, out);
    }

    /// An implicit leaf's intervals in [lo, hi] (its box tested), into @p out (empty).
    void shape(const CsgScene::Node& n, std::uint32_t frame, Real lo, Real hi, TaggedList& out) {
        ++shapeTests;
        s.plain.clear();
        shapeIntervals(s.frames[frame].ray, scene.shapes()[n.payload], lo, hi, s.plain);
        if (s.plain.empty()) return;
        std::uint32_t tag = surface(frame, n.payload, 0);
        const ClipEnds clipped(lo, hi);
        for (const RayInterval& iv : s.plain)
            out.push_back(TaggedInterval{iv.t0, iv.t1, clipped.surfaceStart(iv.t0) ? tag : kNone,
                                         clipped.surfaceEnd(iv.t1) ? tag : kNone});
    }

    /// The intervals of node @p n, not a shape, in [lo, hi] (its box tested), into @p out
    /// (empty).
    BLOBTREE_CSG_NOINLINE void inner(const CsgScene::Node& n, std::uint32_t frame,
                                     std::uint32_t depth, Real lo, Real hi, TaggedList& out) {
        const std::uint32_t* kids = scene.childList().data() + n.first;
        switch (n.kind) {
            case CsgScene::Kind::Shape:
                shape(n, frame, lo, hi, out);
                return;
            case CsgScene::Kind::Blob:
                blob(n, frame, lo, hi, out);
                return;
            case CsgScene::Kind::Transform:
                eval(kids[0], enter(n, frame), depth + 1, lo, hi, out);
                return;
            case CsgScene::Kind::Union: {
                TaggedList& part = s.lists[2 * depth + 1];
                TaggedList& merged = s.lists[2 * depth + 2];
                auto addChild = [&](std::uint32_t c) {
                    eval(c, frame, depth + 1, lo, hi, part);
                    if (part.empty()) return;
                    if (out.empty()) {
                        std::swap(out, part);
                        return;
                    }
                    unionOf(out, part, merged);
                    std::swap(out, merged);
                };
                if (n.payload == CsgScene::kNoBvh) {
                    for (std::uint32_t i = 0; i < n.count; ++i) addChild(kids[i]);
                    return;
                }
                const CsgScene::UnionBvh& bvh = scene.bvhs()[n.payload];
                for (std::uint32_t c : bvh.unbounded) addChild(c);
                // Copies: the children push frames, which may move the vector
                const RaySlabData slab = slabOf(frame);
                const Ray ray = s.frames[frame].ray;
                bvhWalk(
                    bvh.tree,
                    [&](const AABB& box) {
                        Real b0 = 0, b1 = 0;
                        return intersectAABB(ray, slab, box, lo, hi, b0, b1);
                    },
                    [&](std::uint32_t item) { addChild(bvh.children[item]); });
                return;
            }
            case CsgScene::Kind::Intersection:
            case CsgScene::Kind::Difference: {
                bool inter = n.kind == CsgScene::Kind::Intersection;
                eval(kids[0], frame, depth + 1, lo, hi, out);
                TaggedList& part = s.lists[2 * depth + 1];
                TaggedList& merged = s.lists[2 * depth + 2];
                for (std::uint32_t i = 1; i < n.count && !out.empty(); ++i) {
                    // On the node's range, not narrowed to the first operand's span: an
                    // operand's end made by clipping must never meet another's surface
                    eval(kids[i], frame, depth + 1, lo, hi, part);
                    if (inter) {
                        intersectionOf(out, part, merged);
                        std::swap(out, merged);
                    } else if (!part.empty()) {
                        differenceOf(out, part, merged);
                        std::swap(out, merged);
                    }
                }
                return;
            }
        }
    }

    /// A blob leaf's intervals from its crossings in (lo, hi) and its field at lo.
    void blob(const CsgScene::Node& n, std::uint32_t frame, Real lo, Real hi, TaggedList& out) {
        const Ray ray = s.frames[frame].ray;
        BlobIntersector& bi = *blobs[n.payload];
        s.hitScratch.clear();
        bi.allHits(ray, lo, hi, s.hitScratch);
        bool inside;
        if (!s.hitScratch.empty()) {
            inside = !s.hitScratch.front().entering;
        } else {
            Real mid = finitePointIn(lo, hi);
            inside = blobEval[n.payload].value(ray.at(mid)) > bi.program().params().iso;
        }
        Real start = lo;
        std::uint32_t startTag = kNone;
        for (const BlobHit& h : s.hitScratch) {
            s.blobHits.push_back(h);
            std::uint32_t tag = surface(frame, kNone, std::uint32_t(s.blobHits.size() - 1));
            if (h.entering && !inside) {
                start = h.t;
                startTag = tag;
                inside = true;
            } else if (!h.entering && inside) {
                if (h.t > start) out.push_back(TaggedInterval{start, h.t, startTag, tag});
                inside = false;
            }
        }
        if (inside && hi > start) out.push_back(TaggedInterval{start, hi, startTag, kNone});
    }
};

}  // namespace

bool CsgTracer::trace(const Ray& ray, const RaySlabData& slab, Real lo, Real hi, Real tMin,
                      Real tMax, Query query, std::vector<BlobHit>* all, BlobHit* hit) {
    using Surface = detail::CsgScratch::Surface;
    detail::CsgScratch& s = *m_s;
    CsgWalker walker{*m_scene, s, m_blobs, m_blobEval, m_shapeTests};

    auto finish = [&](Real t, const Surface& sf, bool flip, bool entering, BlobHit& h) {
        h.t = t;
        h.p = ray.at(t);
        h.entering = entering;
        if (query == Query::Any) return;
        // Frame 0 is the world's (its ray is this one, its parent kWorldFrame on every ray)
        const detail::CsgScratch::Frame& f = s.frames[sf.frame];
        const Ray& local = sf.frame == 0 ? ray : f.ray;
        // world gradient = normalMap * local gradient, composed up the frames entered (none:
        // the local gradient is the world's)
        Vec3 g;
        Real F = 0;
        if (sf.shape != kNone)
            F = shapeValueAndGradient(m_scene->shapes()[sf.shape], local.at(t), g);
        else
            g = s.blobHits[sf.blobHit].n;
        Vec3 gw = g;
        Real worldNorm = 1;
        if (f.parent != kWorldFrame) {
            const CsgScene::Transform& first = m_scene->transforms()[f.transform];
            Mat3 normalMap = first.normalMap;
            worldNorm = first.worldNorm;
            for (std::uint32_t at = f.parent; s.frames[at].parent != kWorldFrame;
                 at = s.frames[at].parent) {
                const CsgScene::Transform& tr = m_scene->transforms()[s.frames[at].transform];
                normalMap = tr.normalMap * normalMap;
                worldNorm *= tr.worldNorm;
            }
            gw = normalMap * g;
        }
        Real gn = gw.norm();
        Real dist = sf.shape != kNone ? (gn > 0 ? std::fabs(F) / gn : 0)
                                      : s.blobHits[sf.blobHit].error * worldNorm;
        h.n = gn > 0 ? Vec3(gw / gn) : Vec3(-ray.d.normalized());
        if (flip) h.n = -h.n;
        Real pRound = gamma(3) * (ray.o.cwiseAbs().maxCoeff() + std::fabs(t) * ray.d.cwiseAbs().maxCoeff());
        h.error = dist + pRound + m_tolerance * m_scale;
    };

    // Takes the crossing at t (tMin < t < tMax); true when the query is answered
    bool found = false;
    auto take = [&](Real t, const Surface& sf, bool flip, bool entering) {
        found = true;
        if (query != Query::All) {
            finish(t, sf, flip, entering, *hit);
            return true;
        }
        BlobHit h;
        finish(t, sf, flip, entering, h);
        all->push_back(h);
        return false;
    };

    if (m_leaf != kNone) {
        // A shape at the root or under the root's transform: its intervals' ends are the
        // crossings, without a tagged list. Frame 0 (the world's) is this ray, frame 1 the
        // transform's.
        const CsgScene::Node& n = m_scene->nodes()[m_leaf];
        if (n.empty || !(lo <= hi)) return false;
        const bool atRoot = m_leaf == m_scene->root();
        if (!atRoot) {
            s.frames.resize(2);
            walker.setFrame(s.frames[1], m_scene->nodes()[m_scene->root()], ray, 0);
        }
        const std::uint32_t frame = atRoot ? 0 : 1;
        const Ray& local = atRoot ? ray : s.frames[1].ray;
        if (n.cull && !(atRoot && m_rootClipped)) {
            Real b0 = 0, b1 = 0;
            if (!intersectAABB(local, atRoot ? slab : walker.slabOf(1), n.box, lo, hi, b0, b1))
                return false;
            lo = b0;
            hi = b1;
        }
        ++m_shapeTests;
        const ClipEnds clipped(lo, hi);
        const Surface sf{frame, n.payload, 0};
        if (query != Query::All && m_leafFirstEnd) {
            // The first end the loop below would take, where the shape can skip the rest
            const EndWindows windows{std::max(tMin, clipped.lo), tMax, tMin,
                                     std::min(tMax, clipped.hi)};
            Real t = 0;
            bool entering = false;
            int first =
                shapeFirstEnd(local, m_scene->shapes()[n.payload], lo, hi, windows, t, entering);
            if (first >= 0) return first == 1 && take(t, sf, false, entering);
        }
        s.plain.clear();
        shapeIntervals(local, m_scene->shapes()[n.payload], lo, hi, s.plain);
        for (const RayInterval& iv : s.plain) {
            for (int e = 0; e < 2; ++e) {
                Real t = e == 0 ? iv.t0 : iv.t1;
                if (!(t > tMin) || !(e == 0 ? clipped.surfaceStart(t) : clipped.surfaceEnd(t)))
                    continue;
                if (!(t < tMax)) return found;
                if (take(t, sf, false, e == 0)) return true;
            }
        }
        return found;
    }

    // Frame 0 (the world's) is kept; the frames of transforms entered are dropped
    s.frames.resize(1);
    s.frames[0].ray = ray;
    s.frames[0].slab = slab;
    s.frames[0].slabMade = true;
    s.surfaces.clear();
    s.blobHits.clear();
    TaggedList& list = s.lists[0];
    walker.eval(m_scene->root(), 0, 0, lo, hi, list, m_rootClipped);
    for (const TaggedInterval& iv : list) {
        for (int e = 0; e < 2; ++e) {
            Real t = e == 0 ? iv.t0 : iv.t1;
            std::uint32_t tag = e == 0 ? iv.s0 : iv.s1;
            if (!(t > tMin) || tag == kNone) continue;
            if (!(t < tMax)) return found;
            if (take(t, s.surfaces[tag & ~kFlip], (tag & kFlip) != 0, e == 0)) return true;
        }
    }
    return found;
}

}  // namespace blobtree
