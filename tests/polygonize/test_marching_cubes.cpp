// Marching cubes straight from the field: exact counts on tiny grids, and on the scenes of
// known topology (sphere, torus, box offset, drilled box): closed 2-manifold meshes with the
// right Euler characteristic, volume within 1% of the closed form, vertices on the surface.
//
// Tolerances and why:
// - vertex distance to the surface <= 1e-7 h: vertices are root-searched to 1e-10 h along
//   their edge (MarchingCubesOptions::tolerance), the rest is the projection's rounding;
// - volume within 1%: vertices on the surface and flat triangles between them lose the
//   sagitta, about h^2 / (8 r) per unit area (0.2% for a sphere at h = r / 10);
// - ray agreement >= 99%: rays grazing the surface within the sagitta band may hit the field
//   but miss the mesh; hits agree within the sagitta (< h).

#include "scenes.h"
#include "support/random.h"

#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/polygonize/verify.h>

#include <catch2/catch.hpp>

#include <atomic>

using namespace blobtree;
using namespace blobtree::testing;

TEST_CASE("marching cubes: exact counts on grid cubes", "[mc]") {
    // The (2m+1)^3 inside points give 6 (2m)^2 face quads, 12 (2m) edge quads and 8 corner
    // triangles: T = 48 m^2 + 48 m + 8 triangles, and one vertex per crossing edge,
    // V = 6 (2m+1)^2 = 24 m^2 + 24 m + 6 (= 2 + T / 2, a sphere).
    const Real h = 0.1;
    for (int m = 1; m <= 3; ++m) {
        INFO("m = " << m);
        Scene s = gridCubeScene(m, h);
        Program p = s.compile();
        MarchingCubesOptions o;
        o.grid.voxelSize = h;
        MarchingCubesStats st;
        IndexedMesh mesh = marchingCubes(p, o, &st);
        CHECK(mesh.triangles.size() == std::size_t(48 * m * m + 48 * m + 8));
        CHECK(mesh.points.size() == std::size_t(24 * m * m + 24 * m + 6));
        MeshTopology t = analyzeMesh(mesh);
        CHECK(t.closedManifold());
        CHECK(t.eulerCharacteristic == 2);
        CHECK(st.ambiguousFaces == 0);
        CHECK(st.centreVertices == 0);
        CHECK(st.orphanVertices == 0);
        // F is linear along each crossing edge: every vertex is at the edge's midpoint, on a
        // face plane of the cube
        const Real half = (m + 0.5) * h;
        for (const Vec3& v : mesh.points) {
            Real d = (v.cwiseAbs() - Vec3::Constant(half)).cwiseAbs().minCoeff();
            CHECK(d < 1e-14);
        }
        CHECK(t.volume > 0);
    }
}

namespace {

struct Case {
    const char* name;
    Scene scene;
    Real h;
    bool smooth;  ///< no sharp creases (the drilled box has them where the cylinder cuts)
};

}  // namespace

TEST_CASE("marching cubes: closed meshes of scenes with known topology", "[mc]") {
    Scene sphere = sphereScene(), torus = torusScene(), boxS = boxScene(), drilled = drilledBoxScene();
    std::vector<Case> cases = {
        {"sphere", sphere, sphere.feature / 10, true},
        {"torus", torus, torus.feature / 6, true},
        {"box", boxS, boxS.feature / 6, true},
        {"drilled box", drilled, drilled.feature / 5, false},
    };
    for (const Case& c : cases) {
        INFO(c.name << ", h = " << c.h);
        Program p = c.scene.compile();
        MarchingCubesOptions o;
        o.grid.voxelSize = c.h;
        MarchingCubesStats st;
        IndexedMesh mesh = marchingCubes(p, o, &st);
        REQUIRE(!mesh.empty());
        CHECK(mesh.hasNormals());
        CHECK(st.orphanVertices == 0);
        CHECK(st.blocks < st.regionBlocks);

        MeshTopology t = analyzeMesh(mesh);
        CHECK(t.boundaryEdges == 0);
        CHECK(t.nonManifoldEdges == 0);
        CHECK(t.nonManifoldVertices == 0);
        CHECK(t.misorientedEdges == 0);
        CHECK(t.components == 1);
        CHECK(t.eulerCharacteristic == c.scene.euler);
        CHECK(t.volume == Approx(c.scene.volume).epsilon(0.01));

        VerifyOptions vo;
        vo.rays = 1500;
        VerifyReport r = verifyMesh(p, mesh, vo);
        CHECK(r.vertexDistance.failed == 0);
        CHECK(r.vertexDistance.max <= 1e-7 * c.h);
        CHECK(r.flippedTriangles == 0);
        CHECK(r.maxNormalAngle < 1e-9);
        CHECK(r.rayAgreement >= 0.99);
        if (c.smooth) {
            // Between vertices the mesh is off by the sagitta; rays hit within it
            CHECK(r.centroidDistance.max < 0.1 * c.h);
            CHECK(r.maxHitDistance < c.h);
        } else {
            // Creases are cut: triangles across one are off by up to a cell, and rays aimed at
            // the crease may pass the cut corner and hit the surface behind it
            CHECK(r.centroidDistance.max < c.h);
            CHECK(r.meanHitDistance < 0.05 * c.h);
        }
        WARN(c.name << ": " << mesh.triangles.size() << " triangles, volume error "
                    << (t.volume / c.scene.volume - 1) << ", vertex distance max "
                    << r.vertexDistance.max / c.h << " h, centroid distance max "
                    << r.centroidDistance.max / c.h << " h, ray agreement " << r.rayAgreement
                    << ", max hit distance " << r.maxHitDistance / c.h << " h, ambiguous faces "
                    << st.ambiguousFaces << ", centre vertices " << st.centreVertices);
    }
}

