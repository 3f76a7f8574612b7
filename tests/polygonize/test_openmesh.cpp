// OpenMesh adapter: every add_face checked, boundary and non-manifold counts, OBJ/PLY/STL/OFF
// written and read back.

#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/polygonize/openmesh/mesh_io.h>
#include <blobtree/polygonize/openmesh/trimesh.h>
#include <sys/resource.h>

#include <catch2/catch.hpp>
#include <csignal>
#include <cstring>
#include <filesystem>

#include "mesh_files_support.h"

using namespace blobtree;
using namespace blobtree::testing;

TEST_CASE("openmesh: meshes of the scenes are accepted face by face", "[openmesh]") {
    for (const Scene& s : {sphereScene(), torusScene(), boxScene(), drilledBoxScene()}) {
        Program p = s.compile();
        MarchingCubesOptions o;
        o.grid.voxelSize = s.feature / 5;
        IndexedMesh mesh = marchingCubes(p, o);
        OpenMeshReport r;
        TriMesh tm = toTriMesh(mesh, &r);
        CHECK(r.failedFaces == 0);
        CHECK(r.skippedFaces == 0);
        CHECK(r.boundaryEdges == 0);
        CHECK(r.nonManifoldVertices == 0);
        CHECK(r.clean());
        CHECK(tm.n_faces() == mesh.triangles.size());
        // Euler characteristic from OpenMesh's own counts
        long long chi =
            (long long)tm.n_vertices() - (long long)tm.n_edges() + (long long)tm.n_faces();
        CHECK(chi == s.euler);
        IndexedMesh back = fromTriMesh(tm);
        CHECK(back.points == mesh.points);
        CHECK(back.triangles == mesh.triangles);
    }
}

TEST_CASE("openmesh: refused faces are counted and kept", "[openmesh]") {
    // Three triangles on one edge: the third makes the edge non-manifold
    IndexedMesh m;
    m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, 0, 1)};
    m.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}, {0, 0, 1}};
    OpenMeshReport r;
    TriMesh tm = toTriMesh(m, &r);
    CHECK(r.failedFaces == 1);
    CHECK(r.skippedFaces == 1);
    CHECK(tm.n_faces() == 3);
    CHECK(!r.clean());
    CHECK(r.boundaryEdges > 0);
}

TEST_CASE("openmesh: mesh files round trip", "[openmesh]") {
    IndexedMesh mesh = torusMesh();
    MeshTopology ref = analyzeMesh(mesh);
    for (const char* ext : {"obj", "ply", "stl", "off"}) {
        for (bool binary : {true, false}) {
            INFO(ext << (binary ? " binary" : " text"));
            std::string path = tempPath(std::string("torus.") + ext);
            std::filesystem::remove(path);
            MeshWriteOptions wo;
            wo.binary = binary;
            OpenMeshReport wr;
            writeMesh(mesh, path, wo, &wr);
            CHECK(wr.clean());
            OpenMeshReport rr;
            IndexedMesh back = readMesh(path, &rr);
            CHECK(rr.importerComplexFaces == 0);
            MeshTopology t = analyzeMesh(back);
            CHECK(t.closedManifold());
            CHECK(t.vertices == ref.vertices);
            CHECK(t.triangles == ref.triangles);
            CHECK(t.eulerCharacteristic == 0);
            // OpenMesh 9.0's writers store single precision points in every format
            CHECK(t.volume == Approx(ref.volume).epsilon(1e-5));
            if (std::string(ext) != "stl") {
                REQUIRE(back.points.size() == mesh.points.size());
                Real worst = 0;
                for (std::size_t i = 0; i < mesh.points.size(); ++i)
                    worst = std::max(worst,
                                     (back.points[i] - mesh.points[i]).lpNorm<Eigen::Infinity>() /
                                         mesh.points[i].lpNorm<Eigen::Infinity>());
                CHECK(worst <= 0x1p-24);
                CHECK(back.hasNormals());
                CHECK(back.triangles == mesh.triangles);
            }
        }
    }
}

