// Batch evaluation of compiled programs: chunks of kChunk points per pass over the clauses,
// registers in structure-of-arrays form, sum groups as vectorised member-outer loops.

#include "eval_common.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <type_traits>

namespace blobtree::detail {

namespace {

/// The bounding box of a chunk of frame points.
struct ChunkBox {
    Real lo[3], hi[3];

    /// Squared distance from @p c to the box. Rounding is monotone, so it is at most the
    /// computed squared distance to any point of the chunk.
    Real distanceSquared(const Vec3& c) const {
        Real d2 = 0;
        for (int a = 0; a < 3; ++a) {
            Real d = c[a] < lo[a] ? lo[a] - c[a] : c[a] > hi[a] ? c[a] - hi[a] : Real(0);
            d2 += d * d;
        }
        return d2;
    }
};

/// The chunk's points @p pts in group @p g's frame (@p qx, @p qy, @p qz) and their bounding box;
/// the whole space if a coordinate is NaN (the members then give NaN there, as without the box).
ChunkBox toFrameChunk(const Tape& t, const PrimGroup& g, const Vec3* pts, std::size_t n, Real* qx,
                      Real* qy, Real* qz) {
    ChunkBox box{{kInfinity, kInfinity, kInfinity}, {-kInfinity, -kInfinity, -kInfinity}};
    bool nan = false;
    for (std::size_t i = 0; i < n; ++i) {
        Vec3 q = toFrame(t, g.frame, pts[i]);
        qx[i] = q.x();
        qy[i] = q.y();
        qz[i] = q.z();
        for (int a = 0; a < 3; ++a) {
            box.lo[a] = std::min(box.lo[a], q[a]);
            box.hi[a] = std::max(box.hi[a], q[a]);
            nan |= std::isnan(q[a]);
        }
    }
    if (nan)
        for (int a = 0; a < 3; ++a) {
            box.lo[a] = -kInfinity;
            box.hi[a] = kInfinity;
        }
    return box;
}

/// Calls @p body(cx, cy, cz, invR2, uCut, strength) for the point members of @p run whose
/// support reaches @p box (the others add exactly 0 at the chunk's points).
template <typename Body>
void forMembersInReach(const PrimGroup& g, const PrimGroup::Run& run, const ChunkBox& box,
                       Body body) {
    for (std::uint32_t m = run.begin; m < run.end; ++m) {
        const Vec3& c = g.table<PointSkeleton>()[g.skelIndex[m]].center;
        const Real invR2 = g.invR2[m], uCut = g.uCut[m];
        if (!(box.distanceSquared(c) * invR2 < uCut)) continue;
        body(c.x(), c.y(), c.z(), invR2, uCut, g.strength[m]);
    }
}

/// Sum over a run of point primitives with one kernel, for a chunk of frame points in
/// @p box: the innermost loop of sampling, written so the compiler can vectorise it.
template <typename KernelFn>
void accumulatePointRun(const PrimGroup& g, const PrimGroup::Run& run, const Real* __restrict qx,
                        const Real* __restrict qy, const Real* __restrict qz, std::size_t n,
                        const ChunkBox& box, Real* __restrict acc, KernelFn K) {
    // Branch-free: u is clamped to the cut (keeping K finite) and the contribution masked, so
    // that points outside the support add exactly 0.
    forMembersInReach(g, run, box, [&](Real cx, Real cy, Real cz, Real invR2, Real uCut, Real s) {
        for (std::size_t i = 0; i < n; ++i) {
            Real dx = qx[i] - cx, dy = qy[i] - cy, dz = qz[i] - cz;
            Real u = (dx * dx + dy * dy + dz * dz) * invR2;
            Real w = u < uCut ? s : Real(0);
            acc[i] += w * K(std::min(u, uCut));
        }
    });
}

void batchPrims(const Tape& t, const PrimGroup& g, const Vec3* pts, std::size_t n, Real* out) {
    if (!g.bvh.empty() || g.op != GroupOp::Sum) {
        for (std::size_t i = 0; i < n; ++i) out[i] = evalPrims(t, g, pts[i], nullptr);
        return;
    }
    Real qx[kChunk], qy[kChunk], qz[kChunk];
    const ChunkBox box = toFrameChunk(t, g, pts, n, qx, qy, qz);
    std::fill(out, out + n, Real(0));
    for (const PrimGroup::Run& run : g.runs) {
        const Kernel& k = g.kernels[g.kernel[run.begin]];
        if (g.skel[run.begin] == SkeletonType::Point) {
            if (k.type == KernelType::Wyvill) {
                accumulatePointRun(g, run, qx, qy, qz, n, box, out, [](Real u) {
                    return 1 + u * (Real(-22) / 9 + u * (Real(17) / 9 + u * (Real(-4) / 9)));
                });
                continue;
            }
            if (k.type == KernelType::Poly && k.exponent <= 4) {
                int e = k.exponent;
                accumulatePointRun(g, run, qx, qy, qz, n, box, out, [e](Real u) {
                    Real w = 1 - u, r = w;
                    if (e >= 2) r *= w;
                    if (e >= 3) r *= w;
                    if (e >= 4) r *= w;
                    return r;
                });
                continue;
            }
            if (k.type == KernelType::CubicSpline) {
                // Kernel::valueSq for u <= uCut = 1, to the last bit: the same branch-free
                // function of a = sqrt(u). This file is compiled without errno for the math
                // functions (tree/CMakeLists.txt), so that sqrt is the vector instruction.
                accumulatePointRun(g, run, qx, qy, qz, n, box, out,
                                   [](Real u) { return cubicSplinePieces(std::sqrt(u)); });
                continue;
            }
            accumulatePointRun(g, run, qx, qy, qz, n, box, out,
                               [&k](Real u) { return k.valueSq(u); });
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

/// Sum over a run of point primitives with one kernel, with gradients, for a chunk of frame
/// points in @p box. Term by term as evalPrims (same value, derivative and order of sums).
/// With @p finiteAtCut (K and dK finite at the cut) the loop is branch-free: u is clamped to
/// the cut and the strength masked, so that points outside the support add exactly 0.
template <bool finiteAtCut, typename KernelFn>
void accumulatePointRunGradient(const PrimGroup& g, const PrimGroup::Run& run,
                                const Real* __restrict qx, const Real* __restrict qy,
                                const Real* __restrict qz, std::size_t n, const ChunkBox& box,
                                Real* __restrict acc, Real* __restrict gx, Real* __restrict gy,
                                Real* __restrict gz, KernelFn K) {
    forMembersInReach(g, run, box, [&](Real cx, Real cy, Real cz, Real invR2, Real uCut, Real s) {
        for (std::size_t i = 0; i < n; ++i) {
            Real dx = qx[i] - cx, dy = qy[i] - cy, dz = qz[i] - cz;
            Real u = (dx * dx + dy * dy + dz * dz) * invR2;
            if constexpr (finiteAtCut) {
                Real w = u < uCut ? s : Real(0);
                Real wg = u > 0 ? w : Real(0);  // no gradient term at the centre
                Real dK;
                acc[i] += w * K(std::min(u, uCut), dK);
                Real f = wg * dK * 2 * invR2;
                gx[i] += f * dx;
                gy[i] += f * dy;
                gz[i] += f * dz;
            } else {
                if (!(u < uCut)) continue;
                Real dK;
                acc[i] += s * K(u, dK);
                if (u > 0) {
                    Real f = s * dK * 2 * invR2;
                    gx[i] += f * dx;
                    gy[i] += f * dy;
                    gz[i] += f * dz;
                }
            }
        }
    });
}

/// batchPrims with gradients (@p gx, @p gy, @p gz: the gradient's components).
void batchPrimsGradient(const Tape& t, const PrimGroup& g, const Vec3* pts, std::size_t n,
                        Real* out, Real* gx, Real* gy, Real* gz) {
    if (!g.bvh.empty() || g.op != GroupOp::Sum) {
        for (std::size_t i = 0; i < n; ++i) {
            Vec3 gr;
            out[i] = evalPrims(t, g, pts[i], &gr);
            gx[i] = gr.x();
            gy[i] = gr.y();
            gz[i] = gr.z();
        }
        return;
    }
    Real qx[kChunk], qy[kChunk], qz[kChunk];
    const ChunkBox box = toFrameChunk(t, g, pts, n, qx, qy, qz);
    for (Real* o : {out, gx, gy, gz}) std::fill(o, o + n, Real(0));
    for (const PrimGroup::Run& run : g.runs) {
        const Kernel& k = g.kernels[g.kernel[run.begin]];
        if (g.skel[run.begin] == SkeletonType::Point) {
            if (k.type == KernelType::Poly && k.exponent >= 1 && k.exponent <= 4) {
                // Kernel::valueDerivativeSq for u <= uCut = 1, the exponent a constant
                auto poly = [&](auto exponent) {
                    constexpr int e = decltype(exponent)::value;
                    accumulatePointRunGradient<true>(g, run, qx, qy, qz, n, box, out, gx, gy, gz,
                                                     [](Real u, Real& dK) {
                                                         Real p = 1 - u, q = 1;
                                                         for (int j = 1; j < e; ++j) q *= p;
                                                         dK = -e * q;
                                                         return q * p;
                                                     });
                };
                switch (k.exponent) {
                    case 1: poly(std::integral_constant<int, 1>()); break;
                    case 2: poly(std::integral_constant<int, 2>()); break;
                    case 3: poly(std::integral_constant<int, 3>()); break;
                    default: poly(std::integral_constant<int, 4>()); break;
                }
                continue;
            }
            accumulatePointRunGradient<false>(
                g, run, qx, qy, qz, n, box, out, gx, gy, gz,
                [&k](Real u, Real& dK) { return k.valueDerivativeSq(u, dK); });
            continue;
        }
        // Other skeletons: as evalPrims, member by member
        for (std::uint32_t m = run.begin; m < run.end; ++m) {
            for (std::size_t i = 0; i < n; ++i) {
                Vec3 q(qx[i], qy[i], qz[i]), c;
                Real u = g.distanceSquared(m, q, c) * g.invR2[m];
                if (!(u < g.uCut[m])) continue;
                Real dK;
                out[i] += g.strength[m] * k.valueDerivativeSq(u, dK);
                if (u > 0) {
                    Vec3 gm = (g.strength[m] * dK * 2 * g.invR2[m]) * (q - c);
                    gx[i] += gm.x();
                    gy[i] += gm.y();
                    gz[i] += gm.z();
                }
            }
        }
    }
    if (g.frame != 0) {
        const Mat3& M = t.frames[g.frame].gradientMap;
        for (std::size_t i = 0; i < n; ++i) {
            Vec3 gr = M * Vec3(gx[i], gy[i], gz[i]);
            gx[i] = gr.x();
            gy[i] = gr.y();
            gz[i] = gr.z();
        }
    }
}

}  // namespace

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
                case Op::Particles:
                    for (std::size_t i = 0; i < m; ++i)
                        o[i] = evalParticles(t, *t.particles[c.a], p[i], nullptr);
                    break;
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

void batchTapeGradients(const ProgramData& d, const Vec3* pts, std::size_t n, Real* out,
                        Vec3* grads, EvalScratch& s) {
    const Tape& t = *d.tapes[0];
    Level& L = s.level(0);
    const std::size_t regs = std::size_t(t.registers);
    if (L.bv.size() < regs * kChunk) L.bv.resize(regs * kChunk);
    if (L.bg.size() < 3 * regs * kChunk) L.bg.resize(3 * regs * kChunk);
    const Real twoIso = 2 * d.params.iso;
    Real* V = L.bv.data();
    Real* G = L.bg.data();
    // Register r: values V + r kChunk, gradient component a: G + (3 r + a) kChunk
    auto val = [&](std::uint32_t r) { return V + std::size_t(r) * kChunk; };
    auto grad = [&](std::uint32_t r, int a) {
        return G + (3 * std::size_t(r) + std::size_t(a)) * kChunk;
    };
    auto setPoint = [&](std::uint32_t r, std::size_t i, Real v, const Vec3& g) {
        val(r)[i] = v;
        for (int a = 0; a < 3; ++a) grad(r, a)[i] = g[a];
    };
    // Register out at point i takes register r's value and gradient (as evalTape's copy)
    auto copyPoint = [&](std::uint32_t to, std::uint32_t r, std::size_t i) {
        val(to)[i] = val(r)[i];
        for (int a = 0; a < 3; ++a) grad(to, a)[i] = grad(r, a)[i];
    };
    for (std::size_t base = 0; base < n; base += kChunk) {
        std::size_t m = std::min(kChunk, n - base);
        const Vec3* p = pts + base;
        for (const Clause& c : t.clauses) {
            switch (c.op) {
                case Op::Const:
                    for (std::size_t i = 0; i < m; ++i)
                        setPoint(c.out, i, t.constants[c.a], Vec3::Zero());
                    break;
                case Op::Prims:
                    batchPrimsGradient(t, t.prims[c.a], p, m, val(c.out), grad(c.out, 0),
                                       grad(c.out, 1), grad(c.out, 2));
                    break;
                case Op::Instances:
                    for (std::size_t i = 0; i < m; ++i) {
                        Vec3 g;
                        Real v = evalInstGroup(d, t.instGroups[c.a], p[i], &g, s, 0);
                        setPoint(c.out, i, v, g);
                    }
                    break;
                case Op::Call:
                    for (std::size_t i = 0; i < m; ++i) {
                        Vec3 g;
                        Real v = evalInstance(d, (*d.instances)[c.a], p[i], &g, s, 0);
                        setPoint(c.out, i, v, g);
                    }
                    break;
                case Op::Implicit: {
                    const ImplicitLeaf& leaf = t.implicits[c.a];
                    for (std::size_t i = 0; i < m; ++i) {
                        Vec3 gf;
                        Real v = d.params.iso -
                                 leaf.shape.valueAndGradient(toFrame(t, leaf.frame, p[i]), gf);
                        Vec3 g = leaf.frame == 0 ? Vec3(-gf)
                                                 : Vec3(-(t.frames[leaf.frame].gradientMap * gf));
                        setPoint(c.out, i, v, g);
                    }
                    break;
                }
                case Op::Particles:
                    for (std::size_t i = 0; i < m; ++i) {
                        Vec3 g;
                        Real v = evalParticles(t, *t.particles[c.a], p[i], &g);
                        setPoint(c.out, i, v, g);
                    }
                    break;
                case Op::Add:
                    for (std::size_t i = 0; i < m; ++i) val(c.out)[i] = val(c.a)[i] + val(c.b)[i];
                    for (int a = 0; a < 3; ++a)
                        for (std::size_t i = 0; i < m; ++i)
                            grad(c.out, a)[i] = grad(c.a, a)[i] + grad(c.b, a)[i];
                    break;
                case Op::Max:
                    for (std::size_t i = 0; i < m; ++i)
                        copyPoint(c.out, val(c.b)[i] > val(c.a)[i] ? c.b : c.a, i);
                    break;
                case Op::Min:
                    for (std::size_t i = 0; i < m; ++i)
                        copyPoint(c.out, val(c.b)[i] < val(c.a)[i] ? c.b : c.a, i);
                    break;
                case Op::Diff:
                    for (std::size_t i = 0; i < m; ++i) {
                        Real b = twoIso - val(c.b)[i];
                        if (b < val(c.a)[i]) {
                            val(c.out)[i] = b;
                            for (int a = 0; a < 3; ++a) grad(c.out, a)[i] = -grad(c.b, a)[i];
                        } else {
                            copyPoint(c.out, c.a, i);
                        }
                    }
                    break;
                case Op::Reflect:
                    for (std::size_t i = 0; i < m; ++i) {
                        val(c.out)[i] = twoIso - val(c.a)[i];
                        for (int a = 0; a < 3; ++a) grad(c.out, a)[i] = -grad(c.a, a)[i];
                    }
                    break;
                case Op::Copy:
                    for (std::size_t i = 0; i < m; ++i) copyPoint(c.out, c.a, i);
                    break;
            }
        }
        for (std::size_t i = 0; i < m; ++i) {
            out[base + i] = val(t.result)[i];
            grads[base + i] =
                Vec3(grad(t.result, 0)[i], grad(t.result, 1)[i], grad(t.result, 2)[i]);
        }
    }
}

}  // namespace blobtree::detail
