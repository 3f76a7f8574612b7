#pragma once
// Grid set-up and the interval-bound octree descent that selects the blocks near the surface
// (shared by sampling and marching cubes; not installed).

#include <blobtree/polygonize/sampling.h>

#include "parallel_util.h"

#include <vector>

namespace blobtree::detail {

struct GridSetup {
    GridTransform xf;
    AABB region;              ///< world box
    BlockBox blocks;          ///< the region's blocks
    bool empty = true;        ///< no solid and no region: nothing to do
};

/// Resolves voxel size and region (default: bounds grown by @p marginVoxels voxels) and checks
/// the index range. Throws InvalidArgument or ResourceLimitError.
GridSetup setupGrid(const Program& program, const GridOptions& options, Real marginVoxels);

struct SelectParams {
    /// The box tested for block c is the index box [8c - padLo, 8c + 7 + padHi].
    Real padLo = 0;
    Real padHi = 0;
    bool dense = false;         ///< select every block of the region
    std::size_t bytesPerBlock = 1;
    std::size_t maxMemory = 0;  ///< budget for the selected blocks
    const char* what = "sampling";
};

struct BlockSelection {
    std::vector<Coord> blocks;        ///< sorted by (x, y, z)
    std::vector<BlockBox> interior;   ///< sorted by lo
    std::size_t boundsEvaluated = 0;
    std::size_t interiorBlocks = 0;
};

/// World box of the index box [lo, hi] (voxel coordinates, may be fractional).
inline AABB indexBox(const GridTransform& xf, const Vec3& lo, const Vec3& hi) {
    return AABB(xf.worldFromIndex(lo), xf.worldFromIndex(hi));
}

/// Selects the blocks whose test box may hold the surface. Throws ResourceLimitError when the
/// selected blocks would exceed the memory budget (checked while descending, before anything
/// is allocated for them), CancelledError when @p progress asks to stop.
BlockSelection selectBlocks(const Program& program, const GridSetup& grid,
                            const SelectParams& params, const ProgressCallback& progress);

/// Key of a block coordinate for hash maps (coordinates are within +-2^20).
inline std::uint64_t blockKey(const Coord& b) {
    const std::uint64_t m = (std::uint64_t(1) << 21) - 1;
    return ((std::uint64_t(std::int64_t(b.x()) + (1 << 20)) & m) << 42) |
           ((std::uint64_t(std::int64_t(b.y()) + (1 << 20)) & m) << 21) |
           (std::uint64_t(std::int64_t(b.z()) + (1 << 20)) & m);
}

inline bool coordLess(const Coord& a, const Coord& b) {
    if (a.x() != b.x()) return a.x() < b.x();
    if (a.y() != b.y()) return a.y() < b.y();
    return a.z() < b.z();
}

std::string formatBytes(double bytes);

}  // namespace blobtree::detail
