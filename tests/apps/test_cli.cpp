// The `blobtree` command line, run as a separate process: exit statuses, one-line errors,
// nothing written on refused input, and the info and eval subcommands.

#include <blobtree/polygonize/mesh_files.h>
#include <blobtree/scene/scene.h>
#include <blobtree/tree/program.h>
#include <dirent.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli_process.h"
#include "scene/bad_cases.h"
#include "support/random.h"

using namespace blobtree;
using namespace blobtree::clitest;

namespace {

const char* kSmooth = R"({"root": {"type": "sum", "children": [
    {"type": "point", "center": [0, 0, 0], "radius": 1.5},
    {"type": "segment", "a": [0.5, 0, 0], "b": [1.5, 0.5, 0], "radius": 1.2, "kernel": "poly", "exponent": 4},
    {"type": "point", "center": [0.2, 0.8, 0.3], "radius": 1.0, "kernel": "blinn", "blobbiness": 2}
]}})";

std::vector<std::vector<double>> parseCsv(const std::string& text, std::string& header) {
    std::vector<std::vector<double>> rows;
    std::istringstream in(text);
    std::string line;
    std::getline(in, header);
    while (std::getline(in, line)) {
        std::vector<double> row;
        std::size_t start = 0;
        while (true) {
            std::size_t comma = line.find(',', start);
            std::string field =
                line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
            double v = 0;
            std::from_chars(field.data(), field.data() + field.size(), v);
            row.push_back(v);
            if (comma == std::string::npos) break;
            start = comma + 1;
        }
        rows.push_back(row);
    }
    return rows;
}

struct BadScene {
    const char* name;
    const char* text;
    const char* path;
};

#define BLOBTREE_BAD_SCENE_ENTRY(name, text, path, reason) BadScene{name, text, path},
const BadScene kBadScenes[] = {BLOBTREE_BAD_SCENES(BLOBTREE_BAD_SCENE_ENTRY)};

}  // namespace

TEST_CASE("cli: every bad scene exits 2 with one line and writes nothing", "[cli][bad]") {
    for (const BadScene& bad : kBadScenes) {
        DYNAMIC_SECTION(bad.name) {
            TempDir dir;
            dir.write("bad.json", bad.text);
            dir.write("pts.csv", "0,0,0\n");
            Result r = run(dir, "eval bad.json --points pts.csv -o out.csv");
            INFO("stderr: " << r.err);
            CHECK(r.status == 2);
            CHECK(oneLine(r.err));
            std::string expected = std::string("blobtree: bad.json: ") + bad.path;
            CHECK(r.err.rfind(expected, 0) == 0);
            CHECK(r.out.empty());
            CHECK(!exists(dir.file("out.csv")));
            CHECK(dir.entries() == std::vector<std::string>{"bad.json", "pts.csv"});

            Result info = run(dir, "info bad.json");
            CHECK(info.status == 2);
            CHECK(oneLine(info.err));
            CHECK(info.out.empty());
        }
    }
}

TEST_CASE("cli: a scene expanding beyond the primitive limit exits 2", "[cli][bad]") {
    std::string defs = R"("l0": {"type": "point", "center": [0,0,0], "radius": 1})";
    for (int i = 1; i <= 40; ++i) {
        std::string prev = "\"l" + std::to_string(i - 1) + "\"";
        defs += ", \"l" + std::to_string(i) +
                "\": {\"type\": \"sum\", \"children\": [{\"type\": \"ref\", \"name\": " + prev +
                "}, {\"type\": \"ref\", \"name\": " + prev + "}]}";
    }
    TempDir dir;
    dir.write("big.json",
              "{\"definitions\": {" + defs + R"(}, "root": {"type": "ref", "name": "l40"}})");
    Result r = run(dir, "info big.json");
    CHECK(r.status == 2);
    CHECK(oneLine(r.err));
    CHECK(r.err.find("big.json: definitions.l27: expands to more than 100000000 leaves") !=
          std::string::npos);
}

TEST_CASE("cli: an existing output file survives refused input", "[cli][bad]") {
    TempDir dir;
    dir.write("good.json", kSmooth);
    dir.write("bad.json", R"({"root": {"type": "point", "center": [0,0,0], "radius": -1}})");
    dir.write("out.csv", "keep me\n");
    dir.write("pts.csv", "0,0,0\n1,2\n");
    CHECK(run(dir, "eval bad.json --points pts.csv -o out.csv").status == 2);
    CHECK(run(dir, "eval good.json --points pts.csv -o out.csv").status == 2);
    CHECK(readFile(dir.file("out.csv")) == "keep me\n");
    CHECK(dir.entries() == std::vector<std::string>{"bad.json", "good.json", "out.csv", "pts.csv"});
}

