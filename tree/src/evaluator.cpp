// Evaluation of compiled programs: points, batches, interval bounds, Lipschitz bounds and
// specialisation to a box.

#include "program_data.h"

#include <algorithm>
#include <deque>

namespace blobtree {

namespace detail {

constexpr std::size_t kChunk = 64;  // points per batch chunk

struct Level {
    std::vector<Real> v;
    std::vector<Vec3> g;
    std::vector<Interval> iv;
    std::vector<Real> lip;
    std::vector<Real> bv;  // batch values: registers x kChunk
};

struct EvalScratch {
    std::deque<Level> levels;  // one per sub-program call depth (stable references)
    Level& level(int i) {
        while (int(levels.size()) <= i) levels.emplace_back();
        return levels[std::size_t(i)];
    }
};

namespace {

inline Vec3 toFrame(const Tape& t, std::uint32_t frame, const Vec3& p) {
    return frame == 0 ? p : t.frames[frame].localFromTape.apply(p);
}

inline bool better(GroupOp op, Real v, Real acc) { return op == GroupOp::Max ? v > acc : v < acc; }

/// The sum, max or min of a group's members at a point, with the gradient of the member that
/// gives it. Members not visited (out of reach) count as 0 in a max or min.
struct PointFold {
    GroupOp op;
    bool wantGradient;
    Real acc = 0;
    Vec3 ga = Vec3::Zero();
    std::uint32_t visited = 0;
    bool first = true;

    void add(Real v, const Vec3& g) {
        ++visited;
        if (op == GroupOp::Sum) {
            acc += v;
            if (wantGradient) ga += g;
        } else if (first || better(op, v, acc)) {
            acc = v;
            if (wantGradient) ga = g;
            first = false;
        }
    }
    /// The group's value, for @p members members, @p includeZero if a member outside the
    /// group's list contributes 0.
    void finish(std::size_t members, bool includeZero) {
        if (op == GroupOp::Sum) return;
        if (first || ((visited < members || includeZero) && better(op, 0, acc))) {
            acc = 0;
            ga.setZero();
        }
    }
};

/// The same over intervals: ranges of the members over a box.
struct IntervalFold {
    GroupOp op;
    Interval acc = Interval(0);
    std::uint32_t visited = 0;
    bool first = true;

    void add(const Interval& r) {
        ++visited;
        if (op == GroupOp::Sum) {
            acc = acc + r;
        } else {
            acc = first ? r : (op == GroupOp::Max ? max(acc, r) : min(acc, r));
            first = false;
        }
    }
    Interval finish(std::size_t members, bool includeZero) const {
        if (op == GroupOp::Sum) return acc;
        if (first) return Interval(0);
        if (visited < members || includeZero)
            return op == GroupOp::Max ? max(acc, Interval(0)) : min(acc, Interval(0));
        return acc;
    }
};

Real evalTape(const ProgramData& d, std::uint32_t tape, const Vec3& p, Vec3* grad,
              EvalScratch& s, int depth);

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
            case Op::Max:
                if (v[c.b] > v[c.a]) {
                    v[c.out] = v[c.b];
                    if (wantG) g[c.out] = g[c.b];
                } else {
                    v[c.out] = v[c.a];
                    if (wantG) g[c.out] = g[c.a];
                }
                break;
            case Op::Min:
                if (v[c.b] < v[c.a]) {
                    v[c.out] = v[c.b];
                    if (wantG) g[c.out] = g[c.b];
                } else {
                    v[c.out] = v[c.a];
                    if (wantG) g[c.out] = g[c.a];
                }
                break;
            case Op::Diff: {
                Real b = twoIso - v[c.b];
                if (b < v[c.a]) {
                    v[c.out] = b;
                    if (wantG) g[c.out] = -g[c.b];
                } else {
                    v[c.out] = v[c.a];
                    if (wantG) g[c.out] = g[c.a];
                }
                break;
            }
            case Op::Reflect:
                v[c.out] = twoIso - v[c.a];
                if (wantG) g[c.out] = -g[c.a];
                break;
            case Op::Copy:
                v[c.out] = v[c.a];
                if (wantG) g[c.out] = g[c.a];
                break;
        }
    }
    if (wantG) *grad = g[t.result];
    return v[t.result];
}

