// The core's mesh files (mesh_files.h): every writer read back by our readers to the exact
// stored values (doubles in text, floats in binary PLY and STL); hand-written files of every
// supported variant (PLY endiannesses and types, OBJ corner forms, OFF variants, ASCII STL);
// malformed files refused with IoError naming the position; failed writes leave no file.

#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/polygonize/mesh_files.h>

#include <catch2/catch.hpp>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "mesh_files_support.h"

using namespace blobtree;
using namespace blobtree::testing;

namespace {

/// For an STL file: the corners of every triangle, in order (what the file stores).
std::vector<Vec3> corners(const IndexedMesh& m) {
    std::vector<Vec3> out;
    for (const MeshTriangle& t : m.triangles)
        for (std::uint32_t v : t) out.push_back(m.points[v]);
    return out;
}

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// Bytes of @p v in little- (@p big false) or big-endian order.
template <typename T>
std::string bytes(T v, bool big = false) {
    std::string s(sizeof v, '\0');
    std::memcpy(s.data(), &v, sizeof v);
    if (big) std::reverse(s.begin(), s.end());
    return s;
}

IndexedMesh parse(const std::string& data, MeshFormat f) { return parseMesh(data, f, "test"); }

/// The IoError message of parsing @p data, or "" if it parses.
std::string parseError(const std::string& data, MeshFormat f) {
    try {
        parseMesh(data, f, "bad.file");
    } catch (const IoError& e) {
        CHECK(e.path() == "bad.file");
        CHECK(std::string(e.what()).rfind("bad.file: ", 0) == 0);
        return e.what();
    }
    return "";
}

bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

}  // namespace

TEST_CASE("mesh files: every writer read back to the stored values", "[mesh][files]") {
    IndexedMesh mesh = torusMesh();
    REQUIRE(mesh.hasNormals());
    REQUIRE(mesh.triangleCount() > 500);
    for (MeshFormat f : {MeshFormat::Ply, MeshFormat::Obj, MeshFormat::Off, MeshFormat::Stl}) {
        for (bool binary : {true, false}) {
            for (bool normals : {true, false}) {
                INFO(meshFormatName(f)
                     << (binary ? " binary" : " text") << (normals ? " normals" : ""));
                MeshWriteOptions wo;
                wo.binary = binary;
                wo.normals = normals;
                MeshWriteReport report;
                std::string data = encodeMesh(mesh, f, wo, &report);
                CHECK(report.triangles == mesh.triangleCount());
                CHECK(report.skippedTriangles == 0);
                IndexedMesh back = parse(data, f);
                CHECK(back.triangleCount() == mesh.triangleCount());
                // PLY holds floats in both encodings, binary STL floats, other text doubles
                const bool single = f == MeshFormat::Ply || (f == MeshFormat::Stl && binary);
                if (f == MeshFormat::Stl) {
                    CHECK(back.vertexCount() == mesh.vertexCount());  // welded
                    CHECK(!back.hasNormals());
                    CHECK(corners(back) == (single ? toFloat(corners(mesh)) : corners(mesh)));
                    CHECK(analyzeMesh(back).closedManifold());
                    continue;
                }
                CHECK(back.triangles == mesh.triangles);
                CHECK(back.points == (single ? toFloat(mesh.points) : mesh.points));
                CHECK(back.hasNormals() == normals);
                if (normals) CHECK(back.normals == (single ? toFloat(mesh.normals) : mesh.normals));
            }
        }
    }
}

