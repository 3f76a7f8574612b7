// Loading valid scenes: defaults, aliases, the transform order, scene settings, limits and files.

#include <blobtree/scene/scene.h>
#include <blobtree/tree/program.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

using namespace blobtree;

namespace {

std::string errorOf(const std::string& text, const SceneLimits& limits = {}) {
    try {
        parseScene(text, "t.json", limits);
    } catch (const SceneError& e) {
        return e.what();
    }
    return "";
}

/// A scene that sums @p leaves refs to a definition "l0" and doubles @p levels times.
std::string doublingScene(int levels) {
    std::string defs = R"("l0": {"type": "point", "center": [0,0,0], "radius": 1})";
    for (int i = 1; i <= levels; ++i) {
        std::string prev = "l" + std::to_string(i - 1);
        defs += ", \"l" + std::to_string(i) + "\": {\"type\": \"sum\", \"children\": [" +
                "{\"type\": \"ref\", \"name\": \"" + prev +
                "\"}, {\"type\": \"ref\", \"name\": \"" + prev + "\"}]}";
    }
    return "{\"definitions\": {" + defs + "}, \"root\": {\"type\": \"ref\", \"name\": \"l" +
           std::to_string(levels) + "\"}}";
}

}  // namespace

TEST_CASE("the contract's example scene loads", "[scene]") {
    const char* text = R"({
      "version": 1,
      "iso": 0.5,
      "definitions": { "arm": { "type": "segment", "a": [0,0,0], "b": [1,0,0], "radius": 0.5 } },
      "root": { "type": "sum", "children": [
          { "type": "point", "center": [0,0,0], "radius": 1.0, "strength": 1.0, "kernel": "wyvill" },
          { "type": "ref", "name": "arm" },
          { "type": "transform", "translate": [0,2,0], "rotate": {"axis": [0,0,1], "degrees": 90},
            "scale": [1,2,1], "child": { "type": "ref", "name": "arm" } }
      ]},
      "camera": { "eye": [0,0,6], "target": [0,0,0], "up": [0,1,0], "fov_deg": 40 },
      "lights": [ { "type": "point", "position": [5,5,5], "intensity": 1.0 } ],
      "image": { "width": 640, "height": 480 },
      "material": { "color": [0.8, 0.3, 0.2] }
    })";
    Scene s = parseScene(text, "example.json");
    CHECK(s.params.iso == 0.5);
    CHECK(s.params.cutoff == 1e-6);
    REQUIRE(s.definitions.size() == 1);
    CHECK(s.definitions[0].first == "arm");
    CHECK(s.definitions[0].second.node().name == "arm");
    REQUIRE(s.root.type() == NodeType::Sum);
    REQUIRE(s.root.children().size() == 3);
    // Both refs are the definition's node itself
    CHECK(s.root.children()[1].id() == s.definitions[0].second.id());
    CHECK(s.root.children()[2].children()[0].id() == s.definitions[0].second.id());
    TreeInfo info = describe(s.root);
    CHECK(info.uniqueNodes == 4);
    CHECK(info.expandedNodes == 5);
    CHECK(info.sharedNodes == 1);
    REQUIRE(s.camera);
    CHECK(s.camera->eye == Vec3(0, 0, 6));
    CHECK(s.camera->fovDeg == 40);
    REQUIRE(s.lights.size() == 1);
    CHECK(s.lights[0].type == LightType::Point);
    CHECK(s.lights[0].position == Vec3(5, 5, 5));
    CHECK(s.lights[0].color == Vec3(1, 1, 1));
    CHECK(s.image.width == 640);
    CHECK(s.image.height == 480);
    CHECK(s.material.color == Vec3(0.8, 0.3, 0.2));
}

TEST_CASE("defaults of a minimal scene", "[scene]") {
    Scene s =
        parseScene(R"({"root": {"type": "point", "center": [1,2,3], "radius": 2}})", "m.json");
    CHECK(s.params.iso == 0.5);
    CHECK(s.params.cutoff == 1e-6);
    CHECK(!s.camera);
    CHECK(s.lights.empty());
    CHECK(s.image.width == 640);
    CHECK(s.image.height == 480);
    CHECK(s.material.color == Vec3(0.8, 0.3, 0.2));
    const Primitive& p = s.root.node().primitive();
    CHECK(p.strength == 1);
    CHECK(p.radius == 2);
    CHECK(p.kernel == KernelSpec::wyvill());
    CHECK(std::get<PointSkeleton>(p.skeleton).center == Vec3(1, 2, 3));
}

