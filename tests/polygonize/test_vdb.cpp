// OpenVDB adapter: FloatGrid conversion, .vdb files round trip, OpenVDB's volumeToMesh with
// exact counts on tiny grids and closed meshes of the test scenes.

#include "scenes.h"

#include <blobtree/polygonize/sampling.h>
#include <blobtree/polygonize/verify.h>
#include <blobtree/polygonize/vdb/grid.h>
#include <blobtree/polygonize/vdb/vdb.h>

#include <catch2/catch.hpp>

#include <filesystem>
#include <set>

using namespace blobtree;
using namespace blobtree::testing;

namespace {

std::set<std::tuple<int, int, int>> interiorBlocks(const SampledGrid& g) {
    std::set<std::tuple<int, int, int>> s;
    for (const BlockBox& b : g.interior)
        for (int x = b.lo.x(); x <= b.hi.x(); ++x)
            for (int y = b.lo.y(); y <= b.hi.y(); ++y)
                for (int z = b.lo.z(); z <= b.hi.z(); ++z) s.insert({x, y, z});
    return s;
}

}  // namespace

TEST_CASE("vdb: FloatGrid holds the sampled values, transform and metadata", "[vdb]") {
    Scene s = sphereScene();
    Program p = s.compile();
    SampleOptions o;
    o.grid.voxelSize = s.feature / 20;
    o.grid.origin = Vec3(0.001, 0.002, -0.003);
    o.units = "mm";
    SampledGrid g = sample(p, o);
    REQUIRE(g.interior.size() > 0);
    openvdb::FloatGrid::Ptr vg = toFloatGrid(g);
    CHECK(vg->getName() == "field");
    CHECK(vg->tree().leafCount() == g.blocks.size());
    CHECK(vg->activeVoxelCount() == g.activeVoxelCount());
    CHECK(vg->metaValue<double>("iso") == kIso);
    CHECK(vg->metaValue<double>("voxel_size") == g.transform.voxelSize);
    CHECK(vg->metaValue<std::string>("units") == "mm");
    openvdb::FloatGrid::ConstAccessor acc = vg->getConstAccessor();
    for (const SampledGrid::Block& b : g.blocks)
        for (int x = 0; x < 8; x += 3)
            for (int y = 0; y < 8; y += 2)
                for (int z = 0; z < 8; ++z) {
                    Coord v = kBlockDim * b.coord + Coord(x, y, z);
                    openvdb::Coord ijk(v.x(), v.y(), v.z());
                    CHECK(acc.getValue(ijk) == b.values[std::size_t(SampledGrid::offset(x, y, z))]);
                    // World positions agree
                    openvdb::Vec3d w = vg->transform().indexToWorld(ijk);
                    Vec3 ours = g.transform.worldFromIndex(v);
                    CHECK((Vec3(w[0], w[1], w[2]) - ours).norm() < 1e-15);
                }
    // Inside tiles and background
    const BlockBox& in = g.interior.front();
    Coord v = kBlockDim * in.lo;
    CHECK(acc.getValue(openvdb::Coord(v.x(), v.y(), v.z())) == g.insideValue);
    CHECK(acc.getValue(openvdb::Coord(100000, 0, 0)) == g.outsideValue);
}

