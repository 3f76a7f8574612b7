// Marching cubes over sparse blocks, straight from the field (see marching_cubes.h).
//
// The stages of BlockMesher, each parallel over the selected blocks (sorted, so the output is
// deterministic):
//   1. select: the blocks whose cells (index box [8c, 8c + 8]) may hold the surface;
//   2. sample: the 8^3 grid points of each block, in double, on the program specialised to
//      the block's cells (in 4^3 sub-blocks, one evaluator chunk each), and their signs as bit
//      rows; then each block's neighbours: selected blocks, or the sign of a skipped block, or
//      outside the region;
//   3. vertices: a bit mask per block records which of the grid edges it owns (lower end in
//      the block) have a sign change (bit operations on the rows of signs); the edge vertices
//      are numbered block by block; then each block places its vertices on the surface
//      (mc_vertex.h does the root searches; values and gradients at the vertices in one
//      batch), straight into the mesh;
//   4. triangles: each cell takes its loops from the table of sign cases, or, with an
//      ambiguous face, builds them from face segments, and triangulates them (mc_cell.h); an
//      edge's vertex index is the owner block's base plus the rank of the edge in its mask;
//   5. assembly: centre vertices and orphan edge vertices are numbered after the edge
//      vertices, and the triangles' tagged indices are resolved into the IndexedMesh.

#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/tree/tree.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <unordered_map>

#include "block_select.h"
#include "mc_cell.h"
#include "mc_vertex.h"

namespace blobtree {

namespace {

using namespace detail::mc;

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

// Vertex index tags (top two bits) until the final numbering is known
constexpr std::uint32_t kTagMask = 0xC0000000u;
constexpr std::uint32_t kTagCentre = 0x40000000u;
constexpr std::uint32_t kTagOrphan = 0x80000000u;
constexpr std::uint32_t kIndexMask = 0x3FFFFFFFu;

inline int gatherIndex(int x, int y, int z) { return (x * kGather + y) * kGather + z; }
inline int edgeIndex(int x, int y, int z, int axis) {
    return 3 * SampledGrid::offset(x, y, z) + axis;
}

/// Set bits of @p w (SWAR count: the builtin is a library call without -mpopcnt).
inline std::uint32_t popcount64(std::uint64_t w) {
    w = w - ((w >> 1) & 0x5555555555555555u);
    w = (w & 0x3333333333333333u) + ((w >> 2) & 0x3333333333333333u);
    w = (w + (w >> 4)) & 0x0F0F0F0F0F0F0F0Fu;
    return std::uint32_t((w * 0x0101010101010101u) >> 56);
}

struct BlockData {
    Coord coord;
    Program program;  ///< specialised to the block's cells
    std::array<double, kBlockVoxels> values;
    /// Bit z of row x * 8 + y set iff grid point (x, y, z) of the block is inside (f > iso).
    std::array<std::uint8_t, kBlockDim * kBlockDim> insideRows;
    int neighbour[8];  ///< slot dx | dy << 1 | dz << 2: block index or a code
    // Vertices of owned edges: edge e has a vertex iff its mask bit is set; its index is
    // base + (the number of set bits below e)
    std::array<std::uint64_t, kMaskWords> mask{};
    std::array<std::uint32_t, kMaskWords> rankBase{};
    std::uint32_t edgeCount = 0;  ///< vertices of owned edges
    std::uint32_t base = 0;       ///< global index of the first vertex
    // Triangles (tagged indices) and centre vertices
    std::vector<MeshTriangle> triangles;
    std::vector<Vec3> centrePoints, centreNormals;
    std::uint32_t centreBase = 0;
    // Counters
    std::size_t cells = 0, ambiguous = 0, evaluations = 0, iterations = 0, polished = 0;

