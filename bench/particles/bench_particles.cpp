// Particle sets: the SPH surface of a fluid block meshed by `blobtree mesh` (the whole process,
// and the same steps in process, per phase) against OpenVDB's ParticlesToLevelSet +
// volumeToMesh, at about 10^5, 10^6 and 10^7 particles, in one run.
//
// Data, as splashsurf's example sets up a fluid: a lattice of spacing 2r (r = 0.025, the
// particle radius) with a uniform jitter in [-r/4, r/4) per axis (fixed seed, the portable
// draws of tests/support/random.h), filling the box [0, Lx] x [0, Ly] x [0, H] below the wave
// z < H (0.6 + 0.15 sin(2 pi x / Lx) cos(2 pi y / Ly)) (judged at the lattice point). Lx = Ly =
// n 2r and H = Lx / 2, so a set holds about 0.3 n^3 particles; n is chosen from the size asked
// for. Written as binary XYZ (little-endian float32 triples) into the working directory.
//
// Ours: the scene {"iso": 0.6, "root": {"type": "particles", "file": ..., "particle_radius": r,
// "smoothing_length": 2, "kernel": "cubic_spline", "weights": "sph"}} (support radius
// 2 x 2 x r = 4r), meshed by `blobtree mesh SCENE -o OUT.ply --voxel-size 1.5r --threads T`,
// spawned directly; wall clock, user + system time and peak RSS of the child from wait4. In
// process (this program spawned as a child, so that its peak RSS is its own, with TBB limited
// to T threads): readParticles, the particles() builder with SPH weights, compile,
// marchingCubes (the call `blobtree mesh` makes) and the PLY write, each timed (wall and
// user + system). Checks of our mesh: boundary and non-manifold edges and vertices
// (analyzeMesh) and |f(v) - iso| / |grad f(v)| over the vertices, in voxels (the first-order
// distance of a vertex to the surface).
//
// Anchor: OpenVDB's ParticlesToLevelSet on a narrow-band level set (voxel 1.5r, half width 3
// voxels), one sphere of radius 2r per particle (a lattice of spacing 2r with jitter r/4 per
// axis is covered by spheres of radius (sqrt(3) + 0.43) r at worst; 2r covers it but in the
// worst-jittered cells; its surface lies about 2r beyond the outer centres, the SPH surface
// about r), the smallest radius rasterized lowered to 1 voxel (OpenVDB's default 1.5 voxels
// would skip every particle), then volumeToMesh at isovalue 0 and the PLY write, in a child
// process with TBB limited to T threads. It meshes a union of spheres, a different surface:
// the speed anchor, not a reference for the error.
//
// Usage: bench_particles [--sizes 1e5,1e6,1e7] [--threads 1,2] [--radius R] [--dir DIR]
//                        [--blobtree PATH] [--no-vdb] [--markdown] [--keep]
//   --markdown: Markdown tables (default: aligned text). --keep: leave the data and meshes in
//   DIR (default /tmp/blobtree_bench_particles). Runs under 2 s are repeated (best of 3).

#include <blobtree/io/particle_files.h>
#include <blobtree/polygonize/indexed_mesh.h>
#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/polygonize/mesh_files.h>
#include <blobtree/tree/program.h>
#include <blobtree/tree/tree.h>
#include <fcntl.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/ParticlesToLevelSet.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "random.h"

extern char** environ;

using namespace blobtree;
namespace bt = blobtree::testing;

namespace {

const double kIso = 0.6;
const double kSmoothingLength = 2;  ///< in particle radii (splashsurf's -l 2.0)
const double kVoxelFactor = 1.5;    ///< voxel = 1.5 r (splashsurf's -c 1.5)
const double kVdbRadiusFactor = 2;  ///< OpenVDB's sphere radius = 2 r
const double kVdbHalfWidth = 3;     ///< OpenVDB's narrow band, voxels either side
const double kVdbRmin = 1;          ///< smallest sphere OpenVDB rasterizes, voxels
const std::uint64_t kSeed = 11;

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

double seconds(const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); }

/// User + system time of this process so far, seconds.
double coreSelf() {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return seconds(ru.ru_utime) + seconds(ru.ru_stime);
}

/// Peak resident set of this process so far, bytes.
double peakRssSelf() {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return 1024.0 * double(ru.ru_maxrss);
}