TEST_CASE("mesh files: files on disk, precision, skipped triangles", "[mesh][files]") {
    IndexedMesh mesh = torusMesh();
    for (const char* ext : {"obj", "ply", "stl", "off"}) {
        INFO(ext);
        std::string path = tempPath(std::string("files.") + ext);
        std::filesystem::remove(path);
        writeMeshFile(mesh, path);
        MeshFormat f = meshFormatFromPath(path);
        CHECK(slurp(path) == encodeMesh(mesh, f));
        IndexedMesh back = readMeshFile(path);
        CHECK(back.triangleCount() == mesh.triangleCount());
        // Welding on request finds no duplicates in a marching cubes mesh
        IndexedMesh welded = readMeshFile(path, MeshReadOptions{true});
        CHECK(welded.vertexCount() == mesh.vertexCount());
    }
    // Fewer digits: within half a unit of the last digit
    MeshWriteOptions six;
    six.precision = 6;
    IndexedMesh back = parse(encodeMesh(mesh, MeshFormat::Obj, six), MeshFormat::Obj);
    REQUIRE(back.vertexCount() == mesh.vertexCount());
    Real worst = 0;
    for (std::size_t i = 0; i < mesh.points.size(); ++i)
        for (int k = 0; k < 3; ++k)
            if (mesh.points[i][k] != 0)
                worst = std::max(worst, std::abs(back.points[i][k] / mesh.points[i][k] - 1));
    CHECK(worst <= 5e-6);
    CHECK(worst > 0);
    // Repeated and out-of-range indices are not written, and counted
    IndexedMesh m;
    m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
    m.triangles = {{0, 1, 2}, {0, 0, 1}, {0, 1, 7}, {2, 1, 0}};
    for (MeshFormat f : {MeshFormat::Ply, MeshFormat::Obj, MeshFormat::Off, MeshFormat::Stl}) {
        for (bool binary : {true, false}) {
            MeshWriteReport r;
            MeshWriteOptions wo;
            wo.binary = binary;
            IndexedMesh b = parse(encodeMesh(m, f, wo, &r), f);
            CHECK(r.triangles == 2);
            CHECK(r.skippedTriangles == 2);
            CHECK(b.triangles == std::vector<MeshTriangle>{{0, 1, 2}, {2, 1, 0}});
        }
    }
    // The headers OpenMesh wrote
    std::string ply = encodeMesh(mesh, MeshFormat::Ply);
    CHECK(ply.rfind("ply\nformat binary_little_endian 1.0\nelement vertex " +
                        std::to_string(mesh.vertexCount()) +
                        "\nproperty float x\nproperty float y\nproperty float z\nproperty float "
                        "nx\nproperty float ny\nproperty float nz\nelement face " +
                        std::to_string(mesh.triangleCount()) +
                        "\nproperty list uchar int vertex_indices\nend_header\n",
                    0) == 0);
    CHECK(encodeMesh(m, MeshFormat::Obj) ==
          "# 3 vertices, 2 faces\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
          "f 1 2 3\nf 3 2 1\n");
    CHECK(encodeMesh(m, MeshFormat::Off) == "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 2 1 0\n");
    std::string stl = encodeMesh(m, MeshFormat::Stl);
    CHECK(stl.size() == 84 + 2 * 50);
    CHECK(stl.rfind("binary stl file ", 0) == 0);
    // The face normal of (0, 1, 2) is +z
    float normal[3];
    std::memcpy(normal, stl.data() + 84, 12);
    CHECK(normal[0] == 0.0f);
    CHECK(normal[1] == 0.0f);
    CHECK(normal[2] == 1.0f);
}

TEST_CASE("mesh files: write errors leave no file", "[mesh][files]") {
    IndexedMesh m;
    m.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
    m.triangles = {{0, 1, 2}};
    CHECK_THROWS_AS(writeMeshFile(m, tempPath("x.xyz")), InvalidArgument);
    try {
        writeMeshFile(m, "/nonexistent-directory/x.ply");
        FAIL("no exception");
    } catch (const IoError& e) {
        CHECK(e.path() == "/nonexistent-directory/x.ply");
        CHECK(contains(e.what(), "does not exist"));
    }
    auto dir = std::filesystem::path(tempPath("mesh_files_errors"));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    std::filesystem::create_directories(dir / "d.ply");
    CHECK_THROWS_AS(writeMeshFile(m, (dir / "d.ply").string()), IoError);
    std::filesystem::remove(dir / "d.ply");
    std::string path = (dir / "keep.obj").string();
    writeMeshFile(m, path);
    std::string before = slurp(path);
    MeshWriteOptions bad;
    bad.precision = 0;
    CHECK_THROWS_AS(writeMeshFile(m, path, bad), InvalidArgument);
    IndexedMesh nan = m;
    nan.points[1].y() = std::numeric_limits<Real>::quiet_NaN();
    CHECK_THROWS_AS(writeMeshFile(nan, path), InvalidArgument);
    CHECK_THROWS_AS(writeMeshFile(nan, (dir / "new.ply").string()), InvalidArgument);
    CHECK(slurp(path) == before);
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir))
        names.push_back(e.path().filename().string());
    CHECK(names == std::vector<std::string>{"keep.obj"});
    // A directory that cannot be written
    std::filesystem::path locked = dir / "locked";
    std::filesystem::create_directories(locked);
    std::filesystem::permissions(
        locked, std::filesystem::perms::owner_read | std::filesystem::perms::owner_exec);
    if (!std::ofstream((locked / "probe").string())) {  // root may write anyway
        CHECK_THROWS_AS(writeMeshFile(m, (locked / "m.stl").string()), IoError);
        CHECK(std::filesystem::is_empty(locked));
    }
    std::filesystem::permissions(locked, std::filesystem::perms::owner_all);
    std::filesystem::remove_all(dir);
    CHECK_THROWS_AS(readMeshFile(tempPath("missing.ply")), IoError);
}

