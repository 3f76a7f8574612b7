// Sphere tests against a __float128 solution of the same quadratic (inputs are the exact
// doubles of the ray and sphere, so the reference is the exact answer to ~1e-30).

#include <blobtree/raymarch/sphere.h>

#include <catch2/catch.hpp>

#include "reference.h"
#include "shape_stats.h"

using namespace blobtree;
using namespace blobtree::test;

namespace {

struct SphereReference {
    bool hit = false;
    Q t = 0;
    Q margin = 0;  ///< distance from the ray to a tangency (or from the origin to the surface)
};

/// First root t > 0 and the grazing margin, in __float128.
SphereReference sphereReference(const Ray& ray, const Vec3& center, double radius) {
    SphereReference ref;
    QVec o(ray.o), d(ray.d), c(center);
    Q r = radius;
    QVec oc = o - c;
    Q a = dot(d, d), b = 2 * dot(d, oc), cc = dot(oc, oc) - r * r;
    // Margin: origin to the surface, and the closest approach (if ahead) to the surface
    Q dist0 = qabs(norm(oc) - r);
    Q tStar = -b / (2 * a);
    Q f2 = dot(oc, oc) - b * b / (4 * a);
    Q distLine = qabs(qsqrt(qmax(f2, 0)) - r);
    ref.margin = tStar > 0 ? qmin(dist0, distLine) : dist0;
    Q disc = b * b - 4 * a * cc;
    if (disc < 0) return ref;
    Q s = qsqrt(disc);
    Q q = b < 0 ? -(b - s) / 2 : -(b + s) / 2;
    Q t0 = q / a, t1 = cc / q;
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > 0) {
        ref.hit = true;
        ref.t = t0;
    } else if (t1 > 0) {
        ref.hit = true;
        ref.t = t1;
    }
    return ref;
}

struct SphereCase {
    int trial = 0;
    double radius = 1;
    Vec3 center;
    Ray ray;
    SphereReference ref;
};

/// The random spheres and rays (built once, shared by both tests).
const std::vector<SphereCase>& sphereCases(int n) {
    static std::vector<SphereCase> cases;
    if (!cases.empty()) return cases;
    for (int trial = 0; trial < n; ++trial) {
        Rng g(11, trial);
        SphereCase sc;
        sc.trial = trial;
        double radius = sc.radius = g.logUniform(1e-3, 1e3);
        Vec3 center = sc.center =
            radius * Vec3(g.uniform(-2, 2), g.uniform(-2, 2), g.uniform(-2, 2));
        bool inside = g.chance(0.2);
        Vec3 pIn = center + 0.999 * radius * std::cbrt(g.uniform()) * g.unitVector();
        Ray ray = makeTestRay(g, center, radius, Vec3::Constant(1.3), inside, pIn);
        if (!inside && g.chance(0.25)) {
            // Adversarial: a line passing the centre at radius * (1 +- 10^U(-15, -2))
            Vec3 dir = g.unitVector();
            Vec3 side = dir.cross(g.unitVector()).normalized();
            double rho =
                radius * (1 + (g.chance(0.5) ? 1 : -1) * std::pow(10.0, g.uniform(-15, -2)));
            double back = radius * std::pow(10.0, g.uniform(0.01, 6));
            ray.o = center - back * dir + rho * side;
            ray.d = dir * (g.chance(0.5) ? 1.0 : std::pow(10.0, g.uniform(-3, 3)));
        }
        sc.ray = ray;
        sc.ref = sphereReference(ray, center, radius);
        cases.push_back(sc);
    }
    return cases;
}

