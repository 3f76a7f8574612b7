// Marching cubes over sparse blocks, straight from the field (see marching_cubes.h).
//
// Phases, each parallel over the selected blocks (sorted, so the output is deterministic):
//   1. sample: the 8^3 grid points of each block, in double, on the program specialised to
//      the block's cells (index box [8c, 8c + 8]);
//   2. vertices: each block places the vertices of the grid edges it owns (lower end in the
//      block) that have a sign change; a bit mask per block records which edges have one;
//   3. triangles: each cell builds its loops from face segments and triangulates them; an
//      edge's vertex index is the owner block's base plus the rank of the edge in its mask.

#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/tree/tree.h>

#include "block_select.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <unordered_map>

namespace blobtree {

namespace {

// -------------------------------------------------------------------------------------------
// Cube tables. Corner c has offset (c & 1, (c >> 1) & 1, (c >> 2) & 1). Edge e runs along axis
// edgeAxis[e] from corner edgeCorner[e][0] (lower) to edgeCorner[e][1].

struct CubeTables {
    int edgeAxis[12];
    int edgeCorner[12][2];
    int edgeOf[8][8];
    /// Faces (axis a, side s): corners counter-clockwise seen from outside the cube, the edge
    /// between consecutive corners, and the corners in the face's canonical (u, v) layout
    /// (u = (a + 1) % 3, v = (a + 2) % 3): q[0] = (0, 0), q[1] = (1, 0), q[2] = (0, 1),
    /// q[3] = (1, 1).
    int faceCorner[6][4];
    int faceEdge[6][4];
    int faceCanon[6][4];
    /// The face two edges share (-1 if none). Faces are numbered 2 a + s: odd ones are the
    /// cell's upper faces.
    int sharedFace[12][12];

    CubeTables() {
        for (auto& row : edgeOf)
            for (int& v : row) v = -1;
        int e = 0;
        for (int a = 0; a < 3; ++a) {
            int u = (a + 1) % 3, v = (a + 2) % 3;
            for (int k = 0; k < 4; ++k) {
                int c0 = ((k & 1) << u) | (((k >> 1) & 1) << v);
                int c1 = c0 | (1 << a);
                edgeAxis[e] = a;
                edgeCorner[e][0] = c0;
                edgeCorner[e][1] = c1;
                edgeOf[c0][c1] = edgeOf[c1][c0] = e;
                ++e;
            }
        }
        int f = 0;
        for (int a = 0; a < 3; ++a) {
            int u = (a + 1) % 3, v = (a + 2) % 3;
            for (int s = 0; s < 2; ++s) {
                int base = s << a;
                int q00 = base, q10 = base | (1 << u), q01 = base | (1 << v),
                    q11 = base | (1 << u) | (1 << v);
                faceCanon[f][0] = q00;
                faceCanon[f][1] = q10;
                faceCanon[f][2] = q01;
                faceCanon[f][3] = q11;
                // (0,0), (1,0), (1,1), (0,1) is counter-clockwise about +e_a (e_u x e_v = e_a)
                int ccw[4] = {q00, q10, q11, q01};
                for (int i = 0; i < 4; ++i) faceCorner[f][i] = s == 1 ? ccw[i] : ccw[(4 - i) % 4];
                for (int i = 0; i < 4; ++i)
                    faceEdge[f][i] = edgeOf[faceCorner[f][i]][faceCorner[f][(i + 1) % 4]];
                ++f;
            }
        }
        for (auto& row : sharedFace)
            for (int& v : row) v = -1;
        for (int g = 0; g < 6; ++g)
            for (int i = 0; i < 4; ++i)
                for (int j = 0; j < 4; ++j)
                    if (i != j) sharedFace[faceEdge[g][i]][faceEdge[g][j]] = g;
    }
};

const CubeTables& tables() {
    static const CubeTables t;
    return t;
}

// -------------------------------------------------------------------------------------------
// Per-block data

constexpr int kGather = kBlockDim + 1;                      // 9 points per side
constexpr int kGatherPoints = kGather * kGather * kGather;  // 729
constexpr int kEdgesPerBlock = 3 * kBlockVoxels;            // 1536
constexpr int kMaskWords = kEdgesPerBlock / 64;             // 24

// Neighbour slot codes for blocks that were not selected
constexpr int kOutsideRegion = -1;
constexpr int kSkippedInside = -2;
constexpr int kSkippedOutside = -3;

// Grid point states in a gathered block
constexpr std::uint8_t kInside = 1;
constexpr std::uint8_t kKnown = 2;    // value sampled
constexpr std::uint8_t kMissing = 4;  // outside the region

// Vertex index tags (top two bits) until the final numbering is known
constexpr std::uint32_t kTagMask = 0xC0000000u;
constexpr std::uint32_t kTagCentre = 0x40000000u;
constexpr std::uint32_t kTagOrphan = 0x80000000u;
constexpr std::uint32_t kIndexMask = 0x3FFFFFFFu;

inline int gatherIndex(int x, int y, int z) { return (x * kGather + y) * kGather + z; }
inline int edgeIndex(int x, int y, int z, int axis) {
    return 3 * SampledGrid::offset(x, y, z) + axis;
}

struct BlockData {
    Coord coord;
    Program program;  ///< specialised to the block's cells
    std::array<double, kBlockVoxels> values;
    int neighbour[8];  ///< slot dx | dy << 1 | dz << 2: block index or a code
    // Vertices of owned edges
    std::array<std::uint64_t, kMaskWords> mask{};
    std::array<std::uint32_t, kMaskWords> rankBase{};
    std::vector<Vec3> vertexPoints, vertexNormals;
    std::uint32_t base = 0;  ///< global index of the first vertex
    // Triangles (tagged indices) and centre vertices
    std::vector<MeshTriangle> triangles;
    std::vector<Vec3> centrePoints, centreNormals;
    std::uint32_t centreBase = 0;
    // Counters
    std::size_t cells = 0, ambiguous = 0, evaluations = 0, iterations = 0, polished = 0;

