// Every rule of the scene format's "Bad input": the loader refuses the scene with a SceneError
// whose one-line message names the file and the JSON path of the offending value.

#include <blobtree/scene/scene.h>

#include <catch2/catch.hpp>
#include <string>

#include "scene/bad_cases.h"

namespace {

void checkRefused(const char* text, const std::string& path, const std::string& reason) {
    try {
        blobtree::parseScene(text, "bad.json");
        FAIL("the scene was accepted");
    } catch (const blobtree::SceneError& e) {
        std::string what = e.what();
        INFO("message: " << what);
        CHECK(e.file() == "bad.json");
        if (!path.empty() && path.back() == '[') {
            CHECK(e.path().rfind(path, 0) == 0);  // an index chosen by the validator
        } else {
            CHECK(e.path() == path);
        }
        CHECK(what.find(reason) != std::string::npos);
        std::string prefix = path.empty() ? "bad.json: " : "bad.json: " + e.path() + ": ";
        CHECK(what.rfind(prefix, 0) == 0);
        CHECK(what.find('\n') == std::string::npos);
    }
}

}  // namespace

#define BLOBTREE_BAD_SCENE_TEST(name, text, path, reason) \
    TEST_CASE("bad input: " name, "[scene][bad]") { checkRefused(text, path, reason); }

BLOBTREE_BAD_SCENES(BLOBTREE_BAD_SCENE_TEST)
