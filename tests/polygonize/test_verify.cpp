// Checks against the field: projection onto the surface, the field ray caster, and verifyMesh
// on meshes with known defects. References are closed forms (sphere distances and ray hits).

#include "scenes.h"

#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/polygonize/verify.h>

#include <catch2/catch.hpp>

#include <random>

#include "support/random.h"

using namespace blobtree;
using namespace blobtree::testing;

TEST_CASE("projection onto a sphere gives the distance to it", "[verify]") {
    const Vec3 c(0.1, -0.2, 0.05);
    Scene s = sphereScene(c);
    const Real r = s.feature;
    Program p = s.compile();
    Evaluator e(p);
    std::mt19937_64 rng(3);
    testing::Uniform u(-1, 1);
    for (int i = 0; i < 200; ++i) {
        Vec3 dir = Vec3(u(rng), u(rng), u(rng)).normalized();
        Real off = 0.3 * r * u(rng);
        Vec3 x = c + (r + off) * dir;
        Vec3 q;
        Real d = projectToSurface(e, x, r, &q);
        INFO("offset " << off);
        CHECK(d == Approx(std::fabs(off)).margin(1e-12));
        CHECK(((q - c).norm() - r) == Approx(0).margin(1e-12));
    }
    // Nothing within reach: +inf
    CHECK(std::isinf(projectToSurface(e, c + Vec3(3, 0, 0), 0.1)));
}

TEST_CASE("field ray caster agrees with the analytic sphere", "[verify]") {
    const Vec3 c(0.1, -0.2, 0.05);
    Scene s = sphereScene(c);
    const Real r = s.feature;
    Program p = s.compile();
    FieldRayCaster caster(p);
    std::mt19937_64 rng(5);
    testing::Uniform u(-1, 1);
    int hits = 0;
    for (int i = 0; i < 500; ++i) {
        Vec3 o = c + 3 * Vec3(u(rng), u(rng), u(rng)).normalized();
        Vec3 d = (c + 0.8 * Vec3(u(rng), u(rng), u(rng)) - o) * (0.5 + u(rng) * u(rng));
        // Exact: |o + t d - c|^2 = r^2
        Vec3 oc = o - c;
        Real A = d.dot(d), B = 2 * d.dot(oc), C = oc.dot(oc) - r * r;
        Real t0, t1;
        int n = solveQuadratic(A, B, C, t0, t1);
        Real t;
        bool hit = caster.firstHit(Ray(o, d), 0, kInfinity, t);
        // Grazing rays (tiny chord) may go either way
        Real chord = n == 2 ? (t1 - t0) * d.norm() : 0;
        if (n == 2 && chord < 1e-4 * r) continue;
        CHECK(hit == (n == 2 && t1 > 0));
        if (hit && n == 2) {
            ++hits;
            CHECK(t == Approx(t0).epsilon(1e-10));
        }
    }
    CHECK(hits > 100);
}

TEST_CASE("verifyMesh reports defects of a good mesh made bad", "[verify]") {
    Scene s = sphereScene();
    Program p = s.compile();
    MarchingCubesOptions mo;
    mo.grid.voxelSize = s.feature / 6;
    IndexedMesh mesh = marchingCubes(p, mo);
    VerifyOptions vo;
    vo.rays = 500;
    VerifyReport good = verifyMesh(p, mesh, vo);
    CHECK(good.topology.closedManifold());
    CHECK(good.meshHasNormals);
    CHECK(good.normalsCompared == mesh.points.size());
    CHECK(good.rays == 500);
    CHECK(good.raysAgree == good.raysBothHit + (good.rays - good.raysBothHit - good.raysMeshOnly -
                                                 good.raysFieldOnly));

    SECTION("vertices pushed off the surface by 1%") {
        IndexedMesh m = mesh;
        const Vec3& c = kSphereCentre;
        for (Vec3& v : m.points) v = c + 1.01 * (v - c);
        VerifyReport r = verifyMesh(p, m, vo);
        CHECK(r.vertexDistance.max == Approx(0.01 * s.feature).epsilon(1e-6));
        CHECK(r.vertexDistance.mean == Approx(0.01 * s.feature).epsilon(1e-6));
    }
    SECTION("a removed triangle") {
        IndexedMesh m = mesh;
        m.triangles.erase(m.triangles.begin() + 10);
        VerifyReport r = verifyMesh(p, m, vo);
        CHECK(r.topology.boundaryEdges == 3);
        CHECK(r.topology.eulerCharacteristic == 1);
    }
    SECTION("reversed triangles") {
        IndexedMesh m = mesh;
        flipOrientation(m);
        VerifyReport r = verifyMesh(p, m, vo);
        CHECK(r.flippedTriangles == m.triangles.size());
        CHECK(r.topology.volume < 0);
    }
    SECTION("normals turned by 0.1 rad; without normals, face normals are used") {
        IndexedMesh m = mesh;
        for (Vec3& n : m.normals) {
            Vec3 t = n.unitOrthogonal();
            n = std::cos(0.1) * n + std::sin(0.1) * t;
        }
        VerifyReport r = verifyMesh(p, m, vo);
        CHECK(r.maxNormalAngle == Approx(0.1).epsilon(1e-9));
        m.normals.clear();
        VerifyReport f = verifyMesh(p, m, vo);
        CHECK(!f.meshHasNormals);
        CHECK(f.maxNormalAngle > 0);
        CHECK(f.maxNormalAngle < 0.3);
    }
    SECTION("a mesh of another sphere: rays disagree") {
        IndexedMesh m = mesh;
        for (Vec3& v : m.points) v *= 0.5;
        VerifyReport r = verifyMesh(p, m, vo);
        CHECK(r.raysFieldOnly > 0);
        CHECK(r.rayAgreement < 0.95);
    }
}