    bool hasEdge(int e) const { return (mask[std::size_t(e >> 6)] >> (e & 63)) & 1; }
    std::uint32_t rank(int e) const {
        std::uint64_t below = mask[std::size_t(e >> 6)] & ((std::uint64_t(1) << (e & 63)) - 1);
        return rankBase[std::size_t(e >> 6)] + std::uint32_t(__builtin_popcountll(below));
    }
};

/// The 9^3 grid points of a block's cells: values and states.
struct Gathered {
    std::array<double, kGatherPoints> value;
    std::array<std::uint8_t, kGatherPoints> state;
};

void gather(const std::vector<BlockData>& blocks, const BlockData& b, Real iso, Gathered& g) {
    for (int x = 0; x < kGather; ++x)
        for (int y = 0; y < kGather; ++y)
            for (int z = 0; z < kGather; ++z) {
                int slot = (x >> 3) | ((y >> 3) << 1) | ((z >> 3) << 2);
                int n = b.neighbour[slot];
                int gi = gatherIndex(x, y, z);
                if (n >= 0) {
                    double v = blocks[std::size_t(n)].values[std::size_t(
                        SampledGrid::offset(x & 7, y & 7, z & 7))];
                    g.value[std::size_t(gi)] = v;
                    g.state[std::size_t(gi)] = std::uint8_t(kKnown | (v > iso ? kInside : 0));
                } else {
                    g.value[std::size_t(gi)] = 0;
                    g.state[std::size_t(gi)] = n == kOutsideRegion  ? kMissing
                                               : n == kSkippedInside ? kInside
                                                                     : std::uint8_t(0);
                }
            }
}

/// Safeguarded Newton-bisection (pbrt-v4's NewtonBisection) for g(t) = f(x0 + t d) - iso,
/// from @p t inside the bracket whose ends are @p tIn (g > 0, inside) and @p tOut (g <= 0), as
/// the grid points' signs say. Returns t; @p gradient gets grad f at the returned point.
Real newtonBisection(Evaluator& e, const Vec3& x0, const Vec3& d, Real tIn, Real tOut, Real t,
                     Real iso, Real tolerance, int maxIterations, Vec3& gradient,
                     std::size_t& iterations) {
    for (int it = 0; it < maxIterations; ++it) {
        // Evaluate the field and its derivative along the edge
        Real g = e.valueAndGradient(x0 + t * d, gradient) - iso;
        ++iterations;
        if (g > 0) tIn = t;
        else tOut = t;
        if (g == 0 || std::fabs(tIn - tOut) < tolerance) break;
        // Newton step, replaced by bisection when it leaves the bracket
        Real lo = std::min(tIn, tOut), hi = std::max(tIn, tOut);
        Real tn = t - g / gradient.dot(d);
        if (!(tn > lo && tn < hi)) tn = 0.5 * (lo + hi);
        if (std::fabs(tn - t) < tolerance) break;  // t is within the tolerance of the root
        t = tn;
    }
    return t;
}

/// The root on the edge x0 -> x1 whose end x0 is inside iff @p inside0, from the samples g0 and
/// g1 (f - iso at the ends): the first guess is their linear interpolation.
Real edgeRoot(Evaluator& e, const Vec3& x0, const Vec3& x1, Real g0, Real g1, bool inside0,
              Real iso, Real tolerance, int maxIterations, Vec3& gradient,
              std::size_t& iterations) {
    Real t = 0.5;
    if (std::isfinite(g0) && std::isfinite(g1) && g0 != g1) {
        Real s = g0 / (g0 - g1);
        if (s > 0 && s < 1) t = s;
    }
    return newtonBisection(e, x0, x1 - x0, inside0 ? 0 : 1, inside0 ? 1 : 0, t, iso, tolerance,
                           maxIterations, gradient, iterations);
}

constexpr Real kUnknown = std::numeric_limits<Real>::quiet_NaN();

/// Root search on many edges at once, so that the field is evaluated in batches (the
/// vectorised path of the evaluator): bracketed regula falsi with the Anderson-Bjorck
/// modification (Anderson & Bjorck, BIT 13, 1973), superlinear, in lock step over the edges.
/// Each edge keeps a bracket [inside end, outside end] in t in [0, 1] with the grid points'
/// signs (inside: g > 0); an edge is done when its step or its bracket is below the tolerance,
/// or g == 0.
class EdgeBatch {
public:
    void clear() {
        m_edges.clear();
    }
    void add(const Vec3& x0, const Vec3& x1, Real g0, Real g1, bool inside0) {
        Edge e;
        e.x0 = x0;
        e.d = x1 - x0;
        e.tIn = inside0 ? 0 : 1;
        e.tOut = inside0 ? 1 : 0;
        e.gIn = inside0 ? g0 : g1;
        e.gOut = inside0 ? g1 : g0;
        m_edges.push_back(e);
    }
    std::size_t size() const { return m_edges.size(); }
    Vec3 point(std::size_t k) const { return m_edges[k].x0 + m_edges[k].t * m_edges[k].d; }
    /// Polishes edge @p k by safeguarded Newton-bisection from its point, in its bracket.
    Vec3 polish(std::size_t k, Evaluator& ev, Real iso, Real tolerance, int maxIterations,
                Vec3& gradient, std::size_t& iterations) const {
        const Edge& e = m_edges[k];
        Real t = newtonBisection(ev, e.x0, e.d, e.tIn, e.tOut, e.t, iso, tolerance, maxIterations,
                                 gradient, iterations);
        return e.x0 + t * e.d;
    }
    /// Change of t the Newton step from edge @p k's point would make, given f - iso and the
    /// gradient there.
    Real newtonStep(std::size_t k, Real g, const Vec3& gradient) const {
        return std::fabs(g / gradient.dot(m_edges[k].d));
    }