TEST_CASE("marching cubes: the same mesh at every scale", "[mc]") {
    // The torus scaled by 10^k and moved away from the origin: tolerances are relative to h,
    // so topology, relative volume and relative vertex distance do not change
    for (int k : {-6, 0, 6}) {
        INFO("scale 1e" << k);
        const Real scale = std::pow(10.0, k);
        Scene s = torusScene();
        Tree t = s.tree.scaled(scale).translated(Vec3(3, -2, 1) * scale);
        Program p = compile(t, FieldParams{kIso});
        MarchingCubesOptions o;
        o.grid.voxelSize = s.feature / 5 * scale;
        IndexedMesh mesh = marchingCubes(p, o);
        MeshTopology topo = analyzeMesh(mesh);
        CHECK(topo.closedManifold());
        CHECK(topo.eulerCharacteristic == 0);
        CHECK(topo.volume / (scale * scale * scale) == Approx(s.volume).epsilon(0.01));
        VerifyOptions vo;
        vo.rays = 300;
        VerifyReport r = verifyMesh(p, mesh, vo);
        CHECK(r.vertexDistance.max <= 1e-7 * o.grid.voxelSize);
        CHECK(r.rayAgreement >= 0.98);
    }
}

TEST_CASE("marching cubes: volume error falls as h^2", "[mc]") {
    Scene s = sphereScene();
    Program p = s.compile();
    Real err[2];
    for (int i = 0; i < 2; ++i) {
        MarchingCubesOptions o;
        o.grid.voxelSize = s.feature / (8 << i);
        err[i] = std::fabs(analyzeMesh(marchingCubes(p, o)).volume / s.volume - 1);
    }
    // Second order: halving h divides the error by about 4
    CHECK(err[1] < err[0] / 2.5);
}

TEST_CASE("marching cubes: output independent of the thread count", "[mc][threads]") {
    Scene s = torusScene();
    Program p = s.compile();
    MarchingCubesOptions o;
    o.grid.voxelSize = s.feature / 4;
    o.grid.threads = 1;
    MarchingCubesStats statsA, statsB;
    IndexedMesh a = marchingCubes(p, o, &statsA);
    for (int threads : {2, 3}) {
        INFO("threads " << threads);
        o.grid.threads = threads;
        IndexedMesh b = marchingCubes(p, o, &statsB);
        REQUIRE(a.points.size() == b.points.size());
        REQUIRE(a.triangles.size() == b.triangles.size());
        CHECK(a.points == b.points);
        CHECK(a.normals == b.normals);
        CHECK(a.triangles == b.triangles);
        CHECK(statsA.cells == statsB.cells);
        CHECK(statsA.evaluations == statsB.evaluations);
    }
    // Central-difference normals (per-thread evaluators on the full program), cancelled part way
    o.centralNormals = true;
    o.grid.threads = 1;
    IndexedMesh c = marchingCubes(p, o);
    o.grid.threads = 3;
    IndexedMesh d = marchingCubes(p, o);
    CHECK(c.points == d.points);
    CHECK(c.normals == d.normals);
    CHECK(c.triangles == d.triangles);
    std::atomic<int> calls{0};
    CHECK_THROWS_AS(
        marchingCubes(p, o, nullptr, [&](const char*, double f) { return ++calls < 3 && f < 0.5; }),
        CancelledError);
}

TEST_CASE("marching cubes: grid points exactly on the surface count as outside", "[mc]") {
    // Sphere radius chosen so that the grid points (+-r, 0, 0)... lie exactly on the surface
    // of an implicit sphere (F = |p|^2 - r^2 is exact for these numbers)
    const Real h = 0.125, r = 0.5;
    Tree t = implicit(ImplicitShape::sphere(Vec3::Zero(), r));
    Program p = compile(t);
    MarchingCubesOptions o;
    o.grid.voxelSize = h;
    IndexedMesh mesh = marchingCubes(p, o);
    MeshTopology topo = analyzeMesh(mesh);
    CHECK(topo.closedManifold());
    CHECK(topo.eulerCharacteristic == 2);
    CHECK(topo.volume == Approx(4.0 / 3.0 * kPi * r * r * r).epsilon(0.06));
}

