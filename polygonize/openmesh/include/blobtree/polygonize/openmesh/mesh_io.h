#pragma once
/// @file mesh_io.h
/// OpenMesh adapter (target blobtree::openmesh), without OpenMesh types in its interface:
/// mesh files (OBJ, PLY, STL, OFF) through OpenMesh's IO, and OpenMesh's view of a mesh's
/// topology. trimesh.h gives the conversions to and from OpenMesh's TriMesh. The core's own
/// writers and readers of the same formats (MeshFormat, MeshWriteOptions) are in
/// mesh_files.h; these are a second implementation, for OpenMesh's users and as a check.
///
/// OpenMesh's add_face refuses faces that would make an edge or a vertex non-manifold (it
/// returns an invalid handle, silently). Every add_face result is checked here: refused faces
/// are counted and, as OpenMesh's own file importer does, added on copies of their vertices,
/// so that no triangle is lost on the way to a file.

#include <blobtree/polygonize/indexed_mesh.h>
#include <blobtree/polygonize/mesh_files.h>

#include <cstddef>
#include <string>

namespace blobtree {

/// What OpenMesh made of a mesh.
struct OpenMeshReport {
    std::size_t vertices = 0;      ///< in the OpenMesh mesh (refused faces add copies)
    std::size_t faces = 0;
    /// add_face calls that returned an invalid handle (non-manifold edge or vertex); each such
    /// face was added again on copies of its vertices.
    std::size_t failedFaces = 0;
    std::size_t skippedFaces = 0;  ///< repeated or out-of-range indices: not added at all
    std::size_t boundaryEdges = 0;
    std::size_t nonManifoldVertices = 0;  ///< !is_manifold(vh)
    /// Faces flagged non-manifold by OpenMesh's importer while reading a file.
    std::size_t importerComplexFaces = 0;

    bool clean() const {
        return failedFaces == 0 && skippedFaces == 0 && boundaryEdges == 0 &&
               nonManifoldVertices == 0 && importerComplexFaces == 0;
    }
};

/// Builds OpenMesh's TriMesh of @p mesh and reports on it.
OpenMeshReport checkWithOpenMesh(const IndexedMesh& mesh);

/// Writes @p mesh to @p path (format from the extension) through OpenMesh's writers. The file
/// is written under a temporary name in the same directory and renamed when complete (never a
/// half-written file). Throws InvalidArgument for an unknown extension and IoError (naming
/// the path and the reason) if the file cannot be written.
void writeMesh(const IndexedMesh& mesh, const std::string& path,
               const MeshWriteOptions& options = {}, OpenMeshReport* report = nullptr);

/// Reads a mesh file through OpenMesh's readers. With @p weld, points with identical
/// coordinates are merged afterwards (STL stores none, and OpenMesh's importer duplicates the
/// vertices of the faces it refuses), so the connectivity is that of the file's geometry.
/// Normals are read when the file has them. The file is first checked by the core's reader
/// (readMeshFile in mesh_files.h), whose IoError "PATH: REASON" refuses a malformed file; only
/// a file it accepts is read by OpenMesh, whose readers do not check everything (its PLY
/// reader loops forever on a header without end_header). Throws IoError if the file cannot
/// be read.
IndexedMesh readMesh(const std::string& path, OpenMeshReport* report = nullptr, bool weld = true);

}  // namespace blobtree