std::string num(double x) {
    std::ostringstream o;
    o.precision(17);
    o << x;
    return o.str();
}

std::string fmt(double x, const char* f = "%.3f") {
    if (!(x >= 0)) return "-";
    char buf[64];
    std::snprintf(buf, sizeof buf, f, x);
    return buf;
}

// ---------------------------------------------------------------------------------------------
// Data

struct Fluid {
    std::uint64_t asked = 0;  ///< the size asked for
    int n = 0, nz = 0;        ///< lattice cells along x and y, layers along z
    double lx = 0, ly = 0, h = 0;
    std::uint64_t count = 0;  ///< particles written
    std::string file;         ///< path of the XYZ file
    double seconds = 0;       ///< time to make and write it
};

/// Little-endian bytes of @p v, whatever the host's byte order.
void putFloatLe(float v, char* out) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, 4);
    for (int b = 0; b < 4; ++b) out[b] = char((bits >> (8 * b)) & 0xffu);
}

/// The jittered lattice below the wave (see the file comment), written to @p path.
Fluid makeFluid(std::uint64_t asked, double r, const std::string& path) {
    double t0 = now();
    Fluid f;
    f.asked = asked;
    f.file = path;
    const double s = 2 * r;
    f.n = std::max(2, int(std::lround(std::cbrt(double(asked) / 0.3))));
    f.lx = f.ly = f.n * s;
    f.h = f.lx / 2;
    f.nz = int(std::ceil(0.75 * f.h / s));
    const double twoPi = 6.283185307179586;
    bt::Rng rng(kSeed);
    std::vector<char> bytes;
    bytes.reserve(std::size_t(12 * 0.31 * double(f.n) * f.n * f.n) + 12);
    char rec[12];
    for (int k = 0; k < f.nz; ++k)
        for (int j = 0; j < f.n; ++j)
            for (int i = 0; i < f.n; ++i) {
                const double x = (i + 0.5) * s, y = (j + 0.5) * s, z = (k + 0.5) * s;
                const double top =
                    f.h * (0.6 + 0.15 * std::sin(twoPi * x / f.lx) * std::cos(twoPi * y / f.ly));
                if (!(z < top)) continue;
                Eigen::Vector3d p = Eigen::Vector3d(x, y, z) + bt::drawVec([&](int) {
                                        return bt::uniform(rng, -r / 4, r / 4);
                                    });
                for (int c = 0; c < 3; ++c) putFloatLe(float(p[c]), rec + 4 * c);
                bytes.insert(bytes.end(), rec, rec + 12);
                ++f.count;
            }
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), std::streamsize(bytes.size()));
    if (!out) throw std::runtime_error("cannot write " + path);
    f.seconds = now() - t0;
    return f;
}

std::string sizeLabel(std::uint64_t n) {
    int e = 0;
    std::uint64_t m = n;
    while (m >= 10 && m % 10 == 0) {
        m /= 10;
        ++e;
    }
    if (m == 1 && e > 0) return "10^" + std::to_string(e);
    return std::to_string(n);
}

// ---------------------------------------------------------------------------------------------
// Child processes

struct ChildRun {
    bool ok = false;
    double wall = -1, core = -1, peakRss = -1;  ///< from wait4: seconds, seconds, bytes
    std::string out, err;                       ///< its standard output and error
};

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

/// Spawns @p argv directly (no shell), standard output and error to files in @p dir; the wall
/// clock from the spawn to its exit, its user + system time and peak RSS from wait4.
ChildRun spawnMeasured(const std::vector<std::string>& argv, const std::string& dir) {
    ChildRun run;
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const std::string outPath = dir + "/child.out", errPath = dir + "/child.err";
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, outPath.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, errPath.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    double t0 = now();
    pid_t pid = 0;
    int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) {
        run.err = std::string("cannot spawn ") + args[0] + ": " + std::strerror(rc);
        return run;
    }
    int status = 0;
    rusage ru{};
    if (wait4(pid, &status, 0, &ru) != pid) {
        run.err = "wait4 failed";
        return run;
    }
    run.wall = now() - t0;
    run.core = seconds(ru.ru_utime) + seconds(ru.ru_stime);
    run.peakRss = 1024.0 * double(ru.ru_maxrss);
    run.out = slurp(outPath);
    run.err = slurp(errPath);
    run.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    return run;
}