TEST_CASE("verifyMesh: both field ray tracers agree", "[verify]") {
    Scene s = torusScene();
    Program p = s.compile();
    MarchingCubesOptions mo;
    mo.grid.voxelSize = s.feature / 6;
    IndexedMesh mesh = marchingCubes(p, mo);
    VerifyOptions vo;
    vo.rays = 2000;
    vo.fieldRays = FieldRayMethod::BlobIntersector;
    VerifyReport a = verifyMesh(p, mesh, vo);
    vo.fieldRays = FieldRayMethod::IntervalBisection;
    VerifyReport b = verifyMesh(p, mesh, vo);
    CHECK(a.rayAgreement >= 0.99);
    CHECK(b.rayAgreement >= 0.99);
    CHECK(std::fabs(double(a.raysBothHit) - double(b.raysBothHit)) <= 0.005 * vo.rays);
    CHECK(a.maxHitDistance == Approx(b.maxHitDistance).margin(1e-3 * mo.grid.voxelSize));
}

TEST_CASE("verifyMesh does not depend on the thread count", "[verify][threads]") {
    // Counts and maxima are the same whatever the split of the work; sums over threads are
    // added in another order, so the means agree to rounding.
    const Program p = torusScene().compile();
    MarchingCubesOptions mo;
    mo.grid.resolution = 30;  // cells along the longest side of the bounds
    const IndexedMesh mesh = marchingCubes(p, mo);
    for (FieldRayMethod method :
         {FieldRayMethod::BlobIntersector, FieldRayMethod::IntervalBisection}) {
        VerifyOptions vo;
        vo.rays = 600;
        vo.fieldRays = method;
        vo.threads = 1;
        VerifyReport a = verifyMesh(p, mesh, vo);
        REQUIRE(a.raysBothHit > 0);
        for (int threads : {2, 3}) {
            INFO("threads " << threads);
            vo.threads = threads;
            VerifyReport b = verifyMesh(p, mesh, vo);
            CHECK(b.vertexDistance.count == a.vertexDistance.count);
            CHECK(b.vertexDistance.failed == a.vertexDistance.failed);
            CHECK(b.vertexDistance.max == a.vertexDistance.max);
            CHECK(b.vertexDistance.rms == Approx(a.vertexDistance.rms).epsilon(1e-12));
            CHECK(b.centroidDistance.count == a.centroidDistance.count);
            CHECK(b.centroidDistance.max == a.centroidDistance.max);
            CHECK(b.normalsCompared == a.normalsCompared);
            CHECK(b.maxNormalAngle == a.maxNormalAngle);
            CHECK(b.meanNormalAngle == Approx(a.meanNormalAngle).epsilon(1e-12));
            CHECK(b.flippedTriangles == a.flippedTriangles);
            CHECK(b.raysAgree == a.raysAgree);
            CHECK(b.raysBothHit == a.raysBothHit);
            CHECK(b.raysMeshOnly == a.raysMeshOnly);
            CHECK(b.raysFieldOnly == a.raysFieldOnly);
            CHECK(b.maxHitDistance == a.maxHitDistance);
            CHECK(b.meanHitDistance == Approx(a.meanHitDistance).epsilon(1e-12));
        }
    }
}
