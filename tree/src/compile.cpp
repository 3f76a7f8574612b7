// compile(tree) -> Program: analysis of the shared DAG, tapes, groups and BVHs.

#include "program_data.h"

#include <algorithm>
#include <map>
#include <tuple>
#include <unordered_map>

namespace blobtree {

namespace detail {

Real PrimGroup::distanceSquared(std::uint32_t m, const Vec3& q, Vec3& closest) const {
    std::uint32_t i = skelIndex[m];
    return visitSkeletonType(skel[m], [&](auto kind) {
        using S = typename decltype(kind)::type;
        return table<S>()[i].distanceSquared(q, closest);
    });
}

Interval PrimGroup::distanceRange(std::uint32_t m, const AABB& box) const {
    if (!box.isFinite()) return Interval(0, kInfinity);
    std::uint32_t i = skelIndex[m];
    return visitSkeletonType(skel[m], [&](auto kind) {
        using S = typename decltype(kind)::type;
        return table<S>()[i].distanceRange(box);
    });
}

PrimGroup PrimGroup::subset(const std::vector<std::uint32_t>& keep, std::size_t bvhAbove) const {
    PrimGroup g;
    g.op = op;
    g.frame = frame;
    g.totalMembers = totalMembers;
    g.includeZero = includeZero || keep.size() < size();
    g.kernels = kernels;
    for (std::uint32_t m : keep) {
        g.skel.push_back(skel[m]);
        g.kernel.push_back(kernel[m]);
        g.strength.push_back(strength[m]);
        g.invR2.push_back(invR2[m]);
        g.uCut.push_back(uCut[m]);
        g.radius.push_back(radius[m]);
        g.boxes.push_back(boxes[m]);
        g.support.extend(boxes[m]);
        std::uint32_t i = skelIndex[m];
        visitSkeletonType(skel[m], [&](auto kind) {
            using S = typename decltype(kind)::type;
            g.addSkeleton(table<S>()[i]);
        });
    }
    finishGroup(g, 4, bvhAbove);
    return g;
}

namespace {

constexpr std::size_t kBruteForceMembers = 8;  // groups up to this size skip their BVH

/// Analysis of one unique node of the DAG.
struct NodeInfo {
    std::uint32_t parents = 0;
    std::uint64_t primitives = 0;  // in the expanded subtree (saturating)
    int callDepth = 0;             // sub-program nesting below this node
    bool callWorthy = false;       // compiled once as a shared sub-program
    AABB zeroSupport;
    AABB nominal;                  // skeletons inflated by R, and finite implicit shapes
};

Frame makeFrame(const Affine& localFromTape) {
    Frame f;
    f.localFromTape = localFromTape;
    f.gradientMap = localFromTape.A.transpose();
    f.norm = spectralNorm(localFromTape.A);
    return f;
}

class Compiler {
public:
    Compiler(const FieldParams& params, const CompileOptions& options)
        : m_params(params), m_options(options) {}