TEST_CASE("aliases blend, union and intersection", "[scene]") {
    auto rootType = [](const char* type) {
        std::string text = std::string(R"({"root": {"type": ")") + type +
                           R"(", "children": [{"type": "paraboloid"}]}})";
        return parseScene(text, "a.json").root.type();
    };
    CHECK(rootType("blend") == NodeType::Sum);
    CHECK(rootType("sum") == NodeType::Sum);
    CHECK(rootType("union") == NodeType::Max);
    CHECK(rootType("max") == NodeType::Max);
    CHECK(rootType("intersection") == NodeType::Min);
    CHECK(rootType("min") == NodeType::Min);
}

TEST_CASE("kernels and their parameters", "[scene]") {
    auto kernelOf = [](const std::string& extra) {
        std::string text =
            R"({"root": {"type": "point", "center": [0,0,0], "radius": 1)" + extra + "}}";
        return parseScene(text, "k.json").root.node().primitive().kernel;
    };
    CHECK(kernelOf("") == KernelSpec::wyvill());
    CHECK(kernelOf(R"(, "kernel": "poly")") == KernelSpec::poly(3));
    CHECK(kernelOf(R"(, "kernel": "poly", "exponent": 2)") == KernelSpec::poly(2));
    CHECK(kernelOf(R"(, "kernel": "poly", "exponent": 16.0)") == KernelSpec::poly(16));
    CHECK(kernelOf(R"(, "kernel": "metaball")") == KernelSpec::metaball());
    CHECK(kernelOf(R"(, "kernel": "blinn")") == KernelSpec::blinn(3));
    CHECK(kernelOf(R"(, "kernel": "blinn", "blobbiness": 0.5)") == KernelSpec::blinn(0.5));
    CHECK(kernelOf(R"(, "kernel": "inverse_square")") == KernelSpec::inverseSquare());
    CHECK(kernelOf(R"(, "kernel": "cubic_spline")") == KernelSpec::cubicSpline());
    // It has no parameters, and writes back as it reads
    CHECK_THROWS_WITH(kernelOf(R"(, "kernel": "cubic_spline", "exponent": 2)"),
                      Catch::Contains("root.exponent") && Catch::Contains("\"poly\" only"));
    Scene cs = parseScene(
        R"({"root": {"type": "point", "center": [0,0,0], "radius": 1, "kernel": "cubic_spline"}})",
        "k.json");
    std::string written = writeScene(cs);
    CHECK(written.find(R"("kernel": "cubic_spline")") != std::string::npos);
    CHECK(parseScene(written, "w.json").root.node().primitive().kernel ==
          KernelSpec::cubicSpline());
}

TEST_CASE("every skeleton and shape type loads", "[scene]") {
    const char* text = R"({"root": {"type": "sum", "children": [
        {"type": "point", "center": [0,0,0], "radius": 1},
        {"type": "segment", "a": [0,0,0], "b": [1,0,0], "radius": 1, "strength": -0.5},
        {"type": "triangle", "vertices": [[0,0,0],[1,0,0],[0,1,0]], "radius": 1},
        {"type": "polygon", "vertices": [[0,0,0],[2,0,0],[2,2,0],[1,1,0],[0,2,0]], "radius": 1},
        {"type": "circle", "center": [0,0,0], "normal": [0,0,2], "circle_radius": 1, "radius": 0.5},
        {"type": "box", "min": [0,0,0], "max": [1,1,1], "radius": 0.5},
        {"type": "max", "children": [
            {"type": "sphere", "center": [0,0,0], "radius": 1},
            {"type": "cube", "min": [-1,-1,-1], "max": [1,1,1]},
            {"type": "torus", "major": 1, "minor": 0.25},
            {"type": "cylinder", "radius": 1},
            {"type": "paraboloid"},
            {"type": "hyperboloid"},
            {"type": "quadric", "coefficients": [1,1,1,0,0,0,0,0,0,-1]},
            {"type": "superellipsoid", "exponents": [0.5, 2]},
            {"type": "supertoroid", "major": 1, "minor": 0.3, "exponents": [1, 1]},
            {"type": "ratioquadric", "exponents": [0.5, 0.5, 1]},
            {"type": "polynomial", "terms": [[1, 2, 0, 0], [1, 0, 2, 0], [1, 0, 0, 2], [-1, 0, 0, 0]]}
        ]},
        {"type": "difference", "children": [{"type": "paraboloid"}, {"type": "sphere", "center": [0,0,1], "radius": 0.5}]}
    ]}})";
    Scene s = parseScene(text, "all.json");
    TreeInfo info = describe(s.root);
    auto count = [&](const std::string& kind) {
        for (const auto& c : info.counts) {
            if (c.first == kind) return c.second;
        }
        return std::uint64_t(0);
    };
    for (const char* kind : {"point", "segment", "triangle", "polygon", "circle", "box", "sphere",
                             "cube", "torus", "cylinder", "paraboloid", "hyperboloid", "quadric",
                             "superellipsoid", "supertoroid", "ratioquadric", "polynomial"}) {
        INFO(kind);
        CHECK(count(kind) ==
              (std::string(kind) == "paraboloid" || std::string(kind) == "sphere" ? 2 : 1));
    }
    CHECK(count("sum") == 1);
    CHECK(count("max") == 1);
    CHECK(count("difference") == 1);
}

