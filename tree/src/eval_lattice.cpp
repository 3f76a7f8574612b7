// Values on a regular lattice of points (the grid samples of meshing): splatted member by
// member where the root tape is a sum of point members, else in batches of 4^3 sub-blocks.

#include "eval_common.h"
#include "point_kernels.h"

#include <algorithm>
#include <cmath>

namespace blobtree::detail {

namespace {

/// The lattice: coordinates X[a][i] = origin_a + h (base_a + i), i in [0, n).
struct Lattice {
    int n = 0;
    Real h = 1;
    std::vector<Real> x[3];
    AABB box;  ///< the lattice points' bounds

    Lattice(const Vec3& origin, Real step, const std::int32_t base[3], int count) : n(count), h(step) {
        for (int a = 0; a < 3; ++a) {
            x[a].resize(std::size_t(n));
            for (int i = 0; i < n; ++i) x[a][std::size_t(i)] = origin[a] + h * Real(base[a] + i);
        }
        box = AABB(Vec3(x[0].front(), x[1].front(), x[2].front()),
                   Vec3(x[0].back(), x[1].back(), x[2].back()));
    }

    /// Indices i with |x[a][i] - c| possibly <= r (one more each side than the division says).
    bool range(int a, Real c, Real r, int& lo, int& hi) const {
        Real t0 = (c - r - x[a][0]) / h - 1, t1 = (c + r - x[a][0]) / h + 1;
        if (!(t1 >= 0) || !(t0 <= Real(n - 1))) return false;
        lo = t0 <= 0 ? 0 : int(t0);
        hi = t1 >= Real(n - 1) ? n - 1 : int(t1);
        return lo <= hi;
    }
};

/// Adds s K(|p - c|^2 invR2) at the lattice points within the member's support (radius
/// reach >= R aCut): u is clamped to the cut and the strength masked, so points outside the
/// support add exactly 0.
template <typename KernelFn>
inline void splatPoint(const Lattice& L, Real* __restrict acc, const Vec3& c, Real invR2,
                       Real uCut, Real s, Real reach, KernelFn K) {
    int i0, i1, j0, j1, k0, k1;
    if (!L.range(0, c.x(), reach, i0, i1) || !L.range(1, c.y(), reach, j0, j1) ||
        !L.range(2, c.z(), reach, k0, k1))
        return;
    const int n = L.n;
    const Real* __restrict zs = L.x[2].data();
    const Real cz = c.z();
    for (int i = i0; i <= i1; ++i) {
        Real dx = L.x[0][std::size_t(i)] - c.x();
        Real dx2 = dx * dx;
        if (!(dx2 * invR2 < uCut)) continue;
        for (int j = j0; j <= j1; ++j) {
            Real dy = L.x[1][std::size_t(j)] - c.y();
            Real dxy = dx2 + dy * dy;
            if (!(dxy * invR2 < uCut)) continue;
            Real* __restrict row = acc + (std::size_t(i) * std::size_t(n) + std::size_t(j)) * std::size_t(n);
            for (int k = k0; k <= k1; ++k) {
                Real dz = zs[k] - cz;
                Real u = (dxy + dz * dz) * invR2;
                Real w = u < uCut ? s : Real(0);
                row[k] += w * K(std::min(u, uCut));
            }
        }
    }
}

bool splattable(const Tape& t) {
    for (const Clause& c : t.clauses) {
        switch (c.op) {
            case Op::Const:
            case Op::Add:
            case Op::Copy: break;
            case Op::Prims: {
                const PrimGroup& g = t.prims[c.a];
                if (g.op != GroupOp::Sum || g.frame != 0) return false;
                for (const PrimGroup::Run& r : g.runs)
                    if (g.skel[r.begin] != SkeletonType::Point) return false;
                break;
            }
            case Op::Particles:
                if (t.particles[c.a]->frame != 0) return false;
                break;
            case Op::Instances:
            case Op::Call:
            case Op::Implicit:
            case Op::Max:
            case Op::Min:
            case Op::Diff:
            case Op::Reflect: return false;
        }
    }
    return true;
}

void splatGroup(const Lattice& L, const PrimGroup& g, Real* acc) {
    for (const PrimGroup::Run& run : g.runs) {
        const Kernel& k = g.kernels[g.kernel[run.begin]];
        withPointKernel(k, [&](auto K) {
            for (std::uint32_t m = run.begin; m < run.end; ++m) {
                const Vec3& c = g.table<PointSkeleton>()[g.skelIndex[m]].center;
                Real reach = (g.boxes[m].hi.x() - g.boxes[m].lo.x()) / 2;
                splatPoint(L, acc, c, g.invR2[m], g.uCut[m], g.strength[m], reach, K);
            }
        });
    }
}

void splatParticles(const Lattice& L, const ParticleGroup& g, Real* acc) {
    if (g.size() == 0 || !g.support.overlaps(L.box)) return;
    AABB wide(L.box.lo - Vec3::Constant(g.reach), L.box.hi + Vec3::Constant(g.reach));
    withPointKernel(g.kernel, [&](auto K) {
        g.grid.forEachRange(wide, [&](std::uint32_t b, std::uint32_t e) {
            for (std::uint32_t j = b; j < e; ++j) {
                Real r = g.R(j);
                Real invR2 = g.radius.empty() ? g.uniformInvR2 : 1 / (r * r);
                splatPoint(L, acc, g.pos[j], invR2, g.uCut, g.s(j), g.halfWidth(j), K);
            }
        });
    });
}

}  // namespace

void latticeTape(const ProgramData& d, const Vec3& origin, Real h, const std::int32_t base[3],
                 int n, Real* out, EvalScratch& s) {
    const Tape& t = *d.tapes[0];
    const std::size_t count = std::size_t(n) * std::size_t(n) * std::size_t(n);
    if (splattable(t)) {
        Lattice L(origin, h, base, n);
        Level& lv = s.level(0);
        if (lv.bv.size() < std::size_t(t.registers) * count) lv.bv.resize(std::size_t(t.registers) * count);
        auto reg = [&](std::uint32_t r) { return lv.bv.data() + std::size_t(r) * count; };
        for (const Clause& c : t.clauses) {
            Real* o = reg(c.out);
            switch (c.op) {
                case Op::Const: std::fill(o, o + count, t.constants[c.a]); break;
                case Op::Add: {
                    const Real *a = reg(c.a), *b = reg(c.b);
                    for (std::size_t i = 0; i < count; ++i) o[i] = a[i] + b[i];
                    break;
                }
                case Op::Copy: std::copy(reg(c.a), reg(c.a) + count, o); break;
                case Op::Prims:
                    std::fill(o, o + count, Real(0));
                    splatGroup(L, t.prims[c.a], o);
                    break;
                case Op::Particles:
                    std::fill(o, o + count, Real(0));
                    splatParticles(L, *t.particles[c.a], o);
                    break;
                default: break;  // not splattable (checked above)
            }
        }
        std::copy(reg(t.result), reg(t.result) + count, out);
        return;
    }
    // Batches of 4^3 sub-blocks (one evaluator chunk each, so that the point members whose
    // support misses a sub-block are skipped for it)
    std::vector<Vec3> pts(count);
    std::vector<std::size_t> order(count);
    std::vector<Real> vals(count);
    std::size_t k = 0;
    const int sub = n % 4 == 0 ? 4 : n;
    for (int bx = 0; bx < n; bx += sub)
        for (int by = 0; by < n; by += sub)
            for (int bz = 0; bz < n; bz += sub)
                for (int x = bx; x < bx + sub; ++x)
                    for (int y = by; y < by + sub; ++y)
                        for (int z = bz; z < bz + sub; ++z) {
                            order[k] = (std::size_t(x) * std::size_t(n) + std::size_t(y)) *
                                           std::size_t(n) +
                                       std::size_t(z);
                            pts[k++] = origin + h * Vec3(Real(base[0] + x), Real(base[1] + y),
                                                         Real(base[2] + z));
                        }
    batchTape(d, pts.data(), count, vals.data(), s);
    for (std::size_t i = 0; i < count; ++i) out[order[i]] = vals[i];
}

}  // namespace blobtree::detail