    ProgramData run(const Tree& tree) {
        analyse(tree);
        ProgramData data;
        data.params = m_params;
        // Compile the root tape, then every sub-program reached (a work list, no recursion).
        m_tapeRoots.push_back(tree.id());
        m_tapeOf[tree.id()] = 0;
        std::vector<Tape> tapes;
        for (std::size_t t = 0; t < m_tapeRoots.size(); ++t) {
            tapes.push_back(compileTape(m_tapeRoots[t]));
        }
        for (Tape& t : tapes) data.tapes.push_back(std::make_shared<const Tape>(std::move(t)));
        data.instances = std::make_shared<const std::vector<Instance>>(std::move(m_instances));
        const AABB& nominal = m_info[tree.id()].nominal;
        data.extent = nominal;
        data.scale = (nominal.isFinite() && nominal.diagonal() > 0) ? nominal.diagonal() : 1;
        return data;
    }

private:
    // -----------------------------------------------------------------------------------------
    // DAG analysis: parents, expanded primitive counts, zero supports, sub-program choice.
    void analyse(const Tree& tree) {
        std::vector<const Node*> order;
        std::vector<std::pair<const Node*, std::size_t>> stack;
        stack.emplace_back(tree.id(), 0);
        m_info[tree.id()];
        while (!stack.empty()) {
            auto& [n, next] = stack.back();
            if (next < n->children.size()) {
                const Node* c = n->children[next++].id();
                auto [it, fresh] = m_info.try_emplace(c);
                ++it->second.parents;
                if (fresh) stack.emplace_back(c, 0);
            } else {
                order.push_back(n);
                stack.pop_back();
            }
        }
        const std::uint64_t kMax = std::numeric_limits<std::uint64_t>::max() / 4;
        Real tau = m_params.threshold();
        for (const Node* n : order) {
            NodeInfo& in = m_info[n];
            switch (n->type) {
                case NodeType::Primitive: {
                    in.primitives = 1;
                    const Primitive& p = n->primitive();
                    Kernel k = Kernel::resolve(p.kernel, p.strength, tau);
                    AABB b = std::visit([](const auto& s) { return s.bounds(); }, p.skeleton);
                    if (k.aCut > 0)
                        in.zeroSupport = b.inflated(nextUp(p.radius * k.aCut * (1 + gamma(2))));
                    in.nominal = b.inflated(p.radius);
                    break;
                }
                case NodeType::Implicit:
                    in.zeroSupport = AABB::entire();
                    if (n->shape().bounds().isFinite()) in.nominal = n->shape().bounds();
                    break;
                case NodeType::Particles: {
                    const ParticleSet& ps = n->particles();
                    in.primitives = std::max<std::uint64_t>(1, ps.size());
                    if (ps.size() > 0) {
                        Kernel k = Kernel::resolve(
                            ps.input.kernel, ps.uniformStrength() ? ps.input.strength : 1, tau);
                        if (k.aCut > 0)
                            in.zeroSupport = ps.centres.inflated(
                                nextUp(ps.maxRadius * k.aCut * (1 + gamma(2))));
                        in.nominal = ps.centres.inflated(ps.maxRadius);
                    }
                    break;
                }
                default: {
                    int depth = 0;
                    for (const Tree& c : n->children) {
                        const NodeInfo& ci = m_info[c.id()];
                        in.primitives = std::min(kMax, in.primitives + ci.primitives);
                        depth = std::max(depth, ci.callDepth + (ci.callWorthy ? 1 : 0));
                        if (n->type != NodeType::Transform) {
                            in.zeroSupport.extend(ci.zeroSupport);
                            in.nominal.extend(ci.nominal);
                        }
                    }
                    in.callDepth = depth;
                    if (n->type == NodeType::Difference) in.zeroSupport = AABB::entire();
                    if (n->type == NodeType::Transform) {
                        const NodeInfo& ci = m_info[n->children[0].id()];
                        in.zeroSupport = ci.zeroSupport.transformed(n->transform().worldFromChild);
                        in.nominal = ci.nominal.transformed(n->transform().worldFromChild);
                    }
                    break;
                }
            }
            in.callWorthy = n != tree.id() && n->type != NodeType::Primitive &&
                            in.parents >= 2 && in.primitives >= m_options.minInstancePrimitives &&
                            in.callDepth + 1 <= m_options.maxInstanceDepth;
        }
    }

    // -----------------------------------------------------------------------------------------
    // Tape emission

    struct Operand {
        const Node* node;
        std::uint32_t frame;
    };
    struct Task {
        enum Kind { Visit, FinishNary, FinishDiff } kind;
        const Node* node;
        std::uint32_t frame;
        std::size_t pending;  // FinishNary: index into m_pending
    };
    struct Pending {
        GroupOp op;
        std::vector<Operand> prims, insts;
        std::size_t complex;
    };

    std::uint32_t allocRegister(Tape& t) {
        if (!m_free.empty()) {
            std::uint32_t r = m_free.back();
            m_free.pop_back();
            return r;
        }
        return t.registers++;
    }
    void releaseRegister(std::uint32_t r) { m_free.push_back(r); }