TEST_CASE("cli: malformed points are refused with FILE:LINE", "[cli][eval]") {
    struct Case {
        const char* csv;
        const char* where;
        const char* what;
    };
    const Case cases[] = {
        {"0,0,0\n1,2\n", "pts.csv:2: ", "expected 3 comma-separated numbers"},
        {"x,y,z\n0,0,0\n\n1,2,3,4\n", "pts.csv:4: ", "got 4 fields"},
        {"0,0,0\n1,abc,3\n", "pts.csv:2: ", "field 2 is not a number: \"abc\""},
        {"1,2,3\n4,5,inf\n", "pts.csv:2: ", "field 3 is not finite"},
        {"nan,0,0\n", "pts.csv:1: ", "field 1 is not finite"},
        {"1,2,1e999\n", "pts.csv:1: ", "field 3 is not a number"},
        {"x,y,z\nx,y,z\n", "pts.csv:2: ", "field 1 is not a number"},
        {"0x10,0,0\n", "pts.csv:1: ", "field 1 is not a number"},
        {"1,,3\n", "pts.csv:1: ", "field 2 is not a number"},
        {"1,2,3,\n", "pts.csv:1: ", "got 4 fields"},
    };
    for (const Case& c : cases) {
        DYNAMIC_SECTION(c.csv) {
            TempDir dir;
            dir.write("s.json", kSmooth);
            dir.write("pts.csv", c.csv);
            Result r = run(dir, "eval s.json --points pts.csv -o out.csv");
            INFO("stderr: " << r.err);
            CHECK(r.status == 2);
            CHECK(oneLine(r.err));
            CHECK(r.err.rfind(std::string("blobtree: ") + c.where, 0) == 0);
            CHECK(r.err.find(c.what) != std::string::npos);
            CHECK(!exists(dir.file("out.csv")));
        }
    }
}

TEST_CASE("cli: eval writes the field and the analytic gradient with 17 digits", "[cli][eval]") {
    TempDir dir;
    dir.write("s.json", kSmooth);
    std::mt19937_64 rng(42);
    testing::Uniform u(-2, 2);
    std::vector<Vec3> points;
    std::string csv = "x,y,z\r\n";
    for (int i = 0; i < 200; ++i) {
        Vec3 p(u(rng), u(rng), u(rng));
        points.push_back(p);
        char line[128];
        std::snprintf(line, sizeof line, "%.17g, %.17g ,%.17g\r\n", p.x(), p.y(), p.z());
        csv += line;
        if (i % 50 == 0) csv += "\n  \n";
    }
    dir.write("pts.csv", csv);
    Result r = run(dir, "eval s.json --points pts.csv -o out.csv");
    REQUIRE(r.status == 0);
    CHECK(r.err.empty());
    CHECK(r.out.empty());
    std::string header;
    std::vector<std::vector<double>> rows = parseCsv(readFile(dir.file("out.csv")), header);
    CHECK(header == "value,gx,gy,gz");
    REQUIRE(rows.size() == points.size());
    Scene scene = parseScene(kSmooth, "s.json");
    Evaluator ev(compile(scene.root, scene.params));
    for (std::size_t i = 0; i < points.size(); ++i) {
        Vec3 g;
        Real v = ev.valueAndGradient(points[i], g);
        REQUIRE(rows[i].size() == 4);
        CHECK(rows[i][0] == v);  // 17 significant digits read back exactly
        CHECK(rows[i][1] == g.x());
        CHECK(rows[i][2] == g.y());
        CHECK(rows[i][3] == g.z());
    }
    CHECK(dir.entries() == std::vector<std::string>{"out.csv", "pts.csv", "s.json"});
}

TEST_CASE("cli: central differences agree with the analytic gradient", "[cli][eval]") {
    TempDir dir;
    dir.write("s.json", kSmooth);
    std::string csv;
    std::mt19937_64 rng(7);
    testing::Uniform u(-1, 1);
    for (int i = 0; i < 100; ++i) {
        char line[128];
        std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g\n", u(rng), u(rng), u(rng));
        csv += line;
    }
    dir.write("pts.csv", csv);
    Result a = run(dir, "eval s.json --points pts.csv");
    Result c = run(dir, "eval s.json --points pts.csv --gradient central");
    REQUIRE(a.status == 0);
    REQUIRE(c.status == 0);
    std::string ha, hc;
    std::vector<std::vector<double>> ra = parseCsv(a.out, ha), rc = parseCsv(c.out, hc);
    REQUIRE(ra.size() == 100);
    REQUIRE(rc.size() == 100);
    int compared = 0;
    for (std::size_t i = 0; i < ra.size(); ++i) {
        CHECK(ra[i][0] == rc[i][0]);
        Vec3 ga(ra[i][1], ra[i][2], ra[i][3]), gc(rc[i][1], rc[i][2], rc[i][3]);
        if (ga.norm() < 1e-3) continue;
        ++compared;
        CHECK((ga - gc).norm() <= 1e-7 * ga.norm());
    }
    CHECK(compared > 50);
}

