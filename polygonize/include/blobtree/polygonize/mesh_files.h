#pragma once
/// @file mesh_files.h
/// Mesh files (OBJ, PLY, STL, OFF) written and read straight from IndexedMesh, without a mesh
/// library. The OpenMesh adapter (openmesh/mesh_io.h) is a second writer and reader of the
/// same formats.
///
/// What the writers write:
///  - PLY: "format binary_little_endian 1.0" (or "ascii 1.0"), element vertex with float x, y,
///    z and, with normals, float nx, ny, nz; element face with "property list uchar int
///    vertex_indices" (the header OpenMesh writes). PLY values are single precision (float) in
///    both encodings; ASCII PLY writes each float's shortest text.
///  - OBJ: "# N vertices, M faces", then "v x y z" (and "vn nx ny nz" after each "v" line with
///    normals), then "f a b c" or, with normals, "f a//a b//b c//c" (1-based).
///  - OFF: "OFF" or, with normals, "NOFF"; "N M 0"; "x y z [nx ny nz]" lines; "3 a b c" lines.
///  - STL: binary (80-byte header, uint32 count, 50 bytes per triangle: float normal, three
///    float vertices, a zero uint16), or ASCII "solid blobtree ... endsolid blobtree". The
///    normal is the unit face normal (b - a) x (c - a), zero for a triangle of zero area.
/// Text numbers are written by std::to_chars from the double values: with the default
/// precision 17, the shortest text that reads back as the same double (so a text file holds
/// the mesh's points exactly); with a precision p < 17, p significant digits.
/// Triangles with a repeated index or an index out of range are not written (counted in
/// MeshWriteReport), as no format has a meaning for them; points that are not finite are
/// refused (InvalidArgument) before the file exists.

#include <blobtree/polygonize/indexed_mesh.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace blobtree {

enum class MeshFormat { Obj, Ply, Stl, Off };

/// The format named by the extension of @p path (.obj, .ply, .stl, .off; any case). Throws
/// InvalidArgument (field "path") for any other extension.
MeshFormat meshFormatFromPath(const std::string& path);
const char* meshFormatName(MeshFormat f);

struct MeshWriteOptions {
    /// Binary PLY and STL (OBJ and OFF are always text).
    bool binary = true;
    /// Vertex normals in OBJ, PLY and OFF (when the mesh has them). STL stores face normals.
    bool normals = true;
    /// Significant digits of text numbers, in [1, 17]: 17 is the shortest text that reads back
    /// as the same double (at most 17 digits), fewer digits round.
    int precision = 17;
};

/// What a writer left out.
struct MeshWriteReport {
    std::size_t triangles = 0;         ///< triangles written
    std::size_t skippedTriangles = 0;  ///< repeated or out-of-range indices: not written
};

/// Writes @p mesh to @p path in the format of its extension. The file is written under a
/// temporary name beside @p path and renamed when complete (AtomicFile): never a half-written
/// file. Throws InvalidArgument for an unknown extension, a precision outside [1, 17], more
/// points than the format's indices hold, or a point that is not finite; IoError (naming the
/// path and the reason) if the file cannot be written, every write and the final close checked.
void writeMeshFile(const IndexedMesh& mesh, const std::string& path,
                   const MeshWriteOptions& options = {}, MeshWriteReport* report = nullptr);

/// The bytes writeMeshFile would write for @p format.
std::string encodeMesh(const IndexedMesh& mesh, MeshFormat format,
                       const MeshWriteOptions& options = {}, MeshWriteReport* report = nullptr);

struct MeshReadOptions {
    /// Merge points with bit-identical coordinates in every format (weldIdenticalPoints).
    /// STL, which stores each triangle's corners separately, is always welded.
    bool weld = false;
    /// Files larger than this are refused.
    std::uint64_t maxBytes = std::uint64_t(1) << 34;
};

/// Reads a mesh file (format from the extension):
///  - PLY ascii, binary_little_endian and binary_big_endian; vertex x, y, z and optional nx,
///    ny, nz of any scalar type (other properties and elements skipped); faces from the list
///    vertex_indices (or vertex_index) with any count and index types.
///  - OBJ: v, vn and f lines (v, v/t, v//n and v/t/n corners, negative indices relative to the
///    end); other lines ignored. Normals are kept when every point has one, given through the
///    corners (or, without corner normals, when there are as many vn as v lines).
///  - OFF and NOFF (COFF/CNOFF colours skipped).
///  - STL binary and ASCII, welded by identical coordinates.
/// Polygons are split into fans (a, b, c), (a, c, d), ... Normals are read as written.
/// Throws InvalidArgument for an unknown extension and IoError "PATH: REASON" if the file
/// cannot be read or is malformed, REASON naming the line (text) or byte offset (binary).
IndexedMesh readMeshFile(const std::string& path, const MeshReadOptions& options = {});

/// The mesh held by @p data in @p format; @p name names it in messages. As readMeshFile.
IndexedMesh parseMesh(std::string_view data, MeshFormat format, const std::string& name,
                      const MeshReadOptions& options = {});

}  // namespace blobtree