// ---------------------------------------------------------------------------------------------
// Batches

/// Sum over a run of point primitives with one kernel, for a chunk of frame points:
/// the innermost loop of sampling, written so the compiler can vectorise it.
template <typename KernelFn>
void accumulatePointRun(const PrimGroup& g, const PrimGroup::Run& run, const Real* __restrict qx,
                        const Real* __restrict qy, const Real* __restrict qz, std::size_t n,
                        Real* __restrict acc, KernelFn K) {
    // Branch-free: u is clamped to the cut (keeping K finite) and the contribution masked, so
    // that points outside the support add exactly 0.
    for (std::uint32_t m = run.begin; m < run.end; ++m) {
        const Vec3& c = g.table<PointSkeleton>()[g.skelIndex[m]].center;
        const Real cx = c.x(), cy = c.y(), cz = c.z();
        const Real invR2 = g.invR2[m], uCut = g.uCut[m], s = g.strength[m];
        for (std::size_t i = 0; i < n; ++i) {
            Real dx = qx[i] - cx, dy = qy[i] - cy, dz = qz[i] - cz;
            Real u = (dx * dx + dy * dy + dz * dz) * invR2;
            Real w = u < uCut ? s : Real(0);
            acc[i] += w * K(std::min(u, uCut));
        }
    }
}

void batchPrims(const Tape& t, const PrimGroup& g, const Vec3* pts, std::size_t n, Real* out) {
    if (!g.bvh.empty() || g.op != GroupOp::Sum) {
        for (std::size_t i = 0; i < n; ++i) out[i] = evalPrims(t, g, pts[i], nullptr);
        return;
    }
    Real qx[kChunk], qy[kChunk], qz[kChunk];
    for (std::size_t i = 0; i < n; ++i) {
        Vec3 q = toFrame(t, g.frame, pts[i]);
        qx[i] = q.x();
        qy[i] = q.y();
        qz[i] = q.z();
        out[i] = 0;
    }
    for (const PrimGroup::Run& run : g.runs) {
        const Kernel& k = g.kernels[g.kernel[run.begin]];
        if (g.skel[run.begin] == SkeletonType::Point) {
            if (k.type == KernelType::Wyvill) {
                accumulatePointRun(g, run, qx, qy, qz, n, out, [](Real u) {
                    return 1 + u * (Real(-22) / 9 + u * (Real(17) / 9 + u * (Real(-4) / 9)));
                });
                continue;
            }
            if (k.type == KernelType::Poly && k.exponent <= 4) {
                int e = k.exponent;
                accumulatePointRun(g, run, qx, qy, qz, n, out, [e](Real u) {
                    Real w = 1 - u, r = w;
                    if (e >= 2) r *= w;
                    if (e >= 3) r *= w;
                    if (e >= 4) r *= w;
                    return r;
                });
                continue;
            }
            accumulatePointRun(g, run, qx, qy, qz, n, out, [&k](Real u) { return k.valueSq(u); });
            continue;
        }
        // Other skeletons: distance per member and point
        for (std::uint32_t m = run.begin; m < run.end; ++m) {
            for (std::size_t i = 0; i < n; ++i) {
                Vec3 c;
                Real u = g.distanceSquared(m, Vec3(qx[i], qy[i], qz[i]), c) * g.invR2[m];
                if (u < g.uCut[m]) out[i] += g.strength[m] * k.valueSq(u);
            }
        }
    }
}

