#pragma once
/// @file vdb.h
/// OpenVDB adapter (target blobtree::vdb), without OpenVDB types in its interface: .vdb files
/// of sampled grids, and OpenVDB's volumeToMesh on them. grid.h gives the openvdb::FloatGrid
/// conversions for code that uses OpenVDB itself.
///
/// A grid is written as an openvdb::FloatGrid named "field" (GRID_UNKNOWN class: the values
/// are the field f, not a distance; the solid is where f > iso), with a linear transform of
/// the voxel size and origin, one leaf node per sampled block (inactive voxels keep their
/// sampled values), inactive tiles of the inside value for the interior boxes, and the
/// outside value as background. Metadata:
///   "iso" (double), "voxel_size" (double, scene units), "band_width_voxels" (double),
///   "scene_scale" (double), "units" (string), "inside" (string "f > iso"),
///   "inside_value" and "outside_value" (float), "creator" (string).

#include <blobtree/polygonize/indexed_mesh.h>
#include <blobtree/polygonize/sampling.h>
#include <blobtree/tree/program.h>

#include <string>

namespace blobtree {

/// Writes @p grid to @p path as a .vdb file holding one FloatGrid named @p gridName. The file
/// is written under a temporary name in the same directory and renamed at the end, so @p path
/// is never left half-written. Throws IoError (naming the path and the reason) if it cannot be
/// written.
void writeVdb(const SampledGrid& grid, const std::string& path,
              const std::string& gridName = "field");

/// Reads the FloatGrid @p gridName of a .vdb file written by writeVdb back into a SampledGrid
/// (leaf nodes become blocks, inside tiles interior boxes). Throws IoError if the file cannot
/// be read, has no such float grid, lacks the "iso" metadata or has a non-uniform transform.
SampledGrid readVdb(const std::string& path, const std::string& gridName = "field");

struct VolumeMeshOptions {
    /// OpenVDB's adaptivity in [0, 1]: 0 keeps one quad per sign-changing voxel edge; larger
    /// values merge coplanar regions into fewer, larger polygons.
    Real adaptivity = 0;
    /// OpenVDB's relaxDisorientedTriangles (only used with adaptivity > 0).
    bool relaxDisorientedTriangles = true;
    /// If set, vertex normals are -grad f / |grad f| of this program; otherwise area-weighted
    /// face normals.
    const Program* normalsFrom = nullptr;
};

struct VolumeMeshStats {
    std::size_t quads = 0;      ///< quads from volumeToMesh (each split into two triangles)
    std::size_t triangles = 0;  ///< triangles from volumeToMesh (with adaptivity > 0)
    double seconds = 0;         ///< volumeToMesh and the conversion, without sampling
};

/// OpenVDB's volumeToMesh on @p grid at its iso value. Quads are split along their shorter
/// diagonal; triangles are oriented outward (towards f < iso; OpenVDB orients towards values
/// above the iso value, i.e. into our solid, so every polygon is reversed). OpenVDB places the
/// vertices inside the voxels (a dual method), so they lie near, not on, the surface.
IndexedMesh vdbVolumeToMesh(const SampledGrid& grid, const VolumeMeshOptions& options = {},
                            VolumeMeshStats* stats = nullptr);

}  // namespace blobtree
