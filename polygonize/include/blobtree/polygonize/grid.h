#pragma once
/// @file grid.h
/// The voxel grid shared by sampling and meshing: where voxels sit, how the voxel size and the
/// region are chosen, and the limits checked before anything is allocated.
///
/// Voxel (i, j, k) is the point origin + voxelSize (i, j, k) (OpenVDB's linear transform:
/// index space is voxel centres). Voxels are grouped in blocks of 8^3: block (a, b, c) holds
/// voxels 8a .. 8a + 7 along x, and so on, aligned with OpenVDB's leaf nodes.

#include <blobtree/fields/aabb.h>
#include <blobtree/fields/math.h>
#include <blobtree/tree/program.h>

#include <cstddef>
#include <cstdint>

namespace blobtree {

/// Integer voxel or block coordinates.
using Coord = Eigen::Matrix<std::int32_t, 3, 1>;

/// Index space to world space: p = origin + voxelSize * ijk.
struct GridTransform {
    Real voxelSize = 1;          ///< h > 0, scene units
    Vec3 origin = Vec3::Zero();  ///< world position of voxel (0, 0, 0), scene units

    Vec3 worldFromIndex(const Vec3& ijk) const { return origin + voxelSize * ijk; }
    Vec3 worldFromIndex(const Coord& ijk) const { return origin + voxelSize * ijk.cast<Real>(); }
    Vec3 indexFromWorld(const Vec3& p) const { return (p - origin) / voxelSize; }
};

/// Voxels per block side and per block.
constexpr int kBlockDim = 8;
constexpr int kBlockLog2 = 3;
constexpr int kBlockVoxels = 512;

/// Largest |voxel index| along any axis (2^23 = 8388608 voxels either side of the origin).
constexpr std::int64_t kMaxVoxelIndex = std::int64_t(1) << 23;

/// Block holding voxel coordinate @p v (floor division by 8).
inline Coord blockOf(const Coord& v) {
    return Coord(v.x() >> kBlockLog2, v.y() >> kBlockLog2, v.z() >> kBlockLog2);
}

/// How the grid is chosen. Give voxelSize, or resolution (voxelSize wins if both are set).
struct GridOptions {
    /// Voxel size h in scene units (> 0), or 0 to derive it from @c resolution.
    Real voxelSize = 0;
    /// Cells along the longest side of the solid's bounds (or of @c region if given):
    /// h = longest side / resolution.
    int resolution = 0;
    /// Box to sample or mesh, scene units. Empty (the default): the solid's bounds
    /// (Program::bounds(), outside which f <= iso) grown by a margin of a few voxels (see each
    /// function), so that closed surfaces give closed meshes. Required when the solid is
    /// unbounded. The surface is cut open where it leaves the region.
    AABB region;
    /// World position of voxel (0, 0, 0), scene units.
    Vec3 origin = Vec3::Zero();
    /// Memory budget in bytes for the blocks and the output. A request that would need more
    /// (judged from the number of blocks the interval bounds select, before any is
    /// allocated) throws ResourceLimitError. Default 4 GiB.
    std::size_t maxMemory = std::size_t(4) << 30;
    /// Worker threads; 0 means all cores (TBB's default).
    int threads = 0;
};

/// The voxel size @p options ask for: options.voxelSize, or the longest side of the region
/// (or of program.bounds()) divided by options.resolution. Throws InvalidArgument (field
/// "voxelSize", "resolution" or "region") if neither is valid or the bounds are unbounded.
Real resolveVoxelSize(const Program& program, const GridOptions& options);

}  // namespace blobtree
