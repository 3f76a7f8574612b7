// The command line's adapter plugins (apps/adapter_plugin.h): the commands that need no adapter
// (mesh with the default method among them: the core writes mesh files) load neither OpenVDB
// nor OpenMesh; the others (verify, sample, mesh --method vdb) find their plugin beside the
// executable, in the install layout and through BLOBTREE_PLUGIN_DIR; a missing or broken
// plugin exits 2 with one line and writes nothing.

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "apps/cli_process.h"

using namespace blobtree::clitest;

namespace {

const char* kUnitSphere = R"({"root": {"type": "point", "center": [0, 0, 0], "radius": 2}})";

/// Whether the dynamic loader's log (LD_DEBUG=files) shows a library whose name holds @p name.
bool loaded(const std::string& log, const std::string& name) {
    return log.find("file=" + name) != std::string::npos ||
           log.find("/" + name) != std::string::npos;
}

/// Copies @p from to @p to (cp -p).
void copyFile(const std::string& from, const std::string& to) {
    REQUIRE(std::system(("cp -p '" + from + "' '" + to + "'").c_str()) == 0);
}

}  // namespace

TEST_CASE("plugins: info, eval, render, mesh and an error exit load neither OpenVDB nor OpenMesh",
          "[cli][plugins]") {
    TempDir dir;
    dir.write("s.json", kUnitSphere);
    dir.write("pts.csv", "0,0,0\n");
    const std::string debug = "LD_DEBUG=files";
    struct Case {
        const char* args;
        int status;
    };
    for (const Case& c : {Case{"info s.json", 0}, Case{"eval s.json --points pts.csv", 0},
                          Case{"info missing.json", 2},
                          Case{"render s.json -o i.png --width 4 --height 4 --quiet", 0},
                          Case{"mesh s.json -o m.ply --resolution 8 -q", 0}}) {
        Result r = runProgram(dir, debug, BLOBTREE_EXE, c.args);
        INFO(c.args << ": " << r.err);
        CHECK(r.status == c.status);
        if (!loaded(r.err, "libstdc++")) {
            WARN("the dynamic loader does not log with LD_DEBUG: not checked");
            continue;
        }
        CHECK_FALSE(loaded(r.err, "libopenvdb"));
        CHECK_FALSE(loaded(r.err, "libOpenMesh"));
        CHECK_FALSE(loaded(r.err, "libblobtree_cli_"));
    }
#if BLOBTREE_HAVE_OPENMESH
    // The same log shows the plugins of the commands that need them.
    Result verify = runProgram(dir, debug, BLOBTREE_EXE, "verify s.json --mesh m.ply --rays 16");
    CHECK(verify.status == 0);
    if (loaded(verify.err, "libstdc++")) {
        CHECK(loaded(verify.err, "libblobtree_cli_openmesh.so"));
        CHECK(loaded(verify.err, "libOpenMesh"));
        CHECK_FALSE(loaded(verify.err, "libopenvdb"));
    }
#endif
#if BLOBTREE_HAVE_OPENVDB
    Result sample =
        runProgram(dir, debug, BLOBTREE_EXE, "sample s.json -o f.vdb --resolution 8 -q");
    CHECK(sample.status == 0);
    if (loaded(sample.err, "libstdc++")) {
        CHECK(loaded(sample.err, "libblobtree_cli_vdb.so"));
        CHECK(loaded(sample.err, "libopenvdb"));
    }
#endif
}