    bool hasEdge(int e) const { return (mask[std::size_t(e >> 6)] >> (e & 63)) & 1; }
    void setEdge(int e) { mask[std::size_t(e >> 6)] |= std::uint64_t(1) << (e & 63); }
    /// Prefix counts of the mask words and edgeCount, once every edge is set.
    void rankEdges() {
        std::uint32_t r = 0;
        for (int w = 0; w < kMaskWords; ++w) {
            rankBase[std::size_t(w)] = r;
            r += popcount64(mask[std::size_t(w)]);
        }
        edgeCount = r;
    }
    std::uint32_t rank(int e) const {
        std::uint64_t below = mask[std::size_t(e >> 6)] & ((std::uint64_t(1) << (e & 63)) - 1);
        return rankBase[std::size_t(e >> 6)] + popcount64(below);
    }
};

/// The 9^3 grid points of a block's cells. Per row of nine points along z (row x * 9 + y), bit
/// masks (bit z) of the points inside, sampled (kKnown) and outside the region (kMissing); and
/// the values f (0 where not sampled), if gathered.
struct Gathered {
    std::array<double, kGatherPoints> value;
    std::array<std::uint16_t, kGather * kGather> inside, known, missing;

    std::uint8_t state(int x, int y, int z) const {
        const int row = x * kGather + y;
        return std::uint8_t(((inside[std::size_t(row)] >> z) & 1) * kInside |
                            ((known[std::size_t(row)] >> z) & 1) * kKnown |
                            ((missing[std::size_t(row)] >> z) & 1) * kMissing);
    }
    /// The corners of cell (x, y, z) of the block, values as f - iso.
    void cellCorners(int x, int y, int z, Real iso, CellCorners& corners) const {
        for (int c = 0; c < 8; ++c) {
            int cx = x + (c & 1), cy = y + ((c >> 1) & 1), cz = z + ((c >> 2) & 1);
            corners.state[c] = state(cx, cy, cz);
            corners.value[c] = value[std::size_t(gatherIndex(cx, cy, cz))] - iso;
        }
    }
    /// Bit c set iff corner c of cell (x, y, z) of the block is inside.
    int insideMask(int x, int y, int z) const {
        const std::size_t r = std::size_t(x * kGather + y);
        const unsigned r00 = inside[r] >> z, r10 = inside[r + kGather] >> z,
                       r01 = inside[r + 1] >> z, r11 = inside[r + kGather + 1] >> z;
        return int((r00 & 1) | (r10 & 1) << 1 | (r01 & 1) << 2 | (r11 & 1) << 3 | (r00 & 2) << 3 |
                   (r10 & 2) << 4 | (r01 & 2) << 5 | (r11 & 2) << 6);
    }
    /// Bit z set iff cell (x, y, z) of the block has corners inside and outside and none
    /// outside the region.
    unsigned activeCells(int x, int y) const {
        const std::size_t r = std::size_t(x * kGather + y);
        const std::size_t rows[4] = {r, r + kGather, r + 1, r + kGather + 1};
        unsigned all = 0x1FF, any = 0, miss = 0;
        for (std::size_t q : rows) {
            all &= inside[q];
            any |= inside[q];
            miss |= missing[q];
        }
        const unsigned none = ~any & 0x1FF;
        const unsigned uniform = (all & (all >> 1)) | (none & (none >> 1));
        return ~(uniform | miss | (miss >> 1)) & 0xFF;
    }
};

/// Fills @p g for block @p b from the blocks' samples and neighbour codes: the state rows
/// always, the values if @p withValues.
void gather(const std::vector<BlockData>& blocks, const BlockData& b, bool withValues,
            Gathered& g) {
    for (int x = 0; x < kGather; ++x)
        for (int y = 0; y < kGather; ++y) {
            const int slotXY = (x >> 3) | ((y >> 3) << 1);
            const int r = (x & 7) * kBlockDim + (y & 7);
            double* dst = g.value.data() + gatherIndex(x, y, 0);
            unsigned in = 0, known = 0, missing = 0;
            // z = 0..7 from the block at dz = 0, z = 8 from the one at dz = 1
            for (int dz = 0; dz < 2; ++dz) {
                const int n = b.neighbour[slotXY | (dz << 2)];
                const int z0 = dz * kBlockDim, count = dz ? 1 : kBlockDim;
                const unsigned span = dz ? 0x100u : 0xFFu;
                if (n >= 0) {
                    const BlockData& nb = blocks[std::size_t(n)];
                    in |= (unsigned(nb.insideRows[std::size_t(r)]) << z0) & span;
                    known |= span;
                    if (withValues)
                        std::copy_n(nb.values.data() + SampledGrid::offset(x & 7, y & 7, 0), count,
                                    dst + z0);
                } else {
                    if (n == kOutsideRegion) missing |= span;
                    if (n == kSkippedInside) in |= span;
                    if (withValues) std::fill_n(dst + z0, count, 0.0);
                }
            }
            const std::size_t row = std::size_t(x * kGather + y);
            g.inside[row] = std::uint16_t(in);
            g.known[row] = std::uint16_t(known);
            g.missing[row] = std::uint16_t(missing);
        }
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

/// Vertices of edges whose owner block was skipped (only if a bound is wrong): computed once
/// each, under a lock, and shared by every cell around the edge.
class OrphanVertices {
  public:
    /// The index (in creation order) of the orphan vertex of edge @p key, made by @p make
    /// (which fills a point and a normal) the first time; @p pos gets its point.
    template <typename Make>
    std::uint32_t vertex(const OrphanKey& key, Make make, Vec3& pos) {
        std::lock_guard<std::mutex> lock(m_mutex);
        auto it = m_index.find(key);
        if (it == m_index.end()) {
            Vec3 p, n;
            make(p, n);
            it = m_index.emplace(key, std::uint32_t(m_keys.size())).first;
            m_keys.push_back(key);
            m_points.push_back(p);
            m_normals.push_back(n);
        }
        pos = m_points[it->second];
        return it->second;
    }
    std::size_t size() const { return m_keys.size(); }
    /// Creation indices sorted by key: the orphans' order in the mesh.
    std::vector<std::uint32_t> orderByKey() const {
        std::vector<std::uint32_t> order(m_keys.size());
        for (std::uint32_t k = 0; k < m_keys.size(); ++k) order[k] = k;
        std::sort(order.begin(), order.end(),
                  [&](std::uint32_t a, std::uint32_t c) { return m_keys[a] < m_keys[c]; });
        return order;
    }
    const Vec3& point(std::uint32_t k) const { return m_points[k]; }
    const Vec3& normal(std::uint32_t k) const { return m_normals[k]; }

  private:
    std::mutex m_mutex;
    std::map<OrphanKey, std::uint32_t> m_index;
    std::vector<OrphanKey> m_keys;
    std::vector<Vec3> m_points, m_normals;
};

void throwIfTooManyVertices(std::size_t n) {
    if (n >= kIndexMask)
        throw ResourceLimitError("meshing: more than 2^30 vertices; use a larger voxel size");
}

// -------------------------------------------------------------------------------------------
// The stages

class BlockMesher {
  public:
    BlockMesher(const Program& program, const MarchingCubesOptions& options,
                const detail::GridSetup& setup, const ProgressCallback& progress,
                MarchingCubesStats& stats, detail::Stopwatch& clock, IndexedMesh& mesh)
        : m_program(program),
          m_options(options),
          m_setup(setup),
          m_xf(setup.xf),
          m_iso(program.params().iso),
          m_progress(progress),
          m_stats(stats),
          m_clock(clock),
          m_mesh(mesh),
          m_fullEvaluators([&program] { return Evaluator(program); }),
          m_blockEvaluators([&program] { return Evaluator(program); }) {}

    void run() {
        if (!selectBlocks()) return;
        sampleBlocks();
        classifyNeighbours();
        m_stats.sampleSeconds = m_clock.lap();
        maskEdges();
        numberEdgeVertices();
        placeEdgeVertices();
        m_stats.vertexSeconds = m_clock.lap();
        emitTriangles();
        assemble();
        collectStats();
        m_stats.triangleSeconds = m_clock.lap();
    }

  private:
    /// Stage 1: the blocks whose cells (index box [8c, 8c + 8]) may hold the surface, sorted.
    /// False if there are none.
    bool selectBlocks() {
        detail::SelectParams sp;
        sp.padLo = 0;
        sp.padHi = 1;
        sp.bytesPerBlock = sizeof(BlockData) + 16 * 1024;  // with the expected output
        sp.maxMemory = m_options.grid.maxMemory;
        sp.what = "meshing";
        detail::BlockSelection sel = detail::selectBlocks(m_program, m_setup, sp, m_progress);
        m_stats.boundsEvaluated = sel.boundsEvaluated;
        m_stats.selectSeconds = m_clock.lap();
        const std::size_t nBlocks = sel.blocks.size();
        m_stats.blocks = nBlocks;
        if (nBlocks == 0) return false;
        m_blocks.resize(nBlocks);
        m_index.reserve(nBlocks);
        for (std::uint32_t i = 0; i < nBlocks; ++i) {
            m_blocks[i].coord = sel.blocks[i];
            m_index[detail::blockKey(sel.blocks[i])] = i;
        }
        return true;
    }

    /// Stage 2a: each block's grid points on the program specialised to its cells.
    void sampleBlocks() {
        forEachBlock("sample", [&](BlockData& b) {
            const Coord base = kBlockDim * b.coord;
            AABB cells(m_xf.worldFromIndex(base),
                       m_xf.worldFromIndex(Coord(base + Coord::Constant(kBlockDim))));
            b.program = specialize(m_program, cells);
            Evaluator& e = blockEvaluator(b);
            const std::size_t before = e.evaluations();
            const std::int32_t at[3] = {base.x(), base.y(), base.z()};
            e.latticeValues(m_xf.origin, m_xf.voxelSize, at, kBlockDim, b.values.data());
            b.evaluations += e.evaluations() - before;
            for (int r = 0; r < kBlockDim * kBlockDim; ++r) {
                unsigned bits = 0;
                for (int z = 0; z < kBlockDim; ++z)
                    bits |= unsigned(b.values[std::size_t(r * kBlockDim + z)] > m_iso) << z;
                b.insideRows[std::size_t(r)] = std::uint8_t(bits);
            }
        });
    }

    /// This thread's evaluator, set to block @p b's program (the scratch is kept).
    Evaluator& blockEvaluator(const BlockData& b) {
        Evaluator& e = m_blockEvaluators.local();
        e.setProgram(b.program);
        return e;
    }

    /// Stage 2b: each block's neighbours: selected blocks, or the sign of a skipped block (one
    /// evaluation at its first voxel, the same whichever block asks), or outside the region.
    void classifyNeighbours() {
        Evaluator e(m_program);
        std::unordered_map<std::uint64_t, int> skipped;
        for (BlockData& b : m_blocks) {
            for (int slot = 0; slot < 8; ++slot) {
                Coord n = b.coord + Coord(slot & 1, (slot >> 1) & 1, (slot >> 2) & 1);
                std::uint64_t key = detail::blockKey(n);
                auto it = m_index.find(key);
                if (it != m_index.end()) {
                    b.neighbour[slot] = int(it->second);
                } else if (!m_setup.blocks.contains(n)) {
                    b.neighbour[slot] = kOutsideRegion;
                } else {
                    auto s = skipped.find(key);
                    if (s == skipped.end()) {
                        Real v = e.value(m_xf.worldFromIndex(Coord(kBlockDim * n)));
                        int code = v > m_iso ? kSkippedInside : kSkippedOutside;
                        s = skipped.emplace(key, code).first;
                    }
                    b.neighbour[slot] = s->second;
                }
            }
        }
        m_stats.evaluations += e.evaluations();
    }

    /// Stage 3a: every block's owned edges with a sign change (that do not leave the region):
    /// the bit masks and their counts. Bit operations only: not a progress stage of its own.
    void maskEdges() {
        detail::parallelFor(std::size_t(0), m_blocks.size(), [&](std::size_t i) {
            BlockData& b = m_blocks[i];
            Gathered& g = m_gathered.local();
            gather(m_blocks, b, false, g);
            b.mask.fill(0);
            for (int x = 0; x < kBlockDim; ++x)
                for (int y = 0; y < kBlockDim; ++y) {
                    // Bit z of change[a]: edge (x, y, z) -> (x, y, z) + e_a
                    const std::size_t row = std::size_t(x * kGather + y);
                    const std::size_t up[3] = {row + kGather, row + 1, row};
                    const int shift[3] = {0, 0, 1};
                    const unsigned in = g.inside[row];
                    for (int a = 0; a < 3; ++a) {
                        unsigned change = (in ^ (unsigned(g.inside[up[a]]) >> shift[a])) &
                                          ~(unsigned(g.missing[up[a]]) >> shift[a]) & 0xFFu;
                        for (; change != 0; change &= change - 1)
                            b.setEdge(edgeIndex(x, y, __builtin_ctz(change), a));
                    }
                }
            b.rankEdges();
        });
    }

    /// Stage 3b: global numbering of the edge vertices, block by block; the mesh's arrays for
    /// them.
    void numberEdgeVertices() {
        m_totalEdge = 0;
        for (BlockData& b : m_blocks) {
            b.base = std::uint32_t(m_totalEdge);
            m_totalEdge += b.edgeCount;
            throwIfTooManyVertices(m_totalEdge);
        }
        m_mesh.points.resize(m_totalEdge);
        m_mesh.normals.resize(m_totalEdge);
        m_stats.edgeVertices = m_totalEdge;
    }

    /// Stage 3c: the vertices of every block's masked edges, into the mesh.
    void placeEdgeVertices() {
        forEachBlock("vertices", [&](BlockData& b) {
            Gathered& g = m_gathered.local();
            gather(m_blocks, b, true, g);
            placeBlockVertices(b, g, m_batches.local());
        });
    }

    /// The vertices of block @p b's masked edges, in edge order: on the surface (all edges of
    /// the block in lock step, then finished one by one where needed), with their normals.
    void placeBlockVertices(BlockData& b, const Gathered& g, EdgeBatch& batch) {
        Evaluator& e = blockEvaluator(b);
        const std::size_t before = e.evaluations();
        const Coord base = kBlockDim * b.coord;
        batch.clear();
        for (int w = 0; w < kMaskWords; ++w)
            for (std::uint64_t m = b.mask[std::size_t(w)]; m != 0; m &= m - 1) {
                const int ei = 64 * w + __builtin_ctzll(m);
                const int a = ei % 3, o = ei / 3;
                const int x = o >> 6, y = (o >> 3) & 7, z = o & 7;
                const int qx = x + (a == 0), qy = y + (a == 1), qz = z + (a == 2);
                const bool in0 = (g.inside[std::size_t(x * kGather + y)] >> z) & 1;
                const bool known1 = (g.known[std::size_t(qx * kGather + qy)] >> qz) & 1;
                Vec3 x0 = m_xf.worldFromIndex(Coord(base + Coord(x, y, z)));
                Vec3 x1 = m_xf.worldFromIndex(Coord(base + Coord(qx, qy, qz)));
                Real g0 = g.value[std::size_t(gatherIndex(x, y, z))] - m_iso;
                Real g1 = known1 ? g.value[std::size_t(gatherIndex(qx, qy, qz))] - m_iso : kUnknown;
                batch.add(x0, x1, g0, g1, in0);
            }
        const Real tol = m_options.tolerance;
        batch.solve(e, m_iso, tol, m_options.maxIterations, b.iterations);
        const std::size_t nv = batch.size();
        Vec3* points = m_mesh.points.data() + b.base;
        Vec3* normals = m_mesh.normals.data() + b.base;
        // Values and gradients at the points, in one batch (normals into the mesh for now)
        std::vector<Real>& values = m_vertexValues.local();
        values.resize(nv);
        for (std::size_t k = 0; k < nv; ++k) points[k] = batch.point(k);
        e.valuesAndGradients(points, nv, values.data(), normals);
        for (std::size_t k = 0; k < nv; ++k) {
            // The gradient for the normal also checks convergence: where the field is not
            // smooth (CSG creases) the secant steps may stop short; Newton-bisection finishes
            // those edges
            Vec3 pos = points[k];
            Vec3 grad = normals[k];
            Real gv = values[k] - m_iso;
            if (gv != 0 && !batch.newtonStepBelow(k, gv, grad, tol)) {
                pos = batch.polish(k, e, m_iso, tol, grad, b.iterations);
                ++b.polished;
            }
            if (m_options.centralNormals) grad = m_fullEvaluators.local().centralGradient(pos);
            points[k] = pos;
            normals[k] = outwardNormal(grad);
        }
        b.evaluations += e.evaluations() - before;
    }

    /// Stage 4: every block's cells to loops to triangles (tagged vertex indices).
    void emitTriangles() {
        forEachBlock("triangles", [&](BlockData& b) {
            Gathered& g = m_gathered.local();
            gather(m_blocks, b, true, g);
            emitBlockTriangles(b, g);
        });
    }

    /// The vertex of the edge @p e of cell (x, y, z) of block @p b: the owner block's vertex,
    /// or an orphan on the full program. Tagged index; @p pos gets an orphan's point (an edge
    /// vertex's is m_mesh.points[index], read only where needed).
    std::uint32_t edgeVertex(const BlockData& b, int x, int y, int z, int e, Vec3& pos) {
        const CubeTables& T = m_tables;
        int c0 = T.edgeCorner[e][0], a = T.edgeAxis[e];
        int px = x + (c0 & 1), py = y + ((c0 >> 1) & 1), pz = z + ((c0 >> 2) & 1);
        int slot = (px >> 3) | ((py >> 3) << 1) | ((pz >> 3) << 2);
        int owner = b.neighbour[slot];
        int ei = edgeIndex(px & 7, py & 7, pz & 7, a);
        if (owner >= 0 && m_blocks[std::size_t(owner)].hasEdge(ei)) {
            const BlockData& ob = m_blocks[std::size_t(owner)];
            return ob.base + ob.rank(ei);
        }
        // Orphan edge: computed once, under the lock, on the full program
        const Coord base = kBlockDim * b.coord;
        Coord p0 = base + Coord(px, py, pz);
        Coord p1 = p0 + Coord(a == 0, a == 1, a == 2);
        OrphanKey key{p0.x(), p0.y(), p0.z(), a};
        auto make = [&](Vec3& point, Vec3& normal) {
            Evaluator& fe = m_fullEvaluators.local();
            Vec3 x0 = m_xf.worldFromIndex(p0), x1 = m_xf.worldFromIndex(p1);
            Real g0 = fe.value(x0) - m_iso, g1 = fe.value(x1) - m_iso;
            Vec3 grad;
            std::size_t iters = 0;
            Real t = edgeRoot(fe, x0, x1, g0, g1, m_iso, m_options.tolerance, grad, iters);
            point = x0 + t * (x1 - x0);
            normal = outwardNormal(grad);
        };
        return kTagOrphan | m_orphans.vertex(key, make, pos);
    }

    /// The triangles of block @p b's cells, appended to b.triangles; loops without a chord
    /// triangulation get a centre vertex.
    void emitBlockTriangles(BlockData& b, const Gathered& g) {
        const Coord base = kBlockDim * b.coord;
        std::unique_ptr<Evaluator> local;  // for centre vertices, made on demand
        std::vector<std::array<int, 3>>& tris = m_loopTriangles.local();
        // About two triangles per vertex
        b.triangles.reserve(2 * std::size_t(b.edgeCount) + 16);
        for (int x = 0; x < kBlockDim; ++x)
            for (int y = 0; y < kBlockDim; ++y)
                for (unsigned active = g.activeCells(x, y); active != 0; active &= active - 1) {
                    // Cells with corners inside and outside, none outside the region
                    const int z = __builtin_ctz(active);
                    ++b.cells;
                    // The loops from the table, or (ambiguous faces) from the corner values
                    const CubeCase& cc = m_cases[g.insideMask(x, y, z)];
                    const CellLoop* loops = cc.loops;
                    int nLoops = cc.nLoops;
                    CellLoop own[4];
                    if (cc.ambiguous) {
                        CellCorners corners;
                        g.cellCorners(x, y, z, m_iso, corners);
                        int next[12];
                        b.ambiguous += std::size_t(faceSegments(corners, next));
                        nLoops = cellLoops(next, own);
                        loops = own;
                    }
                    // Loops, triangulated inside the cell
                    for (int l = 0; l < nLoops; ++l) {
                        const CellLoop& loop = loops[l];
                        const int n = loop.n;
                        std::uint32_t id[12];
                        Vec3 pos[12];
                        for (int k = 0; k < n; ++k)
                            id[k] = edgeVertex(b, x, y, z, loop.edge[k], pos[k]);
                        // A triangle needs no positions
                        if (n > 3)
                            for (int k = 0; k < n; ++k)
                                if ((id[k] & kTagMask) == 0) pos[k] = m_mesh.points[id[k]];
                        if (triangulateCellLoop(n, loop.edge, pos, tris)) {
                            for (const auto& t : tris)
                                b.triangles.push_back({id[t[0]], id[t[1]], id[t[2]]});
                            continue;
                        }
                        // Centre vertex: on the surface along the loop's normal through its
                        // centroid, inside the cell
                        if (!local) local = std::make_unique<Evaluator>(b.program);
                        AABB cell(m_xf.worldFromIndex(Coord(base + Coord(x, y, z))),
                                  m_xf.worldFromIndex(Coord(base + Coord(x + 1, y + 1, z + 1))));
                        Vec3 c = centreVertex(*local, pos, n, cell, m_iso, m_options.tolerance,
                                              b.iterations);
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
    }

    /// Stage 5: final numbering (edge vertices, then centre vertices by block, then orphans by
    /// key) and the triangles' indices resolved.
    void assemble() {
        const std::size_t nBlocks = m_blocks.size();
        m_totalCentre = 0;
        for (BlockData& b : m_blocks) {
            b.centreBase = std::uint32_t(m_totalEdge + m_totalCentre);
            m_totalCentre += b.centrePoints.size();
        }
        const std::vector<std::uint32_t> orphanOrder = m_orphans.orderByKey();
        std::vector<std::uint32_t> orphanRemap(orphanOrder.size());
        const std::size_t orphanBase = m_totalEdge + m_totalCentre;
        throwIfTooManyVertices(orphanBase + orphanOrder.size());
        for (std::uint32_t k = 0; k < orphanOrder.size(); ++k)
            orphanRemap[orphanOrder[k]] = std::uint32_t(orphanBase + k);

        m_mesh.points.resize(orphanBase + orphanOrder.size());
        m_mesh.normals.resize(m_mesh.points.size());
        std::vector<std::size_t> triBase(nBlocks + 1, 0);
        for (std::size_t i = 0; i < nBlocks; ++i) {
            BlockData& b = m_blocks[i];
            std::copy(b.centrePoints.begin(), b.centrePoints.end(),
                      m_mesh.points.begin() + b.centreBase);
            std::copy(b.centreNormals.begin(), b.centreNormals.end(),
                      m_mesh.normals.begin() + b.centreBase);
            triBase[i + 1] = triBase[i] + b.triangles.size();
        }
        for (std::uint32_t k = 0; k < orphanOrder.size(); ++k) {
            m_mesh.points[orphanBase + k] = m_orphans.point(orphanOrder[k]);
            m_mesh.normals[orphanBase + k] = m_orphans.normal(orphanOrder[k]);
        }
        m_mesh.triangles.resize(triBase[nBlocks]);
        detail::parallelFor(std::size_t(0), nBlocks, [&](std::size_t i) {
            BlockData& b = m_blocks[i];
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
                m_mesh.triangles[o++] = r;
            }
        });
    }

    void collectStats() {
        for (const BlockData& b : m_blocks) {
            m_stats.cells += b.cells;
            m_stats.ambiguousFaces += b.ambiguous;
            m_stats.evaluations += b.evaluations;
            m_stats.rootIterations += b.iterations;
            m_stats.polishedVertices += b.polished;
        }
        m_stats.centreVertices = m_totalCentre;
        m_stats.orphanVertices = m_orphans.size();
        for (const Evaluator& fe : m_fullEvaluators) m_stats.evaluations += fe.evaluations();
    }

    /// Runs @p work on every block in parallel as the progress stage @p name.
    template <typename Work>
    void forEachBlock(const char* name, Work work) {
        detail::StageProgress stage(m_progress, name, m_blocks.size());
        detail::parallelFor(std::size_t(0), m_blocks.size(), [&](std::size_t i) {
            if (stage.cancelled()) return;
            work(m_blocks[i]);
            stage.add(1);
        });
        stage.finish();
    }

    const Program& m_program;
    const MarchingCubesOptions& m_options;
    const detail::GridSetup& m_setup;
    const GridTransform m_xf;
    const Real m_iso;
    const ProgressCallback& m_progress;
    MarchingCubesStats& m_stats;
    detail::Stopwatch& m_clock;
    IndexedMesh& m_mesh;

    std::vector<BlockData> m_blocks;
    std::unordered_map<std::uint64_t, std::uint32_t> m_index;
    detail::ThreadLocal<Gathered> m_gathered;
    detail::ThreadLocal<EdgeBatch> m_batches;
    detail::ThreadLocal<std::vector<std::array<int, 3>>> m_loopTriangles;
    detail::ThreadLocal<std::vector<Real>> m_vertexValues;
    detail::ThreadLocal<Evaluator> m_fullEvaluators;   ///< on the full program
    detail::ThreadLocal<Evaluator> m_blockEvaluators;  ///< set to a block's program
    const CubeTables& m_tables = cubeTables();
    const CubeCase* const m_cases = cubeCases();
    OrphanVertices m_orphans;
    std::size_t m_totalEdge = 0, m_totalCentre = 0;
};

}  // namespace

IndexedMesh marchingCubes(const Program& program, const MarchingCubesOptions& options,
                          MarchingCubesStats* statsOut, const ProgressCallback& progress) {
    if (!program.valid()) throw InvalidArgument("program", "empty program");
    if (!(options.tolerance > 0 && options.tolerance < 1))
        throw InvalidArgument("tolerance", "the root tolerance must lie in (0, 1)");
    if (options.maxIterations < 1)
        throw InvalidArgument("maxIterations", "at least one iteration is needed");

    MarchingCubesStats stats;
    detail::Stopwatch clock;
    IndexedMesh mesh;

    detail::GridSetup setup = detail::setupGrid(program, options.grid, 2);
    stats.regionBlocks = setup.blocks.count();

    detail::runWithThreads(options.grid.threads, [&] {
        BlockMesher(program, options, setup, progress, stats, clock, mesh).run();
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