/// Best of 3 for runs under 2 s (one run otherwise); the failed run if one fails.
ChildRun bestOf(const std::vector<std::string>& argv, const std::string& dir) {
    ChildRun best;
    for (int k = 0; k < 3; ++k) {
        ChildRun r = spawnMeasured(argv, dir);
        if (!r.ok) return r;
        if (!best.ok || r.wall < best.wall) best = r;
        if (r.wall > 2) break;
    }
    return best;
}

/// The last line of @p text that is not empty (a failed command's message).
std::string lastLine(const std::string& text) {
    std::istringstream in(text);
    std::string line, last;
    while (std::getline(in, line))
        if (!line.empty()) last = line;
    return last;
}

/// "key value" lines of a child's standard output.
std::map<std::string, double> parseValues(const std::string& out) {
    std::map<std::string, double> v;
    std::istringstream in(out);
    std::string key;
    double x;
    while (in >> key >> x) v[key] = x;
    return v;
}

double valueOr(const std::map<std::string, double>& v, const std::string& key, double d = -1) {
    auto it = v.find(key);
    return it == v.end() ? d : it->second;
}

/// Faces declared by a PLY file's header ("element face N"), -1 if there is none.
long long plyFaces(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::string line;
    for (int k = 0; k < 64 && std::getline(in, line); ++k) {
        if (line.rfind("element face ", 0) == 0) return std::atoll(line.c_str() + 13);
        if (line.rfind("end_header", 0) == 0) break;
    }
    return -1;
}

// ---------------------------------------------------------------------------------------------
// The in-process runs (this program as a child: --child ours|vdb FILE THREADS R OUT [--check])

/// Times phases, wall clock and user + system time, and prints them as "KEY_wall" and
/// "KEY_core" lines.
struct PhaseClock {
    double wall0 = now(), core0 = coreSelf();
    double wallStart = wall0, coreStart = core0;
    void lap(const char* name) {
        double w = now(), c = coreSelf();
        std::printf("%s_wall %.6f\n%s_core %.6f\n", name, w - wall0, name, c - core0);
        wall0 = w;
        core0 = c;
    }
    /// The totals since the start, and the peak RSS so far.
    void total() {
        std::printf("total_wall %.6f\ntotal_core %.6f\npeak_rss %.0f\n", now() - wallStart,
                    coreSelf() - coreStart, peakRssSelf());
    }
};

void printTopology(const IndexedMesh& mesh) {
    MeshTopology t = analyzeMesh(mesh);
    std::printf("boundary_edges %zu\nnonmanifold_edges %zu\nnonmanifold_vertices %zu\n",
                t.boundaryEdges, t.nonManifoldEdges, t.nonManifoldVertices);
}

int childOurs(const std::string& file, int threads, double r, const std::string& out, bool check) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    PhaseClock clock;
    ParticleArrays arrays = readParticles(file, ParticleFormat::Xyz);
    clock.lap("read");
    ParticleInput in;
    in.positions = std::make_shared<const std::vector<Vec3>>(std::move(arrays.positions));
    in.particleRadius = r;
    in.smoothingLength = kSmoothingLength;
    in.radius = 2 * kSmoothingLength * r;
    in.kernel = KernelSpec::cubicSpline();
    in.weights = ParticleWeights::Sph;
    in.file = file;
    const std::size_t count = in.positions->size();
    Tree tree = particles(std::move(in));
    clock.lap("build");
    FieldParams fp;
    fp.iso = kIso;
    Program program = compile(tree, fp);
    clock.lap("compile");
    MarchingCubesOptions mo;
    mo.grid.voxelSize = kVoxelFactor * r;
    mo.grid.threads = threads;
    MarchingCubesStats stats;
    IndexedMesh mesh = marchingCubes(program, mo, &stats);
    clock.lap("mesh");
    writeMeshFile(mesh, out);
    clock.lap("write");
    clock.total();
    std::printf("particles %zu\ntriangles %zu\nvertices %zu\nblocks %zu\n", count,
                mesh.triangles.size(), mesh.points.size(), stats.blocks);
    if (!check) return 0;
    printTopology(mesh);
    // |f - iso| / |grad f| at the vertices, in voxels
    tbb::enumerable_thread_specific<Evaluator> evals([&] { return Evaluator(program); });
    tbb::enumerable_thread_specific<std::pair<double, long double>> acc(std::make_pair(0.0, 0.0L));
    tbb::parallel_for(std::size_t(0), mesh.points.size(), [&](std::size_t i) {
        Vec3 g;
        Real f = evals.local().valueAndGradient(mesh.points[i], g);
        double e = std::fabs(f - kIso) / g.norm();
        std::pair<double, long double>& a = acc.local();
        a.first = std::isfinite(e) ? std::max(a.first, e) : HUGE_VAL;
        a.second += std::isfinite(e) ? e : 0;
    });
    double worst = 0;
    long double sum = 0;
    for (const auto& a : acc) {
        worst = std::max(worst, a.first);
        sum += a.second;
    }
    const double h = kVoxelFactor * r;
    std::printf("error_max %.6g\nerror_mean %.6g\n", worst / h,
                mesh.points.empty() ? 0.0 : double(sum / mesh.points.size()) / h);
    return 0;
}

