#pragma once
/// @file sampling.h
/// Sparse sampling of a BlobTree's field on a voxel grid, in blocks of 8^3 voxels: only the
/// blocks near the surface are evaluated, the rest is known to be wholly inside or outside
/// from interval bounds.
///
/// Block selection is an octree descent in block units (Mitchell, "Robust ray intersection
/// with interval arithmetic", GI 1990; libfive's interval octree): starting from a cube of
/// blocks covering the region, a node whose interval bound of f (Evaluator::bound) over its
/// voxels, widened by the narrow band, excludes iso is classified wholly inside (f > iso) or
/// wholly outside (f <= iso) and not visited further; the others are split into 8 until single
/// blocks remain. Each selected block is evaluated with the batched evaluator on the program
/// specialised to the block (Evaluator::valuesInBox), in parallel (TBB, one Evaluator per
/// thread, the Program shared).
///
/// Narrow band: a block is evaluated if the surface may come within bandWidth voxels of it
/// (per axis), so every voxel within bandWidth voxels (Euclidean) of the surface is stored. A
/// stored voxel is marked active when |f - iso| <= L * bandWidth * h, L the Lipschitz bound of
/// f over the block widened by the band: every voxel within bandWidth voxels of the surface is
/// active (|f - iso| <= L * distance); some farther ones may be too.

#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/grid.h>

#include <array>
#include <string>
#include <unordered_map>
#include <vector>

namespace blobtree {

struct SampleOptions {
    GridOptions grid;
    /// Half width of the narrow band in voxels (>= 1; OpenVDB's level sets use 3). The
    /// default region is the solid's bounds grown by bandWidth + 1 voxels.
    Real bandWidth = 3;
    /// Evaluate every block of the region (the dense baseline; no interval pruning).
    bool dense = false;
    /// Name of the scene's length unit, stored in the grid's metadata ("" if unknown).
    std::string units;
};

struct SampleStats {
    std::size_t blocks = 0;           ///< blocks evaluated voxel by voxel
    std::size_t regionBlocks = 0;     ///< blocks in the region (a dense grid evaluates all)
    std::size_t boundsEvaluated = 0;  ///< interval bounds computed to select blocks
    std::size_t interiorBlocks = 0;   ///< blocks classified wholly inside
    std::size_t evaluations = 0;      ///< field values computed
    std::size_t activeVoxels = 0;
    double selectSeconds = 0;
    double sampleSeconds = 0;
};

/// Inclusive box of block coordinates.
struct BlockBox {
    Coord lo = Coord::Zero();
    Coord hi = Coord::Constant(-1);
    bool contains(const Coord& b) const {
        return (b.array() >= lo.array()).all() && (b.array() <= hi.array()).all();
    }
    std::size_t count() const {
        Coord d = hi - lo + Coord::Ones();
        return (d.array() > 0).all() ? std::size_t(d.x()) * std::size_t(d.y()) * std::size_t(d.z())
                                     : 0;
    }
};

/// The field sampled in sparse blocks: block coordinates to 8^3 float values.
class SampledGrid {
public:
    /// Offset of voxel (x, y, z), 0 <= x, y, z < 8, inside a block: z fastest (OpenVDB's leaf
    /// layout, so blocks copy straight into leaf buffers).
    static constexpr int offset(int x, int y, int z) { return (x << 6) | (y << 3) | z; }

    struct Block {
        Coord coord = Coord::Zero();  ///< block coordinates: voxels 8 coord .. 8 coord + 7
        std::array<float, kBlockVoxels> values{};  ///< f at each voxel
        std::array<std::uint64_t, 8> active{};     ///< bit offset(x, y, z): in the band
        bool isActive(int off) const { return (active[off >> 6] >> (off & 63)) & 1; }
        void setActive(int off, bool on);
    };

    GridTransform transform;
    Real iso = 0.5;        ///< the surface is {f = iso}, the solid {f > iso}
    Real bandWidth = 3;    ///< narrow band half width, voxels
    Real sceneScale = 1;   ///< Program::scale() of the sampled scene
    std::string units;     ///< scene length unit ("" if unknown)
    /// Value reported for voxels outside every block and interior box (below iso).
    float outsideValue = 0;
    /// Value of the interior boxes (above iso). Both lie beyond every sampled |f - iso|, like
    /// the clamped values of a narrow-band level set.
    float insideValue = 1;
    /// Sampled blocks, sorted by coordinate (x, then y, then z).
    std::vector<Block> blocks;
    /// Boxes of blocks wholly inside the solid (f > iso everywhere), not stored voxel by voxel.
    std::vector<BlockBox> interior;
    SampleStats stats;

    /// Rebuilds the coordinate index; call after changing @c blocks.
    void buildIndex();
    /// The block at block coordinates @p b, or null.
    const Block* findBlock(const Coord& b) const;
    /// Value at voxel @p v: sampled, else insideValue in an interior box, else outsideValue.
    /// (Interior boxes are searched linearly.)
    float value(const Coord& v) const;
    bool isActive(const Coord& v) const;
    std::size_t activeVoxelCount() const;
    /// Bytes held by the blocks.
    std::size_t memoryBytes() const { return blocks.size() * sizeof(Block); }

private:
    std::unordered_map<std::uint64_t, std::uint32_t> m_index;
};

/// Samples @p program's field. Throws InvalidArgument for bad options, ResourceLimitError if
/// the blocks would exceed options.grid.maxMemory or the index range, CancelledError if
/// @p progress returns false. An empty solid gives a grid without blocks.
SampledGrid sample(const Program& program, const SampleOptions& options = {},
                   const ProgressCallback& progress = {});

}  // namespace blobtree