TEST_CASE("marching cubes: a region cutting the surface leaves it open there", "[mc]") {
    Scene s = sphereScene(Vec3::Zero());
    Program p = s.compile();
    MarchingCubesOptions o;
    o.grid.voxelSize = s.feature / 8;
    o.grid.region = AABB(Vec3(-1, -1, -1), Vec3(1, 1, 0.1));
    MeshTopology t = analyzeMesh(marchingCubes(p, o));
    CHECK(t.boundaryEdges > 0);
    CHECK(t.nonManifoldEdges == 0);
}

TEST_CASE("marching cubes: bad options and limits", "[mc]") {
    Program p = sphereScene().compile();
    MarchingCubesOptions o;
    CHECK_THROWS_AS(marchingCubes(p, o), InvalidArgument);  // neither voxel size nor resolution
    o.grid.voxelSize = -1;
    CHECK_THROWS_AS(marchingCubes(p, o), InvalidArgument);
    o.grid.voxelSize = 1e-9;  // beyond the index range
    CHECK_THROWS_AS(marchingCubes(p, o), ResourceLimitError);
    o.grid.voxelSize = 1e-4;  // within the range, over the memory budget
    o.grid.maxMemory = 16 << 20;
    try {
        marchingCubes(p, o);
        FAIL("no exception");
    } catch (const ResourceLimitError& e) {
        CHECK(std::string(e.what()).find("memory budget") != std::string::npos);
    }
    o.grid.maxMemory = GridOptions().maxMemory;
    o.grid.voxelSize = 0;
    o.grid.resolution = 16;
    IndexedMesh m = marchingCubes(p, o);
    CHECK(analyzeMesh(m).closedManifold());
    // Cancelling through the progress callback
    o.grid.resolution = 32;
    std::vector<std::string> stages;
    CHECK_THROWS_AS(marchingCubes(p, o, nullptr,
                                  [&](const char* stage, double) {
                                      stages.emplace_back(stage);
                                      return std::string(stage) != "vertices";
                                  }),
                    CancelledError);
    CHECK(!stages.empty());
    // An empty solid (the field never exceeds iso) gives an empty mesh
    Program none = compile(point(Vec3::Zero(), 1, 0.3, KernelSpec::poly(2)));
    o.grid.voxelSize = 0.05;
    CHECK(marchingCubes(none, o).empty());
    // An unbounded solid needs a region
    Program slab = compile(implicit(ImplicitShape::cylinder(0.3)));
    o.grid.voxelSize = 0.05;
    CHECK_THROWS_AS(marchingCubes(slab, o), InvalidArgument);
    o.grid.region = AABB(Vec3(-1, -1, -1), Vec3(1, 1, 1));
    MeshTopology t = analyzeMesh(marchingCubes(slab, o));
    CHECK(t.boundaryEdges > 0);  // cut open at z = +-1
    CHECK(t.nonManifoldEdges == 0);
}

TEST_CASE("marching cubes: ambiguous faces follow the asymptotic decider", "[mc]") {
    // Two blobs on diagonal corners of a grid face (h = 1): their centres are the only inside
    // grid points. Strength 1 merges them (f at the face centre 0.85 > iso), strength 0.55
    // keeps them apart (0.47 < iso); the decider's bilinear saddle agrees in both cases.
    for (Real s : {1.0, 0.55}) {
        INFO("strength " << s);
        Tree t = point(Vec3(0, 0, 0), 1.2, s, KernelSpec::poly(2)) +
                 point(Vec3(1, 1, 0), 1.2, s, KernelSpec::poly(2));
        Program p = compile(t);
        Evaluator e(p);
        const bool merged = e.value(Vec3(0.5, 0.5, 0)) > kIso;
        CHECK(merged == (s == 1.0));
        MarchingCubesOptions o;
        o.grid.voxelSize = 1;
        MarchingCubesStats st;
        IndexedMesh mesh = marchingCubes(p, o, &st);
        MeshTopology topo = analyzeMesh(mesh);
        CHECK(st.ambiguousFaces == 2);  // the face seen from the cells on either side
        CHECK(topo.closedManifold());
        CHECK(topo.components == (merged ? 1u : 2u));
        CHECK(topo.eulerCharacteristic == (merged ? 2 : 4));
        CHECK(topo.genus() == 0);
    }
}

#include "support/random_trees.h"