/// The particles as OpenVDB's ParticlesToLevelSet reads them: world positions and one radius.
struct VdbParticles {
    using PosType = openvdb::Vec3R;
    const std::vector<Vec3>* positions;
    openvdb::Real radius;
    std::size_t size() const { return positions->size(); }
    void getPos(std::size_t n, openvdb::Vec3R& p) const {
        const Vec3& q = (*positions)[n];
        p = openvdb::Vec3R(q.x(), q.y(), q.z());
    }
    void getPosRad(std::size_t n, openvdb::Vec3R& p, openvdb::Real& rad) const {
        getPos(n, p);
        rad = radius;
    }
};

int childVdb(const std::string& file, int threads, double r, const std::string& out, bool check) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    openvdb::initialize();
    PhaseClock clock;
    ParticleArrays arrays = readParticles(file, ParticleFormat::Xyz);
    clock.lap("read");
    const double h = kVoxelFactor * r;
    openvdb::FloatGrid::Ptr grid = openvdb::createLevelSet<openvdb::FloatGrid>(h, kVdbHalfWidth);
    VdbParticles list{&arrays.positions, kVdbRadiusFactor * r};
    openvdb::tools::ParticlesToLevelSet<openvdb::FloatGrid> raster(*grid);
    raster.setRmin(kVdbRmin);
    raster.rasterizeSpheres(list);
    raster.finalize(true);
    clock.lap("rasterize");
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*grid, points, tris, quads, 0.0, 0.0);
    IndexedMesh mesh;
    mesh.points.reserve(points.size());
    for (const openvdb::Vec3s& q : points) mesh.points.emplace_back(q[0], q[1], q[2]);
    mesh.triangles.reserve(tris.size() + 2 * quads.size());
    for (const openvdb::Vec3I& t : tris) mesh.triangles.push_back({t[0], t[1], t[2]});
    for (const openvdb::Vec4I& q : quads) {
        mesh.triangles.push_back({q[0], q[1], q[2]});
        mesh.triangles.push_back({q[0], q[2], q[3]});
    }
    clock.lap("mesh");
    writeMeshFile(mesh, out);
    clock.lap("write");
    clock.total();
    std::printf(
        "particles %zu\ntriangles %zu\nvertices %zu\nactive_voxels %llu\n"
        "ignored_small %zu\nignored_large %zu\n",
        arrays.positions.size(), mesh.triangles.size(), mesh.points.size(),
        static_cast<unsigned long long>(grid->activeVoxelCount()), raster.getMinCount(),
        raster.getMaxCount());
    if (check) printTopology(mesh);
    return 0;
}

int child(int argc, char** argv) {
    // --child ours|vdb FILE THREADS R OUT [--check]
    if (argc < 7) {
        std::fprintf(stderr, "bench_particles --child: ours|vdb FILE THREADS R OUT [--check]\n");
        return 2;
    }
    const std::string kind = argv[2], file = argv[3], out = argv[6];
    const int threads = std::atoi(argv[4]);
    const double r = std::atof(argv[5]);
    const bool check = argc > 7 && std::strcmp(argv[7], "--check") == 0;
    try {
        return kind == "vdb" ? childVdb(file, threads, r, out, check)
                             : childOurs(file, threads, r, out, check);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 1;
    }
}

// ---------------------------------------------------------------------------------------------
// Tables

struct Table {
    std::vector<std::string> header;
    std::vector<std::vector<std::string>> rows;