    void emit(Tape& t, Op op, std::uint32_t out, std::uint32_t a, std::uint32_t b = 0) {
        if (++m_clauseCount > m_options.maxClauses)
            throw InvalidArgument("root", "the expanded program would exceed " +
                                              std::to_string(m_options.maxClauses) + " clauses");
        t.clauses.push_back(Clause{op, out, a, b});
    }

    std::uint32_t frameFor(Tape& t, std::uint32_t parent, const Node* transform) {
        auto key = std::make_pair(parent, transform);
        auto it = m_frameMemo.find(key);
        if (it != m_frameMemo.end()) return it->second;
        Affine local = transform->transform().childFromWorld * t.frames[parent].localFromTape;
        std::uint32_t idx = std::uint32_t(t.frames.size());
        t.frames.push_back(makeFrame(local));
        m_frameMemo[key] = idx;
        return idx;
    }

    /// Follows transform chains (that are not sub-programs) into frames.
    void unwrap(Tape& t, const Node*& n, std::uint32_t& frame, const Node* tapeRoot) {
        while (n->type == NodeType::Transform && !(n != tapeRoot && m_info[n].callWorthy)) {
            frame = frameFor(t, frame, n);
            n = n->children[0].id();
        }
    }

    std::uint32_t tapeIndex(const Node* n) {
        auto it = m_tapeOf.find(n);
        if (it != m_tapeOf.end()) return it->second;
        std::uint32_t idx = std::uint32_t(m_tapeRoots.size());
        m_tapeRoots.push_back(n);
        m_tapeOf[n] = idx;
        return idx;
    }

    std::uint32_t addInstance(Tape& t, const Node* n, std::uint32_t frame) {
        Instance inst;
        inst.tape = tapeIndex(n);
        inst.localFromTape = t.frames[frame].localFromTape;
        inst.gradientMap = inst.localFromTape.A.transpose();
        inst.norm = spectralNorm(inst.localFromTape.A);
        const AABB& zs = m_info[n].zeroSupport;
        inst.box = zs.isFinite() ? zs.transformed(inst.localFromTape.inverse()) : AABB::entire();
        m_instances.push_back(inst);
        return std::uint32_t(m_instances.size() - 1);
    }

    std::uint16_t kernelIndex(PrimGroup& g, const Kernel& k) {
        for (std::size_t i = 0; i < g.kernels.size(); ++i) {
            const Kernel& o = g.kernels[i];
            if (o.type == k.type && o.exponent == k.exponent && o.blobbiness == k.blobbiness &&
                o.aCut == k.aCut && o.shift == k.shift)
                return std::uint16_t(i);
        }
        if (g.kernels.size() >= 65535) throw InvalidArgument("root", "too many distinct kernels");
        g.kernels.push_back(k);
        return std::uint16_t(g.kernels.size() - 1);
    }