#if BLOBTREE_HAVE_OPENMESH && BLOBTREE_HAVE_OPENVDB
TEST_CASE("plugins: a missing or broken plugin exits 2 with one line and writes nothing",
          "[cli][plugins]") {
    TempDir dir;
    dir.write("s.json", kUnitSphere);
    dir.write("m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    TempDir plugins;
    const std::string env = "BLOBTREE_PLUGIN_DIR='" + plugins.path() + "'";
    const std::string notFound = " could not be loaded: not found in " + plugins.path() +
                                 " (BLOBTREE_PLUGIN_DIR names the plugins' directory)\n";
    const std::string openMesh = "OpenMesh, and its plugin libblobtree_cli_openmesh.so";
    const std::string openVdb = "OpenVDB, and its plugin libblobtree_cli_vdb.so";
    struct Case {
        std::string args, message;
    };
    std::vector<Case> cases = {
        {"verify s.json --mesh m.obj",
         "blobtree: verify: reading mesh files needs " + openMesh + notFound},
        {"sample s.json -o f.vdb", "blobtree: sample needs " + openVdb + notFound},
    };
    auto check = [&](const Case& c) {
        Result r = runProgram(dir, env, BLOBTREE_EXE, c.args);
        INFO(c.args);
        CHECK(r.status == 2);
        CHECK(r.err == c.message);
        CHECK(r.out.empty());
        CHECK(dir.entries() == std::vector<std::string>{"m.obj", "s.json"});
    };
    for (const Case& c : cases) check(c);
    // The commands that need no plugin still run, mesh with the default method among them
    CHECK(runProgram(dir, env, BLOBTREE_EXE, "info s.json").status == 0);
    Result mc = runProgram(dir, env, BLOBTREE_EXE, "mesh s.json -o out.obj --resolution 8 -q");
    CHECK(mc.status == 0);
    CHECK(exists(dir.file("out.obj")));
    std::remove(dir.file("out.obj").c_str());

    // With only the OpenMesh plugin, the vdb method is refused and verify works
    copyFile(BLOBTREE_OPENMESH_PLUGIN, plugins.file("libblobtree_cli_openmesh.so"));
    check({"mesh s.json -o out.obj --method vdb",
           "blobtree: mesh --method vdb needs " + openVdb + notFound});
    CHECK(runProgram(dir, env, BLOBTREE_EXE, "verify s.json --mesh m.obj --rays 16").status == 0);

    // A file that is no shared library, and a library without the entry point
    plugins.write("libblobtree_cli_vdb.so", "not a library");
    Result junk = runProgram(dir, env, BLOBTREE_EXE, "sample s.json -o f.vdb");
    INFO(junk.err);
    CHECK(junk.status == 2);
    CHECK(oneLine(junk.err));
    CHECK(junk.err.rfind("blobtree: sample needs " + openVdb +
                             " could not be loaded: " + plugins.file("libblobtree_cli_vdb.so"),
                         0) == 0);
    copyFile(BLOBTREE_OPENMESH_PLUGIN, plugins.file("libblobtree_cli_vdb.so"));
    Result wrong = runProgram(dir, env, BLOBTREE_EXE, "sample s.json -o f.vdb");
    CHECK(wrong.status == 2);
    CHECK(wrong.err == "blobtree: sample needs " + openVdb +
                           " could not be loaded: " + plugins.file("libblobtree_cli_vdb.so") +
                           ": no symbol blobtree_cli_vdb_plugin\n");
    CHECK(dir.entries() == std::vector<std::string>{"m.obj", "s.json"});
}

TEST_CASE("plugins: found beside the executable, in the install layout and by the variable",
          "[cli][plugins]") {
    TempDir dir;
    dir.write("s.json", kUnitSphere);
    // The build tree: the plugins beside the executable
    Result built = run(dir, "mesh s.json -o built.ply --resolution 12 -q");
    REQUIRE(built.status == 0);
    REQUIRE(run(dir, "sample s.json -o built.vdb --resolution 12 -q").status == 0);

    // The install layout: bin/blobtree and lib/blobtree/libblobtree_cli_*.so
    TempDir prefix;
    REQUIRE(
        std::system(("mkdir -p '" + prefix.file("bin") + "' '" + prefix.file("lib/blobtree") + "'")
                        .c_str()) == 0);
    copyFile(BLOBTREE_EXE, prefix.file("bin/blobtree"));
    copyFile(BLOBTREE_OPENMESH_PLUGIN, prefix.file("lib/blobtree/libblobtree_cli_openmesh.so"));
    copyFile(BLOBTREE_VDB_PLUGIN, prefix.file("lib/blobtree/libblobtree_cli_vdb.so"));
    const std::string installed = prefix.file("bin/blobtree");
    Result r = runProgram(dir, "", installed, "mesh s.json -o installed.ply --resolution 12 -q");
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(readFile(dir.file("installed.ply")) == readFile(dir.file("built.ply")));
    r = runProgram(dir, "", installed, "sample s.json -o installed.vdb --resolution 12 -q");
    REQUIRE(r.status == 0);
    // .vdb files differ only in their random UUID (bytes 21 to 56)
    std::string a = readFile(dir.file("installed.vdb")), b = readFile(dir.file("built.vdb"));
    REQUIRE(a.size() == b.size());
    REQUIRE(a.size() > 57);
    CHECK(a.compare(0, 21, b, 0, 21) == 0);
    CHECK(a.compare(57, std::string::npos, b, 57, std::string::npos) == 0);
    r = runProgram(dir, "", installed, "verify s.json --mesh installed.ply --rays 64");
    CHECK(r.status == 0);

    // The variable wins over both: an empty directory makes the installed copy refuse
    TempDir empty;
    r = runProgram(dir, "BLOBTREE_PLUGIN_DIR='" + empty.path() + "'", installed,
                   "verify s.json --mesh installed.ply --rays 64");
    CHECK(r.status == 2);
    CHECK(oneLine(r.err));
    // and the plugins' directory makes a lone copy of the executable work
    TempDir alone;
    copyFile(BLOBTREE_EXE, alone.file("blobtree"));
    r = runProgram(dir, "", alone.file("blobtree"), "verify s.json --mesh installed.ply --rays 64");
    CHECK(r.status == 2);
    CHECK(oneLine(r.err));
    r = runProgram(dir, "BLOBTREE_PLUGIN_DIR='" + prefix.file("lib/blobtree") + "'",
                   alone.file("blobtree"), "verify s.json --mesh installed.ply --rays 64");
    CHECK(r.status == 0);
    // The mesh files need no plugin: the lone copy writes the same file
    r = runProgram(dir, "", alone.file("blobtree"), "mesh s.json -o lone.ply --resolution 12 -q");
    CHECK(r.status == 0);
    CHECK(readFile(dir.file("lone.ply")) == readFile(dir.file("built.ply")));
}
#endif