    void print(bool markdown) const {
        if (markdown) {
            auto line = [](const std::vector<std::string>& cells) {
                std::string s = "|";
                for (const std::string& c : cells) s += " " + c + " |";
                std::printf("%s\n", s.c_str());
            };
            line(header);
            std::string sep = "|";
            for (std::size_t i = 0; i < header.size(); ++i) sep += "---|";
            std::printf("%s\n", sep.c_str());
            for (const auto& r : rows) line(r);
        } else {
            std::vector<std::size_t> width(header.size(), 0);
            auto widen = [&](const std::vector<std::string>& cells) {
                for (std::size_t i = 0; i < cells.size() && i < width.size(); ++i)
                    width[i] = std::max(width[i], cells[i].size());
            };
            widen(header);
            for (const auto& r : rows) widen(r);
            auto line = [&](const std::vector<std::string>& cells) {
                std::string s;
                for (std::size_t i = 0; i < cells.size(); ++i)
                    s += cells[i] + std::string(width[i] - cells[i].size() + 2, ' ');
                std::printf("%s\n", s.c_str());
            };
            line(header);
            std::size_t total = 0;
            for (std::size_t w : width) total += w + 2;
            std::printf("%s\n", std::string(total, '-').c_str());
            for (const auto& r : rows) line(r);
        }
        std::printf("\n");
    }
};

void heading(const char* title, bool markdown) {
    std::printf(markdown ? "**%s**\n\n" : "%s\n\n", title);
}

std::string gb(double bytes) { return bytes > 0 ? fmt(bytes / double(1ull << 30), "%.2f") : "-"; }

/// "wall (core)" for a phase of a child's output, "-" if it has none.
std::string phaseCell(const std::map<std::string, double>& v, const std::string& phase) {
    double w = valueOr(v, phase + "_wall"), c = valueOr(v, phase + "_core");
    if (w < 0) return "-";
    return fmt(w) + " (" + fmt(c) + ")";
}

std::string cpuModel() {
    std::ifstream in("/proc/cpuinfo");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("model name", 0) == 0) {
            std::size_t k = line.find(':');
            return k == std::string::npos ? line : line.substr(k + 2);
        }
    return "unknown CPU";
}

/// The first three fields of /proc/loadavg.
std::string loadAverage() {
    std::ifstream in("/proc/loadavg");
    std::string a, b, c;
    in >> a >> b >> c;
    return a + " " + b + " " + c;
}

double memTotal() {
    std::ifstream in("/proc/meminfo");
    std::string key;
    double kb = 0;
    while (in >> key >> kb) {
        if (key == "MemTotal:") return 1024 * kb;
        std::string unit;
        in >> unit;
    }
    return -1;
}

std::vector<std::string> splitList(const std::string& s) {
    std::vector<std::string> v;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ','))
        if (!item.empty()) v.push_back(item);
    return v;
}

/// One size and thread count: the whole processes and the in-process phases.
struct Result {
    const Fluid* fluid = nullptr;
    int threads = 0;
    ChildRun cli, ours, vdb;
    std::map<std::string, double> oursValues, vdbValues;
    long long cliTriangles = -1;
};

