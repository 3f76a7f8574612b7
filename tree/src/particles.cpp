// Particle sets: the builder (validation, SPH weights), the cell grid, the compiled group and
// its evaluation at points and over boxes.

#include "eval_common.h"
#include "point_kernels.h"

#include <blobtree/detail/parallel.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace blobtree {

namespace detail {

namespace {

/// Sorts @p keys ascending and permutes @p idx alongside: least significant digit radix sort,
/// 11 bits a pass, over the bits that @p maxKey needs. Stable, O(N) per pass.
void radixSort(std::vector<std::uint64_t>& keys, std::vector<std::uint32_t>& idx,
               std::uint64_t maxKey) {
    const std::size_t n = keys.size();
    int bits = 0;
    while (bits < 64 && (maxKey >> bits) != 0) ++bits;
    constexpr int kDigit = 11;
    constexpr std::size_t kBuckets = std::size_t(1) << kDigit;
    std::vector<std::uint64_t> k2(n);
    std::vector<std::uint32_t> i2(n);
    std::vector<std::size_t> count(kBuckets);
    for (int shift = 0; shift < bits; shift += kDigit) {
        std::fill(count.begin(), count.end(), 0);
        for (std::size_t i = 0; i < n; ++i) ++count[(keys[i] >> shift) & (kBuckets - 1)];
        std::size_t sum = 0;
        for (std::size_t& c : count) {
            std::size_t t = c;
            c = sum;
            sum += t;
        }
        for (std::size_t i = 0; i < n; ++i) {
            std::size_t& slot = count[(keys[i] >> shift) & (kBuckets - 1)];
            k2[slot] = keys[i];
            i2[slot] = idx[i];
            ++slot;
        }
        keys.swap(k2);
        idx.swap(i2);
    }
}

}  // namespace

/// A factor >= 1 + gamma(n + 4): a sum of n non-negative terms, each with up to 3 roundings
/// of its own, times it, bounds the exact sum.
static Real sumRounding(std::size_t n) { return 1 + Real(n + 4) * Real(0x1p-52); }

std::vector<std::uint32_t> ParticleGrid::build(const std::vector<Vec3>& pos, Real cellSize) {
    const std::size_t n = pos.size();
    keys.clear();
    start.clear();
    AABB b;
    for (const Vec3& p : pos) b.extend(p);
    origin = n > 0 ? b.lo : Vec3::Zero();
    Real ext = n > 0 ? b.extent().maxCoeff() : 0;
    // At most 2^20 cells along an axis, so that a key fits in 63 bits
    cell = std::max(cellSize, ext / Real(1 << 20));
    if (!(cell > 0) || !std::isfinite(cell)) cell = 1;
    inv = 1 / cell;
    for (int a = 0; a < 3; ++a) {
        Real span = n > 0 ? (b.hi[a] - b.lo[a]) * inv : 0;
        dims[a] = std::min<std::int64_t>(std::int64_t(span) + 2, (std::int64_t(1) << 21));
    }
    std::vector<std::uint64_t> k(n);
    std::vector<std::uint32_t> order(n);
    parallelFor<std::size_t>(
        0, (n + 4095) / 4096,
        [&](std::size_t blk) {
            std::size_t e = std::min(n, (blk + 1) * 4096);
            for (std::size_t i = blk * 4096; i < e; ++i) {
                k[i] = key(coord(pos[i].x(), 0), coord(pos[i].y(), 1), coord(pos[i].z(), 2));
                order[i] = std::uint32_t(i);
            }
        },
        std::size_t(1));
    radixSort(k, order, key(dims[0] - 1, dims[1] - 1, dims[2] - 1));
    for (std::size_t i = 0; i < n; ++i)
        if (i == 0 || k[i] != k[i - 1]) {
            keys.push_back(k[i]);
            start.push_back(std::uint32_t(i));
        }
    start.push_back(std::uint32_t(n));
    keys.shrink_to_fit();
    start.shrink_to_fit();
    return order;
}

std::shared_ptr<const ParticleGroup> makeParticleGroup(const ParticleSet& set, std::uint32_t frame,
                                                       const FieldParams& params,
                                                       std::vector<std::uint32_t>* orderOut) {
    auto g = std::make_shared<ParticleGroup>();
    g->frame = frame;
    const std::size_t n = set.size();
    // One kernel: compact kernels do not depend on the strength; the non-compact ones are
    // only allowed with one strength for every particle (the builder checks).
    g->kernel = Kernel::resolve(set.input.kernel, set.uniformStrength() ? set.input.strength : 1,
                                params.threshold());
    g->uCut = g->kernel.aCut * g->kernel.aCut;
    g->uniformStrength = set.input.strength;
    g->uniformRadius = set.input.radius;
    g->uniformInvR2 = 1 / (set.input.radius * set.input.radius);
    g->reach = nextUp(set.maxRadius * g->kernel.aCut * (1 + gamma(2)));
    if (!(g->kernel.aCut > 0) || n == 0) return g;  // identically zero
    std::vector<std::uint32_t> order = g->grid.build(*set.input.positions, g->reach);
    if (orderOut) *orderOut = order;
    g->pos.resize(n);
    const bool perStrength = !set.uniformStrength(), perRadius = set.input.radii != nullptr;
    if (perStrength) g->strength.resize(n);
    if (perRadius) g->radius.resize(n);
    parallelFor<std::size_t>(
        0, (n + 4095) / 4096,
        [&](std::size_t blk) {
            std::size_t e = std::min(n, (blk + 1) * 4096);
            for (std::size_t i = blk * 4096; i < e; ++i) {
                std::uint32_t j = order[i];
                g->pos[i] = set.position(j);
                if (perStrength) g->strength[i] = set.strengthOf(j);
                if (perRadius) g->radius[i] = set.radiusOf(j);
            }
        },
        std::size_t(1));
    // Bounds over everything: each particle's contribution lies in s_j [K(aCut), K(0)]
    const Interval kr = g->kernel.range(0, g->kernel.aCut);
    const Real kl = g->kernel.lipschitz();
    if (!perStrength && !perRadius) {
        g->total = Interval(Real(n)) * (Interval(g->uniformStrength) * kr);  // n < 2^53: exact
        g->lipTotal = Real(n) * (std::fabs(g->uniformStrength) * kl / g->uniformRadius) *
                      sumRounding(1);
    } else {
        // Partial sums per block of 8192, in parallel; each block's interval sum is outward
        // rounded, so is their sum
        const std::size_t blocks = (n + 8191) / 8192;
        std::vector<Interval> totals(blocks, Interval(0));
        std::vector<Real> lips(blocks, 0);
        const ParticleGroup& G = *g;
        parallelFor<std::size_t>(
            0, blocks,
            [&](std::size_t b) {
                std::size_t e = std::min(n, (b + 1) * 8192);
                Interval t(0);
                Real l = 0;
                for (std::size_t i = b * 8192; i < e; ++i) {
                    t = t + Interval(G.s(i)) * kr;
                    l += std::fabs(G.s(i)) * kl / G.R(i);
                }
                totals[b] = t;
                lips[b] = l;
            },
            std::size_t(1));
        Interval total(0);
        Real lip = 0;
        for (std::size_t b = 0; b < blocks; ++b) {
            total = total + totals[b];
            lip += lips[b];
        }
        g->total = total;
        g->lipTotal = lip * sumRounding(n);
    }
    g->support = set.centres.inflated(g->reach);
    return g;
}

namespace {

/// Calls f(j) for the particles whose support box overlaps frame box @p qbox.
template <typename F>
void forParticlesNear(const ParticleGroup& g, const AABB& qbox, F&& f) {
    if (!g.support.overlaps(qbox)) return;
    AABB wide(qbox.lo - Vec3::Constant(g.reach), qbox.hi + Vec3::Constant(g.reach));
    g.grid.forEachRange(wide, [&](std::uint32_t b, std::uint32_t e) {
        for (std::uint32_t j = b; j < e; ++j) {
            Real h = g.halfWidth(j);
            AABB sb(g.pos[j] - Vec3::Constant(h), g.pos[j] + Vec3::Constant(h));
            if (sb.overlaps(qbox)) f(j);
        }
    });
}

/// Particles to visit for a box before the whole-set bound is used instead: a box holding more
/// (a large box of a descent, a long segment of a ray) is split by its caller anyway, and the
/// bound of a block of marching cubes inside a fluid would not exclude the surface.
constexpr std::size_t kGatherLimit = 512;

/// Number of particles in the grid ranges for @p qbox (widened by the reach), stopping once
/// it passes @p limit.
std::size_t candidates(const ParticleGroup& g, const AABB& qbox, std::size_t limit) {
    std::size_t c = 0;
    if (!g.support.overlaps(qbox)) return 0;
    AABB wide(qbox.lo - Vec3::Constant(g.reach), qbox.hi + Vec3::Constant(g.reach));
    g.grid.forEachRangeWhile(wide, [&](std::uint32_t b, std::uint32_t e) {
        c += e - b;
        return c <= limit;
    });
    return c;
}

/// True when particle j is certainly beyond reach of frame box @p qbox: its squared distance
/// over R^2 exceeds the cut by far more than the rounding of the distance range (no root).
bool certainlyOutOfReach(const ParticleGroup& g, std::size_t j, const AABB& qbox) {
    const Vec3& c = g.pos[j];
    Vec3 d = (qbox.lo - c).cwiseMax(c - qbox.hi).cwiseMax(Vec3::Zero());
    Real r = g.R(j);
    return d.squaredNorm() > g.uCut * (1 + Real(1e-12)) * (r * r);
}

Interval particleRange(const ParticleGroup& g, std::size_t j, const AABB& qbox, bool& reaches) {
    if (certainlyOutOfReach(g, j, qbox)) {
        reaches = false;
        return Interval(0);
    }
    Interval dr = PointSkeleton{g.pos[j]}.distanceRange(qbox);
    Real r = g.R(j);
    Real a0 = std::max(Real(0), nextDown(dr.lo / r)), a1 = nextUp(dr.hi / r);
    reaches = a0 < g.kernel.aCut;
    if (!reaches) return Interval(0);
    return Interval(g.s(j)) * g.kernel.range(a0, std::min(a1, kInfinity));
}

}  // namespace

Real evalParticles(const Tape& t, const ParticleGroup& g, const Vec3& p, Vec3* grad) {
    Vec3 q = toFrame(t, g.frame, p);
    Real acc = 0;
    Vec3 ga = Vec3::Zero();
    if (g.size() > 0 && g.support.contains(q)) {
        AABB box(q - Vec3::Constant(g.reach), q + Vec3::Constant(g.reach));
        const Kernel& k = g.kernel;
        const bool perR = !g.radius.empty(), perS = !g.strength.empty();
        g.grid.forEachRange(box, [&](std::uint32_t b, std::uint32_t e) {
            for (std::uint32_t j = b; j < e; ++j) {
                const Vec3& c = g.pos[j];
                Real invR2 = perR ? 1 / (g.radius[j] * g.radius[j]) : g.uniformInvR2;
                Real u = (q - c).squaredNorm() * invR2;
                if (!(u < g.uCut)) continue;
                Real s = perS ? g.strength[j] : g.uniformStrength;
                Real dK;
                acc += s * k.valueDerivativeSq(u, dK);
                if (grad && u > 0) ga += (s * dK * 2 * invR2) * (q - c);
            }
        });
    }
    if (grad) *grad = g.frame == 0 ? ga : Vec3(t.frames[g.frame].gradientMap * ga);
    return acc;
}

Interval boundParticles(const Tape& t, const ParticleGroup& g, const AABB& box) {
    AABB qbox = g.frame == 0 ? box : box.transformed(t.frames[g.frame].localFromTape);
    if (g.size() == 0 || !g.support.overlaps(qbox)) return Interval(0);
    if (candidates(g, qbox, kGatherLimit) > kGatherLimit) return g.total;
    Interval acc(0);
    forParticlesNear(g, qbox, [&](std::size_t j) {
        bool reaches;
        Interval r = particleRange(g, j, qbox, reaches);
        if (reaches) acc = acc + r;
    });
    return acc;
}

Real lipParticles(const Tape& t, const ParticleGroup& g, const AABB& box) {
    AABB qbox = g.frame == 0 ? box : box.transformed(t.frames[g.frame].localFromTape);
    if (g.size() == 0 || !g.support.overlaps(qbox)) return 0;
    Real f = g.frame == 0 ? 1 : t.frames[g.frame].norm;
    if (candidates(g, qbox, kGatherLimit) > kGatherLimit) return g.lipTotal * f;
    Real acc = 0;
    std::size_t terms = 0;
    forParticlesNear(g, qbox, [&](std::size_t j) {
        if (certainlyOutOfReach(g, j, qbox)) return;
        ++terms;
        Interval dr = PointSkeleton{g.pos[j]}.distanceRange(qbox);
        Real r = g.R(j);
        Real a0 = std::max(Real(0), nextDown(dr.lo / r)), a1 = nextUp(dr.hi / r);
        acc += std::fabs(g.s(j)) * g.kernel.lipschitz(a0, a1) / r;
    });
    return acc * f * sumRounding(terms);
}


namespace {

/// rho_j = sum_k K(|x_j - x_k|^2 / R_k^2) (unit strengths) for every particle of @p g, in g's
/// order: cell by cell, each particle against the contiguous slot ranges of the 3 x 3 rows of
/// neighbour cells (the cells are at least the largest support wide), in parallel over cells.
std::vector<Real> densities(const ParticleGroup& g) {
    const std::size_t n = g.size(), cells = g.grid.keys.size();
    std::vector<Real> rho(n, 0);
    const ParticleGrid& G = g.grid;
    // Structure of arrays for the inner loop: contiguous loads of each coordinate
    std::vector<Real> xs(n), ys(n), zs(n), inv(g.radius.empty() ? 0 : n);
    parallelFor<std::size_t>(
        0, (n + 4095) / 4096,
        [&](std::size_t blk) {
            std::size_t e = std::min(n, (blk + 1) * 4096);
            for (std::size_t i = blk * 4096; i < e; ++i) {
                xs[i] = g.pos[i].x();
                ys[i] = g.pos[i].y();
                zs[i] = g.pos[i].z();
                if (!inv.empty()) inv[i] = 1 / (g.radius[i] * g.radius[i]);
            }
        },
        std::size_t(1));
    const Real uCut = g.uCut, invR2u = g.uniformInvR2;
    // Cells within reach of a cell: span of them each side. A particle whose distance is
    // within the rounding of the cell coordinates of the reach may fall outside them; it
    // would add K(a) for a within 1e-15 of the support's end, below 1e-14 for every kernel.
    const std::int64_t span = std::max<std::int64_t>(1, std::int64_t(std::ceil(g.reach / G.cell)));
    auto rowRange = [&](std::uint64_t k0, std::uint64_t k1, std::uint32_t& b, std::uint32_t& e) {
        auto it = std::lower_bound(G.keys.begin(), G.keys.end(), k0);
        auto jt = it;
        while (jt != G.keys.end() && *jt <= k1) ++jt;
        if (jt == it) return false;
        b = G.start[std::size_t(it - G.keys.begin())];
        e = G.start[std::size_t(jt - G.keys.begin())];
        return true;
    };
    auto run = [&](auto K, auto perRadius) {
        constexpr bool perR = decltype(perRadius)::value;
        constexpr int kLanes = 4;  // partial sums: a fixed order the compiler can vectorise
        parallelFor<std::size_t>(
            0, (cells + 63) / 64,
            [&](std::size_t blk) {
                std::size_t ce = std::min(cells, (blk + 1) * 64);
                std::vector<std::uint32_t> rb, re;
                for (std::size_t c = blk * 64; c < ce; ++c) {
                    std::uint64_t key = G.keys[c];
                    std::int64_t ix = std::int64_t(key % std::uint64_t(G.dims[0]));
                    std::uint64_t rest = key / std::uint64_t(G.dims[0]);
                    std::int64_t iy = std::int64_t(rest % std::uint64_t(G.dims[1]));
                    std::int64_t iz = std::int64_t(rest / std::uint64_t(G.dims[1]));
                    int rows = 0;
                    rb.clear();
                    re.clear();
                    for (std::int64_t z = iz - span; z <= iz + span; ++z)
                        for (std::int64_t y = iy - span; y <= iy + span; ++y) {
                            if (z < 0 || y < 0 || z >= G.dims[2] || y >= G.dims[1]) continue;
                            std::uint64_t k0 = G.key(std::max<std::int64_t>(ix - span, 0), y, z);
                            std::uint64_t k1 =
                                G.key(std::min<std::int64_t>(ix + span, G.dims[0] - 1), y, z);
                            std::uint32_t b, e;
                            if (!rowRange(k0, k1, b, e)) continue;
                            rb.push_back(b);
                            re.push_back(e);
                            ++rows;
                        }
                    for (std::uint32_t j = G.start[c]; j < G.start[c + 1]; ++j) {
                        const Real xj = xs[j], yj = ys[j], zj = zs[j];
                        Real lane[kLanes] = {0, 0, 0, 0};
                        auto term = [&](std::uint32_t k) {
                            Real dx = xj - xs[k], dy = yj - ys[k], dz = zj - zs[k];
                            Real u = (dx * dx + dy * dy + dz * dz) * (perR ? inv[k] : invR2u);
                            return u < uCut ? K(std::min(u, uCut)) : Real(0);
                        };
                        for (int r = 0; r < rows; ++r) {
                            std::uint32_t k = rb[r];
                            for (; k + kLanes <= re[r]; k += kLanes)
                                for (int l = 0; l < kLanes; ++l) lane[l] += term(k + std::uint32_t(l));
                            for (; k < re[r]; ++k) lane[0] += term(k);
                        }
                        rho[j] = (lane[0] + lane[1]) + (lane[2] + lane[3]);
                    }
                }
            },
            std::size_t(1));
    };
    withPointKernel(g.kernel, [&](auto K) {
        if (inv.empty())
            run(K, std::false_type());
        else
            run(K, std::true_type());
    });
    return rho;
}

}  // namespace

std::vector<Real> sphDensities(const ParticleSet& unit) {
    std::vector<std::uint32_t> order;
    std::shared_ptr<const ParticleGroup> g = makeParticleGroup(unit, 0, FieldParams{}, &order);
    std::vector<Real> sorted = densities(*g), rho(sorted.size());
    for (std::size_t i = 0; i < sorted.size(); ++i) rho[order[i]] = sorted[i];
    return rho;
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// The builder

namespace {

std::string at(const char* array, std::size_t j) {
    return std::string(array) + "[" + std::to_string(j) + "]";
}

}  // namespace

Tree particles(ParticleInput in) {
    if (!in.positions) in.positions = std::make_shared<const std::vector<Vec3>>();
    const std::vector<Vec3>& pos = *in.positions;
    const std::size_t n = pos.size();
    if (n >= std::size_t(0xffffffffu))
        throw InvalidArgument("positions", "holds " + std::to_string(n) +
                                               " particles; a set holds at most 4294967294");
    validateKernel(in.kernel);
    if (in.radii && in.radii->size() != n)
        throw InvalidArgument("radius", "has " + std::to_string(in.radii->size()) +
                                            " entries for " + std::to_string(n) + " particles");
    if (in.strengths && in.strengths->size() != n)
        throw InvalidArgument("strength", "has " + std::to_string(in.strengths->size()) +
                                              " entries for " + std::to_string(n) + " particles");
    if (!in.radii) {
        if (!std::isfinite(in.radius)) throw InvalidArgument("radius", "must be finite");
        if (!(in.radius > 0))
            throw InvalidArgument("radius", "must be > 0, got " + detail::formatReal17(in.radius));
    }
    if (!in.strengths) {
        if (!std::isfinite(in.strength)) throw InvalidArgument("strength", "must be finite");
        if (in.strength == 0) throw InvalidArgument("strength", "must be non-zero");
    }
    if (!in.kernel.compact() && (in.strengths || in.weights != ParticleWeights::None))
        throw InvalidArgument("kernel",
                              std::string(kernelName(in.kernel.type)) +
                                  " is cut off where |strength| K falls below the cutoff, so a "
                                  "particle set with it needs one strength for every particle "
                                  "(no per-particle strengths, no weights)");
    auto set = std::make_shared<ParticleSet>();
    // Validate the arrays in parallel; the first bad index is reported.
    std::size_t badPos = n, badR = n, badS = n;
    {
        const std::size_t blocks = (n + 8191) / 8192;
        std::vector<std::size_t> bp(blocks, n), br(blocks, n), bs(blocks, n);
        std::vector<AABB> boxes(blocks);
        std::vector<Real> maxR(blocks, 0);
        std::vector<char> neg(blocks, 0);
        detail::parallelFor<std::size_t>(
            0, blocks,
            [&](std::size_t b) {
                std::size_t e = std::min(n, (b + 1) * 8192);
                // Comparisons only of finite values (a NaN in an ordered comparison raises
                // FE_INVALID)
                for (std::size_t j = b * 8192; j < e; ++j) {
                    if (!allFinite(pos[j])) {
                        if (bp[b] == n) bp[b] = j;
                    } else {
                        boxes[b].extend(pos[j]);
                    }
                    if (in.radii) {
                        Real r = (*in.radii)[j];
                        if (!(std::isfinite(r) && r > 0)) {
                            if (br[b] == n) br[b] = j;
                        } else {
                            maxR[b] = std::max(maxR[b], r);
                        }
                    }
                    if (in.strengths) {
                        Real s = (*in.strengths)[j];
                        if (!std::isfinite(s) || s == 0) {
                            if (bs[b] == n) bs[b] = j;
                        } else if (s < 0) {
                            neg[b] = 1;
                        }
                    }
                }
            },
            std::size_t(1));
        for (std::size_t b = 0; b < blocks; ++b) {
            badPos = std::min(badPos, bp[b]);
            badR = std::min(badR, br[b]);
            badS = std::min(badS, bs[b]);
            set->centres.extend(boxes[b]);
            set->maxRadius = std::max(set->maxRadius, maxR[b]);
            set->negative = set->negative || neg[b];
        }
    }
    if (badPos < n) throw InvalidArgument(at("positions", badPos), "must be finite");
    if (badR < n) {
        Real r = (*in.radii)[badR];
        throw InvalidArgument(at("radius", badR), std::isfinite(r)
                                                      ? "must be > 0, got " + detail::formatReal17(r)
                                                      : std::string("must be finite"));
    }
    if (badS < n)
        throw InvalidArgument(at("strength", badS), std::isfinite((*in.strengths)[badS])
                                                        ? "must be non-zero"
                                                        : "must be finite");
    if (!in.radii) set->maxRadius = in.radius;
    if (!in.strengths) set->negative = in.strength < 0;
    set->input = std::move(in);
    if (set->input.weights == ParticleWeights::Sph && n > 0) {
        // rho_j = sum_k K(|x_j - x_k| / R_k): the unweighted field with unit strengths at x_j,
        // evaluated through a compiled group of unit strengths.
        ParticleSet unit;
        unit.input = set->input;
        unit.input.strengths = nullptr;
        unit.input.strength = 1;
        unit.input.weights = ParticleWeights::None;
        unit.centres = set->centres;
        unit.maxRadius = set->maxRadius;
        std::vector<Real> rho = detail::sphDensities(unit);
        auto w = std::make_shared<std::vector<Real>>(n);
        for (std::size_t j = 0; j < n; ++j) {
            Real s = set->input.strengths ? (*set->input.strengths)[j] : set->input.strength;
            // rho >= K(0) = 1 > 0: particle j itself is at distance 0
            (*w)[j] = s / rho[j];
        }
        set->weighted = std::move(w);
    }
    auto node = std::make_shared<Node>();
    node->type = NodeType::Particles;
    node->data = std::shared_ptr<const ParticleSet>(std::move(set));
    return Tree(std::move(node));
}

Tree particles(std::vector<Vec3> positions, Real radius, Real strength, const KernelSpec& kernel,
               ParticleWeights weights) {
    ParticleInput in;
    in.positions = std::make_shared<const std::vector<Vec3>>(std::move(positions));
    in.radius = radius;
    in.strength = strength;
    in.kernel = kernel;
    in.weights = weights;
    return particles(std::move(in));
}

}  // namespace blobtree
