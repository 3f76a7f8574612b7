// Point evaluation of compiled programs: values and analytic gradients, through primitive
// groups, implicit leaves and sub-program instances.

#include "eval_common.h"

namespace blobtree::detail {

namespace {

/// A primitive group at tape point p, its members visited by @p walk(q, visit) (q the frame
/// point): the fold of evalPrims and evalPrimsOnLeaves.
template <typename Walk>
Real foldPrims(const Tape& t, const PrimGroup& g, const Vec3& p, Vec3* grad, Walk&& walk) {
    Vec3 q = toFrame(t, g.frame, p);
    PointFold fold{g.op, grad != nullptr};
    auto visit = [&](std::uint32_t m) {
        Vec3 c;
        Real u = g.distanceSquared(m, q, c) * g.invR2[m];
        Real v = 0;
        Vec3 gm = Vec3::Zero();
        if (u < g.uCut[m]) {
            Real dK;
            v = g.strength[m] * g.kernels[g.kernel[m]].valueDerivativeSq(u, dK);
            if (grad && u > 0) gm = (g.strength[m] * dK * 2 * g.invR2[m]) * (q - c);
        }
        fold.add(v, gm);
    };
    if (g.bvh.empty()) {
        for (std::uint32_t m = 0; m < g.size(); ++m) visit(m);
    } else {
        walk(q, visit);
    }
    fold.finish(g.size(), g.includeZero);
    if (grad) *grad = g.frame == 0 ? fold.ga : Vec3(t.frames[g.frame].gradientMap * fold.ga);
    return fold.acc;
}

/// evalPrims with the BVH leaves gathered in @p leaves: the items of those whose box holds
/// the frame point, which are the leaves the BVH walk at the point reaches, in its order (the
/// same members in the same order: the same value and gradient bit for bit).
Real evalPrimsOnLeaves(const Tape& t, const PrimGroup& g, const Vec3& p, Vec3* grad,
                       const std::uint32_t* leaves, std::size_t n) {
    return foldPrims(t, g, p, grad, [&](const Vec3& q, auto& visit) {
        for (std::size_t l = 0; l < n; ++l) {
            const Bvh::Node& leaf = g.bvh.nodes[leaves[l]];
            if (!leaf.box.contains(q)) continue;
            for (std::uint32_t j = 0; j < leaf.count; ++j) visit(g.bvh.items[leaf.first + j]);
        }
    });
}

}  // namespace

Real evalPrims(const Tape& t, const PrimGroup& g, const Vec3& p, Vec3* grad) {
    return foldPrims(t, g, p, grad,
                     [&](const Vec3& q, auto& visit) { g.bvh.forEachContaining(q, visit); });
}

void gatherLeaves(const ProgramData& d, const Vec3* pts, std::size_t n, EvalScratch& s) {
    const Tape& t = *d.tapes[0];
    LeafLists& L = s.leaves;
    L.leaves.clear();
    L.first.assign(1, 0);
    for (const PrimGroup& g : t.prims) {
        if (!g.bvh.empty()) {
            // The points' bounding box in the group's frame, computed from the frame points
            // evalPrims will use: each holds the box, so each leaf whose box holds one of
            // them overlaps it and is reached here, in depth-first order
            AABB box;
            for (std::size_t i = 0; i < n; ++i) box.extend(toFrame(t, g.frame, pts[i]));
            bvhWalkLeaves(
                g.bvh, [&box](const AABB& b) { return b.overlaps(box); },
                [&L](std::uint32_t leaf) { L.leaves.push_back(leaf); });
        }
        L.first.push_back(std::uint32_t(L.leaves.size()));
    }
}

Real evalInstance(const ProgramData& d, const Instance& inst, const Vec3& p, Vec3* grad,
                  EvalScratch& s, int depth) {
    Vec3 q = inst.localFromTape.apply(p);
    if (!grad) return evalTape(d, inst.tape, q, nullptr, s, depth + 1);
    Vec3 gl;
    Real v = evalTape(d, inst.tape, q, &gl, s, depth + 1);
    *grad = inst.gradientMap * gl;
    return v;
}

Real evalInstGroup(const ProgramData& d, const InstGroup& g, const Vec3& p, Vec3* grad,
                   EvalScratch& s, int depth) {
    const std::vector<Instance>& insts = *d.instances;
    PointFold fold{g.op, grad != nullptr};
    auto visit = [&](std::uint32_t m) {
        const Instance& inst = insts[g.instances[m]];
        if (!inst.box.contains(p)) return;  // exactly 0 there
        Vec3 gm;
        Real v = evalInstance(d, inst, p, grad ? &gm : nullptr, s, depth);
        fold.add(v, gm);
    };
    if (g.bvh.empty()) {
        for (std::uint32_t m = 0; m < g.instances.size(); ++m) visit(m);
    } else {
        g.bvh.forEachContaining(p, visit);
    }
    fold.finish(g.instances.size(), g.includeZero);
    if (grad) *grad = fold.ga;
    return fold.acc;
}

Real evalTape(const ProgramData& d, std::uint32_t tape, const Vec3& p, Vec3* grad,
              EvalScratch& s, int depth) {
    const Tape& t = *d.tapes[tape];
    Level& L = s.level(depth);
    if (L.v.size() < t.registers) {
        L.v.resize(t.registers);
        L.g.resize(t.registers);
    }
    Real* v = L.v.data();
    Vec3* g = L.g.data();
    const Real twoIso = 2 * d.params.iso;
    bool wantG = grad != nullptr;
    // Register out takes register r's value and gradient.
    auto copy = [&](std::uint32_t out, std::uint32_t r) {
        v[out] = v[r];
        if (wantG) g[out] = g[r];
    };
    for (const Clause& c : t.clauses) {
        switch (c.op) {
            case Op::Const:
                v[c.out] = t.constants[c.a];
                if (wantG) g[c.out].setZero();
                break;
            case Op::Prims:
                if (depth == 0 && s.leaves.active) {  // the root tape, within gathered leaves
                    const std::uint32_t* l = s.leaves.leaves.data() + s.leaves.first[c.a];
                    v[c.out] = evalPrimsOnLeaves(t, t.prims[c.a], p, wantG ? &g[c.out] : nullptr, l,
                                                 s.leaves.first[c.a + 1] - s.leaves.first[c.a]);
                } else {
                    v[c.out] = evalPrims(t, t.prims[c.a], p, wantG ? &g[c.out] : nullptr);
                }
                break;
            case Op::Instances:
                v[c.out] = evalInstGroup(d, t.instGroups[c.a], p, wantG ? &g[c.out] : nullptr, s, depth);
                break;
            case Op::Call:
                v[c.out] = evalInstance(d, (*d.instances)[c.a], p, wantG ? &g[c.out] : nullptr, s, depth);
                break;
            case Op::Implicit: {
                const ImplicitLeaf& leaf = t.implicits[c.a];
                Vec3 q = toFrame(t, leaf.frame, p);
                if (wantG) {
                    Vec3 gf;
                    v[c.out] = d.params.iso - leaf.shape.valueAndGradient(q, gf);
                    g[c.out] = leaf.frame == 0 ? Vec3(-gf)
                                               : Vec3(-(t.frames[leaf.frame].gradientMap * gf));
                } else {
                    v[c.out] = d.params.iso - leaf.shape.value(q);
                }
                break;
            }
            case Op::Particles:
                v[c.out] = evalParticles(t, *t.particles[c.a], p, wantG ? &g[c.out] : nullptr);
                break;
            case Op::Add:
                v[c.out] = v[c.a] + v[c.b];
                if (wantG) g[c.out] = g[c.a] + g[c.b];
                break;
            case Op::Max: copy(c.out, v[c.b] > v[c.a] ? c.b : c.a); break;
            case Op::Min: copy(c.out, v[c.b] < v[c.a] ? c.b : c.a); break;
            case Op::Diff: {
                Real b = twoIso - v[c.b];
                if (b < v[c.a]) {
                    v[c.out] = b;
                    if (wantG) g[c.out] = -g[c.b];
                } else {
                    copy(c.out, c.a);
                }
                break;
            }
            case Op::Reflect:
                v[c.out] = twoIso - v[c.a];
                if (wantG) g[c.out] = -g[c.a];
                break;
            case Op::Copy: copy(c.out, c.a); break;
        }
    }
    if (wantG) *grad = g[t.result];
    return v[t.result];
}

}  // namespace blobtree::detail
