// Interval and Lipschitz bounds of compiled programs over boxes: outward-rounded ranges of f
// and bounds of |grad f|, through primitive groups, implicit leaves and sub-program instances.

#include "eval_common.h"

#include <algorithm>

namespace blobtree::detail {

/// Range of one member's contribution over a frame box (exactly [0, 0] if out of reach).
Interval memberRange(const PrimGroup& g, std::uint32_t m, const AABB& qbox, bool& reaches) {
    Interval dr = g.distanceRange(m, qbox);
    const Kernel& k = g.kernels[g.kernel[m]];
    Real r = g.radius[m];
    Real a0 = std::max(Real(0), nextDown(dr.lo / r)), a1 = nextUp(dr.hi / r);
    reaches = a0 < k.aCut;
    if (!reaches) return Interval(0);
    return Interval(g.strength[m]) * k.range(a0, std::min(a1, kInfinity));
}

namespace {

Interval boundPrims(const Tape& t, const PrimGroup& g, const AABB& box) {
    AABB qbox = g.frame == 0 ? box : box.transformed(t.frames[g.frame].localFromTape);
    IntervalFold fold{g.op};
    auto visit = [&](std::uint32_t m) {
        if (!g.boxes[m].overlaps(qbox)) return;
        bool reaches;
        Interval r = memberRange(g, m, qbox, reaches);
        if (reaches) fold.add(r);
    };
    if (g.bvh.empty()) {
        for (std::uint32_t m = 0; m < g.size(); ++m) visit(m);
    } else {
        g.bvh.forEachOverlapping(qbox, visit);
    }
    return fold.finish(g.size(), g.includeZero);
}

Interval boundInstance(const ProgramData& d, const Instance& inst, const AABB& box,
                       EvalScratch& s, int depth) {
    AABB local = box.transformed(inst.localFromTape);
    return boundTape(d, inst.tape, local, s, depth + 1);
}

Interval boundInstGroup(const ProgramData& d, const InstGroup& g, const AABB& box,
                        EvalScratch& s, int depth) {
    const std::vector<Instance>& insts = *d.instances;
    IntervalFold fold{g.op};
    auto visit = [&](std::uint32_t m) {
        const Instance& inst = insts[g.instances[m]];
        if (inst.box.overlaps(box)) fold.add(boundInstance(d, inst, box, s, depth));
    };
    if (g.bvh.empty()) {
        for (std::uint32_t m = 0; m < g.instances.size(); ++m) visit(m);
    } else {
        g.bvh.forEachOverlapping(box, visit);
    }
    return fold.finish(g.instances.size(), g.includeZero);
}

Interval boundClause(const ProgramData& d, const Tape& t, const Clause& c, const Interval* iv,
                     const AABB& box, EvalScratch& s, int depth) {
    const Interval twoIso(2 * d.params.iso);
    switch (c.op) {
        case Op::Const: return Interval(t.constants[c.a]);
        case Op::Prims: return boundPrims(t, t.prims[c.a], box);
        case Op::Instances: return boundInstGroup(d, t.instGroups[c.a], box, s, depth);
        case Op::Call: return boundInstance(d, (*d.instances)[c.a], box, s, depth);
        case Op::Implicit: {
            const ImplicitLeaf& leaf = t.implicits[c.a];
            AABB q = leaf.frame == 0 ? box : box.transformed(t.frames[leaf.frame].localFromTape);
            return Interval(d.params.iso) - leaf.shape.range(q);
        }
        case Op::Particles: return boundParticles(t, *t.particles[c.a], box);
        case Op::Add: return iv[c.a] + iv[c.b];
        case Op::Max: return max(iv[c.a], iv[c.b]);
        case Op::Min: return min(iv[c.a], iv[c.b]);
        case Op::Diff: return min(iv[c.a], twoIso - iv[c.b]);
        case Op::Reflect: return twoIso - iv[c.a];
        case Op::Copy: return iv[c.a];
    }
    return Interval::entire();
}

}  // namespace

Interval boundTape(const ProgramData& d, std::uint32_t tape, const AABB& box, EvalScratch& s,
                   int depth, std::vector<Interval>* perClause) {
    const Tape& t = *d.tapes[tape];
    Level& L = s.level(depth);
    if (L.iv.size() < t.registers) L.iv.resize(t.registers);
    Interval* iv = L.iv.data();
    if (perClause) perClause->clear();
    for (const Clause& c : t.clauses) {
        iv[c.out] = boundClause(d, t, c, iv, box, s, depth);
        if (perClause) perClause->push_back(iv[c.out]);
    }
    return iv[t.result];
}

namespace {

Real lipPrims(const Tape& t, const PrimGroup& g, const AABB& box) {
    AABB qbox = g.frame == 0 ? box : box.transformed(t.frames[g.frame].localFromTape);
    Real acc = 0;
    auto visit = [&](std::uint32_t m) {
        if (!g.boxes[m].overlaps(qbox)) return;
        Interval dr = g.distanceRange(m, qbox);
        const Kernel& k = g.kernels[g.kernel[m]];
        Real r = g.radius[m];
        Real a0 = std::max(Real(0), nextDown(dr.lo / r)), a1 = nextUp(dr.hi / r);
        Real l = std::fabs(g.strength[m]) * k.lipschitz(a0, a1) / r;
        acc = g.op == GroupOp::Sum ? acc + l : std::max(acc, l);
    };
    if (g.bvh.empty()) {
        for (std::uint32_t m = 0; m < g.size(); ++m) visit(m);
    } else {
        g.bvh.forEachOverlapping(qbox, visit);
    }
    Real f = g.frame == 0 ? 1 : t.frames[g.frame].norm;
    return acc * f * (1 + gamma(4));
}

}  // namespace

Real lipTape(const ProgramData& d, std::uint32_t tape, const AABB& box, EvalScratch& s, int depth) {
    const Tape& t = *d.tapes[tape];
    Level& L = s.level(depth);
    if (L.lip.size() < t.registers) L.lip.resize(t.registers);
    Real* l = L.lip.data();
    const std::vector<Instance>& insts = *d.instances;
    auto lipInst = [&](const Instance& inst) {
        if (!inst.box.overlaps(box)) return Real(0);
        AABB local = box.transformed(inst.localFromTape);
        return inst.norm * lipTape(d, inst.tape, local, s, depth + 1);
    };
    for (const Clause& c : t.clauses) {
        Real r = 0;
        switch (c.op) {
            case Op::Const: r = 0; break;
            case Op::Prims: r = lipPrims(t, t.prims[c.a], box); break;
            case Op::Instances: {
                const InstGroup& g = t.instGroups[c.a];
                for (std::uint32_t m : g.instances) {
                    Real li = lipInst(insts[m]);
                    r = g.op == GroupOp::Sum ? r + li : std::max(r, li);
                }
                break;
            }
            case Op::Call: r = lipInst(insts[c.a]); break;
            case Op::Implicit: {
                const ImplicitLeaf& leaf = t.implicits[c.a];
                AABB q = leaf.frame == 0 ? box : box.transformed(t.frames[leaf.frame].localFromTape);
                Real f = leaf.frame == 0 ? 1 : t.frames[leaf.frame].norm;
                r = leaf.shape.gradientBound(q) * f;
                break;
            }
            case Op::Particles: r = lipParticles(t, *t.particles[c.a], box); break;
            case Op::Add: r = (l[c.a] + l[c.b]) * (1 + gamma(1)); break;
            case Op::Max:
            case Op::Min:
            case Op::Diff: r = std::max(l[c.a], l[c.b]); break;
            case Op::Reflect:
            case Op::Copy: r = l[c.a]; break;
        }
        l[c.out] = r;
    }
    return l[t.result];
}

}  // namespace blobtree::detail