TEST_CASE("cli: points and the scene from standard input", "[cli][eval]") {
    TempDir dir;
    dir.write("s.json", kSmooth);
    dir.write("pts.csv", "0,0,0\n");
    Result fromStdin = run(dir, "eval s.json --points -", "0,0,0\n1,0,0\n");
    REQUIRE(fromStdin.status == 0);
    std::string header;
    CHECK(parseCsv(fromStdin.out, header).size() == 2);
    Result sceneStdin = run(dir, "eval - --points pts.csv", kSmooth);
    REQUIRE(sceneStdin.status == 0);
    CHECK(parseCsv(sceneStdin.out, header).size() == 1);
    Result both = run(dir, "eval - --points -", kSmooth);
    CHECK(both.status == 2);
    CHECK(oneLine(both.err));
    Result badStdin = run(dir, "info -", "{\"root\": 3}");
    CHECK(badStdin.status == 2);
    CHECK(badStdin.err.rfind("blobtree: <stdin>: root: must be a node object", 0) == 0);
    Result emptyPoints = run(dir, "eval s.json --points -", "");
    CHECK(emptyPoints.status == 0);
    CHECK(emptyPoints.out == "value,gx,gy,gz\n");
}

TEST_CASE("cli: an unwritable output path exits 2", "[cli][eval]") {
    TempDir dir;
    dir.write("s.json", kSmooth);
    dir.write("pts.csv", "0,0,0\n");
    Result r = run(dir, "eval s.json --points pts.csv -o no/such/dir/out.csv");
    CHECK(r.status == 2);
    CHECK(oneLine(r.err));
    CHECK(r.err.find("cannot write no/such/dir/out.csv") != std::string::npos);
    ::mkdir(dir.file("adir").c_str(), 0755);
    Result d = run(dir, "eval s.json --points pts.csv -o adir");
    CHECK(d.status == 2);
    CHECK(d.err.find("is a directory") != std::string::npos);
}

TEST_CASE("cli: usage errors exit 2 with one line", "[cli]") {
    TempDir dir;
    dir.write("s.json", kSmooth);
    dir.write("pts.csv", "0,0,0\n");
    for (const char* args :
         {"", "frobnicate s.json", "eval s.json", "eval", "info", "info s.json --bogus",
          "eval s.json --points pts.csv --gradient sideways", "info s.json extra",
          "eval s.json --points"}) {
        DYNAMIC_SECTION("args: " << args) {
            Result r = run(dir, args);
            INFO("stderr: " << r.err);
            CHECK(r.status == 2);
            CHECK(oneLine(r.err));
            CHECK(r.err.rfind("blobtree: ", 0) == 0);
        }
    }
    Result missing = run(dir, "info missing.json");
    CHECK(missing.status == 2);
    CHECK(oneLine(missing.err));
    CHECK(missing.err.rfind("blobtree: missing.json: cannot open", 0) == 0);
    Result missingPoints = run(dir, "eval s.json --points nope.csv");
    CHECK(missingPoints.status == 2);
    CHECK(missingPoints.err.rfind("blobtree: nope.csv: cannot open", 0) == 0);
}

TEST_CASE("cli: --help on every subcommand", "[cli]") {
    TempDir dir;
    for (const char* args : {"--help", "info --help", "eval --help", "eval -h"}) {
        Result r = run(dir, args);
        INFO(args);
        CHECK(r.status == 0);
        CHECK(r.out.find("Usage") != std::string::npos);
    }
    CHECK(run(dir, "eval --help").out.find("--gradient") != std::string::npos);
    CHECK(run(dir, "--version").status == 0);
}