    /// Builds a primitive group from primitive nodes (all in one frame).
    PrimGroup makePrimGroup(GroupOp op, std::uint32_t frame, const std::vector<const Node*>& nodes) {
        struct Member {
            const Primitive* p;
            Kernel k;
            std::uint16_t kid;
        };
        PrimGroup g;
        g.op = op;
        g.frame = frame;
        g.totalMembers = std::uint32_t(nodes.size());
        Real tau = m_params.threshold();
        std::vector<Member> members;
        members.reserve(nodes.size());
        for (const Node* n : nodes) {
            const Primitive& p = n->primitive();
            Kernel k = Kernel::resolve(p.kernel, p.strength, tau);
            if (!(k.aCut > 0)) continue;  // identically zero
            members.push_back({&p, k, kernelIndex(g, k)});
        }
        g.includeZero = members.size() < nodes.size();
        // Sort by skeleton type, then kernel, so runs share their inner loops
        std::stable_sort(members.begin(), members.end(), [](const Member& a, const Member& b) {
            return std::make_tuple(a.p->skeleton.index(), a.kid) <
                   std::make_tuple(b.p->skeleton.index(), b.kid);
        });
        for (const Member& m : members) {
            const Primitive& p = *m.p;
            g.skel.push_back(p.skeletonType());
            g.kernel.push_back(m.kid);
            g.strength.push_back(p.strength);
            g.radius.push_back(p.radius);
            g.invR2.push_back(1 / (p.radius * p.radius));
            g.uCut.push_back(m.k.aCut * m.k.aCut);
            AABB sb = std::visit([](const auto& s) { return s.bounds(); }, p.skeleton);
            g.boxes.push_back(sb.inflated(nextUp(p.radius * m.k.aCut * (1 + gamma(2)))));
            g.support.extend(g.boxes.back());
            std::visit([&g](const auto& s) { g.addSkeleton(s); }, p.skeleton);
        }
        finishPrimGroup(g, m_options.bvhLeafSize, kBruteForceMembers);
        return g;
    }

public:
    static void finishPrimGroup(PrimGroup& g, int leafSize, std::size_t bvhAbove) {
        g.runs.clear();
        for (std::uint32_t i = 0; i < g.size(); ++i) {
            if (i == 0 || g.skel[i] != g.skel[i - 1] || g.kernel[i] != g.kernel[i - 1])
                g.runs.push_back({i, i + 1});
            else
                g.runs.back().end = i + 1;
        }
        if (g.size() > bvhAbove)
            g.bvh.build(g.boxes, leafSize);
        else
            g.bvh = Bvh();
    }

private:
    void finishNary(Tape& t, const Pending& pd) {
        // Operands: the registers of the complex children (on the value stack), one register per
        // primitive group (one group per frame) and one for the instance group.
        std::vector<std::uint32_t> regs(m_values.end() - pd.complex, m_values.end());
        m_values.resize(m_values.size() - pd.complex);
        if (!pd.prims.empty()) {
            std::map<std::uint32_t, std::vector<const Node*>> byFrame;
            for (const Operand& o : pd.prims) byFrame[o.frame].push_back(o.node);
            for (auto& [frame, nodes] : byFrame) {
                std::uint32_t gi = std::uint32_t(t.prims.size());
                t.prims.push_back(makePrimGroup(pd.op, frame, nodes));
                std::uint32_t r = allocRegister(t);
                emit(t, Op::Prims, r, gi);
                regs.push_back(r);
            }
        }
        if (!pd.insts.empty()) {
            InstGroup ig;
            ig.op = pd.op;
            ig.totalMembers = std::uint32_t(pd.insts.size());
            for (const Operand& o : pd.insts) {
                std::uint32_t ii = addInstance(t, o.node, o.frame);
                ig.instances.push_back(ii);
                ig.boxes.push_back(m_instances[ii].box);
            }
            if (ig.instances.size() > std::size_t(kBruteForceMembers))
                ig.bvh.build(ig.boxes, m_options.bvhLeafSize);
            std::uint32_t gi = std::uint32_t(t.instGroups.size());
            t.instGroups.push_back(std::move(ig));
            std::uint32_t r = allocRegister(t);
            emit(t, Op::Instances, r, gi);
            regs.push_back(r);
        }
        Op op = pd.op == GroupOp::Sum ? Op::Add : (pd.op == GroupOp::Max ? Op::Max : Op::Min);
        std::uint32_t acc = regs[0];
        for (std::size_t i = 1; i < regs.size(); ++i) {
            emit(t, op, acc, acc, regs[i]);
            releaseRegister(regs[i]);
        }
        m_values.push_back(acc);
    }