TEST_CASE("openmesh: write and read errors", "[openmesh]") {
    IndexedMesh m;
    m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
    m.triangles = {{0, 1, 2}};
    CHECK_THROWS_AS(writeMesh(m, tempPath("x.xyz")), InvalidArgument);
    try {
        writeMesh(m, "/nonexistent-directory/x.obj");
        FAIL("no exception");
    } catch (const IoError& e) {
        CHECK(std::string(e.what()).find("does not exist") != std::string::npos);
    }
    std::string dir = tempPath("directory.obj");
    std::filesystem::create_directories(dir);
    CHECK_THROWS_AS(writeMesh(m, dir), IoError);
    CHECK_THROWS_AS(readMesh(tempPath("missing.obj")), IoError);
    // A failed write leaves an existing file untouched
    std::string path = tempPath("keep.obj");
    writeMesh(m, path);
    auto size = std::filesystem::file_size(path);
    CHECK_THROWS(writeMesh(m, path, MeshWriteOptions{true, true, 0}));
    CHECK(std::filesystem::file_size(path) == size);
}

TEST_CASE("openmesh: reads the core's mesh files to the same values", "[openmesh][files]") {
    IndexedMesh mesh = torusMesh();
    for (const char* ext : {"obj", "ply", "stl", "off"}) {
        for (bool binary : {true, false}) {
            INFO(ext << (binary ? " binary" : " text"));
            std::string path = tempPath(std::string("core.") + ext);
            MeshWriteOptions wo;
            wo.binary = binary;
            writeMeshFile(mesh, path, wo);
            OpenMeshReport rr;
            IndexedMesh back = readMesh(path, &rr, /*weld=*/std::string(ext) == "stl");
            CHECK(rr.importerComplexFaces == 0);
            CHECK(back.triangleCount() == mesh.triangleCount());
            // OpenMesh 9.0's readers hold single precision points: the file's values rounded
            // to float (text holds the doubles, PLY and binary STL floats)
            if (std::string(ext) == "stl") {
                CHECK(back.vertexCount() == mesh.vertexCount());
                CHECK(analyzeMesh(back).closedManifold());
                continue;
            }
            CHECK(back.triangles == mesh.triangles);
            CHECK(back.points == toFloat(mesh.points));
            REQUIRE(back.hasNormals());
            CHECK(back.normals == toFloat(mesh.normals));
            // and our reader reads OpenMesh's files as OpenMesh does
            std::string theirs = tempPath(std::string("openmesh.") + ext);
            writeMesh(mesh, theirs, wo);
            IndexedMesh ours = readMeshFile(theirs);
            CHECK(ours.triangles == mesh.triangles);
            CHECK(toFloat(ours.points) == readMesh(theirs, nullptr, false).points);
        }
    }
}

TEST_CASE("openmesh: a write cut short by the file size limit is refused", "[openmesh]") {
    // OpenMesh's writers report success on a stream that failed: the adapter checks it
    Program p = sphereScene().compile();
    MarchingCubesOptions o;
    o.grid.resolution = 32;
    IndexedMesh mesh = marchingCubes(p, o);
    for (const char* ext : {"obj", "ply", "stl", "off"}) {
        INFO(ext);
        std::string path = tempPath(std::string("limited.") + ext);
        writeMesh(mesh, path);
        std::uintmax_t whole = std::filesystem::file_size(path);
        std::filesystem::remove(path);
        REQUIRE(whole > 8192);
        rlimit old{};
        REQUIRE(::getrlimit(RLIMIT_FSIZE, &old) == 0);
        void (*oldHandler)(int) = std::signal(SIGXFSZ, SIG_IGN);
        rlimit lim = old;
        lim.rlim_cur = 4096;
        REQUIRE(::setrlimit(RLIMIT_FSIZE, &lim) == 0);
        std::string message;
        try {
            writeMesh(mesh, path);
        } catch (const IoError& e) {
            message = e.what();
        }
        ::setrlimit(RLIMIT_FSIZE, &old);
        std::signal(SIGXFSZ, oldHandler);
        CHECK(message == "cannot write " + path + ": " + std::strerror(EFBIG));
        CHECK_FALSE(std::filesystem::exists(path));
        for (const auto& e :
             std::filesystem::directory_iterator(std::filesystem::path(path).parent_path()))
            CHECK(e.path().filename().string().rfind(std::string("limited.") + ext + ".", 0) ==
                  std::string::npos);
    }
}
