#pragma once
/// @file trimesh.h
/// Conversions between IndexedMesh and OpenMesh's TriMesh (double precision points and
/// normals, with status flags). Includes OpenMesh.

#include <blobtree/polygonize/openmesh/mesh_io.h>

// OpenMesh's IO must be included before its mesh kernels
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

namespace blobtree {

struct OpenMeshTraits : public OpenMesh::DefaultTraits {
    typedef OpenMesh::Vec3d Point;
    typedef OpenMesh::Vec3d Normal;
    VertexAttributes(OpenMesh::Attributes::Normal | OpenMesh::Attributes::Status);
    FaceAttributes(OpenMesh::Attributes::Normal | OpenMesh::Attributes::Status);
    EdgeAttributes(OpenMesh::Attributes::Status);
};

using TriMesh = OpenMesh::TriMesh_ArrayKernelT<OpenMeshTraits>;

/// OpenMesh's mesh of @p mesh. Every add_face result is checked; a refused face is counted in
/// @p report and added on copies of its vertices (flagged fixed_nonmanifold), so no triangle
/// is lost. Vertex normals are copied when the mesh has them.
TriMesh toTriMesh(const IndexedMesh& mesh, OpenMeshReport* report = nullptr);

/// The IndexedMesh of an OpenMesh mesh (deleted elements skipped), with its vertex normals if
/// @p withNormals.
IndexedMesh fromTriMesh(const TriMesh& mesh, bool withNormals = true);

/// Boundary edges, non-manifold vertices and counts of @p mesh (failedFaces is left 0).
OpenMeshReport inspectTriMesh(const TriMesh& mesh);

}  // namespace blobtree