template <typename Test>
ShapeStats runSphere(const char* name, Test&& test, int n) {
    ShapeStats st;
    st.name = name;
    for (const SphereCase& sc : sphereCases(n)) {
        const int trial = sc.trial;
        const double radius = sc.radius;
        const Vec3& center = sc.center;
        const Ray& ray = sc.ray;
        const SphereReference& ref = sc.ref;
        ShapeHit hit;
        bool got = test(ray, center, radius, 0.0, kInfinity, hit);
        ++st.rays;
        double scale = center.norm() + radius;
        double on = ray.o.norm();
        if (got && !(std::isfinite(hit.t) && hit.p.allFinite())) ++st.nonFinite;
        if (D(ref.margin) < grazingMargin(on, scale)) {
            ++st.grazing;
            continue;
        }
        st.refHits += ref.hit;
        std::ostringstream desc;
        desc.precision(17);
        desc << "trial " << trial << " o=" << ray.o.transpose() << " d=" << ray.d.transpose()
             << " c=" << center.transpose() << " r=" << radius;
        if (got != ref.hit) {
            (got ? st.falseHits : st.missed)++;
            st.fail(desc.str());
            continue;
        }
        if (!got) continue;
        // t error along the ray, scaled by |cos theta| (the root's condition number)
        QVec pRef = QVec(ray.o) + ref.t * QVec(ray.d);
        QVec nRef = pRef - QVec(center);
        Q dLen = norm(QVec(ray.d));
        Q cosT = qabs(dot(nRef, QVec(ray.d))) / (norm(nRef) * dLen);
        Q tErr = qabs(Q(hit.t) - ref.t) * dLen * cosT / (kU * (on + scale));
        st.maxTError = std::max(st.maxTError, D(tErr));
        // Distance of the returned point to the sphere
        Q distErr = qabs(norm(QVec(hit.p) - QVec(center)) - radius) / (kU * (on + scale));
        st.maxDistError = std::max(st.maxDistError, D(distErr));
        if (D(tErr) > 256 || D(distErr) > 256) st.fail("accuracy: " + desc.str());
    }
    return st;
}

}  // namespace

TEST_CASE("Sphere tests agree with a __float128 reference on random rays", "[raymarch][sphere]") {
    const int n = 100000;
    for (int method = 0; method < 2; ++method) {
        ShapeStats st = method == 0 ? runSphere("sphere algebraic", intersectSphereAlgebraic, n)
                                    : runSphere("sphere geometric", intersectSphereGeometric, n);
        // |t - tRef| |d| <= 2^8 u (|o| + scale) / |cos theta|; point within 2^8 u (|o| + scale)
        checkShapeStats(st, n / 5);
    }
}

TEST_CASE("Sphere tests: tangent, inside and degenerate rays", "[raymarch][sphere]") {
    ShapeHit hit;
    // From the centre: the exit at t = r / |d|
    REQUIRE(intersectSphereAlgebraic(Ray(Vec3(0, 0, 0), Vec3(0, 0, 2)), Vec3(0, 0, 0), 3, 0,
                                     kInfinity, hit));
    CHECK(hit.t == 1.5);
    REQUIRE(intersectSphereGeometric(Ray(Vec3(0, 0, 0), Vec3(0, 0, 2)), Vec3(0, 0, 0), 3, 0,
                                     kInfinity, hit));
    CHECK(hit.t == 1.5);
    // Pointing away from outside: no hit
    CHECK_FALSE(intersectSphereGeometric(Ray(Vec3(0, 0, 5), Vec3(0, 0, 1)), Vec3(0, 0, 0), 1, 0,
                                         kInfinity, hit));
    CHECK_FALSE(intersectSphereAlgebraic(Ray(Vec3(0, 0, 5), Vec3(0, 0, 1)), Vec3(0, 0, 0), 1, 0,
                                         kInfinity, hit));
    // Zero and NaN directions
    CHECK_FALSE(intersectSphereAlgebraic(Ray(Vec3(0, 0, 5), Vec3(0, 0, 0)), Vec3(0, 0, 0), 1, 0,
                                         kInfinity, hit));
    CHECK_FALSE(intersectSphereGeometric(Ray(Vec3(0, 0, 5), Vec3(0, 0, 0)), Vec3(0, 0, 0), 1, 0,
                                         kInfinity, hit));
    CHECK_FALSE(intersectSphereAlgebraic(Ray(Vec3(0, 0, 5), Vec3(0, 0, std::nan(""))),
                                         Vec3(0, 0, 0), 1, 0, kInfinity, hit));
    // tMax excludes the hit
    CHECK_FALSE(intersectSphereAlgebraic(Ray(Vec3(0, 0, 5), Vec3(0, 0, -1)), Vec3(0, 0, 0), 1, 0,
                                         3.5, hit));
    // Error bound contains the true point for a distant origin
    REQUIRE(intersectSphereAlgebraic(Ray(Vec3(1e7, 0.3, 0.1), Vec3(-1, 0, 0)), Vec3(0, 0, 0), 1, 0,
                                     kInfinity, hit));
    CHECK(std::fabs(hit.p.norm() - 1) <= hit.pError.norm() + 1e-15);
}
