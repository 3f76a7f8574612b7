#include <blobtree/raymarch/polynomial_surface.h>
#include <blobtree/raymarch/quadric.h>
#include <blobtree/raymarch/shape_intervals.h>
#include <blobtree/raymarch/slab.h>
#include <blobtree/raymarch/sphere.h>
#include <blobtree/raymarch/superquadric.h>
#include <blobtree/raymarch/torus.h>

#include <algorithm>

namespace blobtree {

namespace {

QuadricCoefficients quadricOf(const ImplicitShape& shape) {
    switch (shape.type) {
        case ShapeType::Cylinder:
            return cylinderCoefficients(shape.radius);
        case ShapeType::Paraboloid:
            return paraboloidCoefficients();
        case ShapeType::Hyperboloid:
            return hyperboloidCoefficients();
        default:
            return shape.coefficients;
    }
}

bool intersectCube(const Ray& ray, const AABB& box, Real tMin, Real tMax, ShapeHit& hit) {
    Real t0 = 0, t1 = 0;
    if (!intersectAABB(ray, box, -kInfinity, kInfinity, t0, t1)) return false;
    Real t = (t0 > tMin && t0 < tMax) ? t0 : ((t1 > tMin && t1 < tMax) ? t1 : kInfinity);
    if (t == kInfinity) return false;
    hit.t = t;
    hit.p = ray.o + t * ray.d;
    hit.pError = gamma(3) * (ray.o.cwiseAbs() + (t * ray.d).cwiseAbs());
    return true;
}

}  // namespace

bool intersectShape(const Ray& ray, const ImplicitShape& shape, Real tMin, Real tMax,
                    ShapeHit& hit) {
    switch (shape.type) {
        case ShapeType::Sphere:
            return intersectSphere(ray, shape.center, shape.radius, tMin, tMax, hit);
        case ShapeType::Cube:
            return intersectCube(ray, AABB(shape.lo, shape.hi), tMin, tMax, hit);
        case ShapeType::Torus:
            return intersectTorus(ray, shape.major, shape.minor, tMin, tMax, hit);
        case ShapeType::Cylinder:
            return intersectCylinder(ray, shape.radius, tMin, tMax, hit);
        case ShapeType::Paraboloid:
        case ShapeType::Hyperboloid:
        case ShapeType::Quadric:
            return intersectQuadric(ray, quadricOf(shape), tMin, tMax, hit);
        case ShapeType::Superellipsoid:
            return intersectSuperellipsoid(ray, shape.exponents[0], shape.exponents[1], tMin, tMax,
                                           hit);
        case ShapeType::Supertoroid:
            return intersectSupertoroid(ray, shape.major, shape.minor, shape.exponents[0],
                                        shape.exponents[1], tMin, tMax, hit);
        case ShapeType::Ratioquadric:
            return intersectRatioquadric(ray, shape.exponents, tMin, tMax, hit);
        case ShapeType::Polynomial:
            return intersectPolynomialSurface(ray, shape.terms, tMin, tMax, hit);
    }
    return false;
}

void shapeIntervals(const Ray& ray, const ImplicitShape& shape, Real tMin, Real tMax,
                    RayIntervals& out) {
    switch (shape.type) {
        case ShapeType::Sphere: {
            Real t0 = 0, t1 = 0;
            if (!sphereCrossings(ray, shape.center, shape.radius, t0, t1)) return;
            t0 = std::max(t0, tMin);
            t1 = std::min(t1, tMax);
            if (t0 < t1) out.append(t0, t1);
            return;
        }
        case ShapeType::Cube: {
            Real t0 = 0, t1 = 0;
            if (intersectAABB(ray, AABB(shape.lo, shape.hi), tMin, tMax, t0, t1) && t0 < t1)
                out.append(t0, t1);
            return;
        }
        case ShapeType::Torus:
            torusIntervals(ray, shape.major, shape.minor, tMin, tMax, out);
            return;
        case ShapeType::Cylinder:
            cylinderIntervals(ray, shape.radius, tMin, tMax, out);
            return;
        case ShapeType::Paraboloid:
        case ShapeType::Hyperboloid:
        case ShapeType::Quadric:
            quadricIntervals(ray, quadricOf(shape), tMin, tMax, out);
            return;
        case ShapeType::Superellipsoid:
            superellipsoidIntervals(ray, shape.exponents[0], shape.exponents[1], tMin, tMax, out);
            return;
        case ShapeType::Supertoroid:
            supertoroidIntervals(ray, shape.major, shape.minor, shape.exponents[0],
                                 shape.exponents[1], tMin, tMax, out);
            return;
        case ShapeType::Ratioquadric:
            ratioquadricIntervals(ray, shape.exponents, tMin, tMax, out);
            return;
        case ShapeType::Polynomial:
            polynomialIntervals(ray, shape.terms, tMin, tMax, out);
            return;
    }
}

int shapeFirstEnd(const Ray& ray, const ImplicitShape& shape, Real tMin, Real tMax,
                  const EndWindows& windows, Real& t, bool& entering) {
    if (shape.type != ShapeType::Superellipsoid) return -1;
    return superellipsoidFirstEnd(ray, shape.exponents[0], shape.exponents[1], tMin, tMax, windows,
                                  t, entering);
}

bool shapeHasFirstEnd(const ImplicitShape& shape) {
    return shape.type == ShapeType::Superellipsoid &&
           superellipsoidIsConvex(shape.exponents[0], shape.exponents[1]);
}

Real shapeValueAndGradient(const ImplicitShape& shape, const Vec3& p, Vec3& gradient) {
    if (shape.type == ShapeType::Superellipsoid) {
        Real f = 0;
        if (superellipsoidValueAndGradient(p, shape.exponents[0], shape.exponents[1], f, gradient))
            return f;
    }
    return shape.valueAndGradient(p, gradient);
}

}  // namespace blobtree