    Tape compileTape(const Node* root) {
        Tape t;
        t.frames.push_back(makeFrame(Affine::identity()));
        m_free.clear();
        m_values.clear();
        m_pending.clear();
        m_frameMemo.clear();
        std::vector<Task> tasks;
        tasks.push_back({Task::Visit, root, 0, 0});
        while (!tasks.empty()) {
            Task task = tasks.back();
            tasks.pop_back();
            if (task.kind == Task::FinishNary) {
                finishNary(t, m_pending[task.pending]);
                continue;
            }
            if (task.kind == Task::FinishDiff) {
                std::uint32_t b = m_values.back();
                m_values.pop_back();
                std::uint32_t a = m_values.back();
                emit(t, Op::Diff, a, a, b);
                releaseRegister(b);
                continue;
            }
            const Node* n = task.node;
            std::uint32_t frame = task.frame;
            unwrap(t, n, frame, root);
            if (n != root && m_info[n].callWorthy) {
                std::uint32_t r = allocRegister(t);
                emit(t, Op::Call, r, addInstance(t, n, frame));
                m_values.push_back(r);
                continue;
            }
            switch (n->type) {
                case NodeType::Primitive: {
                    std::uint32_t gi = std::uint32_t(t.prims.size());
                    t.prims.push_back(makePrimGroup(GroupOp::Sum, frame, {n}));
                    std::uint32_t r = allocRegister(t);
                    emit(t, Op::Prims, r, gi);
                    m_values.push_back(r);
                    break;
                }
                case NodeType::Implicit: {
                    std::uint32_t li = std::uint32_t(t.implicits.size());
                    t.implicits.push_back(ImplicitLeaf{n->shape(), frame});
                    std::uint32_t r = allocRegister(t);
                    emit(t, Op::Implicit, r, li);
                    m_values.push_back(r);
                    break;
                }
                case NodeType::Particles: {
                    std::uint32_t pi = std::uint32_t(t.particles.size());
                    auto it = m_particleGroups.find({n, frame});
                    if (it == m_particleGroups.end())
                        it = m_particleGroups
                                 .emplace(std::make_pair(n, frame),
                                          makeParticleGroup(n->particles(), frame, m_params))
                                 .first;
                    t.particles.push_back(it->second);
                    std::uint32_t r = allocRegister(t);
                    emit(t, Op::Particles, r, pi);
                    m_values.push_back(r);
                    break;
                }
                case NodeType::Difference:
                    tasks.push_back({Task::FinishDiff, n, frame, 0});
                    tasks.push_back({Task::Visit, n->children[1].id(), frame, 0});
                    tasks.push_back({Task::Visit, n->children[0].id(), frame, 0});
                    break;
                case NodeType::Sum:
                case NodeType::Max:
                case NodeType::Min: {
                    Pending pd;
                    pd.op = n->type == NodeType::Sum
                                ? GroupOp::Sum
                                : (n->type == NodeType::Max ? GroupOp::Max : GroupOp::Min);
                    std::vector<Operand> complex;
                    // Flatten nested nodes of the same operator (through transforms).
                    std::vector<Operand> st;
                    for (auto it = n->children.rbegin(); it != n->children.rend(); ++it)
                        st.push_back({it->id(), frame});
                    while (!st.empty()) {
                        Operand o = st.back();
                        st.pop_back();
                        unwrap(t, o.node, o.frame, root);
                        const NodeInfo& oi = m_info[o.node];
                        if (oi.callWorthy) {
                            if (oi.zeroSupport.isFinite() || oi.zeroSupport.empty())
                                pd.insts.push_back(o);
                            else
                                complex.push_back(o);
                        } else if (o.node->type == n->type) {
                            for (auto it = o.node->children.rbegin();
                                 it != o.node->children.rend(); ++it)
                                st.push_back({it->id(), o.frame});
                        } else if (o.node->type == NodeType::Primitive) {
                            pd.prims.push_back(o);
                        } else {
                            complex.push_back(o);
                        }
                    }
                    pd.complex = complex.size();
                    m_pending.push_back(std::move(pd));
                    tasks.push_back({Task::FinishNary, n, frame, m_pending.size() - 1});
                    for (const Operand& o : complex) tasks.push_back({Task::Visit, o.node, o.frame, 0});
                    break;
                }
                case NodeType::Transform: break;  // unwrapped above
            }
        }
        t.result = m_values.back();
        t.support = m_info[root].zeroSupport;
        return t;
    }

