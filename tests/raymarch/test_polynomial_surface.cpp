// Algebraic surfaces sum c x^i y^j z^k: the torus written as a quartic, the tanglecube
// (degree 4, several components) and a degree-6 surface. Reference: the univariate
// polynomial along the ray built in __float128 by multiplying linear factors (not binomial
// expansion), from the ray's closest point to the coordinate origin computed in __float128;
// real roots by derivative bracketing; margin |F| / |grad F| at the critical points.
//
// 1e4 rays per shape (the __float128 reference of a degree-6 polynomial costs ~0.1 ms),
// both root finders on each.

#include <blobtree/raymarch/polynomial_surface.h>

#include <catch2/catch.hpp>
#include "support/test_stride.h"

#include "reference.h"
#include "shape_stats.h"

using namespace blobtree;
using namespace blobtree::test;

namespace {

Q powQ(Q x, int n) {
    Q r = 1;
    for (int i = 0; i < n; ++i) r *= x;
    return r;
}

/// F and grad F in __float128.
Q polyF(const std::vector<PolynomialTerm>& terms, const QVec& p, QVec* grad = nullptr) {
    Q f = 0;
    QVec g(0, 0, 0);
    for (const PolynomialTerm& t : terms) {
        Q c = t.c;
        f += c * powQ(p.x, t.i) * powQ(p.y, t.j) * powQ(p.z, t.k);
        if (t.i > 0)
            g.x += c * Q(double(t.i)) * powQ(p.x, t.i - 1) * powQ(p.y, t.j) * powQ(p.z, t.k);
        if (t.j > 0)
            g.y += c * Q(double(t.j)) * powQ(p.x, t.i) * powQ(p.y, t.j - 1) * powQ(p.z, t.k);
        if (t.k > 0)
            g.z += c * Q(double(t.k)) * powQ(p.x, t.i) * powQ(p.y, t.j) * powQ(p.z, t.k - 1);
    }
    if (grad) *grad = g;
    return f;
}

struct PolyReference {
    std::vector<Q> roots;  ///< t > 0
    Q margin = 1e300;
};

PolyReference polyReference(const Ray& ray, const std::vector<PolynomialTerm>& terms) {
    PolyReference ref;
    QVec o0(ray.o), d(ray.d);
    Q tc = -dot(o0, d) / dot(d, d);
    QVec o = o0 + tc * d;
    // q(s) = sum c (ox + s dx)^i (oy + s dy)^j (oz + s dz)^k by repeated multiplication
    QPoly q{0};
    for (const PolynomialTerm& t : terms) {
        QPoly m{Q(t.c)};
        for (int a = 0; a < t.i; ++a) m = mulQ(m, QPoly{o.x, d.x});
        for (int a = 0; a < t.j; ++a) m = mulQ(m, QPoly{o.y, d.y});
        for (int a = 0; a < t.k; ++a) m = mulQ(m, QPoly{o.z, d.z});
        q = addQ(q, m);
    }
    Q lo = -tc, hi = cauchyBoundQ(q);
    auto dist = [&](const QVec& p) {
        QVec g;
        Q f = polyF(terms, p, &g);
        Q gn = norm(g);
        return gn > 0 ? qabs(f) / gn : Q(0);
    };
    ref.margin = dist(o0);
    if (!(lo < hi)) return ref;
    for (Q s : refRootsQ(q, lo, hi)) ref.roots.push_back(tc + s);
    for (Q s : refRootsQ(derivQ(q), lo, hi)) ref.margin = qmin(ref.margin, dist(o + s * d));
    return ref;
}

std::vector<PolynomialTerm> torusTerms(double R, double r) {
    // (x^2 + y^2 + z^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2)
    double k = R * R - r * r;
    return {{1, 4, 0, 0},
            {1, 0, 4, 0},
            {1, 0, 0, 4},
            {2, 2, 2, 0},
            {2, 2, 0, 2},
            {2, 0, 2, 2},
            {2 * k - 4 * R * R, 2, 0, 0},
            {2 * k - 4 * R * R, 0, 2, 0},
            {2 * k, 0, 0, 2},
            {k * k, 0, 0, 0}};
}

std::vector<PolynomialTerm> tanglecubeTerms() {
    return {{1, 4, 0, 0}, {-5, 2, 0, 0}, {1, 0, 4, 0},   {-5, 0, 2, 0},
            {1, 0, 0, 4}, {-5, 0, 0, 2}, {11.8, 0, 0, 0}};
}

std::vector<PolynomialTerm> sexticTerms() {
    return {{1, 6, 0, 0}, {2, 0, 6, 0},   {1, 0, 0, 6},    {1, 2, 2, 0},
            {1, 0, 2, 2}, {1.5, 1, 1, 1}, {-0.5, 2, 0, 0}, {-1, 0, 0, 0}};
}

struct PolyCase {
    Ray ray;
    PolyReference ref;
};

ShapeStats runPoly(const char* name, const std::vector<PolyCase>& cases,
                   const std::vector<PolynomialTerm>& terms, double scale,
                   PolynomialRootMethod method) {
    ShapeStats st;
    st.name = name;
    for (std::size_t trial = 0; trial < cases.size(); ++trial) {
        const Ray& ray = cases[trial].ray;
        const PolyReference& ref = cases[trial].ref;
        ShapeHit hit;
        bool got = intersectPolynomialSurface(ray, terms, 0, kInfinity, hit, method);
        ++st.rays;
        double on = ray.o.norm();
        if (got && !(std::isfinite(hit.t) && hit.p.allFinite())) ++st.nonFinite;
        if (D(ref.margin) < grazingMargin(on, scale)) {
            ++st.grazing;
            continue;
        }
        Q tRef = 0;
        bool refHit = firstPositive(ref.roots, tRef);
        st.refHits += refHit;
        std::ostringstream desc;
        desc.precision(17);
        desc << "trial " << trial << " o=" << ray.o.transpose() << " d=" << ray.d.transpose()
             << " tRef=" << D(tRef) << " t=" << (got ? hit.t : -1.0);
        if (got != refHit) {
            (got ? st.falseHits : st.missed)++;
            st.fail(desc.str());
            continue;
        }
        if (!got) continue;
        QVec p = QVec(ray.o) + tRef * QVec(ray.d), g;
        polyF(terms, p, &g);
        Q dLen = norm(QVec(ray.d));
        Q cosT = qabs(dot(g, QVec(ray.d))) / (norm(g) * dLen);
        Q tErr = qabs(Q(hit.t) - tRef) * dLen * cosT / (kU * (on + scale));
        st.maxTError = std::max(st.maxTError, D(tErr));
        QVec gh;
        Q fh = polyF(terms, QVec(hit.p), &gh);
        Q dist = qabs(fh) / norm(gh) / (kU * (on + scale));
        st.maxDistError = std::max(st.maxDistError, D(dist));
        if (D(tErr) > 256 || D(dist) > 256) st.fail("accuracy: " + desc.str());
    }
    return st;
}

}  // namespace

