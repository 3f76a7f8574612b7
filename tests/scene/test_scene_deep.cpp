// Deep documents: loading, evaluating, writing and destroying 10^5-deep chains never recurse.

#include <blobtree/scene/scene.h>
#include <blobtree/tree/program.h>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <string>

using namespace blobtree;

namespace {

constexpr int kDeep = 100000;

/// kDeep nested transforms, each moving by 1e-5 along x, around one point.
std::string transformChain(int n) {
    std::string text = R"({"root": )";
    text.reserve(static_cast<std::size_t>(n) * 70 + 200);
    for (int i = 0; i < n; ++i)
        text += R"({"type": "transform", "translate": [0.00001, 0, 0], "child": )";
    text += R"({"type": "point", "center": [0, 0, 0], "radius": 0.5})";
    text.append(static_cast<std::size_t>(n), '}');
    text += "}";
    return text;
}

/// kDeep nested sums, level i holding a small point at x = i / 100 and the next level.
std::string sumChain(int n) {
    std::string text = R"({"root": )";
    for (int i = 0; i < n; ++i) {
        text += R"({"type": "sum", "children": [{"type": "point", "center": [)" +
                std::to_string(i) + R"(e-2, 0, 0], "radius": 0.004}, )";
    }
    text += R"({"type": "paraboloid"})";
    for (int i = 0; i < n; ++i) text += "]}";
    text += "}";
    return text;
}

}  // namespace

TEST_CASE("deep: a 10^5-deep chain of transforms loads, evaluates and writes back",
          "[scene][deep]") {
    Scene s = parseScene(transformChain(kDeep), "chain.json");
    TreeInfo info = describe(s.root);
    CHECK(info.depth == kDeep + 1);
    CHECK(info.uniqueNodes == kDeep + 1);
    Program program = compile(s.root, s.params);
    Evaluator ev(program);
    // The point sits at x = 1 (10^5 steps of 1e-5), where the Wyvill kernel is 1
    CHECK(ev.value(Vec3(1, 0, 0)) == Approx(1).margin(1e-6));
    CHECK(ev.value(Vec3(0, 0, 0)) == 0);
    std::string text = writeScene(s);
    Scene back = parseScene(text, "chain2.json");
    CHECK(describe(back.root).depth == kDeep + 1);
    Evaluator ev2(compile(back.root, back.params));
    for (Real x : {0.7, 0.9, 1.0, 1.2, 1.4}) {
        CHECK(ev2.value(Vec3(x, 0.1, 0)) == ev.value(Vec3(x, 0.1, 0)));
    }
}

TEST_CASE("deep: a 10^5-deep chain of sums loads and evaluates", "[scene][deep]") {
    Scene s = parseScene(sumChain(kDeep), "sums.json");
    TreeInfo info = describe(s.root);
    CHECK(info.depth == kDeep + 1);
    Program program = compile(s.root, s.params);
    Evaluator ev(program);
    // At a point's centre only that point contributes, plus the paraboloid's iso - F
    for (int i : {0, 17, 5000, kDeep - 1}) {
        Vec3 p(i * 1e-2, 0, 0);
        Real expected = 1 + (s.params.iso - (p.x() * p.x()));
        CHECK(ev.value(p) == Approx(expected).epsilon(1e-12));
    }
    Scene back = parseScene(writeScene(s), "sums2.json");
    CHECK(describe(back.root).depth == kDeep + 1);
}

TEST_CASE("deep: an error at the bottom of a deep chain has a short path", "[scene][deep]") {
    std::string text = transformChain(kDeep);
    std::size_t at = text.find("\"radius\": 0.5");
    REQUIRE(at != std::string::npos);
    text.replace(at, 13, "\"radius\": -0.5");
    try {
        parseScene(text, "chain.json");
        FAIL("accepted");
    } catch (const SceneError& e) {
        std::string what = e.what();
        INFO(what);
        CHECK(what.size() < 400);
        CHECK(what.find("chain.json: root.child.child.") == 0);
        CHECK(what.find(".<" + std::to_string(kDeep + 1 - 40) + " more>") != std::string::npos);
        CHECK(what.find(".child.child.radius: must be > 0") != std::string::npos);
    }
}

TEST_CASE("deep: 10^5-deep JSON arrays and objects parse and are destroyed without recursion",
          "[scene][deep]") {
    std::string arrays = std::string(kDeep, '[') + std::string(kDeep, ']');
    {
        nlohmann::json j = nlohmann::json::parse(arrays);
        CHECK(j.is_array());
    }  // destroyed here
    // Through the loader's own parser: refused with the path of the first level that is not
    // a node, after the whole document was parsed into a DOM (and then destroyed)
    std::string text = R"({"root": {"type": "sum", "children": )" + arrays + "}}";
    try {
        parseScene(text, "arrays.json");
        FAIL("accepted");
    } catch (const SceneError& e) {
        CHECK(std::string(e.what()).find("arrays.json: root.children[0]: must be a node object") ==
              0);
    }
    std::string objects;
    for (int i = 0; i < kDeep; ++i) objects += "{\"a\": ";
    objects += "1" + std::string(kDeep, '}');
    text = R"({"root": {"type": "sum", "children": [)" + objects + "]}}";
    try {
        parseScene(text, "objects.json");
        FAIL("accepted");
    } catch (const SceneError& e) {
        CHECK(std::string(e.what()).find("objects.json: root.children[0].type: missing") == 0);
    }
}
