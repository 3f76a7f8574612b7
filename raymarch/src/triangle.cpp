#include <blobtree/raymarch/triangle.h>

#include <cmath>

namespace blobtree {

bool intersectTriangleMollerTrumbore(const Ray& ray, const Vec3& p0, const Vec3& p1, const Vec3& p2,
                                     Real tMin, Real tMax, TriangleHit& hit) {
    // Determinant from the edge vectors and the direction
    Vec3 e1 = p1 - p0, e2 = p2 - p0;
    Vec3 pvec = ray.d.cross(e2);
    Real det = e1.dot(pvec);
    if (det == 0 || !std::isfinite(det)) return false;
    Real invDet = 1 / det;
    // Barycentric u; NaN-safe: the negated tests reject NaN
    Vec3 tvec = ray.o - p0;
    Real u = tvec.dot(pvec) * invDet;
    if (!(u >= 0 && u <= 1)) return false;
    // Barycentric v
    Vec3 qvec = tvec.cross(e1);
    Real v = ray.d.dot(qvec) * invDet;
    if (!(v >= 0 && u + v <= 1)) return false;
    Real t = e2.dot(qvec) * invDet;
    if (!(t > tMin && t < tMax)) return false;
    hit.t = t;
    hit.b0 = 1 - u - v;
    hit.b1 = u;
    hit.b2 = v;
    return true;
}

BadouelTriangle BadouelTriangle::make(const Vec3& p0, const Vec3& p1, const Vec3& p2) {
    BadouelTriangle tri;
    Vec3 e1 = p1 - p0, e2 = p2 - p0;
    tri.n = e1.cross(e2);
    tri.planeD = tri.n.dot(p0);
    // Drop the dominant axis of the normal
    Vec3 an = tri.n.cwiseAbs();
    int k = an.x() > an.y() ? (an.x() > an.z() ? 0 : 2) : (an.y() > an.z() ? 1 : 2);
    tri.u = (k + 1) % 3;
    tri.v = (k + 2) % 3;
    tri.p0u = p0[tri.u];
    tri.p0v = p0[tri.v];
    tri.e1u = e1[tri.u];
    tri.e1v = e1[tri.v];
    tri.e2u = e2[tri.u];
    tri.e2v = e2[tri.v];
    Real det = differenceOfProducts(tri.e1u, tri.e2v, tri.e1v, tri.e2u);
    tri.valid = det != 0 && std::isfinite(det);
    tri.invDet = tri.valid ? 1 / det : 0;
    return tri;
}

bool intersectTriangleBadouel(const Ray& ray, const BadouelTriangle& tri, Real tMin, Real tMax,
                              TriangleHit& hit) {
    if (!tri.valid) return false;
    // Intersect the plane n . p = planeD
    Real denom = tri.n.dot(ray.d);
    if (denom == 0) return false;
    Real t = (tri.planeD - tri.n.dot(ray.o)) / denom;
    if (!(t > tMin && t < tMax)) return false;
    // Project the hit point and solve for the barycentrics in 2D
    Real pu = ray.o[tri.u] + t * ray.d[tri.u] - tri.p0u;
    Real pv = ray.o[tri.v] + t * ray.d[tri.v] - tri.p0v;
    Real b1 = (pu * tri.e2v - pv * tri.e2u) * tri.invDet;
    if (!(b1 >= 0 && b1 <= 1)) return false;
    Real b2 = (tri.e1u * pv - tri.e1v * pu) * tri.invDet;
    if (!(b2 >= 0 && b1 + b2 <= 1)) return false;
    hit.t = t;
    hit.b0 = 1 - b1 - b2;
    hit.b1 = b1;
    hit.b2 = b2;
    return true;
}

WatertightRay::WatertightRay(const Ray& ray) {
    o = ray.o;
    // Checked first: NaN components never reach a comparison
    valid = allFinite(ray.d) && allFinite(ray.o);
    if (!valid) return;
    Vec3 ad = ray.d.cwiseAbs();
    // Permute so that the largest |d| component becomes z
    kz = ad.x() > ad.y() ? (ad.x() > ad.z() ? 0 : 2) : (ad.y() > ad.z() ? 1 : 2);
    kx = kz + 1;
    if (kx == 3) kx = 0;
    ky = kx + 1;
    if (ky == 3) ky = 0;
    Real dz = ray.d[kz];
    valid = dz != 0;
    if (!valid) return;
    // Shear coefficients that map d onto +z
    sx = -ray.d[kx] / dz;
    sy = -ray.d[ky] / dz;
    sz = 1 / dz;
}

namespace {

/// a b - c d evaluated exactly and rounded once (products of doubles are exact in
/// __float128's 113-bit significand), for the sign of an edge function that rounded to 0.
Real exactDifferenceOfProducts(Real a, Real b, Real c, Real d) {
    __float128 r = (__float128)a * (__float128)b - (__float128)c * (__float128)d;
    return (Real)r;
}

}  // namespace

bool intersectTriangleWatertight(const WatertightRay& wr, const Vec3& p0, const Vec3& p1,
                                 const Vec3& p2, Real tMin, Real tMax, TriangleHit& hit) {
    if (!wr.valid) return false;
    // Return no intersection if the triangle is degenerate
    if ((p2 - p0).cross(p1 - p0).squaredNorm() == 0) return false;
    // Translate vertices to the ray origin
    Vec3 p0t = p0 - wr.o, p1t = p1 - wr.o, p2t = p2 - wr.o;
    // Permute components
    Vec3 q0(p0t[wr.kx], p0t[wr.ky], p0t[wr.kz]);
    Vec3 q1(p1t[wr.kx], p1t[wr.ky], p1t[wr.kz]);
    Vec3 q2(p2t[wr.kx], p2t[wr.ky], p2t[wr.kz]);
    // Apply the shear to x and y (z is scaled later, only if needed)
    q0.x() += wr.sx * q0.z();
    q0.y() += wr.sy * q0.z();
    q1.x() += wr.sx * q1.z();
    q1.y() += wr.sy * q1.z();
    q2.x() += wr.sx * q2.z();
    q2.y() += wr.sy * q2.z();
    // Edge functions
    Real e0 = differenceOfProducts(q1.x(), q2.y(), q1.y(), q2.x());
    Real e1 = differenceOfProducts(q2.x(), q0.y(), q2.y(), q0.x());
    Real e2 = differenceOfProducts(q0.x(), q1.y(), q0.y(), q1.x());
    // Fall back to exact evaluation at edges
    if (e0 == 0 || e1 == 0 || e2 == 0) {
        e0 = exactDifferenceOfProducts(q1.x(), q2.y(), q1.y(), q2.x());
        e1 = exactDifferenceOfProducts(q2.x(), q0.y(), q2.y(), q0.x());
        e2 = exactDifferenceOfProducts(q0.x(), q1.y(), q0.y(), q1.x());
    }
    // Edge and determinant tests
    if ((e0 < 0 || e1 < 0 || e2 < 0) && (e0 > 0 || e1 > 0 || e2 > 0)) return false;
    Real det = e0 + e1 + e2;
    if (det == 0 || !std::isfinite(det)) return false;
    // Scaled hit distance
    q0.z() *= wr.sz;
    q1.z() *= wr.sz;
    q2.z() *= wr.sz;
    Real tScaled = e0 * q0.z() + e1 * q1.z() + e2 * q2.z();
    Real invDet = 1 / det;
    Real t = tScaled * invDet;
    if (!(t > tMin && t < tMax)) return false;
    // Ensure that t is conservatively greater than zero (pbrt-v4's deltaT)
    if (tMin >= 0) {
        Real maxZt = Vec3(q0.z(), q1.z(), q2.z()).cwiseAbs().maxCoeff();
        Real deltaZ = gamma(3) * maxZt;
        Real maxXt = Vec3(q0.x(), q1.x(), q2.x()).cwiseAbs().maxCoeff();
        Real maxYt = Vec3(q0.y(), q1.y(), q2.y()).cwiseAbs().maxCoeff();
        Real deltaX = gamma(5) * (maxXt + maxZt);
        Real deltaY = gamma(5) * (maxYt + maxZt);
        Real deltaE = 2 * (gamma(2) * maxXt * maxYt + deltaY * maxXt + deltaX * maxYt);
        Real maxE = Vec3(e0, e1, e2).cwiseAbs().maxCoeff();
        Real deltaT =
            3 * (gamma(3) * maxE * maxZt + deltaE * maxZt + deltaZ * maxE) * std::fabs(invDet);
        if (t <= deltaT) return false;
    }
    hit.t = t;
    hit.b0 = e0 * invDet;
    hit.b1 = e1 * invDet;
    hit.b2 = e2 * invDet;
    return true;
}

Vec3 triangleNormal(const Vec3& p0, const Vec3& p1, const Vec3& p2) {
    Vec3 n = (p1 - p0).cross(p2 - p0);
    Real len = n.norm();
    return len > 0 ? Vec3(n / len) : Vec3::Zero();
}

}  // namespace blobtree
