#pragma once
/// @file triangle.h
/// Ray–triangle tests. None uses an absolute epsilon: an absolute determinant threshold
/// scales with edge length squared and loses every triangle of a small mesh.
/// - Möller & Trumbore, "Fast, Minimum Storage Ray/Triangle Intersection", JGT 2(1), 1997:
///   no precomputation; det == 0 rejects. Not watertight.
/// - Badouel, "An Efficient Ray-Polygon Intersection", Graphics Gems, 1990: precomputed
///   plane, projection onto the plane of the two non-dominant normal axes, 2D barycentrics.
///   Not watertight.
/// - Woop, Benthin & Wald, "Watertight Ray/Triangle Intersection", JCGT 2(1), 2013, in the
///   form of pbrt-v4 (IntersectTriangle): translate to the ray origin, permute so that the
///   largest |d| component is z, shear the ray onto +z, and evaluate 2D edge functions with
///   differenceOfProducts. Edges shared by two triangles give bit-identical edge functions
///   (same vertices, same ray transform), so no ray passes between them. An edge function that
///   is exactly 0 is re-evaluated exactly in __float128 (the products of doubles are exact
///   there). t is accepted only if t > deltaT, pbrt's conservative bound on its error.
///
/// Results: t and the barycentrics (b0, b1, b2) of the hit p = b0 p0 + b1 p1 + b2 p2. The
/// normal is not computed (triangleNormal() does it on request).

#include <blobtree/raymarch/ray.h>

namespace blobtree {

struct TriangleHit {
    Real t = kInfinity;
    Real b0 = 0, b1 = 0, b2 = 0;
};

/// Möller–Trumbore; accepts tMin < t < tMax.
bool intersectTriangleMollerTrumbore(const Ray& ray, const Vec3& p0, const Vec3& p1, const Vec3& p2,
                                     Real tMin, Real tMax, TriangleHit& hit);

/// Precomputed data of Badouel's test.
struct BadouelTriangle {
    Vec3 n = Vec3::Zero();  ///< plane normal (p1 - p0) x (p2 - p0), not normalised
    Real planeD = 0;        ///< n . p0
    int u = 0, v = 1;       ///< the projection axes (the dominant axis of n is dropped)
    Real p0u = 0, p0v = 0;  ///< p0 projected
    Real e1u = 0, e1v = 0, e2u = 0, e2v = 0;  ///< p1 - p0 and p2 - p0 projected
    Real invDet = 0;                          ///< 1 / (e1u e2v - e1v e2u)
    bool valid = false;                       ///< false for degenerate triangles

    static BadouelTriangle make(const Vec3& p0, const Vec3& p1, const Vec3& p2);
};

/// Badouel's test; accepts tMin < t < tMax.
bool intersectTriangleBadouel(const Ray& ray, const BadouelTriangle& tri, Real tMin, Real tMax,
                              TriangleHit& hit);

/// The ray transform of the watertight test, computed once per ray.
struct WatertightRay {
    int kx = 0, ky = 1, kz = 2;   ///< permutation: kz is the axis of largest |d|
    Real sx = 0, sy = 0, sz = 1;  ///< shear: -d_kx / d_kz, -d_ky / d_kz, 1 / d_kz
    Vec3 o = Vec3::Zero();
    bool valid = false;  ///< false for zero or non-finite directions

    explicit WatertightRay(const Ray& ray);
};

/// Watertight test (Woop et al. 2013 / pbrt-v4); accepts tMin < t < tMax, and when tMin >= 0
/// also requires t > deltaT.
bool intersectTriangleWatertight(const WatertightRay& wr, const Vec3& p0, const Vec3& p1,
                                 const Vec3& p2, Real tMin, Real tMax, TriangleHit& hit);

inline bool intersectTriangleWatertight(const Ray& ray, const Vec3& p0, const Vec3& p1,
                                        const Vec3& p2, Real tMin, Real tMax, TriangleHit& hit) {
    return intersectTriangleWatertight(WatertightRay(ray), p0, p1, p2, tMin, tMax, hit);
}

/// Unit geometric normal (p1 - p0) x (p2 - p0) / |...| (zero for a degenerate triangle).
Vec3 triangleNormal(const Vec3& p0, const Vec3& p1, const Vec3& p2);

}  // namespace blobtree