void batchTape(const ProgramData& d, const Vec3* pts, std::size_t n, Real* out, EvalScratch& s) {
    const Tape& t = *d.tapes[0];
    Level& L = s.level(0);
    if (L.bv.size() < std::size_t(t.registers) * kChunk) L.bv.resize(std::size_t(t.registers) * kChunk);
    const Real twoIso = 2 * d.params.iso;
    for (std::size_t base = 0; base < n; base += kChunk) {
        std::size_t m = std::min(kChunk, n - base);
        const Vec3* p = pts + base;
        for (const Clause& c : t.clauses) {
            Real* o = L.bv.data() + std::size_t(c.out) * kChunk;
            const Real* a = L.bv.data() + std::size_t(c.a) * kChunk;
            const Real* b = L.bv.data() + std::size_t(c.b) * kChunk;
            switch (c.op) {
                case Op::Const:
                    for (std::size_t i = 0; i < m; ++i) o[i] = t.constants[c.a];
                    break;
                case Op::Prims: batchPrims(t, t.prims[c.a], p, m, o); break;
                case Op::Instances:
                    for (std::size_t i = 0; i < m; ++i)
                        o[i] = evalInstGroup(d, t.instGroups[c.a], p[i], nullptr, s, 0);
                    break;
                case Op::Call:
                    for (std::size_t i = 0; i < m; ++i)
                        o[i] = evalInstance(d, (*d.instances)[c.a], p[i], nullptr, s, 0);
                    break;
                case Op::Implicit: {
                    const ImplicitLeaf& leaf = t.implicits[c.a];
                    for (std::size_t i = 0; i < m; ++i)
                        o[i] = d.params.iso - leaf.shape.value(toFrame(t, leaf.frame, p[i]));
                    break;
                }
                case Op::Add:
                    for (std::size_t i = 0; i < m; ++i) o[i] = a[i] + b[i];
                    break;
                case Op::Max:
                    for (std::size_t i = 0; i < m; ++i) o[i] = b[i] > a[i] ? b[i] : a[i];
                    break;
                case Op::Min:
                    for (std::size_t i = 0; i < m; ++i) o[i] = b[i] < a[i] ? b[i] : a[i];
                    break;
                case Op::Diff:
                    for (std::size_t i = 0; i < m; ++i) {
                        Real r = twoIso - b[i];
                        o[i] = r < a[i] ? r : a[i];
                    }
                    break;
                case Op::Reflect:
                    for (std::size_t i = 0; i < m; ++i) o[i] = twoIso - a[i];
                    break;
                case Op::Copy:
                    for (std::size_t i = 0; i < m; ++i) o[i] = a[i];
                    break;
            }
        }
        const Real* r = L.bv.data() + std::size_t(t.result) * kChunk;
        std::copy(r, r + m, out + base);
    }
}

// ---------------------------------------------------------------------------------------------
// Interval and Lipschitz bounds

Interval boundTape(const ProgramData& d, std::uint32_t tape, const AABB& box, EvalScratch& s,
                   int depth, std::vector<Interval>* perClause = nullptr);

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
        case Op::Add: return iv[c.a] + iv[c.b];
        case Op::Max: return max(iv[c.a], iv[c.b]);
        case Op::Min: return min(iv[c.a], iv[c.b]);
        case Op::Diff: return min(iv[c.a], twoIso - iv[c.b]);
        case Op::Reflect: return twoIso - iv[c.a];
        case Op::Copy: return iv[c.a];
    }
    return Interval::entire();
}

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

Real lipTape(const ProgramData& d, std::uint32_t tape, const AABB& box, EvalScratch& s, int depth);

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

}  // namespace

// ---------------------------------------------------------------------------------------------
// Specialisation