TEST_CASE("cli: info reports counts, depth, bounds and program sizes", "[cli][info]") {
    TempDir dir;
    dir.write(
        "s.json",
        R"({"iso": 0.4, "definitions": {"arm": {"type": "segment", "a": [0,0,0], "b": [1,0,0], "radius": 0.5}},
      "root": {"type": "sum", "children": [
        {"type": "point", "center": [0,0,0], "radius": 1},
        {"type": "ref", "name": "arm"},
        {"type": "transform", "translate": [0,2,0], "child": {"type": "ref", "name": "arm"}}]}})");
    Result r = run(dir, "info s.json");
    REQUIRE(r.status == 0);
    CHECK(r.err.empty());
    nlohmann::json j = nlohmann::json::parse(r.out);
    CHECK(j["counts"]["point"] == 1);
    CHECK(j["counts"]["segment"] == 2);
    CHECK(j["counts"]["sum"] == 1);
    CHECK(j["counts"]["transform"] == 1);
    CHECK(j["nodes"]["unique"] == 4);
    CHECK(j["nodes"]["expanded"] == 5);
    CHECK(j["nodes"]["shared"] == 1);
    CHECK(j["depth"] == 3);
    CHECK(j["definitions"] == 1);
    CHECK(j["iso"] == 0.4);
    CHECK(j["cutoff"] == 1e-6);
    // The solid lies within the supports: x in [-1, 1.5], y in [-1, 2.5]
    REQUIRE(j["bounds"].is_object());
    CHECK(j["bounds"]["min"][0].get<double>() <= -0.5);
    CHECK(j["bounds"]["min"][0].get<double>() >= -1.01);
    CHECK(j["bounds"]["max"][1].get<double>() >= 2.2);
    CHECK(j["bounds"]["max"][1].get<double>() <= 2.51);
    CHECK(j["lipschitz"].is_number());
    CHECK(j["lipschitz"].get<double>() > 0);
    CHECK(j["scale"].get<double>() > 0);
    CHECK(j["program"]["primitives"].get<int>() >= 2);
    CHECK(j["program"]["tapes"].get<int>() >= 1);
    CHECK(j["program"].contains("clauses"));
    CHECK(j["program"].contains("instances"));
}

TEST_CASE("cli: info writes null for the infinite sides of the bounds", "[cli][info]") {
    TempDir dir;
    dir.write("c.json", R"({"root": {"type": "cylinder", "radius": 1}})");
    Result r = run(dir, "info c.json");
    REQUIRE(r.status == 0);
    nlohmann::json j = nlohmann::json::parse(r.out);
    CHECK(j["counts"]["cylinder"] == 1);
    INFO(r.out);
    // The cylinder is infinite along z
    REQUIRE(j["bounds"].is_object());
    CHECK(j["bounds"]["min"][2].is_null());
    CHECK(j["bounds"]["max"][2].is_null());
}

TEST_CASE("cli: info and eval on a 10^5-deep chain", "[cli][deep]") {
    TempDir dir;
    std::string text = R"({"root": )";
    const int n = 100000;
    for (int i = 0; i < n; ++i)
        text += R"({"type": "transform", "translate": [0.00001, 0, 0], "child": )";
    text += R"({"type": "point", "center": [0, 0, 0], "radius": 0.5})" + std::string(n, '}') + "}";
    dir.write("deep.json", text);
    Result info = run(dir, "info deep.json");
    REQUIRE(info.status == 0);
    nlohmann::json j = nlohmann::json::parse(info.out);
    CHECK(j["depth"] == n + 1);
    Result ev = run(dir, "eval deep.json --points -", "1,0,0\n");
    REQUIRE(ev.status == 0);
    std::string header;
    std::vector<std::vector<double>> rows = parseCsv(ev.out, header);
    REQUIRE(rows.size() == 1);
    CHECK(rows[0][0] == Approx(1).margin(1e-6));
}

TEST_CASE("cli: every example scene passes info", "[cli][info]") {
    TempDir dir;
    for (const char* name : {"default", "molecule", "figure", "bracket"}) {
        std::string path =
            std::string(BLOBTREE_TEST_SOURCE_DIR) + "/examples/scenes/" + name + ".json";
        Result r = run(dir, "info '" + path + "'");
        INFO(name << ": " << r.err);
        CHECK(r.status == 0);
        CHECK(nlohmann::json::parse(r.out)["nodes"]["unique"].get<int>() > 5);
    }
}

TEST_CASE("cli: the particle example reads its file and meshes closed", "[cli][particles]") {
    TempDir dir;
    std::string scene = std::string(BLOBTREE_TEST_SOURCE_DIR) + "/examples/scenes/fluid.json";
    Result info = run(dir, "info '" + scene + "'");
    INFO(info.err);
    REQUIRE(info.status == 0);
    CHECK(nlohmann::json::parse(info.out)["particles"].get<int>() == 6670);
    std::string out = dir.file("fluid.ply");
    Result mesh = run(dir, "mesh '" + scene + "' -o '" + out + "' --cube-size 1.5 --threads 2");
    INFO(mesh.err);
    REQUIRE(mesh.status == 0);
    CHECK(mesh.err.find(" 0 boundary and 0 non-manifold edges, Euler characteristic 2,") !=
          std::string::npos);
    // --cube-size with a voxel size, or without a particle radius in the scene, is refused
    Result both = run(dir, "mesh '" + scene + "' -o '" + out + "' --cube-size 1.5 --voxel-size 0.1");
    CHECK(both.status == 2);
}