std::string failure(const ChildRun& r) {
    std::string m = lastLine(r.err);
    return m.empty() ? "exit status not 0" : m;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc > 1 && std::strcmp(argv[1], "--child") == 0) return child(argc, argv);

    std::vector<std::string> sizes = {"1e5", "1e6", "1e7"};
    std::vector<int> threadCounts = {1, 2};
    double r = 0.025;
    std::string dir = "/tmp/blobtree_bench_particles", cli = BLOBTREE_BENCH_CLI;
    bool runVdb = true, markdown = false, keep = false;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--sizes" && i + 1 < argc)
            sizes = splitList(argv[++i]);
        else if (a == "--threads" && i + 1 < argc) {
            threadCounts.clear();
            for (const std::string& t : splitList(argv[++i])) threadCounts.push_back(std::stoi(t));
        } else if (a == "--radius" && i + 1 < argc)
            r = std::atof(argv[++i]);
        else if (a == "--dir" && i + 1 < argc)
            dir = argv[++i];
        else if (a == "--blobtree" && i + 1 < argc)
            cli = argv[++i];
        else if (a == "--no-vdb")
            runVdb = false;
        else if (a == "--markdown")
            markdown = true;
        else if (a == "--keep")
            keep = true;
        else {
            std::fprintf(stderr,
                         "usage: bench_particles [--sizes 1e5,1e6,1e7] [--threads 1,2] "
                         "[--radius R] [--dir DIR] [--blobtree PATH] [--no-vdb] [--markdown] "
                         "[--keep]\n");
            return 2;
        }
    }
    std::vector<std::uint64_t> counts;
    for (const std::string& s : sizes) {
        double n = std::atof(s.c_str());
        if (!(n >= 8 && n <= 1e9) || threadCounts.empty() || !(r > 0)) {
            std::fprintf(stderr, "bench_particles: bad --sizes, --threads or --radius\n");
            return 2;
        }
        counts.push_back(std::uint64_t(std::llround(n)));
    }
    for (int t : threadCounts)
        if (t < 1) {
            std::fprintf(stderr, "bench_particles: --threads must be >= 1\n");
            return 2;
        }
    if (std::system(("mkdir -p '" + dir + "'").c_str()) != 0) return 2;
    char self[4096];
    ssize_t len = readlink("/proc/self/exe", self, sizeof self - 1);
    if (len <= 0) return 1;
    self[len] = 0;

    const double h = kVoxelFactor * r;
    const double start = now();
    const std::string loadStart = loadAverage();
    std::vector<Fluid> fluids;
    fluids.reserve(counts.size());
    std::vector<Result> results;
    std::vector<std::string> notes;
    for (std::uint64_t n : counts) {
        const std::string label = sizeLabel(n), stem = dir + "/fluid_" + std::to_string(n);
        std::fprintf(stderr, "[%.0f s] %s: making the data\n", now() - start, label.c_str());
        fluids.push_back(makeFluid(n, r, stem + ".xyz"));
        const Fluid& f = fluids.back();
        const std::string scene = stem + ".json";
        std::ofstream(scene) << "{\"iso\": " << kIso << ", \"root\": {\"type\": \"particles\", "
                             << "\"file\": \"fluid_" << n
                             << ".xyz\", \"particle_radius\": " << num(r)
                             << ", \"smoothing_length\": " << num(kSmoothingLength)
                             << ", \"kernel\": \"cubic_spline\", \"weights\": \"sph\"}}\n";
        for (std::size_t ti = 0; ti < threadCounts.size(); ++ti) {
            const int t = threadCounts[ti];
            const std::string ts = std::to_string(t);
            Result res;
            res.fluid = &f;
            res.threads = t;
            std::fprintf(stderr, "[%.0f s] %s, %d thread(s): blobtree mesh\n", now() - start,
                         label.c_str(), t);
            const std::string cliMesh = stem + "_cli.ply";
            res.cli = bestOf(
                {cli, "mesh", scene, "-o", cliMesh, "--voxel-size", num(h), "--threads", ts}, dir);
            if (res.cli.ok)
                res.cliTriangles = plyFaces(cliMesh);
            else
                notes.push_back(label + ", " + ts +
                                " thread(s): blobtree mesh failed: " + failure(res.cli));
            // This program as a child: the in-process run of @p kind, its values parsed
            auto runChild = [&](const char* kind, const char* what, ChildRun& run,
                                std::map<std::string, double>& values) {
                std::fprintf(stderr, "[%.0f s] %s, %d thread(s): %s\n", now() - start,
                             label.c_str(), t, what);
                std::vector<std::string> args = {
                    self, "--child", kind, f.file, ts, num(r), stem + "_" + kind + ".ply"};
                if (ti == 0) args.push_back("--check");
                run = bestOf(args, dir);
                values = parseValues(run.out);
                if (!run.ok)
                    notes.push_back(label + ", " + ts + " thread(s): " + what +
                                    " failed: " + failure(run));
            };
            runChild("ours", "in process", res.ours, res.oursValues);
            if (runVdb) runChild("vdb", "OpenVDB", res.vdb, res.vdbValues);
            results.push_back(res);
        }
        if (!keep)
            for (const char* ext : {".xyz", ".json", "_cli.ply", "_ours.ply", "_vdb.ply"})
                std::remove((stem + ext).c_str());
    }

    // Tables
    std::printf("%sParticle sets: our SPH surface against OpenVDB's ParticlesToLevelSet\n\n",
                markdown ? "### " : "");
    std::printf("machine: %s, %d cores, %s GB; compiler and flags: %s; blobtree binary: %s\n\n",
                cpuModel().c_str(), int(sysconf(_SC_NPROCESSORS_ONLN)), gb(memTotal()).c_str(),
                BLOBTREE_BENCH_FLAGS, cli.c_str());
    std::printf(
        "load average (1, 5, 15 min) at the start: %s, at the end: %s (other work on "
        "the machine stretches the wall clocks; the core times are this run's own)\n\n",
        loadStart.c_str(), loadAverage().c_str());
    std::printf(
        "r = %g, support radius %g (smoothing length %g r, cubic_spline, SPH weights), "
        "iso %g, voxel %g (%g r); OpenVDB: spheres of radius %g r, half width %g "
        "voxels, isovalue 0\n\n",
        r, 2 * kSmoothingLength * r, kSmoothingLength, kIso, h, kVoxelFactor, kVdbRadiusFactor,
        kVdbHalfWidth);

    Table data{{"size", "particles", "lattice (x y z)", "domain Lx x Ly x H", "XYZ file (MB)",
                "made in (s)"},
               {}};
    for (const Fluid& f : fluids)
        data.rows.push_back(
            {sizeLabel(f.asked), std::to_string(f.count),
             std::to_string(f.n) + " x " + std::to_string(f.n) + " x " + std::to_string(f.nz),
             fmt(f.lx, "%.2f") + " x " + fmt(f.ly, "%.2f") + " x " + fmt(f.h, "%.2f"),
             fmt(12e-6 * double(f.count), "%.1f"), fmt(f.seconds, "%.2f")});
    heading("Data (jittered lattice below the wave, binary XYZ)", markdown);
    data.print(markdown);

    Table whole{{"particles", "threads", "ours wall (s)", "ours core (s)", "µs core / particle",
                 "ours peak RSS (GB)", "ours triangles", "OpenVDB wall (s)", "OpenVDB core (s)",
                 "OpenVDB peak RSS (GB)", "OpenVDB triangles", "OpenVDB wall / ours"},
                {}};
    for (const Result& res : results) {
        const double n = double(res.fluid->count);
        const ChildRun& c = res.cli;
        const ChildRun& v = res.vdb;
        whole.rows.push_back({std::to_string(res.fluid->count), std::to_string(res.threads),
                              c.ok ? fmt(c.wall) : "failed", c.ok ? fmt(c.core) : "-",
                              c.ok ? fmt(1e6 * c.core / n, "%.2f") : "-",
                              c.ok ? gb(c.peakRss) : "-",
                              res.cliTriangles >= 0 ? std::to_string(res.cliTriangles) : "-",
                              v.ok ? fmt(v.wall) : (runVdb ? "failed" : "-"),
                              v.ok ? fmt(v.core) : "-", v.ok ? gb(v.peakRss) : "-",
                              v.ok ? fmt(valueOr(res.vdbValues, "triangles"), "%.0f") : "-",
                              c.ok && v.ok ? fmt(v.wall / c.wall, "%.2fx") : "-"});
    }
    heading(
        "Whole processes (`blobtree mesh`; OpenVDB: read, rasterize, volumeToMesh, write "
        "PLY), wall clock, user + system time and peak RSS from wait4",
        markdown);
    whole.print(markdown);

    Table phases{{"particles", "threads", "engine", "read", "build (SPH weights)", "compile",
                  "rasterize", "mesh", "write PLY", "total", "µs core / particle", "peak RSS (GB)"},
                 {}};
    for (const Result& res : results) {
        const double n = double(res.fluid->count);
        auto row = [&](const char* engine, const ChildRun& run,
                       const std::map<std::string, double>& v) {
            if (!run.ok && run.out.empty()) return;
            double core = valueOr(v, "total_core");
            phases.rows.push_back(
                {std::to_string(res.fluid->count), std::to_string(res.threads), engine,
                 phaseCell(v, "read"), phaseCell(v, "build"), phaseCell(v, "compile"),
                 phaseCell(v, "rasterize"), phaseCell(v, "mesh"), phaseCell(v, "write"),
                 phaseCell(v, "total"), core >= 0 ? fmt(1e6 * core / n, "%.2f") : "-",
                 gb(valueOr(v, "peak_rss"))});
        };
        row("ours", res.ours, res.oursValues);
        if (runVdb) row("OpenVDB", res.vdb, res.vdbValues);
    }
    heading("In process, per phase: wall s (user + system s); peak RSS at the end of the write",
            markdown);
    phases.print(markdown);

    Table checks{{"particles", "engine", "triangles", "boundary edges",
                  "non-manifold edges / vertices", "vertex error max (voxels)",
                  "vertex error mean (voxels)", "same triangle count as `blobtree mesh`"},
                 {}};
    for (const Result& res : results) {
        auto has = [](const std::map<std::string, double>& v) {
            return v.count("boundary_edges") > 0;
        };
        const std::map<std::string, double>& o = res.oursValues;
        if (has(o)) {
            double tri = valueOr(o, "triangles");
            checks.rows.push_back(
                {std::to_string(res.fluid->count), "ours", fmt(tri, "%.0f"),
                 fmt(valueOr(o, "boundary_edges"), "%.0f"),
                 fmt(valueOr(o, "nonmanifold_edges"), "%.0f") + " / " +
                     fmt(valueOr(o, "nonmanifold_vertices"), "%.0f"),
                 fmt(valueOr(o, "error_max"), "%.2e"), fmt(valueOr(o, "error_mean"), "%.2e"),
                 res.cliTriangles < 0 ? "-" : (double(res.cliTriangles) == tri ? "yes" : "no")});
        }
        const std::map<std::string, double>& v = res.vdbValues;
        if (has(v))
            checks.rows.push_back(
                {std::to_string(res.fluid->count), "OpenVDB", fmt(valueOr(v, "triangles"), "%.0f"),
                 fmt(valueOr(v, "boundary_edges"), "%.0f"),
                 fmt(valueOr(v, "nonmanifold_edges"), "%.0f") + " / " +
                     fmt(valueOr(v, "nonmanifold_vertices"), "%.0f"),
                 "(another surface)",
                 "spheres skipped: " + fmt(valueOr(v, "ignored_small"), "%.0f") + " too small, " +
                     fmt(valueOr(v, "ignored_large"), "%.0f") + " too large",
                 ""});
    }
    heading(
        "Mesh checks (first thread count; meshes do not depend on it); vertex error: "
        "|f(v) - iso| / |grad f(v)| in voxels",
        markdown);
    checks.print(markdown);

    // Targets, at the largest size run
    Table targets{{"target", "measured", "met"}, {}};
    std::uint64_t largest = 0;
    for (const Result& res : results) largest = std::max(largest, res.fluid->count);
    const double ram = memTotal();
    for (const Result& res : results) {
        if (res.fluid->count != largest) continue;
        const std::string at =
            sizeLabel(res.fluid->asked) + ", " + std::to_string(res.threads) + " thread(s)";
        const ChildRun& c = res.cli;
        const ChildRun& v = res.vdb;
        if (c.ok) {
            double us = 1e6 * c.core / double(largest);
            targets.rows.push_back(
                {"µs of core time per particle, `blobtree mesh` end to end "
                 "<= 2.0 at 10^7 (splashsurf: 2.6, 14 cores of an M4 Pro); " +
                     at,
                 fmt(us, "%.2f"), us <= 2.0 ? "yes" : "no"});
            targets.rows.push_back(
                {"peak RSS within 24 GB (this machine: " + gb(ram) + " GB); " + at,
                 gb(c.peakRss) + " GB", c.peakRss <= 24.0 * (1ull << 30) ? "yes" : "no"});
        }
        const double inCore = valueOr(res.oursValues, "total_core");
        if (res.ours.ok && inCore >= 0) {
            double us = 1e6 * inCore / double(largest);
            targets.rows.push_back(
                {"the same in process (read, build, compile, mesh, write); " + at, fmt(us, "%.2f"),
                 us <= 2.0 ? "yes" : "no"});
        }
        if (c.ok && v.ok)
            targets.rows.push_back({"whole process faster than OpenVDB's; " + at,
                                    fmt(c.wall) + " s against " + fmt(v.wall) + " s",
                                    c.wall < v.wall ? "yes" : "no"});
    }
    heading("Targets (largest size run)", markdown);
    targets.print(markdown);

    for (const std::string& n : notes) std::printf("%s%s\n", markdown ? "- " : "", n.c_str());
    if (!notes.empty()) std::printf("\n");
    std::printf("Total run %.0f s.\n", now() - start);
    return 0;
}