TEST_CASE("mesh files: hand-written PLY of both endiannesses and any types", "[mesh][files]") {
    const std::vector<Vec3> points = {Vec3(0.1, -2.5, 3e-7), Vec3(1, 0, 0), Vec3(0, 1, 0.25),
                                      Vec3(1, 1, 1.0 / 3)};
    SECTION("ASCII with double properties, an extra property, a quad and a comment") {
        std::string text =
            "ply\r\nformat ascii 1.0\ncomment made by hand\nelement vertex 4\n"
            "property double x\nproperty double y\nproperty double z\nproperty uchar red\n"
            "element face 2\nproperty list uchar int vertex_indices\nproperty int flags\n"
            "end_header\n"
            "0.1 -2.5 3e-7 255\n1 0 0 0\n0 1 0.25 7\n1 1 0.33333333333333331 1\n"
            "3 0 1 2 5\n4 0 1 3 2 6\n";
        IndexedMesh m = parse(text, MeshFormat::Ply);
        CHECK(m.points == points);
        CHECK(!m.hasNormals());
        CHECK(m.triangles == std::vector<MeshTriangle>{{0, 1, 2}, {0, 1, 3}, {0, 3, 2}});
    }
    for (bool big : {false, true}) {
        INFO((big ? "big" : "little") << " endian");
        // double x y z, float normals, then an unused element; faces with ushort counts and
        // uint indices, an int8 property first
        std::string data = std::string("ply\nformat ") +
                           (big ? "binary_big_endian" : "binary_little_endian") +
                           " 1.0\nelement vertex 4\nproperty double x\nproperty double y\n"
                           "property double z\nproperty float nx\nproperty float ny\n"
                           "property float nz\nelement face 2\nproperty char tag\n"
                           "property list ushort uint vertex_indices\nelement edge 1\n"
                           "property int vertex1\nproperty int vertex2\nend_header\n";
        for (const Vec3& p : points) {
            for (int k = 0; k < 3; ++k) data += bytes(double(p[k]), big);
            for (float n : {0.0f, 0.0f, 1.0f}) data += bytes(n, big);
        }
        data += bytes(std::int8_t(-1), big) + bytes(std::uint16_t(3), big);
        for (std::uint32_t v : {0u, 1u, 2u}) data += bytes(v, big);
        data += bytes(std::int8_t(2), big) + bytes(std::uint16_t(4), big);
        for (std::uint32_t v : {0u, 1u, 3u, 2u}) data += bytes(v, big);
        data += bytes(std::int32_t(0), big) + bytes(std::int32_t(1), big);
        IndexedMesh m = parse(data, MeshFormat::Ply);
        CHECK(m.points == points);
        REQUIRE(m.hasNormals());
        CHECK(m.normals[3] == Vec3(0, 0, 1));
        CHECK(m.triangles == std::vector<MeshTriangle>{{0, 1, 2}, {0, 1, 3}, {0, 3, 2}});
        // Truncated anywhere in the body: refused with the byte offset
        std::size_t body = data.find("end_header\n") + 11;
        for (std::size_t cut = body; cut < data.size(); cut += 7) {
            std::string e = parseError(data.substr(0, cut), MeshFormat::Ply);
            INFO(e);
            CHECK(contains(e, "byte "));
            // Found reading, or by the counts' bound before the element is read
            CHECK((contains(e, "ends inside") || contains(e, "do not fit") ||
                   contains(e, "list count")));
        }
    }
}

