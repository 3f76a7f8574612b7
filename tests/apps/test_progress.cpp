// The command line's progress reporter (apps/progress.cpp) on a terminal, on a log file and
// quiet, in-process and in the built `blobtree` with its standard error on a pseudo-terminal,
// a pipe and quiet; and the kinds of the library's errors that the command line maps to exit
// statuses.

#include <blobtree/io/file.h>
#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/scene/scene.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdio>
#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "../../apps/progress.h"
#include "apps/cli_process.h"

using namespace blobtree;
using blobtree::cli::ProgressReporter;

namespace {

/// What @p feed writes through a reporter (quiet, terminal) into a temporary file.
template <class F>
std::string reported(bool quiet, bool terminal, F&& feed) {
    std::FILE* f = std::tmpfile();
    REQUIRE(f);
    ProgressReporter r(quiet, terminal, f);
    feed(r);
    std::string out;
    std::rewind(f);
    char buf[4096];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
    std::fclose(f);
    return out;
}

/// Two stages of 1000 reports each, every stage ending with fraction 1 (twice: a repeated end
/// is reported once).
void twoStages(ProgressReporter& r) {
    for (const char* stage : {"select", "sample"}) {
        for (int i = 0; i <= 1000; ++i) CHECK(r.report(stage, i / 1000.0));
        CHECK(r.report(stage, 1.0));
    }
}

std::size_t count(const std::string& s, char c) {
    return static_cast<std::size_t>(std::count(s.begin(), s.end(), c));
}

}  // namespace

TEST_CASE("progress: a bar on a terminal, one line per stage otherwise, nothing quiet",
          "[progress]") {
    std::string tty = reported(false, true, twoStages);
    // One frame per percentage (0..100) and stage, each ended by a newline at 100%
    CHECK(count(tty, '\r') == 2 * 101);
    CHECK(count(tty, '\n') == 2);
    CHECK(tty.rfind("\rselect    [                         ]   0%", 0) == 0);
    CHECK(tty.find("\rselect    [#########################] 100%\n") != std::string::npos);
    CHECK(tty.find("\rsample    [############             ]  50%") != std::string::npos);

    std::string log = reported(false, false, twoStages);
    CHECK(count(log, '\r') == 0);
    CHECK(count(log, '\n') == 2);
    CHECK(log.rfind("select: done in ", 0) == 0);
    CHECK(log.find("\nsample: done in ") != std::string::npos);

    CHECK(reported(true, true, twoStages).empty());
    CHECK(reported(true, false, twoStages).empty());

    // A stage that never completes writes no line on a log; the renderer's stage callback
    std::string partial = reported(false, false, [](ProgressReporter& r) {
        r.report("rays", 0.5);
        std::function<void(double)> render = r.stageCallback("render");
        for (int i = 0; i <= 10; ++i) render(i / 10.0);
    });
    CHECK(partial.rfind("render: done in ", 0) == 0);
    CHECK(count(partial, '\n') == 1);
}

TEST_CASE("errors: every library error is a blobtree::Error of the right kind", "[errors]") {
    auto kindOf = [](auto&& f) {
        try {
            f();
        } catch (const Error& e) {
            return e.exitStatus();
        }
        return 0;
    };
    CHECK(kindOf([] { parseScene("{\"root\": 3}", "t.json"); }) == 2);       // SceneError
    CHECK(kindOf([] { readFile("/nonexistent/blobtree/file", 10); }) == 2);  // IoError
    CHECK(kindOf([] { throw ResourceLimitError("too many blocks"); }) == 2);
    CHECK(kindOf([] { throw InvalidArgument("radius", "must be > 0"); }) == 2);
    CHECK(kindOf([] { throw CancelledError(); }) == 1);
    // Cancelling a meshing run throws CancelledError
    Tree t = point(Vec3(0, 0, 0), 1);
    MarchingCubesOptions mo;
    mo.grid.resolution = 16;
    CHECK_THROWS_AS(
        marchingCubes(compile(t), mo, nullptr, [](const char*, double) { return false; }),
        CancelledError);
}

