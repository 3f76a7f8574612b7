// The `particles` leaf in scene files: inline centres (points or a flat array), particle files
// relative to the scene, SPH units, writing back, and every refusal naming its JSON path (and
// for a bad file, the file and its line or byte).

#include <blobtree/io/particle_files.h>
#include <blobtree/scene/scene.h>
#include <blobtree/tree/program.h>

#include <catch2/catch.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

using namespace blobtree;
namespace fs = std::filesystem;

namespace {

std::string errorOf(const std::string& text, const std::string& name = "t.json") {
    try {
        parseScene(text, name);
    } catch (const SceneError& e) {
        return e.what();
    }
    return "";
}

/// A fresh directory under the temporary directory, removed at the end of the test.
struct TempDir {
    fs::path path;
    TempDir() {
        char tmpl[] = "/tmp/blobtree_particles_XXXXXX";
        path = mkdtemp(tmpl);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
    std::string file(const std::string& name) const { return (path / name).string(); }
};

void writeText(const std::string& path, const std::string& text) {
    std::ofstream f(path, std::ios::binary);
    f << text;
}

Real valueAt(const Scene& s, const Vec3& p) {
    Program prog = compile(s.root, s.params);
    Evaluator e(prog);
    return e.value(p);
}

}  // namespace

TEST_CASE("particles: inline centres as points or a flat array", "[scene][particles]") {
    Scene a = parseScene(R"({"root": {"type": "particles", "radius": 0.5, "kernel": "poly",
        "exponent": 2, "positions": [[0, 0, 0], [0.3, 0, 0], [0, 0.2, 0.1]]}})",
                         "a.json");
    Scene b = parseScene(R"({"root": {"type": "particles", "radius": 0.5, "kernel": "poly",
        "exponent": 2, "positions": [0, 0, 0, 0.3, 0, 0, 0, 0.2, 0.1]}})",
                         "b.json");
    Scene pts = parseScene(R"({"root": {"type": "sum", "children": [
        {"type": "point", "center": [0, 0, 0], "radius": 0.5, "kernel": "poly", "exponent": 2},
        {"type": "point", "center": [0.3, 0, 0], "radius": 0.5, "kernel": "poly", "exponent": 2},
        {"type": "point", "center": [0, 0.2, 0.1], "radius": 0.5, "kernel": "poly", "exponent": 2}]}})",
                           "p.json");
    REQUIRE(a.root.type() == NodeType::Particles);
    CHECK(a.root.node().particles().size() == 3);
    for (const Vec3& p : {Vec3(0.1, 0.05, 0), Vec3(0.2, -0.1, 0.05), Vec3(0.45, 0, 0)}) {
        Real v = valueAt(pts, p);
        CHECK(valueAt(a, p) == Approx(v).epsilon(1e-14));
        CHECK(valueAt(b, p) == Approx(v).epsilon(1e-14));
    }
    // Per-particle arrays and SPH units: R = 2 smoothing_length particle_radius
    Scene c = parseScene(R"({"root": {"type": "particles", "radius": [0.4, 0.5],
        "strength": [1, -0.5], "positions": [[0, 0, 0], [0.3, 0, 0]]}})",
                         "c.json");
    CHECK((*c.root.node().particles().input.radii)[1] == 0.5);
    CHECK((*c.root.node().particles().input.strengths)[1] == -0.5);
    Scene d = parseScene(R"({"root": {"type": "particles", "particle_radius": 0.05,
        "kernel": "cubic_spline", "weights": "sph", "positions": [[0, 0, 0]]}})",
                         "d.json");
    CHECK(d.root.node().particles().input.radius == Approx(0.2).epsilon(1e-15));
    CHECK(d.root.node().particles().input.weights == ParticleWeights::Sph);
    // One particle with weights: its own density is K(0) = 1, so s_j = 1
    CHECK(valueAt(d, Vec3::Zero()) == 1);
}

TEST_CASE("particles: files relative to the scene, every format", "[scene][particles]") {
    TempDir dir;
    fs::create_directories(dir.path / "frames");
    ParticleArrays arrays;
    for (int i = 0; i < 50; ++i)
        arrays.positions.push_back(Vec3(0.05 * i, 0.5 * std::sin(0.3 * i), 0.25 * std::cos(0.7 * i)));
    for (int i = 0; i < 50; ++i) arrays.radius.push_back(0.2 + 0.002 * i);
    ParticleEncoding doubles;
    doubles.doubles = true;
    writeParticles(dir.file("frames/f.vtk"), arrays, ParticleFormat::Vtk, doubles);
    writeParticles(dir.file("frames/f.ply"), arrays, ParticleFormat::Ply, doubles);
    writeParticles(dir.file("frames/f.csv"), arrays, ParticleFormat::Csv, doubles);
    ParticleArrays positionsOnly;
    positionsOnly.positions = arrays.positions;
    writeParticles(dir.file("frames/f.xyz"), positionsOnly, ParticleFormat::Xyz);
    const std::string scenePath = dir.file("scene.json");
    std::vector<Real> values;
    for (const char* name : {"frames/f.vtk", "frames/f.ply", "frames/f.csv"}) {
        INFO(name);
        writeText(scenePath, std::string(R"({"root": {"type": "particles", "file": ")") + name +
                                 R"(", "kernel": "wyvill"}})");
        Scene s = loadScene(scenePath);
        const ParticleSet& ps = s.root.node().particles();
        REQUIRE(ps.size() == 50);
        REQUIRE(ps.input.radii);  // the file's radii
        CHECK((*ps.input.radii)[49] == arrays.radius[49]);
        CHECK(ps.position(7) == arrays.positions[7]);
        values.push_back(valueAt(s, Vec3(0.5, 0.1, 0)));
        // Written back, the file keeps its name and the arrays are inline
        Scene back = parseScene(writeScene(s), scenePath);
        CHECK(back.root.node().particles().input.file == name);
        CHECK(valueAt(back, Vec3(0.5, 0.1, 0)) == values.back());
    }
    CHECK(values[0] == values[1]);
    CHECK(values[0] == values[2]);
    // Binary XYZ (float32): a radius from the scene, and "format" overriding the extension
    std::filesystem::copy_file(dir.file("frames/f.xyz"), dir.file("frames/f.bin"));
    writeText(scenePath, R"({"root": {"type": "particles", "file": "frames/f.bin",
        "format": "xyz", "radius": 0.3}})");
    Scene x = loadScene(scenePath);
    CHECK(x.root.node().particles().size() == 50);
    CHECK(x.root.node().particles().position(3).x() == double(float(arrays.positions[3].x())));
    CHECK(x.root.node().particles().input.format == "xyz");
}

