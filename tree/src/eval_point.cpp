// Point evaluation of compiled programs: values and analytic gradients, through primitive
// groups, implicit leaves and sub-program instances.

#include "eval_common.h"

namespace blobtree::detail {

/// A primitive group at tape point p.
Real evalPrims(const Tape& t, const PrimGroup& g, const Vec3& p, Vec3* grad) {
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
        g.bvh.forEachContaining(q, visit);
    }
    fold.finish(g.size(), g.includeZero);
    if (grad) *grad = g.frame == 0 ? fold.ga : Vec3(t.frames[g.frame].gradientMap * fold.ga);
    return fold.acc;
}

namespace {

/// A primitive group's value at n <= kChunk tape points, each bit for bit what evalPrims gives
/// there: the BVH leaves that overlap the points' bounding box (in the frame) are gathered in
/// one walk, in depth-first order, and each point visits the items of those whose box contains
/// it, which are the leaves evalPrims' own walk reaches, in the same order.
void evalPrimsAt(const Tape& t, const PrimGroup& g, const Vec3* pts, std::size_t n, Real* out) {
    if (g.bvh.empty()) {
        for (std::size_t i = 0; i < n; ++i) out[i] = evalPrims(t, g, pts[i], nullptr);
        return;
    }
    Vec3 q[kChunk];
    AABB box;
    for (std::size_t i = 0; i < n; ++i) {
        q[i] = toFrame(t, g.frame, pts[i]);
        box.extend(q[i]);
    }
    // Leaves gathered on the stack; more than fit (a crowded neighbourhood) take the point walks
    constexpr int kMaxLeaves = 128;
    std::uint32_t leaves[kMaxLeaves];
    int nl = 0;
    bool overflow = false;
    const std::vector<Bvh::Node>& nodes = g.bvh.nodes;
    {
        std::uint32_t stack[64];
        int sp = 0;
        std::uint32_t k = 0;
        for (;;) {
            const Bvh::Node& node = nodes[k];
            if (node.box.overlaps(box)) {
                if (node.count == 0) {
                    stack[sp++] = node.first;
                    k = k + 1;
                    continue;
                }
                if (nl == kMaxLeaves) {
                    overflow = true;
                    break;
                }
                leaves[nl++] = k;
            }
            if (sp == 0) break;
            k = stack[--sp];
        }
    }
    if (overflow) {
        for (std::size_t i = 0; i < n; ++i) out[i] = evalPrims(t, g, pts[i], nullptr);
        return;
    }
    for (std::size_t i = 0; i < n; ++i) {
        PointFold fold{g.op, false};
        const Vec3& qi = q[i];
        for (int l = 0; l < nl; ++l) {
            const Bvh::Node& leaf = nodes[leaves[l]];
            if (!leaf.box.contains(qi)) continue;
            for (std::uint32_t j = 0; j < leaf.count; ++j) {
                const std::uint32_t m = g.bvh.items[leaf.first + j];
                Vec3 c;
                Real u = g.distanceSquared(m, qi, c) * g.invR2[m];
                Real v = 0;
                if (u < g.uCut[m]) {
                    Real dK;
                    v = g.strength[m] * g.kernels[g.kernel[m]].valueDerivativeSq(u, dK);
                }
                fold.add(v, Vec3::Zero());
            }
        }
        fold.finish(g.size(), g.includeZero);
        out[i] = fold.acc;
    }
}

}  // namespace

void evalTapeAt(const ProgramData& d, std::uint32_t tape, const Vec3* pts, std::size_t n,
                Real* out, EvalScratch& s, int depth) {
    const Tape& t = *d.tapes[tape];
    Level& L = s.level(depth);
    if (L.bv.size() < std::size_t(t.registers) * kChunk) L.bv.resize(std::size_t(t.registers) * kChunk);
    const Real twoIso = 2 * d.params.iso;
    // Register r's values at the n points
    auto reg = [&](std::uint32_t r) { return L.bv.data() + std::size_t(r) * kChunk; };
    for (const Clause& c : t.clauses) {
        Real* o = reg(c.out);
        // The register operands, for the clauses that have them
        const Real* a = detail::opInfo(c.op).a == Operand::Register ? reg(c.a) : nullptr;
        const Real* b = detail::opInfo(c.op).b == Operand::Register ? reg(c.b) : nullptr;
        switch (c.op) {
            case Op::Const:
                for (std::size_t i = 0; i < n; ++i) o[i] = t.constants[c.a];
                break;
            case Op::Prims: evalPrimsAt(t, t.prims[c.a], pts, n, o); break;
            case Op::Instances:
                for (std::size_t i = 0; i < n; ++i)
                    o[i] = evalInstGroup(d, t.instGroups[c.a], pts[i], nullptr, s, depth);
                break;
            case Op::Call:
                for (std::size_t i = 0; i < n; ++i)
                    o[i] = evalInstance(d, (*d.instances)[c.a], pts[i], nullptr, s, depth);
                break;
            case Op::Implicit: {
                const ImplicitLeaf& leaf = t.implicits[c.a];
                for (std::size_t i = 0; i < n; ++i)
                    o[i] = d.params.iso - leaf.shape.value(toFrame(t, leaf.frame, pts[i]));
                break;
            }
            case Op::Add:
                for (std::size_t i = 0; i < n; ++i) o[i] = a[i] + b[i];
                break;
            case Op::Max:
                for (std::size_t i = 0; i < n; ++i) o[i] = b[i] > a[i] ? b[i] : a[i];
                break;
            case Op::Min:
                for (std::size_t i = 0; i < n; ++i) o[i] = b[i] < a[i] ? b[i] : a[i];
                break;
            case Op::Diff:
                for (std::size_t i = 0; i < n; ++i) {
                    Real bi = twoIso - b[i];
                    o[i] = bi < a[i] ? bi : a[i];
                }
                break;
            case Op::Reflect:
                for (std::size_t i = 0; i < n; ++i) o[i] = twoIso - a[i];
                break;
            case Op::Copy:
                for (std::size_t i = 0; i < n; ++i) o[i] = a[i];
                break;
        }
    }
    std::copy(reg(t.result), reg(t.result) + n, out);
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
            case Op::Prims: v[c.out] = evalPrims(t, t.prims[c.a], p, wantG ? &g[c.out] : nullptr); break;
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