TEST_CASE("transform parts apply scale, then rotate, then translate, then matrix", "[scene]") {
    const char* text = R"({"root": {"type": "transform",
        "scale": [2, 1, 1], "rotate": {"axis": [0, 0, 1], "degrees": 90}, "translate": [1, 0, 0],
        "matrix": [[1, 0, 0, 0], [0, 1, 0, 5], [0, 0, 1, 0], [0, 0, 0, 1]],
        "child": {"type": "point", "center": [1, 0, 0], "radius": 1}}})";
    Scene s = parseScene(text, "t.json");
    REQUIRE(s.root.type() == NodeType::Transform);
    const Affine& m = s.root.node().transform().worldFromChild;
    Affine expected = Affine::translation(Vec3(0, 5, 0)) * Affine::translation(Vec3(1, 0, 0)) *
                      Affine::rotation(Vec3(0, 0, 1), 90) * Affine::scaling(Vec3(2, 1, 1));
    CHECK(m.A == expected.A);
    CHECK(m.b == expected.b);
    // The child's centre (1,0,0): scaled to (2,0,0), rotated to (0,2,0), moved to (1,7,0)
    Vec3 c = m.apply(Vec3(1, 0, 0));
    CHECK(c.x() == Approx(1).margin(1e-12));
    CHECK(c.y() == Approx(7).margin(1e-12));
    CHECK(c.z() == Approx(0).margin(1e-12));
    // The stretched axis ends up along y: the field reaches further along y than along x
    ReferenceEvaluator ev(s.root, s.params);
    CHECK(ev.value(Vec3(1, 7, 0)) == Approx(1));
    CHECK(ev.value(Vec3(1, 8.5, 0)) > 0);
    CHECK(ev.value(Vec3(2.5, 7, 0)) == 0);
}

TEST_CASE("a flat 16-number matrix and a uniform scale", "[scene]") {
    Scene s = parseScene(R"({"root": {"type": "transform", "scale": 3,
        "matrix": [1,0,0,1, 0,1,0,2, 0,0,1,3, 0,0,0,1], "child": {"type": "paraboloid"}}})",
                         "f.json");
    const Affine& m = s.root.node().transform().worldFromChild;
    CHECK(m.A == Mat3(Vec3::Constant(3).asDiagonal()));
    CHECK(m.b == Vec3(1, 2, 3));
}

TEST_CASE("a small uniform scale is not singular", "[scene]") {
    Scene s = parseScene(R"({"root": {"type": "transform", "scale": 1e-6,
        "child": {"type": "point", "center": [0,0,0], "radius": 1}}})",
                         "s.json");
    CHECK(s.root.type() == NodeType::Transform);
}