    FieldParams m_params;
    CompileOptions m_options;
    std::unordered_map<const Node*, NodeInfo> m_info;
    std::unordered_map<const Node*, std::uint32_t> m_tapeOf;
    std::vector<const Node*> m_tapeRoots;
    std::vector<Instance> m_instances;
    std::vector<std::uint32_t> m_free, m_values;
    std::vector<Pending> m_pending;
    std::map<std::pair<std::uint32_t, const Node*>, std::uint32_t> m_frameMemo;
    std::size_t m_clauseCount = 0;
    /// Particle sets compiled, per node and frame (one tape may use a set more than once).
    std::map<std::pair<const Node*, std::uint32_t>, std::shared_ptr<const ParticleGroup>>
        m_particleGroups;
};

}  // namespace

void finishGroup(PrimGroup& g, int leafSize, std::size_t bvhAbove) {
    Compiler::finishPrimGroup(g, leafSize, bvhAbove);
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// Program

const FieldParams& Program::params() const { return m_data->params; }
const AABB& Program::bounds() const { return m_data->bounds; }
const AABB& Program::support() const { return m_data->support; }
const AABB& Program::extent() const { return m_data->extent; }
Real Program::scale() const { return m_data->scale; }
Real Program::lipschitz() const { return m_data->lipschitz; }
const Tree& Program::tree() const { return m_data->tree; }

ProgramStats Program::stats() const {
    ProgramStats s;
    s.tapes = m_data->tapes.size();
    s.instances = m_data->instances->size();
    s.bytes = sizeof(detail::ProgramData) + s.instances * sizeof(detail::Instance);
    for (const auto& tp : m_data->tapes) {
        const detail::Tape& t = *tp;
        s.clauses += t.clauses.size();
        s.frames += t.frames.size() - 1;
        s.groups += t.prims.size() + t.instGroups.size();
        s.bytes += t.clauses.size() * sizeof(detail::Clause) + t.frames.size() * sizeof(detail::Frame);
        for (const detail::PrimGroup& g : t.prims) {
            s.primitives += g.size();
            s.bvhNodes += g.bvh.nodes.size();
            s.bytes += g.size() * (sizeof(Real) * 4 + sizeof(AABB) + 8) +
                       g.bvh.nodes.size() * sizeof(detail::Bvh::Node);
            forEachSkeletonType([&](auto kind) {
                using S = typename decltype(kind)::type;
                for (const S& sk : g.table<S>()) s.bytes += sizeof(S) + heapBytes(sk);
            });
        }
        for (const auto& pg : t.particles) {
            const detail::ParticleGroup& g = *pg;
            s.primitives += g.size();
            s.bytes += sizeof(detail::ParticleGroup) + g.pos.capacity() * sizeof(Vec3) +
                       (g.strength.capacity() + g.radius.capacity()) * sizeof(Real) +
                       g.grid.keys.capacity() * sizeof(std::uint64_t) +
                       g.grid.start.capacity() * sizeof(std::uint32_t);
        }
        for (const detail::InstGroup& g : t.instGroups) s.bvhNodes += g.bvh.nodes.size();
    }
    return s;
}

Program compile(const Tree& tree, const FieldParams& params, const CompileOptions& options) {
    if (!tree.valid()) throw InvalidArgument("root", "is an empty tree");
    if (!std::isfinite(params.iso)) throw InvalidArgument("iso", "must be finite");
    if (!(params.cutoff > 0 && params.cutoff < 1))
        throw InvalidArgument("cutoff", "must be in (0, 1)");
    detail::Compiler compiler(params, options);
    auto data = std::make_shared<detail::ProgramData>(compiler.run(tree));
    data->bounds = solidBounds(tree, params.iso, params);
    data->support = zeroSupport(tree, params);
    bool csgRoot = tree.type() == NodeType::Implicit || tree.type() == NodeType::Max ||
                   tree.type() == NodeType::Min || tree.type() == NodeType::Difference ||
                   tree.type() == NodeType::Transform;
    bool hasImplicit = false;
    for (const auto& tape : data->tapes) hasImplicit = hasImplicit || !tape->implicits.empty();
    if (csgRoot && hasImplicit) data->tree = tree;
    Program program(data);
    // Global Lipschitz bound: over the zero support (the field is 0 outside), else over the
    // solid's bounds.
    AABB region = data->support.isFinite() ? data->support : data->bounds;
    if (region.isFinite()) {
        Evaluator e(program);
        data->lipschitz = e.lipschitz(region);
    } else {
        data->lipschitz = kInfinity;
    }
    return program;
}

}  // namespace blobtree
