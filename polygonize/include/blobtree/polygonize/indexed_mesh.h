#pragma once
/// @file indexed_mesh.h
/// The neutral triangle mesh every mesher writes and every checker reads (OpenVDB's
/// volumeToMesh and libigl's V/F matrices have the same shape): shared points, triangles as
/// index triples, optional per-vertex normals. No mesh library types.
///
/// Orientation: a triangle (a, b, c) faces the side its normal (b - a) x (c - a) points to;
/// for meshes of a BlobTree that is the outside, where f < iso.

#include <blobtree/fields/math.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace blobtree {

using MeshTriangle = std::array<std::uint32_t, 3>;

struct IndexedMesh {
    std::vector<Vec3> points;
    std::vector<MeshTriangle> triangles;
    /// Unit outward vertex normals, one per point, or empty.
    std::vector<Vec3> normals;

    std::size_t vertexCount() const { return points.size(); }
    std::size_t triangleCount() const { return triangles.size(); }
    bool hasNormals() const { return !normals.empty() && normals.size() == points.size(); }
    bool empty() const { return triangles.empty(); }
};

/// Combinatorial and metric properties of a mesh, computed from its index triples alone
/// (independently of any mesh library).
struct MeshTopology {
    std::size_t vertices = 0;      ///< points referenced by at least one triangle
    std::size_t unusedVertices = 0;  ///< points no triangle references
    std::size_t triangles = 0;
    std::size_t edges = 0;         ///< distinct undirected edges
    std::size_t boundaryEdges = 0;     ///< edges of exactly one triangle
    std::size_t nonManifoldEdges = 0;  ///< edges of three or more triangles
    /// Interior edges whose two triangles traverse them in the same direction (inconsistent
    /// orientation; libfive's CHECK_EDGE_PAIRS wants every edge once in each direction).
    std::size_t misorientedEdges = 0;
    /// Vertices whose triangles, linked through the edges they share at the vertex, form more
    /// than one group (e.g. two cones touching at their tips).
    std::size_t nonManifoldVertices = 0;
    std::size_t degenerateTriangles = 0;  ///< repeated index or zero area
    std::size_t invalidIndices = 0;       ///< triangles with an index out of range (ignored)
    std::size_t components = 0;           ///< connected components of triangles
    /// Euler characteristic V - E + F (V: referenced vertices). 2 for a sphere, 0 for a torus,
    /// 2 - 2g per closed orientable component of genus g.
    long long eulerCharacteristic = 0;
    Real area = 0;
    /// Enclosed volume by the divergence theorem, sum of p0 . (p1 x p2) / 6 (positive for a
    /// closed mesh whose triangles face outward; meaningful only when closed).
    Real volume = 0;

    /// No boundary edges, no non-manifold edges or vertices, consistently oriented.
    bool closedManifold() const {
        return triangles > 0 && boundaryEdges == 0 && nonManifoldEdges == 0 &&
               nonManifoldVertices == 0 && misorientedEdges == 0 && invalidIndices == 0;
    }
    /// Total genus (components - chi / 2) of a closed orientable manifold mesh; -1 otherwise.
    long long genus() const;
};

/// Counts and measures of @p mesh.
MeshTopology analyzeMesh(const IndexedMesh& mesh);

/// Signed volume (divergence theorem) of @p mesh, accumulated in long double around the
/// centroid of the points.
Real meshVolume(const IndexedMesh& mesh);

/// Unit area-weighted vertex normals from the triangles (zero for isolated points).
std::vector<Vec3> faceAreaNormals(const IndexedMesh& mesh);

/// Merges points with bit-identical coordinates (mesh readers duplicate vertices; STL stores
/// none), remaps the triangles and drops unused points. Normals of merged points are averaged.
/// @return the number of points removed.
std::size_t weldIdenticalPoints(IndexedMesh& mesh);

/// Reverses the orientation of every triangle.
void flipOrientation(IndexedMesh& mesh);

}  // namespace blobtree