TEST_CASE("scene settings are read", "[scene]") {
    Scene s = parseScene(R"({"iso": 0.25, "cutoff": 0.001, "root": {"type": "paraboloid"},
        "camera": {"eye": [1, 2, 3], "target": [0, 1, 0]},
        "lights": [{"type": "directional", "direction": [0, -1, -1], "intensity": 0.5, "color": [1, 0.9, 0.8]},
                   {"type": "point", "position": [1, 1, 1]}],
        "image": {"width": 320},
        "material": {"color": [0.1, 0.2, 0.3], "specular": 0.5, "shininess": 64}})",
                         "s.json");
    CHECK(s.params.iso == 0.25);
    CHECK(s.params.cutoff == 0.001);
    REQUIRE(s.camera);
    CHECK(s.camera->up == Vec3::UnitY());
    CHECK(s.camera->fovDeg == 40);
    REQUIRE(s.lights.size() == 2);
    CHECK(s.lights[0].type == LightType::Directional);
    CHECK(s.lights[0].direction == Vec3(0, -1, -1));
    CHECK(s.lights[0].intensity == 0.5);
    CHECK(s.lights[0].color == Vec3(1, 0.9, 0.8));
    CHECK(s.lights[1].intensity == 1);
    CHECK(s.image.width == 320);
    CHECK(s.image.height == 480);
    CHECK(s.material.specular == 0.5);
    CHECK(s.material.shininess == 64);
}

TEST_CASE("a definition that is a ref is the node it names", "[scene]") {
    Scene s = parseScene(R"({"definitions": {
        "a": {"type": "point", "center": [0,0,0], "radius": 1},
        "b": {"type": "ref", "name": "a"}},
        "root": {"type": "sum", "children": [{"type": "ref", "name": "a"}, {"type": "ref", "name": "b"}]}})",
                         "alias.json");
    REQUIRE(s.root.children().size() == 2);
    CHECK(s.root.children()[0].id() == s.root.children()[1].id());
    CHECK(describe(s.root).uniqueNodes == 2);
}

TEST_CASE("definitions may use definitions in any order", "[scene]") {
    Scene s = parseScene(R"({"definitions": {
        "a": {"type": "transform", "translate": [1,0,0], "child": {"type": "ref", "name": "z"}},
        "z": {"type": "point", "center": [0,0,0], "radius": 1}},
        "root": {"type": "ref", "name": "a"}})",
                         "order.json");
    CHECK(s.root.type() == NodeType::Transform);
    CHECK(s.root.children()[0].node().name == "z");
}

TEST_CASE("limits: nesting depth", "[scene][limits]") {
    SceneLimits limits;
    limits.maxDepth = 100;
    auto chain = [](int n) {
        std::string text = R"({"root": )";
        for (int i = 0; i < n; ++i)
            text += R"({"type": "transform", "translate": [1,0,0], "child": )";
        text += R"({"type": "point", "center": [0,0,0], "radius": 1})";
        text += std::string(static_cast<std::size_t>(n), '}') + "}";
        return text;
    };
    CHECK(errorOf(chain(99), limits).empty());
    std::string e = errorOf(chain(100), limits);
    CHECK(e.find("t.json: root") == 0);
    CHECK(e.find("nesting deeper than the limit of 100") != std::string::npos);
}

TEST_CASE("limits: depth through refs", "[scene][limits]") {
    SceneLimits limits;
    limits.maxDepth = 10;
    std::string defs = R"("d0": {"type": "point", "center": [0,0,0], "radius": 1})";
    for (int i = 1; i <= 12; ++i) {
        defs +=
            ", \"d" + std::to_string(i) +
            "\": {\"type\": \"transform\", \"translate\": [1,0,0], \"child\": {\"type\": \"ref\", "
            "\"name\": \"d" +
            std::to_string(i - 1) + "\"}}";
    }
    std::string text =
        "{\"definitions\": {" + defs + R"(}, "root": {"type": "ref", "name": "d12"}})";
    std::string e = errorOf(text, limits);
    CHECK(e.find("nesting deeper than the limit of 10") != std::string::npos);
}

TEST_CASE("limits: node count", "[scene][limits]") {
    SceneLimits limits;
    limits.maxNodes = 4;
    std::string ok =
        R"({"root": {"type": "sum", "children": [{"type": "paraboloid"}, {"type": "paraboloid"}, {"type": "paraboloid"}]}})";
    CHECK(errorOf(ok, limits).empty());
    std::string bad =
        R"({"root": {"type": "sum", "children": [{"type": "paraboloid"}, {"type": "paraboloid"}, {"type": "paraboloid"}, {"type": "paraboloid"}]}})";
    std::string e = errorOf(bad, limits);
    CHECK(e.find("t.json: root.children[3]: more than 4 nodes") == 0);
}

