// Output of the `blobtree` command line under faults, the built executable run as a child
// process: SIGKILL while mesh, sample and render compute and while they write; writes that
// fail part-way (the file size limit, a directory the process may not write, a full file
// system); standard input and output as the lists and the CSV where the contract allows them.
//
// The invariants: no file appears under the final name unless it is whole (byte-identical to
// the output of a run that was not disturbed); an old file there stays byte-identical; a
// refused write is one line on standard error naming the path and the reason, exit status 2,
// and leaves no temporary file behind. A killed process cannot remove its temporary file: the
// tests check that only files of the documented pattern NAME.XXXXXX.tmp are left.

#include <sched.h>
#include <sys/mount.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <csignal>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli_process.h"

using namespace blobtree::clitest;

namespace {

/// 60 point blobs on a helix: a scene whose mesh and grid are large enough (tens of MB at the
/// resolutions below) that the commands are still computing or writing when they are killed.
std::string helixScene() {
    std::ostringstream s;
    s << R"({"root": {"type": "sum", "children": [)";
    for (int i = 0; i < 60; ++i) {
        double t = i / 60.0 * 4 * M_PI;
        s << (i ? ", " : "") << R"({"type": "point", "center": [)" << 2 * std::cos(t) << ", "
          << 2 * std::sin(t) << ", " << 3 * (i / 60.0 - 0.5) << R"(], "radius": 0.9})";
    }
    s << "]}}";
    return s.str();
}

const char* kSphere = R"({"root": {"type": "point", "center": [0, 0, 0], "radius": 1.5}})";
const std::string kOld = "an old file that must survive\n";

/// Whether @p entry is a temporary file of an AtomicFile for @p target:
/// "TARGET.XXXXXX.tmp" (six characters from mkstemp), or that followed by the extension.
bool isTemporaryOf(const std::string& entry, const std::string& target) {
    std::string prefix = target + ".";
    if (entry.size() < prefix.size() + 10 || entry.compare(0, prefix.size(), prefix) != 0)
        return false;
    std::string rest = entry.substr(prefix.size() + 6);
    std::string ext = target.substr(std::min(target.size(), target.rfind('.')));
    return rest == ".tmp" || rest == ".tmp" + ext;
}

std::vector<std::string> split(const std::string& s) {
    std::istringstream in(s);
    std::vector<std::string> words;
    for (std::string w; in >> w;) words.push_back(w);
    return words;
}

double secondsSince(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// @p got equals the undisturbed output @p whole. A .vdb file holds a random UUID (36
/// characters after the 21-byte header start): that is compared by length only.
bool sameOutput(const std::string& got, const std::string& whole, bool vdb) {
    if (!vdb) return got == whole;
    return got.size() == whole.size() && got.size() > 57 && got.compare(0, 21, whole, 0, 21) == 0 &&
           got.compare(57, std::string::npos, whole, 57, std::string::npos) == 0;
}

/// A subcommand writing `out.EXT` in the test directory, and the stage line it prints on a
/// log just before it starts writing the file.
struct KillCase {
    std::string args;
    std::string output;
    std::string lastStage;
    std::size_t minBytes;  ///< the whole output is larger
};

/// Whether a temporary file of @p target is in @p dir (the writer has started).
bool writing(const TempDir& dir, const std::string& target) {
    for (const std::string& e : dir.entries()) {
        if (isTemporaryOf(e, target)) return true;
    }
    return false;
}

/// Kills @p c at several moments and checks what is left. Returns after the checks.
void checkKills(const KillCase& kc, const std::string& scene) {
    TempDir dir;
    dir.write("scene.json", scene);
    const bool vdb =
        kc.output.size() > 4 && kc.output.compare(kc.output.size() - 4, 4, ".vdb") == 0;
    SpawnOptions so;
    so.dir = dir.path();
    so.args = split(kc.args);

    // The undisturbed run: its output and its time
    auto start = std::chrono::steady_clock::now();
    Result whole = runChild(so);
    double seconds = secondsSince(start);
    INFO(kc.args << "\n" << whole.err);
    REQUIRE(whole.status == 0);
    REQUIRE(whole.err.find(kc.lastStage) != std::string::npos);
    const std::string reference = readFile(dir.file(kc.output));
    REQUIRE(reference.size() > kc.minBytes);
    std::remove(dir.file(kc.output).c_str());

    // Kills spread over the run time, then kills as soon as the writer's temporary file appears
    // after the last stage was reported (the command is then writing the file)
    struct Attempt {
        double delay;  ///< seconds; < 0: after the last stage line
        bool old;      ///< an old file is at the final name
    };
    std::vector<Attempt> attempts;
    for (int i = 1; i <= 6; ++i) attempts.push_back({seconds * i / 7, i % 2 == 1});
    for (int i = 0; i < 4; ++i) attempts.push_back({-1, i % 2 == 0});
    int inWrite = 0, killed = 0;
    for (const Attempt& a : attempts) {
        INFO("kill " << (a.delay < 0 ? "after \"" + kc.lastStage + "\""
                                     : "at " + std::to_string(a.delay) + " s")
                     << (a.old ? ", over an old file" : ""));
        if (a.old) dir.write(kc.output, kOld);
        Child c = spawn(so);
        auto t0 = std::chrono::steady_clock::now();
        bool sent = false;
        Result r = finish(c, 120, [&](const Child& child, const Result& sofar) {
            if (sent) return;
            bool now = a.delay < 0 ? sofar.err.find(kc.lastStage) != std::string::npos &&
                                         writing(dir, kc.output)
                                   : secondsSince(t0) >= a.delay;
            if (now) {
                ::kill(child.pid, SIGKILL);
                sent = true;
            }
        });
        // Killed, or finished before the kill arrived (then the output is whole)
        CHECK((r.signal == SIGKILL || r.status == 0));
        if (r.signal == SIGKILL) ++killed;
        bool finalExists = exists(dir.file(kc.output));
        if (finalExists) {
            std::string got = readFile(dir.file(kc.output));
            bool untouched = a.old && got == kOld;
            CHECK((untouched || sameOutput(got, reference, vdb)));
        } else {
            CHECK(r.status != 0);
            CHECK_FALSE(a.old);  // the old file must never disappear
        }
        // Left behind: the final file and temporaries of the documented pattern only
        bool temporary = false;
        for (const std::string& e : dir.entries()) {
            if (e == "scene.json" || e == kc.output) continue;
            INFO(e);
            CHECK(isTemporaryOf(e, kc.output));
            temporary = true;
            std::remove(dir.file(e).c_str());
        }
        if (a.delay < 0 && temporary && r.signal == SIGKILL) ++inWrite;
        std::remove(dir.file(kc.output).c_str());
    }
    CHECK(killed >= 3);
    // Some kills landed while the file was being written (a temporary was left)
    CHECK(inWrite >= 1);
}

/// What a refused write must leave: exit 2, one line naming @p path and @p reason, no file at
/// @p path (or @p old there, intact), nothing else new in @p dir besides @p keep.
void checkRefused(const Result& r, const std::string& path, const std::string& reason,
                  const std::vector<std::string>& before, const std::vector<std::string>& after,
                  const std::string& finalFile, const std::string* old) {
    INFO("stderr: " << r.err);
    CHECK(r.status == 2);
    CHECK(oneLine(r.err));
    CHECK(r.err.rfind("blobtree: ", 0) == 0);
    CHECK(r.err.find(path) != std::string::npos);
    CHECK(r.err.find(reason) != std::string::npos);
    CHECK(after == before);
    if (old) {
        CHECK(readFile(finalFile) == *old);
    } else {
        CHECK_FALSE(exists(finalFile));
    }
}

/// Each writing subcommand with the output name it takes (OUT is replaced by the name).
struct WriteCase {
    const char* args;
    const char* output;
    bool needsVdb;
};

const WriteCase kWriteCases[] = {
    {"mesh scene.json -o OUT --resolution 48 -q", "out.obj", false},
    {"mesh scene.json -o OUT --resolution 48 -q", "out.ply", false},
    {"mesh scene.json -o OUT --resolution 48 -q", "out.stl", false},
    {"mesh scene.json -o OUT --resolution 48 -q", "out.off", false},
    {"sample scene.json -o OUT --resolution 96 -q", "out.vdb", true},
    {"render scene.json -o OUT --width 400 --height 400 -q", "out.png", false},
    {"eval scene.json --points pts.csv -o OUT", "out.csv", false},
    {"trace scene.json --rays rays.csv -o OUT", "out.csv", false},
};

std::vector<std::string> argsFor(const WriteCase& w, const std::string& output) {
    std::vector<std::string> args = split(w.args);
    for (std::string& a : args) {
        if (a == "OUT") a = output;
    }
    return args;
}

/// The helix scene, and points and rays enough for more than 100 kB of CSV.
void writeInputs(const TempDir& dir) {
    dir.write("scene.json", helixScene());
    std::string pts, rays;
    for (int i = 0; i < 3000; ++i) {
        double u = i / 3000.0;
        pts += std::to_string(4 * u - 2) + "," + std::to_string(std::sin(7 * u)) + ",0.25\n";
        rays += "-5," + std::to_string(2 * u - 1) + ",0.1,1,0,0\n";
    }
    dir.write("pts.csv", pts);
    dir.write("rays.csv", rays);
}

bool runnable(const WriteCase& w) { return !w.needsVdb || BLOBTREE_HAVE_OPENVDB; }

}  // namespace

TEST_CASE("faults: SIGKILL during mesh leaves the old file or none, never a partial one",
          "[faults][kill]") {
    checkKills({"mesh scene.json -o out.obj --resolution 160 --threads 1", "out.obj",
                "triangles: done in", 5000000},
               helixScene());
}

#if BLOBTREE_HAVE_OPENVDB
TEST_CASE("faults: SIGKILL during sample leaves the old file or none, never a partial one",
          "[faults][kill]") {
    checkKills({"sample scene.json -o out.vdb --resolution 224 --threads 1", "out.vdb",
                "sample: done in", 5000000},
               helixScene());
}
#endif

TEST_CASE("faults: SIGKILL during render leaves the old file or none, never a partial one",
          "[faults][kill]") {
    checkKills({"render scene.json -o out.png --width 1000 --height 1000 --threads 2", "out.png",
                "render: done in", 20000},
               kSphere);
}

TEST_CASE("faults: a write beyond the file size limit exits 2 and leaves nothing partial",
          "[faults][limit]") {
    for (const WriteCase& w : kWriteCases) {
        if (!runnable(w)) continue;
        DYNAMIC_SECTION(w.args << " " << w.output) {
            TempDir dir;
            writeInputs(dir);
            SpawnOptions so;
            so.dir = dir.path();
            so.args = argsFor(w, w.output);
            // Without a limit: the file is larger than the limit below. It stays as the old file.
            Result whole = runChild(so);
            INFO(whole.err);
            REQUIRE(whole.status == 0);
            std::string old = readFile(dir.file(w.output));
            const long long limit = 8192;
            REQUIRE(old.size() > std::size_t(2 * limit));
            std::vector<std::string> before = dir.entries();
            so.fileSizeLimit = limit;
            Result r = runChild(so);
            checkRefused(r, "cannot write " + std::string(w.output), "File too large", before,
                         dir.entries(), dir.file(w.output), &old);
            // And with no file there before
            std::remove(dir.file(w.output).c_str());
            before = dir.entries();
            r = runChild(so);
            checkRefused(r, "cannot write " + std::string(w.output), "File too large", before,
                         dir.entries(), dir.file(w.output), nullptr);
        }
    }
}

TEST_CASE("faults: a directory the process may not write: exit 2, one line, nothing written",
          "[faults][readonly]") {
    // Root ignores permission bits: the child then runs as the unprivileged "nobody"
    const bool root = ::geteuid() == 0;
    for (const WriteCase& w : kWriteCases) {
        if (!runnable(w)) continue;
        DYNAMIC_SECTION(w.args << " " << w.output) {
            TempDir dir;
            REQUIRE(::chmod(dir.path().c_str(), 0755) == 0);
            writeInputs(dir);
            REQUIRE(::mkdir(dir.file("ro").c_str(), 0755) == 0);
            const std::string target = "ro/" + std::string(w.output);
            SpawnOptions so;
            so.dir = dir.path();
            so.args = argsFor(w, target);
            if (root) so.uid = 65534;
            for (bool withOld : {true, false}) {
                if (withOld) {
                    dir.write(target, kOld);
                } else {
                    std::remove(dir.file(target).c_str());
                }
                REQUIRE(::chmod(dir.file("ro").c_str(), root ? 0755 : 0555) == 0);
                std::vector<std::string> before = dir.entries();
                Result r = runChild(so);
                REQUIRE(::chmod(dir.file("ro").c_str(), 0755) == 0);
                INFO((withOld ? "over an old file" : "no old file"));
                checkRefused(r, "cannot write " + target, "Permission denied", before,
                             dir.entries(), dir.file(target), withOld ? &kOld : nullptr);
                std::vector<std::string> inRo;
                if (DIR* d = ::opendir(dir.file("ro").c_str())) {
                    while (dirent* e = ::readdir(d)) {
                        std::string n = e->d_name;
                        if (n != "." && n != "..") inRo.push_back(n);
                    }
                    ::closedir(d);
                }
                CHECK(inRo ==
                      (withOld ? std::vector<std::string>{w.output} : std::vector<std::string>{}));
            }
        }
    }
}

namespace {

/// Runs @p script with /bin/sh in a new mount namespace in which a 16 KiB tmpfs is mounted on
/// DIR/full (the child's working directory is DIR). Returns false, with nothing run, where
/// the namespace or the mount cannot be made (no privileges, no user namespaces).
bool runOnFullFileSystem(const TempDir& dir, const std::string& script, Result& r) {
    REQUIRE(::mkdir(dir.file("full").c_str(), 0755) == 0);
    const std::string mountPoint = dir.file("full");
    const uid_t uid = ::geteuid();
    const gid_t gid = ::getegid();
    SpawnOptions so;
    so.dir = dir.path();
    so.exe = "/bin/sh";
    so.args = {"-c", script};
    so.inChild = [&] {
        int flags = CLONE_NEWNS | (uid == 0 ? 0 : CLONE_NEWUSER);
        if (::unshare(flags) != 0) return false;
        if (uid != 0) {
            auto put = [](const char* file, const std::string& text) {
                int fd = ::open(file, O_WRONLY);
                bool ok = fd >= 0 && ::write(fd, text.data(), text.size()) == ssize_t(text.size());
                if (fd >= 0) ::close(fd);
                return ok;
            };
            put("/proc/self/setgroups", "deny");
            if (!put("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1\n") ||
                !put("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1\n"))
                return false;
        }
        return ::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) == 0 &&
               ::mount("blobtree-full", mountPoint.c_str(), "tmpfs", 0, "size=16k") == 0;
    };
    r = runChild(so);
    return r.status != 126;
}

}  // namespace