namespace {

struct Val {
    bool isConst = true;
    Real c = 0;
    std::uint32_t reg = 0;
};

/// Removes clauses whose results are not needed and renumbers registers with reuse.
void compactTape(Tape& t) {
    std::size_t n = t.clauses.size();
    std::vector<char> live(n, 0);
    std::vector<char> needed(t.registers, 0);
    needed[t.result] = 1;
    // Every register is written once in a fresh tape, so liveness is a backward scan.
    for (std::size_t i = n; i-- > 0;) {
        const Clause& c = t.clauses[i];
        if (!needed[c.out]) continue;
        live[i] = 1;
        switch (c.op) {
            case Op::Add:
            case Op::Max:
            case Op::Min:
            case Op::Diff: needed[c.a] = needed[c.b] = 1; break;
            case Op::Reflect:
            case Op::Copy: needed[c.a] = 1; break;
            default: break;
        }
    }
    // Last use of each register, then linear-scan allocation.
    std::vector<std::size_t> lastUse(t.registers, 0);
    for (std::size_t i = 0; i < n; ++i) {
        if (!live[i]) continue;
        const Clause& c = t.clauses[i];
        lastUse[c.out] = std::max(lastUse[c.out], i);
        switch (c.op) {
            case Op::Add:
            case Op::Max:
            case Op::Min:
            case Op::Diff: lastUse[c.a] = i; lastUse[c.b] = i; break;
            case Op::Reflect:
            case Op::Copy: lastUse[c.a] = i; break;
            default: break;
        }
    }
    lastUse[t.result] = n;
    std::vector<std::uint32_t> map(t.registers, 0), freeRegs;
    std::uint32_t count = 0;
    std::vector<Clause> out;
    for (std::size_t i = 0; i < n; ++i) {
        if (!live[i]) continue;
        Clause c = t.clauses[i];
        bool binary = c.op == Op::Add || c.op == Op::Max || c.op == Op::Min || c.op == Op::Diff;
        bool unary = c.op == Op::Reflect || c.op == Op::Copy;
        if (binary || unary) c.a = map[c.a];
        if (binary) c.b = map[c.b];
        // Operands whose last use is here free their registers before the result is placed.
        if ((binary || unary) && lastUse[t.clauses[i].a] == i) freeRegs.push_back(c.a);
        if (binary && lastUse[t.clauses[i].b] == i && t.clauses[i].b != t.clauses[i].a)
            freeRegs.push_back(c.b);
        std::uint32_t r;
        if (!freeRegs.empty()) {
            r = freeRegs.back();
            freeRegs.pop_back();
        } else {
            r = count++;
        }
        map[t.clauses[i].out] = r;
        c.out = r;
        out.push_back(c);
    }
    t.result = map[t.result];
    t.clauses = std::move(out);
    t.registers = std::max<std::uint32_t>(count, 1);
}

Tape specializeTape(const ProgramData& d, const Tape& t, const AABB& box, EvalScratch& s) {
    std::vector<Interval> iv;
    boundTape(d, 0, box, s, 0, &iv);
    Tape nt;
    nt.frames = t.frames;
    nt.implicits = t.implicits;
    nt.support = t.support.intersection(box);
    std::vector<Val> cur(t.registers);
    std::vector<Interval> curIv(t.registers);
    std::uint32_t fresh = 0;
    auto emit = [&](Op op, std::uint32_t a, std::uint32_t b) {
        nt.clauses.push_back(Clause{op, fresh, a, b});
        return fresh++;
    };
    auto materialise = [&](const Val& v) -> std::uint32_t {
        if (!v.isConst) return v.reg;
        nt.constants.push_back(v.c);
        return emit(Op::Const, std::uint32_t(nt.constants.size() - 1), 0);
    };
    auto reg = [](std::uint32_t r) {
        Val v;
        v.isConst = false;
        v.reg = r;
        return v;
    };
    auto constant = [](Real c) {
        Val v;
        v.c = c;
        return v;
    };
    const Real twoIso = 2 * d.params.iso;
    for (std::size_t i = 0; i < t.clauses.size(); ++i) {
        const Clause& c = t.clauses[i];
        Interval I = iv[i];
        Val result;
        switch (c.op) {
            case Op::Const: result = constant(t.constants[c.a]); break;
            case Op::Prims: {
                const PrimGroup& g = t.prims[c.a];
                AABB qbox = g.frame == 0 ? box : box.transformed(t.frames[g.frame].localFromTape);
                std::vector<std::uint32_t> keep;
                auto consider = [&](std::uint32_t m) {
                    if (!g.boxes[m].overlaps(qbox)) return;
                    bool reaches;
                    memberRange(g, m, qbox, reaches);
                    if (reaches) keep.push_back(m);
                };
                if (g.bvh.empty()) {
                    for (std::uint32_t m = 0; m < g.size(); ++m) consider(m);
                } else {
                    g.bvh.forEachOverlapping(qbox, consider);
                    std::sort(keep.begin(), keep.end());  // keep the runs' order
                }
                if (keep.empty()) {
                    result = constant(0);
                } else {
                    // A specialised program serves batches in its box: brute force over its members
                    // vectorises and beats a BVH walk per point up to a few thousand members.
                    nt.prims.push_back(g.subset(keep, 2048));
                    result = reg(emit(Op::Prims, std::uint32_t(nt.prims.size() - 1), 0));
                }
                break;
            }
            case Op::Instances: {
                const InstGroup& g = t.instGroups[c.a];
                const std::vector<Instance>& insts = *d.instances;
                InstGroup ng;
                ng.op = g.op;
                ng.totalMembers = g.totalMembers;
                for (std::uint32_t m = 0; m < g.instances.size(); ++m)
                    if (insts[g.instances[m]].box.overlaps(box)) {
                        ng.instances.push_back(g.instances[m]);
                        ng.boxes.push_back(g.boxes[m]);
                    }
                ng.includeZero = g.includeZero || ng.instances.size() < g.instances.size();
                if (ng.instances.empty()) {
                    result = constant(0);
                } else {
                    if (ng.instances.size() > 8) ng.bvh.build(ng.boxes, 4);
                    nt.instGroups.push_back(std::move(ng));
                    result = reg(emit(Op::Instances, std::uint32_t(nt.instGroups.size() - 1), 0));
                }
                break;
            }
            case Op::Call: result = reg(emit(Op::Call, c.a, 0)); break;
            case Op::Implicit: result = reg(emit(Op::Implicit, c.a, 0)); break;
            case Op::Add: {
                const Val &a = cur[c.a], &b = cur[c.b];
                if (a.isConst && b.isConst) result = constant(a.c + b.c);
                else if (a.isConst && a.c == 0) result = b;
                else if (b.isConst && b.c == 0) result = a;
                else result = reg(emit(Op::Add, materialise(a), materialise(b)));
                break;
            }
            case Op::Max:
            case Op::Min: {
                const Val &a = cur[c.a], &b = cur[c.b];
                const Interval &Ia = curIv[c.a], &Ib = curIv[c.b];
                bool isMax = c.op == Op::Max;
                if (a.isConst && b.isConst) {
                    result = constant(isMax ? (b.c > a.c ? b.c : a.c) : (b.c < a.c ? b.c : a.c));
                } else if (isMax ? Ia.lo >= Ib.hi : Ia.hi <= Ib.lo) {
                    result = a;  // a dominates (and wins ties)
                } else if (isMax ? Ib.lo > Ia.hi : Ib.hi < Ia.lo) {
                    result = b;
                } else {
                    result = reg(emit(c.op, materialise(a), materialise(b)));
                }
                break;
            }
            case Op::Diff: {
                const Val &a = cur[c.a], &b = cur[c.b];
                const Interval& Ia = curIv[c.a];
                Interval Ir = Interval(twoIso) - curIv[c.b];
                if (a.isConst && b.isConst) {
                    Real r = twoIso - b.c;
                    result = constant(r < a.c ? r : a.c);
                } else if (Ia.hi <= Ir.lo) {
                    result = a;
                } else if (Ir.hi < Ia.lo) {
                    result = b.isConst ? constant(twoIso - b.c) : reg(emit(Op::Reflect, b.reg, 0));
                } else {
                    result = reg(emit(Op::Diff, materialise(a), materialise(b)));
                }
                break;
            }
            case Op::Reflect: {
                const Val& a = cur[c.a];
                result = a.isConst ? constant(twoIso - a.c) : reg(emit(Op::Reflect, a.reg, 0));
                break;
            }
            case Op::Copy: result = cur[c.a]; break;
        }
        cur[c.out] = result;
        curIv[c.out] = I;
    }
    Val r = cur[t.result];
    nt.registers = fresh + 1;
    nt.result = materialise(r);
    nt.registers = fresh;
    compactTape(nt);
    return nt;
}

}  // namespace

}  // namespace detail