TEST_CASE("limits: expanded primitive count under instancing", "[scene][limits]") {
    // 2^26 leaves expand fine; 2^27 > 10^8 is refused by the default limits
    CHECK(errorOf(doublingScene(26)).empty());
    std::string e = errorOf(doublingScene(27));
    CHECK(e.find("t.json: definitions.l27: expands to more than 100000000 leaves") == 0);
    // Doubling far past 2^64 is refused, never overflows
    e = errorOf(doublingScene(200));
    CHECK(e.find("t.json: definitions.l27: expands to more than 100000000 leaves") == 0);
}

TEST_CASE("limits: expanded node count", "[scene][limits]") {
    SceneLimits limits;
    limits.maxExpandedNodes = 1000;
    std::string e = errorOf(doublingScene(9), limits);  // 2^10 - 1 nodes
    CHECK(e.find("t.json: definitions.l9: expands to more than 1000 nodes") == 0);
}

TEST_CASE("limits: JSON nesting is bounded while parsing", "[scene][limits]") {
    SceneLimits limits;
    limits.maxDepth = 100;  // allows 216 levels of arrays and objects
    std::string text = R"({"root": {"type": "point", "center": )" + std::string(300, '[') +
                       std::string(300, ']') + R"(, "radius": 1}})";
    std::string e = errorOf(text, limits);
    CHECK(e.find("t.json: root.center[0][0]") == 0);
    CHECK(e.find("nesting deeper than 216") != std::string::npos);
}

TEST_CASE("loadScene names the file and refuses unreadable ones", "[scene]") {
    std::string dir = "/tmp/blobtree_scene_test_XXXXXX";
    REQUIRE(::mkdtemp(dir.data()));
    std::string good = dir + "/good.json", bad = dir + "/part.json";
    std::ofstream(good) << R"({"root": {"type": "point", "center": [0,0,0], "radius": 1}})";
    std::ofstream(bad) << R"({"root": {"type": "sum", "children": [{"type": "paraboloid"},
        {"type": "paraboloid"}, {"type": "paraboloid"},
        {"type": "point", "center": [0,0,0], "radius": -1}]}})";
    CHECK(loadScene(good).root.type() == NodeType::Primitive);
    try {
        loadScene(bad);
        FAIL("accepted");
    } catch (const SceneError& e) {
        CHECK(std::string(e.what()) == bad + ": root.children[3].radius: must be > 0, got -1");
    }
    try {
        loadScene(dir + "/missing.json");
        FAIL("accepted");
    } catch (const SceneError& e) {
        CHECK(std::string(e.what()).find(dir + "/missing.json: cannot open") == 0);
    }
    try {
        loadScene(dir);
        FAIL("accepted");
    } catch (const SceneError& e) {
        CHECK(std::string(e.what()).find("is a directory") != std::string::npos);
    }
    SceneLimits tiny;
    tiny.maxFileBytes = 10;
    try {
        loadScene(good, tiny);
        FAIL("accepted");
    } catch (const SceneError& e) {
        CHECK(std::string(e.what()).find("larger than the limit") != std::string::npos);
    }
    std::remove(good.c_str());
    std::remove(bad.c_str());
    ::rmdir(dir.c_str());
}

TEST_CASE("framingCamera sees the whole box", "[scene]") {
    AABB box(Vec3(-1, -2, -3), Vec3(3, 2, 1));
    Camera c = framingCamera(box, 4.0 / 3.0, 40);
    CHECK(c.target == box.center());
    Real r = 0.5 * box.diagonal();
    Real d = (c.eye - c.target).norm();
    CHECK(std::asin(r / d) <= 0.5 * 40 * kPi / 180);
    CHECK(d > r);
}

TEST_CASE("quadric coefficients need only be finite; a shape's other numbers are limited",
          "[scene]") {
    // The limit on every leaf number but coefficients (SceneLimits::maxMagnitude)
    const Real big = 1e200;
    REQUIRE(big > SceneLimits().maxMagnitude);
    std::string quadric = "{\"root\": {\"type\": \"quadric\", \"coefficients\": [1, 1, 1, 0, 0, 0, 0, 0, 0, -" +
                          std::string("1e200") + "]}}";
    Scene s = parseScene(quadric, "q.json");
    CHECK(s.root.node().shape().coefficients[9] == -big);
    std::string exponents =
        "{\"root\": {\"type\": \"superellipsoid\", \"exponents\": [1, 1e200]}}";
    CHECK_THROWS_WITH(parseScene(exponents, "e.json"), Catch::Contains("root.exponents[1]"));
}