TEST_CASE("faults: a full file system: exit 2, one line, the old file intact", "[faults][full]") {
    for (const WriteCase& w : kWriteCases) {
        if (!runnable(w)) continue;
        DYNAMIC_SECTION(w.args << " " << w.output) {
            TempDir dir;
            writeInputs(dir);
            std::string args;
            for (const std::string& a : argsFor(w, "full/" + std::string(w.output)))
                args += " '" + a + "'";
            // In the namespace: an old file, the command, then what the directory holds
            std::string script = "printf %s '" + kOld.substr(0, kOld.size() - 1) + "' > full/" +
                                 w.output + " && '" BLOBTREE_EXE "'" + args +
                                 "; s=$?; echo \"status $s\"; ls -A full; cat full/" + w.output +
                                 "; exit 0";
            Result r;
            if (!runOnFullFileSystem(dir, script, r)) {
                WARN("no mount namespace here ("
                     << r.err << "): a full disk is covered by the file size limit and /dev/full");
                return;
            }
            INFO("stdout: " << r.out << "\nstderr: " << r.err);
            CHECK(r.out ==
                  "status 2\n" + std::string(w.output) + "\n" + kOld.substr(0, kOld.size() - 1));
            CHECK(oneLine(r.err));
            CHECK(r.err.find("cannot write full/" + std::string(w.output) +
                             ": No space left on device") != std::string::npos);
        }
    }
}