#ifdef BLOBTREE_EXAMPLE_DIR
TEST_CASE("examples: the programs write the committed scenes", "[cli][examples]") {
    for (const char* name : {"molecule", "figure", "bracket"}) {
        INFO(name);
        TempDir dir;
        std::string out = dir.file(std::string(name) + ".json");
        std::string cmd = std::string("'" BLOBTREE_EXAMPLE_DIR "/example_") + name + "' '" + out +
                          "' > '" + dir.file("log.txt") + "'";
        REQUIRE(std::system(cmd.c_str()) == 0);
        CHECK(readFile(dir.file("log.txt")).find("bounds of the solid") != std::string::npos);
        Scene written = loadScene(out);
        Scene committed =
            loadScene(std::string(BLOBTREE_TEST_SOURCE_DIR) + "/examples/scenes/" + name + ".json");
        TreeInfo a = describe(written.root), b = describe(committed.root);
        CHECK(a.uniqueNodes == b.uniqueNodes);
        CHECK(a.counts == b.counts);
        // The same field, up to the last bits that another compiler or flags may change
        Program pa = compile(written.root, written.params);
        Program pb = compile(committed.root, committed.params);
        Evaluator ea(pa), eb(pb);
        std::mt19937_64 rng(5);
        AABB box = pb.bounds();
        REQUIRE(box.isFinite());
        for (int i = 0; i < 500; ++i) {
            Vec3 p;
            for (int k = 0; k < 3; ++k) {
                p[k] = testing::uniform(rng, box.lo[k], box.hi[k]);
            }
            Real va = ea.value(p), vb = eb.value(p);
            CHECK(std::fabs(va - vb) <= 1e-12 * (1 + std::fabs(vb)));
        }
    }
}
#endif

TEST_CASE("cli: trace reports first hits with outward unit normals", "[cli][trace]") {
    TempDir dir;
    // A single wyvill point of radius 2 at the origin: the surface is the sphere of radius 1.
    dir.write("s.json", R"({"root": {"type": "point", "center": [0, 0, 0], "radius": 2}})");
    dir.write("rays.csv", "ox,oy,oz,dx,dy,dz\n0,0,5,0,0,-2\n5,0.5,0,-1,0,0\n0,3,0,1,0,0\n0,0,0,0,1,0\n");
    Result r = run(dir, "trace s.json --rays rays.csv");
    INFO(r.err);
    REQUIRE(r.status == 0);
    std::string header;
    std::vector<std::vector<double>> rows = parseCsv(r.out, header);
    CHECK(header == "hit,t,px,py,pz,nx,ny,nz");
    REQUIRE(rows.size() == 4);
    // Along -z from z = 5 with |d| = 2: the sphere at z = 1, t = 2 in units of d.
    CHECK(rows[0][0] == 1);
    CHECK(std::fabs(rows[0][1] - 2) < 1e-12);
    CHECK(std::fabs(rows[0][4] - 1) < 1e-12);
    CHECK(std::fabs(rows[0][7] - 1) < 1e-7);
    // Off-centre: x = sqrt(1 - 0.25) on the sphere, normal along the point.
    CHECK(rows[1][0] == 1);
    CHECK(std::fabs(rows[1][2] - std::sqrt(0.75)) < 1e-12);
    CHECK(std::fabs(rows[1][5] - std::sqrt(0.75)) < 1e-7);
    CHECK(std::fabs(std::hypot(rows[1][5], rows[1][6], rows[1][7]) - 1) < 1e-12);
    // A miss: the other columns are empty.
    CHECK(r.out.find("\n0,,,,,,,\n") != std::string::npos);
    // From inside, the first hit with t > 0 is the exit, with the normal still outward.
    CHECK(rows[3][0] == 1);
    CHECK(std::fabs(rows[3][3] - 1) < 1e-12);
    CHECK(std::fabs(rows[3][6] - 1) < 1e-7);
}