Program specialize(const Program& program, const AABB& box) {
    const detail::ProgramData& src = program.data();
    detail::EvalScratch scratch;
    auto data = std::make_shared<detail::ProgramData>();
    data->params = src.params;
    data->tapes = src.tapes;
    data->tapes[0] = std::make_shared<const detail::Tape>(
        detail::specializeTape(src, *src.tapes[0], box, scratch));
    data->instances = src.instances;
    data->bounds = src.bounds;
    data->support = src.support;
    data->extent = src.extent;
    data->scale = src.scale;
    data->lipschitz = src.lipschitz;
    return Program(data);
}

// ---------------------------------------------------------------------------------------------
// Evaluator

Evaluator::Evaluator(const Program& program)
    : m_program(program), m_scratch(std::make_unique<detail::EvalScratch>()) {
    if (!program.valid()) throw std::invalid_argument("Evaluator: empty program");
}
Evaluator::~Evaluator() = default;

void Evaluator::setProgram(const Program& program) {
    if (!program.valid()) throw std::invalid_argument("Evaluator: empty program");
    m_program = program;
}
Evaluator::Evaluator(Evaluator&&) noexcept = default;
Evaluator& Evaluator::operator=(Evaluator&&) noexcept = default;

Real Evaluator::value(const Vec3& p) {
    ++m_evaluations;
    return detail::evalTape(m_program.data(), 0, p, nullptr, *m_scratch, 0);
}

