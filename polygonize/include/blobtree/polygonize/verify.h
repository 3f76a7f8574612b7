#pragma once
/// @file verify.h
/// Checks a mesh against the field it was made from: distance of its vertices to the surface,
/// rays traced against the mesh and against the field, normals, and topology.

#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/indexed_mesh.h>
#include <blobtree/raymarch/ray.h>
#include <blobtree/tree/program.h>

#include <cstddef>
#include <cstdint>

namespace blobtree {

/// First crossing of {f = iso} along a ray, for checking meshes: the ray is clipped to the
/// solid's bounds, then split front to back into segments; a segment whose interval bound of f
/// (over the segment's box) excludes iso holds no surface and is skipped (Mitchell 1990); the
/// others are halved down to minFeature * scale, where a sign change of f between the ends is
/// refined by safeguarded Newton-bisection. Surface pieces thinner than minFeature * scale
/// along the ray and tangent grazes may be missed; nothing thicker is. One per thread.
class FieldRayCaster {
public:
    explicit FieldRayCaster(const Program& program, Real minFeature = 1e-6,
                            Real tolerance = 1e-13);
    /// Rays are clipped to this box (default: the solid's bounds, if finite; an unbounded
    /// solid needs a box here, or nothing is hit).
    void setClip(const AABB& box) { m_clip = box; }
    /// Smallest t in (tMin, tMax) with a crossing.
    bool firstHit(const Ray& ray, Real tMin, Real tMax, Real& t);
    std::size_t evaluations() const { return m_eval.evaluations(); }
    std::size_t boundsEvaluated() const { return m_bounds; }

private:
    Real field(const Ray& ray, Real t);
    Evaluator m_eval;
    Real m_minLength, m_tolerance, m_iso;
    AABB m_clip;
    std::size_t m_bounds = 0;
};

/// Projection of a point onto {f = iso}, bracketed: (1) the gradient line p + s grad f / |grad f|
/// is searched both ways for a sign change of f - iso (from the Newton estimate, doubling);
/// (2) Newton projection steps x - (f - iso) grad f / |grad f|^2 follow the gradient field
/// until the sign changes. Each bracket is refined by safeguarded Newton-bisection to a point
/// of the surface. @return the distance from @p p to the nearest surface point found, an upper
/// bound of the distance to the surface (equal to it where the surface is locally flat); +inf
/// if none lies within @p maxDistance. @p onSurface gets that point. @p tolerance (scene
/// units; 0: 1e-14 max(scale, |p|)) ends the refinement.
Real projectToSurface(Evaluator& eval, const Vec3& p, Real maxDistance, Vec3* onSurface = nullptr,
                      Real tolerance = 0);

/// How rays are traced against the field.
enum class FieldRayMethod : std::uint8_t {
    BlobIntersector,    ///< raymarch's BlobIntersector (exact polynomial spans where possible)
    IntervalBisection   ///< FieldRayCaster above (independent of raymarch's intersector)
};

struct VerifyOptions {
    /// Rays traced against both the mesh and the field. Origins lie on the sphere of twice the
    /// radius of the bounding sphere of the solid's bounds (and of the mesh), aimed at uniform
    /// points of the box.
    std::size_t rays = 4096;
    std::uint64_t seed = 1;
    /// Also measure the distance to the surface at triangle centroids.
    bool centroids = true;
    /// Projection gives up beyond this distance, times Program::scale().
    Real maxProjection = 0.25;
    FieldRayMethod fieldRays = FieldRayMethod::BlobIntersector;
    /// Thinnest surface piece along a ray the field tracer must find (times scale; the
    /// minFeature of BlobIntersector and FieldRayCaster).
    Real rayMinFeature = 1e-6;
    int threads = 0;  ///< 0: all cores
};

struct DistanceStats {
    std::size_t count = 0;   ///< points measured
    std::size_t failed = 0;  ///< points with no surface within VerifyOptions::maxProjection
    Real max = 0;            ///< over the measured points, scene units
    Real mean = 0;
    Real rms = 0;
};

struct VerifyReport {
    MeshTopology topology;
    Real scale = 1;  ///< Program::scale(), the scene's characteristic length

    /// Distance of the vertices to the surface along the gradient (projectToSurface).
    DistanceStats vertexDistance;
    /// The same at triangle centroids (between vertices).
    DistanceStats centroidDistance;

    std::size_t rays = 0;
    std::size_t raysAgree = 0;      ///< both hit, or both miss
    std::size_t raysBothHit = 0;
    std::size_t raysMeshOnly = 0;   ///< the mesh is hit, the field is not
    std::size_t raysFieldOnly = 0;  ///< the field is hit, the mesh is not
    Real rayAgreement = 1;          ///< raysAgree / rays
    Real maxHitDistance = 0;        ///< largest |p_mesh - p_field| over rays that both hit
    Real meanHitDistance = 0;

    /// Angle between the mesh's vertex normals (or, without them, area-weighted face
    /// normals) and -grad f / |grad f| at the vertices, radians.
    bool meshHasNormals = false;
    std::size_t normalsCompared = 0;
    Real maxNormalAngle = 0;
    Real meanNormalAngle = 0;
    /// Triangles whose geometric normal points into the solid at their centroid
    /// ((b - a) x (c - a) . grad f > 0): wrongly oriented.
    std::size_t flippedTriangles = 0;
    double seconds = 0;
};

/// Verifies @p mesh against @p program. Throws InvalidArgument for an empty program,
/// CancelledError if @p progress returns false.
VerifyReport verifyMesh(const Program& program, const IndexedMesh& mesh,
                        const VerifyOptions& options = {}, const ProgressCallback& progress = {});

}  // namespace blobtree