TEST_CASE("faults: lists from a pipe and CSV into a pipe, a closed pipe and a full device",
          "[faults][streams]") {
    TempDir dir;
    writeInputs(dir);
    struct Case {
        std::vector<std::string> fromFile, fromPipe;
        const char* list;
    };
    const Case cases[] = {
        {{"eval", "scene.json", "--points", "pts.csv"},
         {"eval", "scene.json", "--points", "-"},
         "pts.csv"},
        {{"trace", "scene.json", "--rays", "rays.csv"},
         {"trace", "scene.json", "--rays", "-"},
         "rays.csv"},
    };
    for (const Case& c : cases) {
        INFO(c.fromPipe[0]);
        SpawnOptions so;
        so.dir = dir.path();
        so.args = c.fromFile;
        Result file = runChild(so);
        REQUIRE(file.status == 0);
        REQUIRE(file.err.empty());
        REQUIRE(file.out.size() > 100000);  // more than a pipe's buffer
        // The list on a pipe, the CSV into a pipe
        so.args = c.fromPipe;
        so.input = readFile(dir.file(c.list));
        Result piped = runChild(so);
        CHECK(piped.status == 0);
        CHECK(piped.err.empty());
        CHECK(piped.out == file.out);
        // The scene on a pipe instead
        so.args = c.fromFile;
        so.args[1] = "-";
        so.input = readFile(dir.file("scene.json"));
        Result scenePiped = runChild(so);
        CHECK(scenePiped.status == 0);
        CHECK(scenePiped.out == file.out);
        // Into a closed pipe: killed by SIGPIPE (the convention of a pipeline such as
        // `blobtree eval ... | head`), or with SIGPIPE ignored one line naming the error, exit 2
        so.args = c.fromFile;
        so.input.clear();
        so.stdoutTo = SpawnOptions::Stdout::ClosedPipe;
        Result closed = runChild(so, 60);
        CHECK(closed.signal == SIGPIPE);
        CHECK(closed.err.empty());
        so.ignoreSigpipe = true;
        closed = runChild(so, 60);
        CHECK(closed.status == 2);
        CHECK(closed.err == "blobtree: cannot write <stdout>: Broken pipe\n");
        so.ignoreSigpipe = false;
        // Into a full device
        so.stdoutTo = SpawnOptions::Stdout::DevFull;
        Result full = runChild(so, 60);
        CHECK(full.status == 2);
        CHECK(full.err == "blobtree: cannot write <stdout>: No space left on device\n");
        CHECK(dir.entries() == std::vector<std::string>{"pts.csv", "rays.csv", "scene.json"});
    }
}