TEST_CASE("cli: trace and render refuse bad input", "[cli][trace][render]") {
    TempDir dir;
    dir.write("s.json", R"({"root": {"type": "point", "center": [0, 0, 0], "radius": 2}})");
    dir.write("zero.csv", "0,0,5,0,0,0\n");
    dir.write("short.csv", "0,0,5,0,0\n");
    Result r = run(dir, "trace s.json --rays zero.csv -o out.csv");
    CHECK(r.status == 2);
    CHECK(oneLine(r.err));
    CHECK(!exists(dir.file("out.csv")));
    r = run(dir, "trace s.json --rays short.csv -o out.csv");
    CHECK(r.status == 2);
    CHECK(oneLine(r.err));
    CHECK(r.err.find("short.csv:1") != std::string::npos);
    CHECK(!exists(dir.file("out.csv")));
    r = run(dir, "render s.json -o /nonexistent/dir/x.png --quiet");
    CHECK(r.status == 2);
    CHECK(oneLine(r.err));
    r = run(dir, "render s.json -o x.png --width 0 --quiet");
    CHECK(r.status == 2);
    CHECK(oneLine(r.err));
    CHECK(!exists(dir.file("x.png")));
    r = run(dir, "render missing.json -o x.png --quiet");
    CHECK(r.status == 2);
    CHECK(!exists(dir.file("x.png")));
}

TEST_CASE("cli: render writes a PNG of the requested size", "[cli][render]") {
    TempDir dir;
    dir.write("s.json", R"({"root": {"type": "point", "center": [0, 0, 0], "radius": 2}})");
    Result r = run(dir, "render s.json -o img.png --width 40 --height 30 --threads 1 --quiet");
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(r.err.empty());
    std::string png = readFile(dir.file("img.png"));
    REQUIRE(png.size() > 33);
    CHECK(png.compare(1, 3, "PNG") == 0);
    // IHDR: width and height, big-endian, at bytes 16..23
    auto be32 = [&](std::size_t i) {
        return (unsigned(std::uint8_t(png[i])) << 24) | (unsigned(std::uint8_t(png[i + 1])) << 16) |
               (unsigned(std::uint8_t(png[i + 2])) << 8) | unsigned(std::uint8_t(png[i + 3]));
    };
    CHECK(be32(16) == 40);
    CHECK(be32(20) == 30);
    std::vector<std::string> names = dir.entries();
    CHECK(std::find(names.begin(), names.end(), "img.png.tmp") == names.end());
}

#if BLOBTREE_HAVE_OPENVDB && BLOBTREE_HAVE_OPENMESH
TEST_CASE("cli: mesh, verify and sample a blob; bad input exits 2 and writes nothing", "[cli][mesh]") {
    TempDir dir;
    dir.write("s.json", R"({"root": {"type": "point", "center": [0, 0, 0], "radius": 2}})");
    Result r = run(dir, "mesh s.json -o m.obj --resolution 24 --quiet");
    INFO(r.err);
    REQUIRE(r.status == 0);
    REQUIRE(exists(dir.file("m.obj")));
    r = run(dir, "verify s.json --mesh m.obj --rays 256");
    REQUIRE(r.status == 0);
    nlohmann::json j = nlohmann::json::parse(r.out);
    CHECK(j["topology"]["boundary_edges"] == 0);
    CHECK(j["topology"]["non_manifold_edges"] == 0);
    CHECK(j["topology"]["euler_characteristic"] == 2);
    // The sphere of radius 1; verify reads the vertices through OpenMesh, in single precision.
    CHECK(j["vertex_distance"]["max"].get<double>() < 1e-6);
    CHECK(j["rays"]["agreement"].get<double>() > 0.99);
    r = run(dir, "sample s.json -o f.vdb --resolution 24 --quiet");
    REQUIRE(r.status == 0);
    CHECK(exists(dir.file("f.vdb")));
    for (const char* args : {"mesh s.json -o m.xyz --quiet", "mesh s.json -o nodir/m.obj --quiet",
                             "mesh s.json -o m2.obj --voxel-size -1 --quiet",
                             "sample s.json -o nodir/f.vdb --quiet", "verify s.json --mesh missing.obj",
                             "mesh s.json -o m3.obj --voxel-size 1e-9 --quiet",
                             "mesh s.json -o m4.obj --threads -2 --quiet",
                             "verify s.json --mesh m.obj --threads -1"}) {
        Result bad = run(dir, args);
        INFO(args << ": " << bad.err);
        CHECK(bad.status == 2);
        CHECK(oneLine(bad.err));
    }
    CHECK(!exists(dir.file("m2.obj")));
    CHECK(!exists(dir.file("m3.obj")));
    CHECK(!exists(dir.file("m4.obj")));
    for (const std::string& n : dir.entries()) CHECK(n.find(".tmp") == std::string::npos);
}
#endif