TEST_CASE("mesh files: hand-written OBJ, OFF and ASCII STL", "[mesh][files]") {
    SECTION("OBJ corner forms, negative indices and polygons") {
        std::string text =
            "# comment\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0 1.0\n"
            "vt 0 0\nvt 1 0\nvn 0 0 1\nvn 0 0 -1\ng group\ns off\n"
            "f 1 2 3\nf 1/1 2/2 3/1\nf -4//1 -3//1 -2//1 -1//1\nf\t1/1/1  2/2/1 3/1/1\r\n";
        IndexedMesh m = parse(text, MeshFormat::Obj);
        CHECK(m.points.size() == 4);
        CHECK(m.triangles ==
              std::vector<MeshTriangle>{{0, 1, 2}, {0, 1, 2}, {0, 1, 2}, {0, 2, 3}, {0, 1, 2}});
        REQUIRE(m.hasNormals());
        CHECK(m.normals[3] == Vec3(0, 0, 1));
        // vn as many as v, no corner normals: taken in order
        IndexedMesh n = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 1 0 0\nvn 0 1 0\nvn 0 0 1\nf 1 2 3\n",
                              MeshFormat::Obj);
        REQUIRE(n.hasNormals());
        CHECK(n.normals[1] == Vec3(0, 1, 0));
        // Corner normals on some points only: none kept
        CHECK(!parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2 3\n", MeshFormat::Obj)
                   .hasNormals());
    }
    SECTION("OFF, NOFF, COFF with comments and colours") {
        IndexedMesh m = parse(
            "OFF\n# a square\n4 2 0\n0 0 0\n1 0 0\n1 1 0 # corner\n0 1 0\n"
            "4 0 1 2 3 255 0 0\n3 0 2 3\n",
            MeshFormat::Off);
        CHECK(m.points.size() == 4);
        CHECK(m.triangles == std::vector<MeshTriangle>{{0, 1, 2}, {0, 2, 3}, {0, 2, 3}});
        IndexedMesh n =
            parse("NOFF 3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n", MeshFormat::Off);
        REQUIRE(n.hasNormals());
        CHECK(n.normals[2] == Vec3(0, 0, 1));
        IndexedMesh c = parse(
            "COFF\n3 1 0\n0 0 0 1 0 0 1\n1 0 0 0 1 0 1\n0 1 0 0 0 1 1\n"
            "3 0 1 2\n",
            MeshFormat::Off);
        CHECK(c.points[1] == Vec3(1, 0, 0));
        CHECK(!c.hasNormals());
    }
    SECTION("ASCII STL, welded; binary STL of a header starting with 'solid'") {
        std::string text =
            "solid cube part\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n"
            "   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n endfacet\n"
            " FACET NORMAL 0 0 1\n  OUTER LOOP\n   VERTEX 1 0 0\n   VERTEX 1 1 0\n"
            "   VERTEX 0 1 0\n  ENDLOOP\n ENDFACET\nendsolid cube part\n";
        IndexedMesh m = parse(text, MeshFormat::Stl);
        CHECK(m.points.size() == 4);
        CHECK(m.triangles == std::vector<MeshTriangle>{{0, 1, 2}, {1, 3, 2}});
        std::string bin = "solid but binary";
        bin.resize(80, ' ');
        bin += bytes(std::uint32_t(1));
        for (float v : {0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f})
            bin += bytes(v);
        bin += bytes(std::uint16_t(0));
        IndexedMesh b = parse(bin, MeshFormat::Stl);
        CHECK(b.points == std::vector<Vec3>{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)});
        CHECK(b.triangles == std::vector<MeshTriangle>{{0, 1, 2}});
        // One byte short, one too many: neither binary nor ASCII
        CHECK(contains(parseError(bin.substr(0, bin.size() - 1), MeshFormat::Stl), "line "));
        std::string longer = "binary";
        longer.resize(80, ' ');
        longer += bytes(std::uint32_t(1)) + std::string(51, '\0');
        CHECK(contains(parseError(longer, MeshFormat::Stl), "should have 134 bytes"));
    }
}