TEST_CASE("faults: the JSON of info and verify into a full device or a closed pipe",
          "[faults][streams]") {
    TempDir dir;
    dir.write("scene.json", kSphere);
    SpawnOptions so;
    so.dir = dir.path();
    std::vector<std::vector<std::string>> commands = {{"info", "scene.json"}};
#if BLOBTREE_HAVE_OPENMESH
    so.args = {"mesh", "scene.json", "-o", "m.obj", "--resolution", "16", "-q"};
    REQUIRE(runChild(so).status == 0);
    commands.push_back({"verify", "scene.json", "--mesh", "m.obj", "--rays", "64"});
#endif
    for (const std::vector<std::string>& args : commands) {
        INFO(args[0]);
        so.args = args;
        so.stdoutTo = SpawnOptions::Stdout::Pipe;
        Result ok = runChild(so);
        CHECK(ok.status == 0);
        CHECK(ok.out.rfind("{", 0) == 0);
        so.stdoutTo = SpawnOptions::Stdout::DevFull;
        Result full = runChild(so);
        CHECK(full.status == 2);
        CHECK(full.err == "blobtree: cannot write <stdout>: No space left on device\n");
        so.stdoutTo = SpawnOptions::Stdout::ClosedPipe;
        so.ignoreSigpipe = true;
        Result closed = runChild(so);
        CHECK(closed.status == 2);
        CHECK(closed.err == "blobtree: cannot write <stdout>: Broken pipe\n");
        so.ignoreSigpipe = false;
    }
}

