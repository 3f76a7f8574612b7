#pragma once
/// @file mesh_bvh.h
/// A bounding volume hierarchy over the triangles of an IndexedMesh: closest ray hits with the
/// watertight ray-triangle test (Woop, Benthin & Wald, JCGT 2013; raymarch/triangle.h) and the
/// robust slab test (Williams et al. 2005; raymarch/slab.h), and closest-point queries
/// (Ericson, "Real-Time Collision Detection", 2005, section 5.1.5).

#include <blobtree/fields/aabb.h>
#include <blobtree/polygonize/indexed_mesh.h>
#include <blobtree/raymarch/ray.h>

#include <cstdint>
#include <vector>

namespace blobtree {

struct MeshHit {
    Real t = kInfinity;
    std::uint32_t triangle = 0;
    Real b0 = 0, b1 = 0, b2 = 0;  ///< barycentrics of the hit point
};

class TriangleBvh {
public:
    /// Builds over the triangles of @p mesh (copied: the mesh need not outlive the BVH).
    /// Degenerate triangles and triangles with invalid indices are left out.
    explicit TriangleBvh(const IndexedMesh& mesh, int leafSize = 4);

    /// Closest hit with tMin < t < tMax. Triangles are two-sided.
    bool closestHit(const Ray& ray, Real tMin, Real tMax, MeshHit& hit) const;
    /// Every hit with tMin < t < tMax (unsorted): for parity (inside/outside) tests.
    std::size_t countHits(const Ray& ray, Real tMin, Real tMax) const;
    /// Closest point of the mesh to @p p; @return its distance (+inf for an empty mesh).
    Real closestPoint(const Vec3& p, Vec3& closest, std::uint32_t* triangle = nullptr) const;

    const AABB& bounds() const { return m_bounds; }
    std::size_t triangleCount() const { return m_tris.size(); }

private:
    struct Node {
        AABB box;
        std::uint32_t first = 0;  ///< leaf: first triangle; inner: left child (right: first + 1)
        std::uint32_t count = 0;  ///< leaf: triangle count; inner: 0
    };
    struct Tri {
        Vec3 p0, p1, p2;
        std::uint32_t id;
    };
    std::vector<Node> m_nodes;
    std::vector<Tri> m_tris;
    AABB m_bounds;
};

/// Closest point to @p p on the triangle (a, b, c).
Vec3 closestPointOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace blobtree