TEST_CASE("particles: refusals name the key, the file and the place in it", "[scene][particles]") {
    TempDir dir;
    const std::string scenePath = dir.file("s.json");
    auto fileError = [&](const std::string& leaf) {
        writeText(scenePath, "{\"root\": " + leaf + "}");
        try {
            loadScene(scenePath);
        } catch (const SceneError& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    // A missing file
    std::string e = fileError(R"({"type": "particles", "file": "none.xyz", "radius": 1})");
    CHECK(e.find(scenePath) == 0);
    CHECK(e.find("root.file") != std::string::npos);
    CHECK(e.find("none.xyz") != std::string::npos);
    // A truncated binary file: the particle file and the byte offset
    writeText(dir.file("cut.xyz"), std::string(20, '\1'));
    e = fileError(R"({"type": "particles", "file": "cut.xyz", "radius": 1})");
    CHECK(e.find("cut.xyz") != std::string::npos);
    CHECK(e.find("byte") != std::string::npos);
    CHECK(e.find('\n') == std::string::npos);
    // A NaN in a text file: the line
    writeText(dir.file("nan.csv"), "x,y,z\n0,0,0\n1,nan,2\n");
    e = fileError(R"({"type": "particles", "file": "nan.csv", "radius": 1})");
    CHECK(e.find("nan.csv") != std::string::npos);
    CHECK(e.find("line 3") != std::string::npos);
    // An unknown extension and format
    e = fileError(R"({"type": "particles", "file": "a.dat", "radius": 1})");
    CHECK(e.find("format") != std::string::npos);
    e = fileError(R"({"type": "particles", "file": "a.dat", "format": "bgeo", "radius": 1})");
    CHECK(e.find("root.format") != std::string::npos);

    const std::string pos = R"("positions": [[0, 0, 0], [1, 0, 0]])";
    struct Case {
        std::string leaf, where;
    };
    const Case cases[] = {
        {R"({"type": "particles", "radius": 1})", "root"},
        {R"({"type": "particles", "file": "x.xyz", "radius": 1, )" + pos + "}", "root"},
        {R"({"type": "particles", )" + pos + "}", "root"},
        {R"({"type": "particles", "radius": [1], )" + pos + "}", "root.radius"},
        {R"({"type": "particles", "radius": [1, -1], )" + pos + "}", "root.radius[1]"},
        {R"({"type": "particles", "radius": -1, )" + pos + "}", "root.radius"},
        {R"({"type": "particles", "radius": 1, "strength": [1, 0], )" + pos + "}",
         "root.strength[1]"},
        {R"({"type": "particles", "radius": 1, "weights": "mass", )" + pos + "}", "root.weights"},
        {R"({"type": "particles", "radius": 1, "particle_radius": 1, )" + pos + "}", "root"},
        {R"({"type": "particles", "smoothing_length": 2, "radius": 1, )" + pos + "}",
         "root.smoothing_length"},
        {R"({"type": "particles", "particle_radius": 0, )" + pos + "}", "root.particle_radius"},
        {R"({"type": "particles", "radius": 1, "format": "xyz", )" + pos + "}", "root.format"},
        {R"({"type": "particles", "radius": 1, "positions": [0, 0, 0, 1]})", "root.positions"},
        {R"({"type": "particles", "radius": 1, "positions": [[0, 0, 1e300]]})",
         "root.positions[0]"},
        {R"({"type": "particles", "radius": 1, "kernel": "blinn", "strength": [1, 2], )" + pos +
             "}",
         "root.kernel"},
        {R"({"type": "particles", "radius": 1, "colour": 1, )" + pos + "}", "root"},
    };
    for (const Case& c : cases) {
        INFO(c.leaf);
        std::string msg = errorOf("{\"root\": " + c.leaf + "}");
        INFO(msg);
        REQUIRE(!msg.empty());
        CHECK(msg.find('\n') == std::string::npos);
        CHECK(msg.find("t.json: " + c.where) == 0);
    }
}