TEST_CASE("faults: the scene from standard input for the writing subcommands",
          "[faults][streams]") {
    TempDir dir;
    dir.write("scene.json", kSphere);
    std::vector<std::vector<std::string>> commands = {
        {"mesh", "SCENE", "-o", "out.obj", "--resolution", "24", "-q"},
        {"render", "SCENE", "-o", "out.png", "--width", "40", "--height", "30", "-q"},
    };
#if BLOBTREE_HAVE_OPENVDB
    commands.push_back({"sample", "SCENE", "-o", "out.vdb", "--resolution", "24", "-q"});
#endif
    for (std::vector<std::string> args : commands) {
        INFO(args[0]);
        SpawnOptions so;
        so.dir = dir.path();
        args[1] = "scene.json";
        so.args = args;
        REQUIRE(runChild(so).status == 0);
        std::string fromFile = readFile(dir.file(args[3]));
        std::remove(dir.file(args[3]).c_str());
        args[1] = "-";
        so.args = args;
        so.input = kSphere;
        Result r = runChild(so);
        CHECK(r.status == 0);
        CHECK(r.err.empty());
        CHECK(sameOutput(readFile(dir.file(args[3])), fromFile, args[0] == "sample"));
        // A bad scene on standard input is named <stdin>
        so.input = "{\"root\": 3}";
        std::remove(dir.file(args[3]).c_str());
        r = runChild(so);
        CHECK(r.status == 2);
        CHECK(oneLine(r.err));
        CHECK(r.err.find("<stdin>") != std::string::npos);
        CHECK_FALSE(exists(dir.file(args[3])));
    }
}