TEST_CASE("marching cubes: random trees give closed 2-manifold meshes", "[mc][random]") {
    // Every node kind, negative strengths, non-compact kernels, CSG: the topology guarantee
    // must hold whatever the field. Trees with unbounded solids are meshed in a box (open
    // where the surface leaves it).
    std::size_t ambiguous = 0, centres = 0, closed = 0;
    for (std::uint64_t seed = 1; seed <= 400; ++seed) {
        INFO("seed " << seed);
        RandomTrees rt(seed);
        Tree t = rt.tree(4);
        Program p = compile(t);
        const bool bounded = p.bounds().isFinite();
        if (bounded && p.bounds().empty()) continue;
        MarchingCubesOptions o;
        o.grid.voxelSize = p.scale() / (seed % 2 ? 20 : 48);
        o.grid.origin = Vec3(0.0123, -0.0071, 0.0033) * p.scale();
        if (!bounded) o.grid.region = AABB(Vec3::Constant(-2.5), Vec3::Constant(2.5));
        MarchingCubesStats st;
        IndexedMesh mesh = marchingCubes(p, o, &st);
        MeshTopology topo = analyzeMesh(mesh);
        CHECK(topo.nonManifoldEdges == 0);
        CHECK(topo.nonManifoldVertices == 0);
        CHECK(topo.misorientedEdges == 0);
        CHECK(st.orphanVertices == 0);
        if (bounded) {
            CHECK(topo.boundaryEdges == 0);
            if (!mesh.empty()) {
                CHECK(topo.genus() >= 0);
                ++closed;
            }
        }
        // Vertices lie on the surface along their edges: |f - iso| is tiny against |grad f| h
        Evaluator e(p);
        Real worst = 0;
        for (std::size_t v = 0; v < mesh.points.size(); v += 7) {
            Vec3 g;
            Real f = e.valueAndGradient(mesh.points[v], g) - p.params().iso;
            Real gn = g.norm();
            if (gn > 0 && std::isfinite(gn) && std::isfinite(f)) worst = std::max(worst, std::fabs(f) / (gn * o.grid.voxelSize));
        }
        CHECK(worst < 1e-6);
        ambiguous += st.ambiguousFaces;
        centres += st.centreVertices;
    }
    WARN("random trees: " << closed << " closed meshes, " << ambiguous << " ambiguous faces, "
                          << centres << " centre vertices");
    CHECK(ambiguous > 0);
}

TEST_CASE("marching cubes: particle sets give closed meshes on their surface", "[mc][particles]") {
    // An SPH-like block (a jittered lattice of spacing 2r below a wave, support 4r, volume
    // weights, iso 0.6, cells of 1.5r), alone, under a transform, and mixed with other leaves
    const Real r = 0.05;
    Rng rng(31);
    std::vector<Vec3> pos;
    for (int i = 0; i < 20; ++i)
        for (int j = 0; j < 16; ++j)
            for (int k = 0; k < 14; ++k) {
                Vec3 p(2 * r * i, 2 * r * j, 2 * r * k);
                if (p.z() > 0.9 + 0.3 * std::sin(3 * p.x()) * std::cos(4 * p.y())) continue;
                pos.push_back(p + drawVec([&](int) { return uniform(rng, -0.25, 0.25) * r; }));
            }
    Tree fluid = particles(pos, 4 * r, 1, KernelSpec::poly(3), ParticleWeights::Sph);
    Tree scenes[] = {
        fluid,
        fluid.rotated(Vec3(1, 1, 0), 30).scaled(Vec3(1, 1.3, 0.8)),
        difference(sum({fluid, point(Vec3(1, 0.8, 1.2), 0.5)}),
                   implicit(ImplicitShape::sphere(Vec3(0.4, 0.4, 0.3), 0.3)))};
    for (int s = 0; s < 3; ++s) {
        INFO("scene " << s);
        FieldParams fp;
        fp.iso = 0.6;
        Program p = compile(scenes[s], fp);
        MarchingCubesOptions o;
        o.grid.voxelSize = 1.5 * r;
        o.grid.threads = 1;
        MarchingCubesStats st;
        IndexedMesh mesh = marchingCubes(p, o, &st);
        MeshTopology topo = analyzeMesh(mesh);
        CHECK(mesh.triangles.size() > 1000);
        CHECK(topo.closedManifold());
        CHECK(st.orphanVertices == 0);
        Evaluator e(p);
        Real worst = 0;
        for (const Vec3& v : mesh.points) {
            Vec3 g;
            Real f = e.valueAndGradient(v, g) - fp.iso;
            worst = std::max(worst, std::fabs(f) / (g.norm() * o.grid.voxelSize));
        }
        CHECK(worst < 1e-7);
        // The same mesh on two threads
        o.grid.threads = 2;
        IndexedMesh two = marchingCubes(p, o);
        CHECK(two.points == mesh.points);
        CHECK(two.triangles.size() == mesh.triangles.size());
    }
}