TEST_CASE("vdb: written and read back gives the same grid", "[vdb]") {
    Scene s = torusScene();
    Program p = s.compile();
    SampleOptions o;
    o.grid.voxelSize = s.feature / 10;
    o.bandWidth = 2;
    SampledGrid g = sample(p, o);
    std::string path = tempPath("torus.vdb");
    std::filesystem::remove(path);
    writeVdb(g, path);
    REQUIRE(std::filesystem::exists(path));
    SampledGrid r = readVdb(path);
    CHECK(r.iso == g.iso);
    CHECK(r.bandWidth == g.bandWidth);
    CHECK(r.sceneScale == g.sceneScale);
    CHECK(r.transform.voxelSize == g.transform.voxelSize);
    CHECK((r.transform.origin - g.transform.origin).norm() == 0);
    CHECK(r.insideValue == g.insideValue);
    CHECK(r.outsideValue == g.outsideValue);
    REQUIRE(r.blocks.size() == g.blocks.size());
    for (std::size_t i = 0; i < g.blocks.size(); ++i) {
        CHECK(r.blocks[i].coord == g.blocks[i].coord);
        CHECK(r.blocks[i].values == g.blocks[i].values);
        CHECK(r.blocks[i].active == g.blocks[i].active);
    }
    CHECK(interiorBlocks(r) == interiorBlocks(g));

    // Errors: unknown grid, missing file, unwritable path (nothing left behind)
    CHECK_THROWS_AS(readVdb(path, "density"), IoError);
    CHECK_THROWS_AS(readVdb(tempPath("missing.vdb")), IoError);
    try {
        writeVdb(g, "/nonexistent-directory/x.vdb");
        FAIL("no exception");
    } catch (const IoError& e) {
        CHECK(std::string(e.what()).find("does not exist") != std::string::npos);
        CHECK(e.path() == "/nonexistent-directory/x.vdb");
    }
    CHECK_THROWS_AS(writeVdb(g, std::filesystem::path(path).parent_path().string()), IoError);
    for (const auto& entry : std::filesystem::directory_iterator(std::filesystem::path(path).parent_path()))
        CHECK(entry.path().filename().string().find(".tmp-") == std::string::npos);
}

TEST_CASE("vdb: volumeToMesh exact counts on grid cubes", "[vdb]") {
    // One quad per sign-changing voxel edge: 6 (2m+1)^2 quads (OpenVDB's 6^3 box: 216), one
    // point per voxel cell holding the surface: 24 m^2 + 24 m + 8
    const Real h = 0.1;
    for (int m = 1; m <= 3; ++m) {
        INFO("m = " << m);
        Scene s = gridCubeScene(m, h);
        Program p = s.compile();
        SampleOptions o;
        o.grid.voxelSize = h;
        SampledGrid g = sample(p, o);
        VolumeMeshStats st;
        IndexedMesh mesh = vdbVolumeToMesh(g, {}, &st);
        CHECK(st.quads == std::size_t(6 * (2 * m + 1) * (2 * m + 1)));
        CHECK(st.triangles == 0);
        CHECK(mesh.triangles.size() == 2 * st.quads);
        CHECK(mesh.points.size() == std::size_t(24 * m * m + 24 * m + 8));
        MeshTopology t = analyzeMesh(mesh);
        CHECK(t.closedManifold());
        CHECK(t.eulerCharacteristic == 2);
        CHECK(t.volume > 0);
    }
}

TEST_CASE("vdb: volumeToMesh of scenes with known topology", "[vdb]") {
    Scene sphere = sphereScene(), torus = torusScene(), boxS = boxScene(), drilled = drilledBoxScene();
    // volumeToMesh's vertices lie inside the cells, off the surface by a few hundredths of a
    // voxel where it is smooth (measured: 0.04 h sphere, 0.045 h torus, 0.06 h box) and by up
    // to a voxel at creases (0.7 h on the drilled box); its volume error is about twice ours,
    // so the grids are finer here to stay within 1%
    struct Case {
        const char* name;
        Scene scene;
        Real h;
        Real maxDistance;  ///< times h
    };
    std::vector<Case> cases = {
        {"sphere", sphere, sphere.feature / 14, 0.1},
        {"torus", torus, torus.feature / 8, 0.1},
        {"box", boxS, boxS.feature / 6, 0.1},
        {"drilled box", drilled, drilled.feature / 5, 1.0},
    };
    for (const Case& c : cases) {
        INFO(c.name << ", h = " << c.h);
        Program p = c.scene.compile();
        SampleOptions o;
        o.grid.voxelSize = c.h;
        SampledGrid g = sample(p, o);
        VolumeMeshOptions vo;
        vo.normalsFrom = &p;
        IndexedMesh mesh = vdbVolumeToMesh(g, vo);
        MeshTopology t = analyzeMesh(mesh);
        CHECK(t.boundaryEdges == 0);
        CHECK(t.nonManifoldEdges == 0);
        CHECK(t.misorientedEdges == 0);
        CHECK(t.eulerCharacteristic == c.scene.euler);
        CHECK(t.volume == Approx(c.scene.volume).epsilon(0.01));
        VerifyOptions opt;
        opt.rays = 1000;
        VerifyReport r = verifyMesh(p, mesh, opt);
        CHECK(r.flippedTriangles == 0);
        CHECK(r.vertexDistance.max < c.maxDistance * c.h);
        CHECK(r.rayAgreement >= 0.98);
        WARN(c.name << " (volumeToMesh): " << mesh.triangles.size() << " triangles, volume error "
                    << (t.volume / c.scene.volume - 1) << ", vertex distance max "
                    << r.vertexDistance.max / c.h << " h, mean " << r.vertexDistance.mean / c.h
                    << " h, non-manifold vertices " << t.nonManifoldVertices);
    }
    // Adaptivity merges flat regions into fewer polygons, still closed
    Program p = boxS.compile();
    SampleOptions o;
    o.grid.voxelSize = boxS.feature / 6;
    SampledGrid g = sample(p, o);
    VolumeMeshOptions vo;
    IndexedMesh fine = vdbVolumeToMesh(g, vo);
    vo.adaptivity = 0.5;
    IndexedMesh coarse = vdbVolumeToMesh(g, vo);
    CHECK(coarse.triangles.size() < fine.triangles.size());
    CHECK(analyzeMesh(coarse).boundaryEdges == 0);
    vo.adaptivity = 2;
    CHECK_THROWS_AS(vdbVolumeToMesh(g, vo), InvalidArgument);
}