TEST_CASE("mesh files: malformed files are refused with their position", "[mesh][files]") {
    struct Case {
        MeshFormat format;
        std::string data, message;
    };
    const std::string plyHead =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\nelement face 1\n"
        "property list uchar int vertex_indices\nend_header\n";
    const std::string binHead =
        "ply\nformat binary_little_endian 1.0\nelement vertex 1\n"
        "property float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\n"
        "end_header\n";
    std::string zeros = bytes(0.0f) + bytes(0.0f) + bytes(0.0f);
    const std::vector<Case> cases = {
        {MeshFormat::Ply, "", "not a PLY file"},
        {MeshFormat::Ply, "ply\nformat ascii 1.0\nelement vertex 1\n", "no end_header"},
        {MeshFormat::Ply, "ply\nelement vertex 0\nend_header\n", "no format line"},
        {MeshFormat::Ply, "ply\nformat ascii 2.0\nend_header\n", "unknown format version"},
        {MeshFormat::Ply, "ply\nformat ascii 1.0\nelement vertex -1\nend_header\n", "negative"},
        {MeshFormat::Ply, "ply\nformat ascii 1.0\nproperty float x\nend_header\n",
         "property before any element"},
        {MeshFormat::Ply, "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n",
         "unknown property type"},
        {MeshFormat::Ply, plyHead + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "line 13: vertex index 3"},
        {MeshFormat::Ply, plyHead + "0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n", "vertex index -1"},
        {MeshFormat::Ply, plyHead + "0 0 0\n1 0 0\n0 1 zero\n3 0 1 2\n", "line 12:"},
        {MeshFormat::Ply, plyHead + "0 0 0\n1 0 0\n0 1 nan\n3 0 1 2\n", "not a finite number"},
        {MeshFormat::Ply, plyHead + "0 0 0\n1 0 0\n0 1 1e999\n3 0 1 2\n", "not a finite number"},
        {MeshFormat::Ply, plyHead + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "a face of 2 < 3"},
        {MeshFormat::Ply, plyHead + "0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n", "not an integer"},
        {MeshFormat::Ply, plyHead + "0 0 0\n1 0 0\n0 1 0\n", "found the end of the file"},
        {MeshFormat::Ply,
         "ply\nformat ascii 1.0\nelement vertex 1000\nproperty float x\n"
         "property float y\nproperty float z\nend_header\n0 0 0\n",
         "do not fit"},
        {MeshFormat::Ply, binHead + zeros + "\xff", "byte "},
        {MeshFormat::Ply, binHead + zeros + "\x03" + bytes(0) + bytes(0) + bytes(1),
         "vertex index 1"},
        {MeshFormat::Ply,
         binHead + bytes(0.0f) + bytes(NAN) + bytes(0.0f) + "\x03" + bytes(0) + bytes(0) + bytes(0),
         "not finite"},
        {MeshFormat::Obj, "v 0 0 0\nv 1 0 0\nf 1 2 3\n", "line 3: vertex index 3 out of range"},
        {MeshFormat::Obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "vertex index 0"},
        {MeshFormat::Obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 2 3\n", "vertex index -4"},
        {MeshFormat::Obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "a face of 2 < 3"},
        {MeshFormat::Obj, "v 0 0\n", "line 1: expected a coordinate"},
        {MeshFormat::Obj, "v 0 0 1x\n", "'1x' is not a finite number"},
        {MeshFormat::Obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//2 2//1 3\n", "normal index 2"},
        {MeshFormat::Obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3a\n", "not an integer"},
        {MeshFormat::Off, "", "no OFF keyword"},
        {MeshFormat::Off, "4OFF\n", "not supported"},
        {MeshFormat::Off, "OFF BINARY\n", "binary OFF"},
        {MeshFormat::Off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "line 6: vertex index 3"},
        {MeshFormat::Off, "OFF\n999 1 0\n0 0 0\n", "more than the file holds"},
        {MeshFormat::Off, "OFF\n-3 1 0\n", "negative"},
        {MeshFormat::Off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1\n3 0 1 2\n", "line 5: expected"},
        {MeshFormat::Off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n", "found the end of the file"},
        {MeshFormat::Stl, "", "too short"},
        {MeshFormat::Stl, "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nendloop\n",
         "a facet of 1 < 3"},
        {MeshFormat::Stl, "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 z\n",
         "line 4: a coordinate 'z'"},
        {MeshFormat::Stl, "solid x\nfacet normal 0 0 1\n", "expected 'outer'"},
        {MeshFormat::Stl, "solid x\n", "no endsolid"},
    };
    for (const Case& c : cases) {
        INFO(meshFormatName(c.format) << ": " << c.data);
        std::string e = parseError(c.data, c.format);
        INFO(e);
        CHECK(contains(e, c.message));
    }
}