namespace {

std::vector<std::string> linesOf(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) out.push_back(line);
    return out;
}

struct ProgressCase {
    std::vector<std::string> args;   ///< the command, progress shown
    std::vector<std::string> quiet;  ///< extra arguments for no progress
    const char* summary;             ///< the summary line's start ("" if none)
};

}  // namespace

TEST_CASE("progress: the subcommands on a terminal, a pipe and quiet", "[progress][cli]") {
    using namespace blobtree::clitest;
    TempDir dir;
    dir.write("s.json", R"({"root": {"type": "point", "center": [0, 0, 0], "radius": 2}})");
    SpawnOptions make;
    make.dir = dir.path();
    make.args = {"mesh", "s.json", "-o", "m.obj", "--resolution", "24", "-q"};
    REQUIRE(runChild(make).status == 0);
    std::vector<ProgressCase> cases = {
        {{"render", "s.json", "-o", "r.png", "--width", "64", "--height", "48"},
         {"--quiet"},
         "render: 64x48, "},
        {{"mesh", "s.json", "-o", "m2.obj", "--resolution", "32"}, {"-q"}, "mesh: "},
    };
#if BLOBTREE_HAVE_OPENVDB
    cases.push_back(
        {{"sample", "s.json", "-o", "f.vdb", "--resolution", "32"}, {"--quiet"}, "sample: "});
#endif
#if BLOBTREE_HAVE_OPENMESH
    // verify is quiet unless asked (its report is the JSON on standard output)
    cases.push_back(
        {{"verify", "s.json", "--mesh", "m.obj", "--rays", "256", "--progress"}, {"--quiet"}, ""});
#endif
    for (const ProgressCase& c : cases) {
        INFO(c.args[0]);
        SpawnOptions so;
        so.dir = dir.path();
        so.args = c.args;
        // A terminal: a bar per stage, redrawn with '\r', ended at 100%
        so.stderrTerminal = true;
        Result tty = runChild(so);
        INFO("terminal: " << tty.err);
        CHECK(tty.status == 0);
        CHECK(tty.err.find('\r') != std::string::npos);
        CHECK(tty.err.find("[#########################] 100%\n") != std::string::npos);
        CHECK(tty.err.find("done in") == std::string::npos);
        // A pipe: at most one line per stage, no '\r', and the summary
        so.stderrTerminal = false;
        Result log = runChild(so);
        INFO("pipe: " << log.err);
        CHECK(log.status == 0);
        CHECK(log.err.find('\r') == std::string::npos);
        std::set<std::string> stages;
        std::size_t summaries = 0;
        for (const std::string& line : linesOf(log.err)) {
            std::size_t colon = line.find(": done in ");
            if (colon != std::string::npos && line.size() > 2 &&
                line.compare(line.size() - 2, 2, " s") == 0) {
                CHECK(stages.insert(line.substr(0, colon)).second);  // once per stage
            } else {
                CHECK(*c.summary != '\0');
                CHECK(line.rfind(c.summary, 0) == 0);
                ++summaries;
            }
        }
        CHECK(!stages.empty());
        CHECK(summaries == (*c.summary ? 1u : 0u));
        CHECK(log.err.back() == '\n');
        // Quiet: nothing, on a terminal or not
        so.args.insert(so.args.end(), c.quiet.begin(), c.quiet.end());
        for (bool terminal : {true, false}) {
            so.stderrTerminal = terminal;
            Result quiet = runChild(so);
            CHECK(quiet.status == 0);
            CHECK(quiet.err.empty());
        }
    }
#if BLOBTREE_HAVE_OPENMESH
    // verify without --progress: nothing on a terminal either
    SpawnOptions so;
    so.dir = dir.path();
    so.args = {"verify", "s.json", "--mesh", "m.obj", "--rays", "64"};
    so.stderrTerminal = true;
    Result r = runChild(so);
    CHECK(r.status == 0);
    CHECK(r.err.empty());
#endif
}