    void solve(Evaluator& ev, Real iso, Real tolerance, int maxIterations, std::size_t& iterations) {
        const std::size_t n = m_edges.size();
        m_active.clear();
        // Ends without a sample (in blocks the bounds skipped) are evaluated first
        for (std::size_t k = 0; k < n; ++k) {
            Edge& e = m_edges[k];
            if (std::isnan(e.gIn) || std::isnan(e.gOut)) m_active.push_back(std::uint32_t(k));
        }
        evaluate(ev, iso, [&](Edge& e) { return std::isnan(e.gIn) ? e.tIn : e.tOut; },
                 [&](Edge& e, Real g) {
                     if (std::isnan(e.gIn)) e.gIn = g;
                     else e.gOut = g;
                 });
        m_active.resize(n);
        for (std::size_t k = 0; k < n; ++k) {
            m_edges[k].t = kUnknown;  // no previous point: the first step never ends the search
            m_active[k] = std::uint32_t(k);
        }
        // A step below tolerance^0.6 leaves an error of about step^1.7 < tolerance (the
        // method's order): the next point is then taken without evaluating it
        const Real acceptStep = std::pow(tolerance, Real(0.6));
        for (int it = 0; it < maxIterations && !m_active.empty(); ++it) {
            // Next point: the secant of the bracket (bisection if it is unusable)
            std::size_t w = 0;
            for (std::uint32_t k : m_active) {
                Edge& e = m_edges[k];
                Real lo = std::min(e.tIn, e.tOut), hi = std::max(e.tIn, e.tOut);
                Real t = e.tIn - e.gIn * (e.tOut - e.tIn) / (e.gOut - e.gIn);
                if (!(t > lo && t < hi)) t = 0.5 * (lo + hi);
                e.step = std::fabs(t - e.t);
                e.t = t;
                if (!(e.step < acceptStep)) m_active[w++] = k;
            }
            m_active.resize(w);
            iterations += m_active.size();
            evaluate(ev, iso, [](Edge& e) { return e.t; }, [&](Edge& e, Real g) {
                // Keep the bracket; Anderson-Bjorck scaling of the end kept twice in a row
                int side = g > 0 ? 1 : -1;
                if (side == e.lastSide) {
                    Real replaced = side > 0 ? e.gIn : e.gOut;
                    Real m = 1 - g / replaced;
                    if (!(m > 0)) m = 0.5;
                    if (side > 0) e.gOut *= m;
                    else e.gIn *= m;
                }
                if (side > 0) {
                    e.tIn = e.t;
                    e.gIn = g;
                } else {
                    e.tOut = e.t;
                    e.gOut = g;
                }
                e.lastSide = side;
                e.done = g == 0 || e.step < tolerance || std::fabs(e.tIn - e.tOut) < tolerance;
            });
            w = 0;
            for (std::uint32_t k : m_active)
                if (!m_edges[k].done) m_active[w++] = k;
            m_active.resize(w);
        }
    }

private:
    struct Edge {
        Vec3 x0, d;
        Real tIn, tOut, gIn, gOut;
        Real t = 0.5, step = 1;
        int lastSide = 0;
        bool done = false;
    };

    /// Evaluates f - iso at the active edges' points @p where, handing each value to @p use.
    template <typename Where, typename Use>
    void evaluate(Evaluator& ev, Real iso, Where where, Use use) {
        const std::size_t m = m_active.size();
        if (m == 0) return;
        m_points.resize(m);
        m_values.resize(m);
        for (std::size_t i = 0; i < m; ++i) {
            Edge& e = m_edges[m_active[i]];
            m_points[i] = e.x0 + where(e) * e.d;
        }
        ev.values(m_points.data(), m, m_values.data());
        for (std::size_t i = 0; i < m; ++i) use(m_edges[m_active[i]], m_values[i] - iso);
    }