#include "support/random_trees.h"

TEST_CASE("vdb: volumeToMesh on random trees", "[vdb][random]") {
    // OpenVDB's meshes of bounded solids are closed too; its vertices stay within a voxel
    // diagonal of the surface (they are averages of edge crossings inside the voxel)
    std::size_t nonManifold = 0, meshes = 0;
    for (std::uint64_t seed = 1; seed <= 60; ++seed) {
        INFO("seed " << seed);
        RandomTrees rt(seed);
        Program p = compile(rt.tree(4));
        if (!p.bounds().isFinite() || p.bounds().empty()) continue;
        SampleOptions o;
        o.grid.voxelSize = p.scale() / 24;
        o.bandWidth = 1;
        IndexedMesh mesh = vdbVolumeToMesh(sample(p, o));
        if (mesh.empty()) continue;
        ++meshes;
        MeshTopology t = analyzeMesh(mesh);
        CHECK(t.boundaryEdges == 0);
        CHECK(t.misorientedEdges == 0);
        nonManifold += t.nonManifoldEdges + t.nonManifoldVertices;
    }
    WARN("volumeToMesh on random trees: " << meshes << " meshes, " << nonManifold
                                          << " non-manifold edges and vertices");
    CHECK(meshes > 10);
}

TEST_CASE("vdb: infinite field values are stored as the largest float of their sign", "[vdb]") {
    // An inverse-square kernel is +inf on and inside its box skeleton (and -inf with a negative
    // strength): the sampled grid holds those infinities; the OpenVDB grid holds +-FLT_MAX,
    // which its mesher takes (it throws on non-finite values)
    Program p = compile(sum({box(Vec3(-0.5, -0.5, -0.5), Vec3(0, 0.5, 0.5), 0.8, 1,
                                 KernelSpec::inverseSquare()),
                             box(Vec3(0.3, -0.2, -0.2), Vec3(0.6, 0.2, 0.2), 0.3, -1,
                                 KernelSpec::inverseSquare())}));
    SampleOptions o;
    o.grid.voxelSize = p.scale() / 16;
    o.bandWidth = 1;
    SampledGrid sg = sample(p, o);
    int posInf = 0, negInf = 0;
    for (const SampledGrid::Block& b : sg.blocks)
        for (float v : b.values) {
            posInf += v == HUGE_VALF;
            negInf += v == -HUGE_VALF;
        }
    REQUIRE(posInf > 0);
    REQUIRE(negInf > 0);
    openvdb::FloatGrid::Ptr g = toFloatGrid(sg);
    int posMax = 0, negMax = 0, nonFinite = 0;
    for (auto it = g->tree().cbeginValueAll(); it; ++it) {
        float v = *it;
        nonFinite += !std::isfinite(v);
        posMax += v == std::numeric_limits<float>::max();
        negMax += v == -std::numeric_limits<float>::max();
    }
    CHECK(nonFinite == 0);
    CHECK(posMax >= posInf);
    CHECK(negMax >= negInf);
    IndexedMesh mesh = vdbVolumeToMesh(sg);
    CHECK(!mesh.empty());
    CHECK(analyzeMesh(mesh).boundaryEdges == 0);
}
