#include <blobtree/raymarch/sphere.h>

#include <cmath>

namespace blobtree {

namespace {

/// Fills @p hit for parameter t: re-projection onto the sphere and pbrt's error bound.
void finishSphereHit(const Ray& ray, const Vec3& center, Real radius, Real t, ShapeHit& hit) {
    Vec3 local = ray.o + t * ray.d - center;
    Real len = local.norm();
    if (len > 0) local *= radius / len;
    hit.t = t;
    hit.p = center + local;
    hit.pError = gamma(5) * local.cwiseAbs() + gamma(1) * hit.p.cwiseAbs();
}

/// The nearer of the two roots inside the open interval (tMin, tMax).
bool pickRoot(Real t0, Real t1, Real tMin, Real tMax, Real& t) {
    if (t0 > tMin && t0 < tMax) {
        t = t0;
        return true;
    }
    if (t1 > tMin && t1 < tMax) {
        t = t1;
        return true;
    }
    return false;
}

}  // namespace

bool sphereCrossings(const Ray& ray, const Vec3& center, Real radius, Real& t0, Real& t1) {
    // Compute quadratic sphere coefficients
    Vec3 oc = ray.o - center;
    Real a = ray.d.squaredNorm();
    if (!std::isfinite(a) || !(a > 0)) return false;  // isfinite first: a NaN never compares
    Real b = 2 * ray.d.dot(oc);
    Real c = oc.squaredNorm() - radius * radius;
    // Discriminant from the closest point f (pbrt-v4): 4a (r + |f|)(r - |f|)
    Vec3 f = oc - (b / (2 * a)) * ray.d;
    Real lenF = f.norm();
    Real disc = 4 * a * (radius + lenF) * (radius - lenF);
    if (!(disc >= 0)) return false;
    // Stable roots q / a and c / q
    Real root = std::sqrt(disc);
    Real q = (b < 0) ? -0.5 * (b - root) : -0.5 * (b + root);
    if (q == 0) {
        t0 = t1 = 0;
        return true;
    }
    t0 = q / a;
    t1 = c / q;
    if (t0 > t1) std::swap(t0, t1);
    return true;
}

bool intersectSphereAlgebraic(const Ray& ray, const Vec3& center, Real radius, Real tMin, Real tMax,
                              ShapeHit& hit) {
    Real t0 = 0, t1 = 0, t = 0;
    if (!sphereCrossings(ray, center, radius, t0, t1)) return false;
    if (!pickRoot(t0, t1, tMin, tMax, t)) return false;
    finishSphereHit(ray, center, radius, t, hit);
    return true;
}

bool intersectSphereGeometric(const Ray& ray, const Vec3& center, Real radius, Real tMin, Real tMax,
                              ShapeHit& hit) {
    Real a = ray.d.squaredNorm();
    if (!std::isfinite(a) || !(a > 0)) return false;  // isfinite first: a NaN never compares
    // Vector from the origin to the centre and parameter of the closest approach
    Vec3 l = center - ray.o;
    Real l2 = l.squaredNorm();
    Real r2 = radius * radius;
    Real tca = l.dot(ray.d) / a;
    bool outside = l2 > r2;
    // Early out: origin outside and the ray points away
    if (outside && tca < 0) return false;
    // Early out: the closest approach is beyond the radius (f from the centre to it)
    Vec3 f = tca * ray.d - l;
    Real lenF = f.norm();
    if (!(lenF <= radius)) return false;
    // Half chord, in units of t
    Real thc = std::sqrt((radius + lenF) * (radius - lenF) / a);
    Real t = 0;
    if (!pickRoot(tca - thc, tca + thc, tMin, tMax, t)) return false;
    finishSphereHit(ray, center, radius, t, hit);
    return true;
}

}  // namespace blobtree