TEST_CASE("faults: -o - is refused by the subcommands that write only files", "[faults][streams]") {
    // The contract gives render, mesh and sample an output FILE; "-" elsewhere names a standard
    // stream, so it is refused rather than taken as a file named "-"
    TempDir dir;
    dir.write("scene.json", kSphere);
    std::vector<std::vector<std::string>> commands = {
        {"render", "scene.json", "-o", "-", "--width", "8", "--height", "8"},
        {"mesh", "scene.json", "-o", "-", "--resolution", "8"},
    };
#if BLOBTREE_HAVE_OPENVDB
    commands.push_back({"sample", "scene.json", "-o", "-", "--resolution", "8"});
#endif
    for (const std::vector<std::string>& args : commands) {
        INFO(args[0]);
        SpawnOptions so;
        so.dir = dir.path();
        so.args = args;
        Result r = runChild(so);
        CHECK(r.status == 2);
        CHECK(r.out.empty());
        CHECK(r.err == "blobtree: " + args[0] + " -o -: the " +
                           (args[0] == "render" ? "PNG image is written to a file"
                            : args[0] == "mesh" ? "mesh is written to a file"
                                                : "grid is written to a .vdb file") +
                           ", not to standard output\n");
        CHECK(dir.entries() == std::vector<std::string>{"scene.json"});
    }
}