    std::vector<Edge> m_edges;
    std::vector<std::uint32_t> m_active;
    std::vector<Vec3> m_points;
    std::vector<Real> m_values;
};

Vec3 outwardNormal(const Vec3& gradient) {
    Real len = gradient.norm();
    if (!(len > 0) || !std::isfinite(len)) return Vec3::Zero();
    return -gradient / len;
}

/// Minimum total chord length triangulation of a loop. A chord between vertices on two edges
/// of one cell face lies in that face, where the neighbouring cell could make the same chord
/// (an edge of four triangles): such chords are allowed on the cell's upper faces only, so
/// of the two cells sharing a face only the lower one may use them. Writes triangles as loop
/// positions; false if no triangulation exists.
bool triangulateLoop(int n, const int* cubeEdge, const Vec3* pos,
                     std::vector<std::array<int, 3>>& out) {
    const CubeTables& T = tables();
    constexpr Real kInf = kInfinity;
    Real cost[12][12];
    int split[12][12];
    auto chord = [&](int i, int j) -> Real {
        bool side = (j == i + 1) || (i == 0 && j == n - 1);
        if (side) return 0;
        int f = T.sharedFace[cubeEdge[i]][cubeEdge[j]];
        if (f >= 0 && (f & 1) == 0) return kInf;
        return (pos[i] - pos[j]).norm();
    };
    for (int len = 1; len < n; ++len)
        for (int i = 0; i + len < n; ++i) {
            int j = i + len;
            if (len == 1) {
                cost[i][j] = 0;
                continue;
            }
            Real best = kInf;
            int bestK = -1;
            Real w = chord(i, j);
            if (w < kInf) {
                for (int k = i + 1; k < j; ++k) {
                    Real c = cost[i][k] + cost[k][j];
                    if (c < best) {
                        best = c;
                        bestK = k;
                    }
                }
            }
            cost[i][j] = bestK >= 0 ? best + w : kInf;
            split[i][j] = bestK;
        }
    if (!(cost[0][n - 1] < kInf)) return false;
    // Reconstruct
    int stack[24][2];
    int top = 0;
    stack[top][0] = 0;
    stack[top][1] = n - 1;
    ++top;
    while (top > 0) {
        --top;
        int i = stack[top][0], j = stack[top][1];
        if (j - i < 2) continue;
        int k = split[i][j];
        out.push_back({i, k, j});
        stack[top][0] = i;
        stack[top][1] = k;
        ++top;
        stack[top][0] = k;
        stack[top][1] = j;
        ++top;
    }
    return true;
}

/// A point of {f = iso} for the centre of a loop that has no triangulation by chords: the
/// loop's centroid moved along the loop's area normal (sum of p_i x p_i+1) to the nearest sign
/// change of f - iso inside the cell (16 samples each way, then safeguarded Newton-bisection);
/// the centroid itself if the line meets none.
Vec3 centreVertex(Evaluator& e, const Vec3* pos, int n, const AABB& cell, Real iso,
                  Real tolerance, int maxIterations, std::size_t& iterations) {
    Vec3 c = Vec3::Zero(), area = Vec3::Zero();
    for (int k = 0; k < n; ++k) c += pos[k];
    c /= Real(n);
    for (int k = 0; k < n; ++k) area += (pos[k] - c).cross(pos[(k + 1) % n] - c);
    Real len = area.norm();
    Real gc = e.value(c) - iso;
    ++iterations;
    if (!(len > 0) || gc == 0) return c;
    Vec3 u = area / len;
    // The part of the line c + s u inside the cell
    Real sLo = -kInfinity, sHi = kInfinity;
    for (int a = 0; a < 3; ++a) {
        if (u[a] == 0) continue;
        Real s0 = (cell.lo[a] - c[a]) / u[a], s1 = (cell.hi[a] - c[a]) / u[a];
        sLo = std::max(sLo, std::min(s0, s1));
        sHi = std::min(sHi, std::max(s0, s1));
    }
    if (!(sLo <= 0 && 0 <= sHi)) return c;
    const bool in0 = gc > 0;
    const int kSteps = 16;
    for (int k = 1; k <= kSteps; ++k) {
        for (Real end : {sHi, sLo}) {
            Real s = end * Real(k) / kSteps, sPrev = end * Real(k - 1) / kSteps;
            if (s == sPrev) continue;
            Real g = e.value(c + s * u) - iso;
            ++iterations;
            if ((g > 0) == in0) continue;
            // Bracket [sPrev, s] (sPrev on c's side): refine as along an edge
            Vec3 x0 = c + sPrev * u, x1 = c + s * u;
            Real g0 = e.value(x0) - iso;
            Vec3 grad;
            Real t = edgeRoot(e, x0, x1, g0, g, g0 > 0, iso, tolerance, maxIterations, grad,
                              iterations);
            Vec3 p = x0 + t * (x1 - x0);
            return cell.contains(p) ? p : c;
        }
    }
    return c;
}

struct OrphanKey {
    std::int32_t x, y, z, axis;
    bool operator<(const OrphanKey& o) const {
        if (x != o.x) return x < o.x;
        if (y != o.y) return y < o.y;
        if (z != o.z) return z < o.z;
        return axis < o.axis;
    }
};

}  // namespace

IndexedMesh marchingCubes(const Program& program, const MarchingCubesOptions& options,
                          MarchingCubesStats* statsOut, const ProgressCallback& progress) {
    if (!program.valid()) throw InvalidArgument("program", "empty program");
    if (!(options.tolerance > 0 && options.tolerance < 1))
        throw InvalidArgument("tolerance", "the root tolerance must lie in (0, 1)");
    if (options.maxIterations < 1)
        throw InvalidArgument("maxIterations", "at least one iteration is needed");

    const CubeTables& T = tables();
    MarchingCubesStats stats;
    detail::Stopwatch clock;
    IndexedMesh mesh;
    const Real iso = program.params().iso;

    detail::GridSetup setup = detail::setupGrid(program, options.grid, 2);
    stats.regionBlocks = setup.blocks.count();
    const GridTransform xf = setup.xf;

    detail::runWithThreads(options.grid.threads, [&] {
        // Select the blocks whose cells (index box [8c, 8c + 8]) may hold the surface
        detail::SelectParams sp;
        sp.padLo = 0;
        sp.padHi = 1;
        sp.bytesPerBlock = sizeof(BlockData) + 16 * 1024;  // with the expected output
        sp.maxMemory = options.grid.maxMemory;
        sp.what = "meshing";
        detail::BlockSelection sel = detail::selectBlocks(program, setup, sp, progress);
        stats.boundsEvaluated = sel.boundsEvaluated;
        stats.selectSeconds = clock.lap();
        const std::size_t nBlocks = sel.blocks.size();
        stats.blocks = nBlocks;
        if (nBlocks == 0) return;

        std::vector<BlockData> blocks(nBlocks);
        std::unordered_map<std::uint64_t, std::uint32_t> index;
        index.reserve(nBlocks);
        for (std::uint32_t i = 0; i < nBlocks; ++i) {
            blocks[i].coord = sel.blocks[i];
            index[detail::blockKey(sel.blocks[i])] = i;
        }

        // Phase 1: sample each block on the program specialised to its cells
        {
            detail::StageProgress stage(progress, "sample", nBlocks);
            tbb::parallel_for(std::size_t(0), nBlocks, [&](std::size_t i) {
                if (stage.cancelled()) return;
                BlockData& b = blocks[i];
                const Coord base = kBlockDim * b.coord;
                AABB cells(xf.worldFromIndex(base),
                           xf.worldFromIndex(Coord(base + Coord::Constant(kBlockDim))));
                b.program = specialize(program, cells);
                Vec3 points[kBlockVoxels];
                for (int x = 0; x < kBlockDim; ++x)
                    for (int y = 0; y < kBlockDim; ++y)
                        for (int z = 0; z < kBlockDim; ++z)
                            points[SampledGrid::offset(x, y, z)] =
                                xf.worldFromIndex(Coord(base + Coord(x, y, z)));
                Evaluator e(b.program);
                e.values(points, kBlockVoxels, b.values.data());
                b.evaluations += e.evaluations();
                stage.add(1);
            });
            stage.finish();
        }

        // Neighbours: selected blocks, or the sign of a skipped block (one evaluation at its
        // first voxel, the same whichever block asks), or outside the region
        {
            Evaluator e(program);
            std::unordered_map<std::uint64_t, int> skipped;
            for (BlockData& b : blocks) {
                for (int slot = 0; slot < 8; ++slot) {
                    Coord n = b.coord + Coord(slot & 1, (slot >> 1) & 1, (slot >> 2) & 1);
                    std::uint64_t key = detail::blockKey(n);
                    auto it = index.find(key);
                    if (it != index.end()) {
                        b.neighbour[slot] = int(it->second);
                    } else if (!setup.blocks.contains(n)) {
                        b.neighbour[slot] = kOutsideRegion;
                    } else {
                        auto s = skipped.find(key);
                        if (s == skipped.end()) {
                            Real v = e.value(xf.worldFromIndex(Coord(kBlockDim * n)));
                            int code = v > iso ? kSkippedInside : kSkippedOutside;
                            s = skipped.emplace(key, code).first;
                        }
                        b.neighbour[slot] = s->second;
                    }
                }
            }
            stats.evaluations += e.evaluations();
        }
        stats.sampleSeconds = clock.lap();

        // Phase 2: vertices of the owned edges with a sign change
        tbb::enumerable_thread_specific<Gathered> gathered;
        tbb::enumerable_thread_specific<EdgeBatch> batches;
        tbb::enumerable_thread_specific<Evaluator> fullEvaluators([&] { return Evaluator(program); });
        {
            detail::StageProgress stage(progress, "vertices", nBlocks);
            tbb::parallel_for(std::size_t(0), nBlocks, [&](std::size_t i) {
                if (stage.cancelled()) return;
                BlockData& b = blocks[i];
                Gathered& g = gathered.local();
                gather(blocks, b, iso, g);
                Evaluator e(b.program);
                const Coord base = kBlockDim * b.coord;
                EdgeBatch& batch = batches.local();
                batch.clear();
                // Collect the owned edges with a sign change, in edge order
                for (int x = 0; x < kBlockDim; ++x)
                    for (int y = 0; y < kBlockDim; ++y)
                        for (int z = 0; z < kBlockDim; ++z) {
                            const int p = gatherIndex(x, y, z);
                            const bool in0 = g.state[std::size_t(p)] & kInside;
                            for (int a = 0; a < 3; ++a) {
                                int qx = x + (a == 0), qy = y + (a == 1), qz = z + (a == 2);
                                const int q = gatherIndex(qx, qy, qz);
                                const std::uint8_t sq = g.state[std::size_t(q)];
                                if (sq & kMissing) continue;
                                if (bool(sq & kInside) == in0) continue;
                                Vec3 x0 = xf.worldFromIndex(Coord(base + Coord(x, y, z)));
                                Vec3 x1 = xf.worldFromIndex(Coord(base + Coord(qx, qy, qz)));
                                Real g0 = g.value[std::size_t(p)] - iso;
                                Real g1 = (sq & kKnown) ? g.value[std::size_t(q)] - iso : kUnknown;
                                batch.add(x0, x1, g0, g1, in0);
                                int ei = edgeIndex(x, y, z, a);
                                b.mask[std::size_t(ei >> 6)] |= std::uint64_t(1) << (ei & 63);
                            }
                        }
                // Place the vertices on the surface, all edges of the block in lock step
                batch.solve(e, iso, options.tolerance, options.maxIterations, b.iterations);
                const std::size_t nv = batch.size();
                b.vertexPoints.resize(nv);
                b.vertexNormals.resize(nv);
                for (std::size_t k = 0; k < nv; ++k) {
                    // The gradient for the normal also checks convergence: where the field is
                    // not smooth (CSG creases) the secant steps may stop short; Newton-bisection
                    // finishes those edges
                    Vec3 pos = batch.point(k);
                    Vec3 grad;
                    Real gv = e.valueAndGradient(pos, grad) - iso;
                    if (gv != 0 && !(batch.newtonStep(k, gv, grad) < options.tolerance)) {
                        pos = batch.polish(k, e, iso, options.tolerance, options.maxIterations,
                                           grad, b.iterations);
                        ++b.polished;
                    }
                    if (options.centralNormals) grad = fullEvaluators.local().centralGradient(pos);
                    b.vertexPoints[k] = pos;
                    b.vertexNormals[k] = outwardNormal(grad);
                }
                std::uint32_t r = 0;
                for (int w = 0; w < kMaskWords; ++w) {
                    b.rankBase[std::size_t(w)] = r;
                    r += std::uint32_t(__builtin_popcountll(b.mask[std::size_t(w)]));
                }
                b.evaluations += e.evaluations();
                stage.add(1);
            });
            stage.finish();
        }

        // Global numbering of the edge vertices
        std::size_t totalEdge = 0;
        for (BlockData& b : blocks) {
            b.base = std::uint32_t(totalEdge);
            totalEdge += b.vertexPoints.size();
            if (totalEdge >= kIndexMask)
                throw ResourceLimitError("meshing: more than 2^30 vertices; use a larger voxel size");
        }
        mesh.points.resize(totalEdge);
        mesh.normals.resize(totalEdge);
        tbb::parallel_for(std::size_t(0), nBlocks, [&](std::size_t i) {
            BlockData& b = blocks[i];
            std::copy(b.vertexPoints.begin(), b.vertexPoints.end(), mesh.points.begin() + b.base);
            std::copy(b.vertexNormals.begin(), b.vertexNormals.end(), mesh.normals.begin() + b.base);
            std::vector<Vec3>().swap(b.vertexPoints);
            std::vector<Vec3>().swap(b.vertexNormals);
        });
        stats.edgeVertices = totalEdge;
        stats.vertexSeconds = clock.lap();

        // Orphans: edges whose owner block was skipped (only if a bound is wrong)
        std::mutex orphanMutex;
        std::map<OrphanKey, std::uint32_t> orphanIndex;
        std::vector<OrphanKey> orphanKeys;
        std::vector<Vec3> orphanPoints, orphanNormals;

        // Phase 3: cells to loops to triangles
        {
            detail::StageProgress stage(progress, "triangles", nBlocks);
            tbb::parallel_for(std::size_t(0), nBlocks, [&](std::size_t i) {
                if (stage.cancelled()) return;
                BlockData& b = blocks[i];
                Gathered& g = gathered.local();
                gather(blocks, b, iso, g);
                const Coord base = kBlockDim * b.coord;
                std::unique_ptr<Evaluator> local;  // for centre vertices, made on demand
                std::vector<std::array<int, 3>> tris;

                // Vertex of cell edge (corner c0 of cell (x, y, z), axis a)
                auto vertexOf = [&](int x, int y, int z, int e, Vec3& pos) -> std::uint32_t {
                    int c0 = T.edgeCorner[e][0], a = T.edgeAxis[e];
                    int px = x + (c0 & 1), py = y + ((c0 >> 1) & 1), pz = z + ((c0 >> 2) & 1);
                    int slot = (px >> 3) | ((py >> 3) << 1) | ((pz >> 3) << 2);
                    int owner = b.neighbour[slot];
                    int ei = edgeIndex(px & 7, py & 7, pz & 7, a);
                    if (owner >= 0 && blocks[std::size_t(owner)].hasEdge(ei)) {
                        const BlockData& ob = blocks[std::size_t(owner)];
                        std::uint32_t v = ob.base + ob.rank(ei);
                        pos = mesh.points[v];
                        return v;
                    }
                    // Orphan edge: computed once, under the lock, on the full program
                    Coord p0 = base + Coord(px, py, pz);
                    Coord p1 = p0 + Coord(a == 0, a == 1, a == 2);
                    OrphanKey key{p0.x(), p0.y(), p0.z(), a};
                    std::lock_guard<std::mutex> lock(orphanMutex);
                    auto it = orphanIndex.find(key);
                    if (it == orphanIndex.end()) {
                        Evaluator& fe = fullEvaluators.local();
                        Vec3 x0 = xf.worldFromIndex(p0), x1 = xf.worldFromIndex(p1);
                        bool in0 = g.state[std::size_t(gatherIndex(px, py, pz))] & kInside;
                        Real g0 = fe.value(x0) - iso, g1 = fe.value(x1) - iso;
                        Vec3 grad;
                        std::size_t iters = 0;
                        Real t = edgeRoot(fe, x0, x1, g0, g1, in0, iso, options.tolerance,
                                          options.maxIterations, grad, iters);
                        it = orphanIndex.emplace(key, std::uint32_t(orphanKeys.size())).first;
                        orphanKeys.push_back(key);
                        orphanPoints.push_back(x0 + t * (x1 - x0));
                        orphanNormals.push_back(outwardNormal(grad));
                    }
                    pos = orphanPoints[it->second];
                    return kTagOrphan | it->second;
                };

                for (int x = 0; x < kBlockDim; ++x)
                    for (int y = 0; y < kBlockDim; ++y)
                        for (int z = 0; z < kBlockDim; ++z) {
                            // Corner states; skip cells leaving the region
                            int cube = 0;
                            bool missing = false;
                            std::uint8_t st[8];
                            double val[8];
                            for (int c = 0; c < 8; ++c) {
                                int gi = gatherIndex(x + (c & 1), y + ((c >> 1) & 1),
                                                     z + ((c >> 2) & 1));
                                st[c] = g.state[std::size_t(gi)];
                                val[c] = g.value[std::size_t(gi)] - iso;
                                missing |= (st[c] & kMissing) != 0;
                                cube |= (st[c] & kInside) ? (1 << c) : 0;
                            }
                            if (missing || cube == 0 || cube == 255) continue;
                            ++b.cells;

                            // Face segments: next[entry edge] = exit edge, inside on the right
                            int next[12];
                            for (int& v : next) v = -1;
                            for (int f = 0; f < 6; ++f) {
                                bool in[4];
                                int crossings = 0;
                                for (int k = 0; k < 4; ++k) in[k] = st[T.faceCorner[f][k]] & kInside;
                                for (int k = 0; k < 4; ++k) crossings += in[k] != in[(k + 1) % 4];
                                if (crossings == 2) {
                                    int entry = -1, exit = -1;
                                    for (int k = 0; k < 4; ++k) {
                                        if (!in[k] && in[(k + 1) % 4]) entry = T.faceEdge[f][k];
                                        if (in[k] && !in[(k + 1) % 4]) exit = T.faceEdge[f][k];
                                    }
                                    next[entry] = exit;
                                } else if (crossings == 4) {
                                    // Ambiguous face: asymptotic decider on the canonical corners
                                    ++b.ambiguous;
                                    const int* q = T.faceCanon[f];
                                    bool known = true;
                                    for (int k = 0; k < 4; ++k) known &= (st[q[k]] & kKnown) != 0;
                                    bool connected = false;
                                    if (known) {
                                        Real det = differenceOfProducts(val[q[0]], val[q[3]],
                                                                        val[q[1]], val[q[2]]);
                                        connected = (st[q[0]] & kInside) ? det > 0 : det < 0;
                                    }
                                    for (int k = 0; k < 4; ++k) {
                                        if (!in[k]) continue;
                                        int entry = T.faceEdge[f][(k + 3) % 4];
                                        next[entry] = connected ? T.faceEdge[f][(k + 2) % 4]
                                                                : T.faceEdge[f][k];
                                    }
                                }
                            }

                            // Loops, triangulated inside the cell
                            bool visited[12] = {};
                            for (int e0 = 0; e0 < 12; ++e0) {
                                if (next[e0] < 0 || visited[e0]) continue;
                                int loopEdge[12];
                                std::uint32_t id[12];
                                Vec3 pos[12];
                                int n = 0;
                                for (int e = e0; !visited[e]; e = next[e]) {
                                    visited[e] = true;
                                    loopEdge[n] = e;
                                    id[n] = vertexOf(x, y, z, e, pos[n]);
                                    ++n;
                                }
                                if (n == 3) {
                                    b.triangles.push_back({id[0], id[1], id[2]});
                                    continue;
                                }
                                if (n == 4) {
                                    // The shorter allowed diagonal
                                    int f02 = T.sharedFace[loopEdge[0]][loopEdge[2]];
                                    int f13 = T.sharedFace[loopEdge[1]][loopEdge[3]];
                                    bool ok02 = f02 < 0 || (f02 & 1), ok13 = f13 < 0 || (f13 & 1);
                                    if (ok02 && (!ok13 || (pos[0] - pos[2]).squaredNorm() <=
                                                              (pos[1] - pos[3]).squaredNorm())) {
                                        b.triangles.push_back({id[0], id[1], id[2]});
                                        b.triangles.push_back({id[0], id[2], id[3]});
                                        continue;
                                    }
                                    if (ok13) {
                                        b.triangles.push_back({id[1], id[2], id[3]});
                                        b.triangles.push_back({id[1], id[3], id[0]});
                                        continue;
                                    }
                                }
                                tris.clear();
                                if (triangulateLoop(n, loopEdge, pos, tris)) {
                                    for (const auto& t : tris)
                                        b.triangles.push_back({id[t[0]], id[t[1]], id[t[2]]});
                                    continue;
                                }
                                // Centre vertex: on the surface along the loop's normal through
                                // its centroid, inside the cell
                                if (!local) local = std::make_unique<Evaluator>(b.program);
                                AABB cell(xf.worldFromIndex(Coord(base + Coord(x, y, z))),
                                          xf.worldFromIndex(Coord(base + Coord(x + 1, y + 1, z + 1))));
                                Vec3 c = centreVertex(*local, pos, n, cell, iso, options.tolerance,
                                                      options.maxIterations, b.iterations);
                                Vec3 grad;
                                local->valueAndGradient(c, grad);
                                std::uint32_t ci = kTagCentre | std::uint32_t(b.centrePoints.size());
                                b.centrePoints.push_back(c);
                                b.centreNormals.push_back(outwardNormal(grad));
                                for (int k = 0; k < n; ++k)
                                    b.triangles.push_back({ci, id[k], id[(k + 1) % n]});
                            }
                        }
                if (local) b.evaluations += local->evaluations();
                stage.add(1);
            });
            stage.finish();
        }

        // Final numbering: edge vertices, then centre vertices by block, then orphans by key
        std::size_t totalCentre = 0;
        for (BlockData& b : blocks) {
            b.centreBase = std::uint32_t(totalEdge + totalCentre);
            totalCentre += b.centrePoints.size();
        }
        std::vector<std::uint32_t> orphanOrder(orphanKeys.size()), orphanRemap(orphanKeys.size());
        for (std::uint32_t k = 0; k < orphanKeys.size(); ++k) orphanOrder[k] = k;
        std::sort(orphanOrder.begin(), orphanOrder.end(), [&](std::uint32_t a, std::uint32_t c) {
            return orphanKeys[a] < orphanKeys[c];
        });
        const std::size_t orphanBase = totalEdge + totalCentre;
        if (orphanBase + orphanKeys.size() >= kIndexMask)
            throw ResourceLimitError("meshing: more than 2^30 vertices; use a larger voxel size");
        for (std::uint32_t k = 0; k < orphanOrder.size(); ++k)
            orphanRemap[orphanOrder[k]] = std::uint32_t(orphanBase + k);

        mesh.points.resize(orphanBase + orphanKeys.size());
        mesh.normals.resize(mesh.points.size());
        std::vector<std::size_t> triBase(nBlocks + 1, 0);
        for (std::size_t i = 0; i < nBlocks; ++i) {
            BlockData& b = blocks[i];
            std::copy(b.centrePoints.begin(), b.centrePoints.end(),
                      mesh.points.begin() + b.centreBase);
            std::copy(b.centreNormals.begin(), b.centreNormals.end(),
                      mesh.normals.begin() + b.centreBase);
            triBase[i + 1] = triBase[i] + b.triangles.size();
        }
        for (std::uint32_t k = 0; k < orphanOrder.size(); ++k) {
            mesh.points[orphanBase + k] = orphanPoints[orphanOrder[k]];
            mesh.normals[orphanBase + k] = orphanNormals[orphanOrder[k]];
        }
        mesh.triangles.resize(triBase[nBlocks]);
        tbb::parallel_for(std::size_t(0), nBlocks, [&](std::size_t i) {
            BlockData& b = blocks[i];
            std::size_t o = triBase[i];
            for (const MeshTriangle& t : b.triangles) {
                MeshTriangle r;
                for (int k = 0; k < 3; ++k) {
                    std::uint32_t v = t[std::size_t(k)];
                    std::uint32_t tag = v & kTagMask, idx = v & kIndexMask;
                    r[std::size_t(k)] = tag == 0            ? idx
                                        : tag == kTagCentre ? b.centreBase + idx
                                                            : orphanRemap[idx];
                }
                mesh.triangles[o++] = r;
            }
        });

        for (const BlockData& b : blocks) {
            stats.cells += b.cells;
            stats.ambiguousFaces += b.ambiguous;
            stats.evaluations += b.evaluations;
            stats.rootIterations += b.iterations;
            stats.polishedVertices += b.polished;
        }
        stats.centreVertices = totalCentre;
        stats.orphanVertices = orphanKeys.size();
        for (const Evaluator& fe : fullEvaluators) stats.evaluations += fe.evaluations();
        stats.triangleSeconds = clock.lap();
    });

    // Vertices without a usable gradient get the area-weighted normal of their triangles
    bool fix = false;
    for (const Vec3& n : mesh.normals) fix |= n.squaredNorm() == 0;
    if (fix) {
        std::vector<Vec3> fn = faceAreaNormals(mesh);
        for (std::size_t v = 0; v < mesh.normals.size(); ++v)
            if (mesh.normals[v].squaredNorm() == 0) mesh.normals[v] = fn[v];
    }
    if (statsOut) *statsOut = stats;
    return mesh;
}

}  // namespace blobtree