namespace {

/// A wyvill point of radius 2 at the origin: the surface is the sphere of radius 1.
const char* kUnitSphere = R"({"root": {"type": "point", "center": [0, 0, 0], "radius": 2}})";

/// The lines of @p text (each ended by '\n').
std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) out.push_back(line);
    return out;
}

/// Checks the standard error of a command run with it redirected to a file: no '\r' frames,
/// one "STAGE: done in T s" line per stage at most, then the command's own summary line
/// (starting with @p summary).
void checkProgressLog(const std::string& err, const std::string& summary) {
    INFO("stderr: " << err);
    CHECK(err.find('\r') == std::string::npos);
    std::vector<std::string> ls = lines(err);
    REQUIRE(!ls.empty());
    CHECK(ls.back().rfind(summary, 0) == 0);
    std::vector<std::string> stages;
    for (std::size_t i = 0; i + 1 < ls.size(); ++i) {
        std::size_t colon = ls[i].find(": done in ");
        REQUIRE(colon != std::string::npos);
        CHECK(ls[i].substr(ls[i].size() - 2) == " s");
        stages.push_back(ls[i].substr(0, colon));
    }
    std::vector<std::string> unique = stages;
    std::sort(unique.begin(), unique.end());
    unique.erase(std::unique(unique.begin(), unique.end()), unique.end());
    CHECK(unique.size() == stages.size());
    CHECK(stages.size() <= 4);
}

}  // namespace

TEST_CASE("cli: progress on a redirected standard error is one line per stage", "[cli][progress]") {
    TempDir dir;
    dir.write("s.json", kUnitSphere);
    Result r = run(dir, "render s.json -o img.png --width 64 --height 48");
    REQUIRE(r.status == 0);
    checkProgressLog(r.err, "render: 64x48, ");
    CHECK(r.err.find("render: done in ") == 0);
    r = run(dir, "render s.json -o img.png --width 64 --height 48 --quiet");
    REQUIRE(r.status == 0);
    CHECK(r.err.empty());
#if BLOBTREE_HAVE_OPENVDB
    // sample used to write a "\r" frame for every percent of every stage into the log
    r = run(dir, "sample s.json -o f.vdb --resolution 64");
    REQUIRE(r.status == 0);
    checkProgressLog(r.err, "sample: ");
    CHECK(r.err.find("sample: done in ") != std::string::npos);
    r = run(dir, "sample s.json -o f.vdb --resolution 64 --quiet");
    REQUIRE(r.status == 0);
    CHECK(r.err.empty());
#endif
    r = run(dir, "mesh s.json -o m.obj --resolution 32");
    REQUIRE(r.status == 0);
    checkProgressLog(r.err, "mesh: ");
    r = run(dir, "mesh s.json -o m.obj --resolution 32 --quiet");
    REQUIRE(r.status == 0);
    CHECK(r.err.empty());
#if BLOBTREE_HAVE_OPENMESH
    r = run(dir, "verify s.json --mesh m.obj --rays 64 --progress");
    REQUIRE(r.status == 0);
    CHECK(r.err.find('\r') == std::string::npos);
    CHECK(lines(r.err).size() <= 4);
    r = run(dir, "verify s.json --mesh m.obj --rays 64");
    REQUIRE(r.status == 0);
    CHECK(r.err.empty());
#endif
}

TEST_CASE("cli: render leaves a file under the old fixed temporary name alone", "[cli][render]") {
    TempDir dir;
    dir.write("s.json", kUnitSphere);
    dir.write("out.png.tmp", "not mine");
    Result r = run(dir, "render s.json -o out.png --width 16 --height 16 --quiet");
    REQUIRE(r.status == 0);
    CHECK(readFile(dir.file("out.png.tmp")) == "not mine");
    CHECK(readFile(dir.file("out.png")).compare(1, 3, "PNG") == 0);
    CHECK(dir.entries() == std::vector<std::string>{"out.png", "out.png.tmp", "s.json"});
    // Refused input leaves both as they were
    std::string png = readFile(dir.file("out.png"));
    r = run(dir, "render s.json -o out.png --samples 99 --quiet");
    CHECK(r.status == 2);
    CHECK(readFile(dir.file("out.png")) == png);
    CHECK(readFile(dir.file("out.png.tmp")) == "not mine");
}