TEST_CASE("Polynomial surfaces: Laguerre and Sturm against a __float128 reference",
          "[raymarch][polynomial_surface]") {
    const int n = 100000;
    struct Shape {
        const char* name;
        std::vector<PolynomialTerm> terms;
        double scale;
        Vec3 aim;
    } shapes[] = {{"torus (quartic terms)", torusTerms(1, 0.3), 1.3, Vec3(1.3, 1.3, 0.4)},
                  {"tanglecube", tanglecubeTerms(), 2.5, Vec3(2.5, 2.5, 2.5)},
                  {"sextic", sexticTerms(), 1.3, Vec3(1.3, 1.3, 1.3)}};
    int seed = 81;
    for (const Shape& sh : shapes) {
        std::vector<PolyCase> cases;
        for (int trial = 0; trial < n; ++trial) {
            if (!testing::strideKeeps(trial)) continue;
            Rng g(seed, trial);
            Vec3 pIn = Vec3::Zero();
            bool have = false;
            for (int k = 0; k < 30 && !have; ++k) {
                Vec3 c = g.inBox(-sh.aim, sh.aim);
                if (D(polyF(sh.terms, QVec(c))) < -1e-3) {
                    pIn = c;
                    have = true;
                }
            }
            PolyCase pc;
            pc.ray = makeTestRay(g, Vec3::Zero(), sh.scale, sh.aim / sh.scale,
                                 have && g.chance(0.2), pIn);
            pc.ref = polyReference(pc.ray, sh.terms);
            if (!pc.ref.roots.empty() && g.chance(0.3)) {
                // Adversarial: tangent at the first reference crossing, offset along the normal
                QVec pq = QVec(pc.ray.o) + pc.ref.roots[0] * QVec(pc.ray.d), gq;
                polyF(sh.terms, pq, &gq);
                Vec3 nrm = gq.toVec3().normalized();
                Vec3 tangent = nrm.cross(g.unitVector()).normalized();
                Vec3 p = pq.toVec3() + (g.chance(0.5) ? 1 : -1) *
                                           std::pow(10.0, g.uniform(-15, -2)) * sh.scale * nrm;
                pc.ray.o = p - sh.scale * std::pow(10.0, g.uniform(0.01, 6)) * tangent;
                pc.ray.d = tangent * (g.chance(0.5) ? 1.0 : std::pow(10.0, g.uniform(-3, 3)));
                pc.ref = polyReference(pc.ray, sh.terms);
            }
            cases.push_back(pc);
        }
        ++seed;
        for (PolynomialRootMethod m :
             {PolynomialRootMethod::Laguerre, PolynomialRootMethod::Sturm}) {
            std::string name =
                std::string(sh.name) + (m == PolynomialRootMethod::Sturm ? " Sturm" : " Laguerre");
            ShapeStats st = runPoly(name.c_str(), cases, sh.terms, sh.scale, m);
            checkShapeStats(st, testing::strided(n) / 20);
        }
    }
}