Real Evaluator::valueAndGradient(const Vec3& p, Vec3& gradient) {
    ++m_evaluations;
    return detail::evalTape(m_program.data(), 0, p, &gradient, *m_scratch, 0);
}

Vec3 Evaluator::centralGradient(const Vec3& p) {
    // h = cbrt(eps) * scale balances rounding (eps |f| / h) against truncation (h^2 f''' / 6).
    const Real h = std::cbrt(std::numeric_limits<Real>::epsilon()) * m_program.scale();
    Vec3 g;
    for (int i = 0; i < 3; ++i) {
        Vec3 a = p, b = p;
        a[i] += h;  // the step actually taken is (a_i - b_i), representable by construction
        b[i] -= h;
        g[i] = (value(a) - value(b)) / (a[i] - b[i]);
    }
    return g;
}

void Evaluator::values(const Vec3* points, std::size_t n, Real* out) {
    m_evaluations += n;
    detail::batchTape(m_program.data(), points, n, out, *m_scratch);
}

void Evaluator::valuesAndGradients(const Vec3* points, std::size_t n, Real* out, Vec3* grads) {
    m_evaluations += n;
    for (std::size_t i = 0; i < n; ++i)
        out[i] = detail::evalTape(m_program.data(), 0, points[i], &grads[i], *m_scratch, 0);
}

void Evaluator::valuesInBox(const AABB& box, const Vec3* points, std::size_t n, Real* out) {
    m_evaluations += n;
    Program sp = specialize(m_program, box);
    detail::batchTape(sp.data(), points, n, out, *m_scratch);
}

Interval Evaluator::bound(const AABB& box) {
    return detail::boundTape(m_program.data(), 0, box, *m_scratch, 0);
}

Real Evaluator::lipschitz(const AABB& box) {
    return detail::lipTape(m_program.data(), 0, box, *m_scratch, 0);
}

}  // namespace blobtree