TEST_CASE("cli: two renders to one path both succeed with one whole image", "[cli][render]") {
    TempDir dir;
    dir.write("s.json", kUnitSphere);
    const char* sizes[2] = {"--width 120 --height 90", "--width 90 --height 120"};
    std::string alone[2];
    for (int i = 0; i < 2; ++i) {
        Result r = run(dir, std::string("render s.json -o alone.png --quiet ") + sizes[i]);
        REQUIRE(r.status == 0);
        alone[i] = readFile(dir.file("alone.png"));
    }
    for (int round = 0; round < 3; ++round) {
        std::string cmd = "cd '" + dir.path() + "' || exit 1; ";
        for (int i = 0; i < 2; ++i) {
            cmd += "( '" BLOBTREE_EXE "' render s.json -o same.png --quiet " +
                   std::string(sizes[i]) + " 2> err" + std::to_string(i) + "; echo $? > status" +
                   std::to_string(i) + " ) & ";
        }
        cmd += "wait";
        REQUIRE(std::system(cmd.c_str()) == 0);
        for (int i = 0; i < 2; ++i) {
            CHECK(readFile(dir.file("status" + std::to_string(i))) == "0\n");
            CHECK(readFile(dir.file("err" + std::to_string(i))).empty());
        }
        std::string result = readFile(dir.file("same.png"));
        CHECK((result == alone[0] || result == alone[1]));
    }
    for (const std::string& n : dir.entries()) CHECK(n.find(".tmp") == std::string::npos);
}

TEST_CASE("cli: mesh writes every format with the core's writers, no plugin needed",
          "[cli][mesh]") {
    TempDir dir;
    dir.write("s.json", kUnitSphere);
    TempDir noPlugins;
    const std::string env = "BLOBTREE_PLUGIN_DIR='" + noPlugins.path() + "'";
    for (const char* ext : {"obj", "ply", "stl", "off"}) {
        std::string name = std::string("m.") + ext;
        Result r = runProgram(dir, env, BLOBTREE_EXE, "mesh s.json -o " + name + " --resolution 20");
        INFO(name << ": " << r.err);
        REQUIRE(r.status == 0);
        blobtree::IndexedMesh mesh = blobtree::readMeshFile(dir.file(name));
        blobtree::MeshTopology topo = blobtree::analyzeMesh(mesh);
        CHECK(topo.closedManifold());
        CHECK(topo.eulerCharacteristic == 2);
        // The summary line counts what the file holds (but in STL, which merges the points
        // that the surface's passage through grid corners (1, 0, 0), ... makes coincide)
        if (std::string(ext) != "stl")
            CHECK(r.err.find("mesh: " + std::to_string(topo.vertices) + " vertices, " +
                             std::to_string(topo.triangles) + " triangles, 0 boundary") !=
                  std::string::npos);
        // On the unit sphere, to float precision (PLY, STL) or exactly as computed (text)
        double worst = 0;
        for (const blobtree::Vec3& p : mesh.points) worst = std::max(worst, std::abs(p.norm() - 1));
        CHECK(worst < 1e-6);
    }
    for (const std::string& n : dir.entries()) CHECK(n.find(".tmp") == std::string::npos);
}

#if !BLOBTREE_HAVE_OPENVDB || !BLOBTREE_HAVE_OPENMESH
TEST_CASE("cli: commands that need a missing adapter exit 2 and write nothing", "[cli][adapters]") {
    TempDir dir;
    dir.write("s.json", kUnitSphere);
    dir.write("m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    struct Case {
        const char* args;
        const char* message;
    };
    std::vector<Case> cases;
#if !BLOBTREE_HAVE_OPENVDB
    cases.push_back({"sample s.json -o f.vdb",
                     "blobtree: sample needs OpenVDB, and this blobtree was built without it "
                     "(BLOBTREE_WITH_OPENVDB=OFF)\n"});
#if BLOBTREE_HAVE_OPENMESH
    cases.push_back({"mesh s.json -o out.obj --method vdb",
                     "blobtree: mesh --method vdb needs OpenVDB, and this blobtree was built "
                     "without it (BLOBTREE_WITH_OPENVDB=OFF)\n"});
#endif
#endif
#if !BLOBTREE_HAVE_OPENMESH
    cases.push_back({"verify s.json --mesh m.obj",
                     "blobtree: verify: reading mesh files needs OpenMesh, and this blobtree was "
                     "built without it (BLOBTREE_WITH_OPENMESH=OFF)\n"});
#endif
    for (const Case& c : cases) {
        Result r = run(dir, c.args);
        INFO(c.args);
        CHECK(r.status == 2);
        CHECK(r.err == c.message);
        CHECK(r.out.empty());
        CHECK(dir.entries() == std::vector<std::string>{"m.obj", "s.json"});
    }
}
#endif