TEST_CASE("Polynomial surfaces: a sphere written as terms, exact cases",
          "[raymarch][polynomial_surface]") {
    std::vector<PolynomialTerm> sphere = {{1, 2, 0, 0}, {1, 0, 2, 0}, {1, 0, 0, 2}, {-4, 0, 0, 0}};
    ShapeHit hit;
    REQUIRE(
        intersectPolynomialSurface(Ray(Vec3(0, 0, -10), Vec3(0, 0, 2)), sphere, 0, kInfinity, hit));
    CHECK(hit.t == Approx(4).epsilon(1e-15));
    REQUIRE(intersectPolynomialSurface(Ray(Vec3(0, 0, -10), Vec3(0, 0, 2)), sphere, 0, kInfinity,
                                       hit, PolynomialRootMethod::Laguerre));
    CHECK(hit.t == Approx(4).epsilon(1e-15));
    std::vector<Real> t =
        polynomialCrossings(Ray(Vec3(0, 0, -10), Vec3(0, 0, 2)), sphere, -kInfinity, kInfinity);
    REQUIRE(t.size() == 2);
    CHECK(t[1] == Approx(6).epsilon(1e-15));
    // The paraboloid along its axis: the t^2 coefficient vanishes exactly
    std::vector<PolynomialTerm> para = {{1, 2, 0, 0}, {1, 0, 2, 0}, {-1, 0, 0, 1}};
    REQUIRE(
        intersectPolynomialSurface(Ray(Vec3(0, 0, -3), Vec3(0, 0, 1)), para, 0, kInfinity, hit));
    CHECK(hit.t == Approx(3).epsilon(1e-15));
    CHECK_FALSE(
        intersectPolynomialSurface(Ray(Vec3(0, 0, -3), Vec3(0, 0, 0)), para, 0, kInfinity, hit));
}
