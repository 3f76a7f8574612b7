// The command line as users run it, against POV-Ray 3.7 and Blender 3.4, in one run: whole
// processes with default options, beside the time each command reports inside.
//
// Scenes: 1000 balls with centres uniform in [-1, 1]^3 (fixed seed), strength 1, iso 0.6, at two
// densities, R = 0.2 (a point lies in about 4 supports) and R = 0.3 (about 14):
//   - render: kernel `poly` exponent 2 (POV-Ray's blob field s (1 - d^2/R^2)^2), camera at
//     (0, 0, 7.5) looking at the origin (POV-Ray's `right x*4/3 up y direction z*1.7`), one point
//     light with shadows, 640x480, default material and normals (central differences), no
//     antialiasing;
//   - mesh: kernel `poly` exponent 3 (Blender's metaball field stiffness (1 - d^2/R^2)^3),
//     voxel 0.02 (Blender's resolution), to binary PLY and to OBJ, STL and OFF.
// Measures:
//   - `blobtree render S -o X.png --threads T` (T = 1, 2): wall clock of the process and the
//     render time it reports; `povray +WT1` / `+WT2`: wall clock and its Trace Time. Error
//     columns: pixels where the two images' silhouettes differ, and the largest distance along
//     the ray from a `blobtree trace` hit (the same camera rays, every 16th pixel in x and y) to
//     the long double reference crossing (dense sampling of the field and bisection), with the
//     count of missed and false hits;
//   - `blobtree mesh S -o X.ply --voxel-size 0.02 --threads 1` (and .obj, .stl, .off): wall clock
//     and the time it reports; Blender: its depsgraph evaluation with to_mesh() (the
//     polygonization), and the wall clock of the whole `blender -b` process. Error columns:
//     `blobtree verify` on each mesh (largest and mean vertex distance to the surface, relative to
//     the voxel), Blender's mesh checked the same way against the same field;
//   - start-up: `blobtree info` and `blobtree eval` (one point) on a one-point scene, spawned
//     directly (no shell): fastest and median wall clock of 20 runs, beside /bin/true's.
// Runs under 2 s are repeated (best of 3); the wall clocks of render and mesh are of the whole
// process as a shell runs it (the shell adds about a millisecond).
//
// Usage: bench_cli [--no-povray] [--no-blender] [--quick] [--blobtree PATH] [--dir DIR]
//   --quick: R = 0.2 only, no 2-thread runs. PATH defaults to the blobtree binary of the build
//   tree. Needs `povray` (apt-get install povray) and `blender` (apt-get install blender) on the
//   PATH unless told not to run them.

#include <blobtree/scene/scene.h>
#include <blobtree/tree/program.h>
#include <png.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "povray_util.h"

using namespace blobtree;

namespace {

using LD = long double;

const int kWidth = 640, kHeight = 480;
const int kBalls = 1000;
const double kIso = 0.6;
const double kEye = 7.5;
const double kVoxel = 0.02;
const Vec3 kLight(-5, 6, 8);
const int kRefStride = 16;

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

std::string num(double x) {
    std::ostringstream o;
    o.precision(17);
    o << x;
    return o.str();
}

/// Runs @p cmd through the shell; its standard output and error (2>&1) in @p out, the wall
/// clock returned (negative if the command failed).
double runTimed(const std::string& cmd, std::string& out) {
    double t0 = now();
    out.clear();
    FILE* p = popen((cmd + " 2>&1").c_str(), "r");
    if (!p) return -1;
    char buf[4096];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    int status = pclose(p);
    double wall = now() - t0;
    return status == 0 ? wall : -1;
}

/// Runs @p argv[0] with the arguments @p argv directly (no shell), standard output and error
/// to /dev/null; the wall clock from the spawn to the child's exit, negative if it failed.
double spawnTimed(const std::vector<std::string>& argv) {
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    double t0 = now();
    pid_t pid = 0;
    int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) return -1;
    int status = 0;
    if (waitpid(pid, &status, 0) != pid) return -1;
    double wall = now() - t0;
    return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? wall : -1;
}

/// The number before " s -> " on the line starting with @p prefix (the time the command
/// reports), or -1.
double reportedSeconds(const std::string& log, const std::string& prefix) {
    std::istringstream in(log);
    std::string line;
    double t = -1;
    while (std::getline(in, line)) {
        if (line.compare(0, prefix.size(), prefix) != 0) continue;
        std::size_t k = line.rfind(" s -> ");
        if (k == std::string::npos) continue;
        std::size_t b = line.rfind(' ', k - 1);
        t = std::atof(line.c_str() + (b == std::string::npos ? 0 : b + 1));
    }
    return t;
}

/// Best of 3 for runs under 2 s (one run otherwise): the wall clock and, through @p parse, the
/// inside time of the fastest run.
template <typename Parse>
bool bestOf(const std::string& cmd, double& wall, double& inside, Parse&& parse,
            std::string* lastLog = nullptr) {
    wall = inside = -1;
    for (int k = 0; k < 3; ++k) {
        std::string log;
        double w = runTimed(cmd, log);
        if (w < 0) {
            std::fprintf(stderr, "failed: %s\n%s\n", cmd.c_str(), log.c_str());
            return false;
        }
        if (wall < 0 || w < wall) {
            wall = w;
            inside = parse(log);
            if (lastLog) *lastLog = log;
        }
        if (w > 2) break;
    }
    return true;
}

struct Balls {
    double radius;
    std::vector<Vec3> centres;
};

Balls makeBalls(double radius) {
    Balls b;
    b.radius = radius;
    std::mt19937_64 rng(2024);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < kBalls; ++i) {
        double x = u(rng), y = u(rng), z = u(rng);
        b.centres.emplace_back(x, y, z);
    }
    return b;
}

double fovDeg() { return bench::povFovDeg(); }

void writeScene(const Balls& b, int exponent, const std::string& path) {
    std::ofstream o(path);
    o << "{\"version\": 1, \"iso\": " << kIso
      << ",\n \"root\": {\"type\": \"sum\", \"children\": [\n";
    for (std::size_t i = 0; i < b.centres.size(); ++i) {
        const Vec3& c = b.centres[i];
        o << "  {\"type\": \"point\", \"center\": [" << num(c.x()) << ", " << num(c.y()) << ", "
          << num(c.z()) << "], \"radius\": " << b.radius
          << ", \"strength\": 1, \"kernel\": \"poly\", \"exponent\": " << exponent << "}"
          << (i + 1 < b.centres.size() ? ",\n" : "\n");
    }
    o << " ]},\n \"camera\": {\"eye\": [0, 0, " << kEye
      << "], \"target\": [0, 0, 0], \"up\": [0, 1, 0], \"fov_deg\": " << num(fovDeg()) << "},\n"
      << " \"lights\": [{\"type\": \"point\", \"position\": [" << kLight.x() << ", " << kLight.y()
      << ", " << kLight.z() << "]}],\n"
      << " \"image\": {\"width\": " << kWidth << ", \"height\": " << kHeight << "}\n}\n";
}

/// POV-Ray's blob of the same balls, left-handed (z negated), one point light with shadows.
void writePov(const Balls& b, const std::string& path) {
    std::ofstream pov(path);
    pov.precision(17);
    pov << "camera { perspective location <0,0," << -kEye << "> look_at <0,0,0> right x*"
        << double(kWidth) / kHeight << " up y direction z*" << bench::kPovPlane << " }\n";
    pov << "light_source { <" << kLight.x() << "," << kLight.y() << "," << -kLight.z()
        << "> color rgb 1 }\n";
    pov << "background { color rgb 0 }\n";
    pov << "blob { threshold " << kIso << "\n";
    for (const Vec3& c : b.centres)
        pov << "  sphere { <" << c.x() << "," << c.y() << "," << -c.z() << ">, " << b.radius
            << ", strength 1 }\n";
    pov << "  pigment { color rgb <0.8,0.3,0.2> } finish { ambient 0.1 diffuse 0.9 }\n}\n";
}

/// Camera rays of every kRefStride-th pixel, as `blobtree trace` reads them.
std::vector<std::pair<Vec3, Vec3>> referenceRays() {
    std::vector<std::pair<Vec3, Vec3>> rays;
    Vec3 eye(0, 0, kEye), forward(0, 0, -1), right(1, 0, 0), up(0, 1, 0);
    double tanHalf = std::tan(0.5 * fovDeg() * kPi / 180), aspect = double(kWidth) / kHeight;
    for (int y = kRefStride / 2; y < kHeight; y += kRefStride)
        for (int x = kRefStride / 2; x < kWidth; x += kRefStride) {
            double sx = (2 * (x + 0.5) / kWidth - 1) * tanHalf * aspect;
            double sy = (1 - 2 * (y + 0.5) / kHeight) * tanHalf;
            rays.emplace_back(eye, Vec3(forward + sx * right + sy * up));
        }
    return rays;
}

/// The field of the balls in long double (the benchmark's own, not the library's).
LD fieldL(const Balls& b, int exponent, const LD p[3]) {
    LD f = 0, r2 = LD(b.radius) * b.radius;
    for (const Vec3& c : b.centres) {
        LD dx = p[0] - c.x(), dy = p[1] - c.y(), dz = p[2] - c.z();
        LD d2 = dx * dx + dy * dy + dz * dz;
        if (d2 >= r2) continue;
        LD q = 1 - d2 / r2, v = 1;
        for (int k = 0; k < exponent; ++k) v *= q;
        f += v;
    }
    return f - LD(kIso);
}

struct TraceCheck {
    int rays = 0, refHits = 0, missed = 0, falseHits = 0;
    double maxError = 0;  ///< largest |t - t_ref| |d|
};

/// `blobtree trace` on the reference rays against dense long double sampling of the field
/// (steps of 1e-3 along the ray through the balls' box) and bisection.
TraceCheck checkTrace(const std::string& cli, const std::string& scene, const Balls& b,
                      const std::string& dir) {
    TraceCheck tc;
    std::vector<std::pair<Vec3, Vec3>> rays = referenceRays();
    {
        std::ofstream csv(dir + "/rays.csv");
        csv.precision(17);
        for (const auto& r : rays)
            csv << r.first.x() << "," << r.first.y() << "," << r.first.z() << "," << r.second.x()
                << "," << r.second.y() << "," << r.second.z() << "\n";
    }
    std::string log;
    if (runTimed("'" + cli + "' trace '" + scene + "' -r '" + dir + "/rays.csv' -o '" + dir +
                     "/hits.csv'",
                 log) < 0) {
        std::fprintf(stderr, "blobtree trace failed:\n%s\n", log.c_str());
        return tc;
    }
    std::ifstream in(dir + "/hits.csv");
    std::string line;
    std::getline(in, line);  // header
    const LD extent = 1 + b.radius;
    for (const auto& r : rays) {
        if (!std::getline(in, line)) break;
        bool got = line.size() > 0 && line[0] == '1';
        double t = got ? std::atof(line.c_str() + 2) : 0;
        // Reference: the ray's chord of the box [-extent, extent]^3
        LD o[3] = {r.first.x(), r.first.y(), r.first.z()};
        LD d[3] = {r.second.x(), r.second.y(), r.second.z()};
        LD t0 = 0, t1 = 1e30L;
        for (int i = 0; i < 3; ++i) {
            if (d[i] == 0) continue;
            LD a = (-extent - o[i]) / d[i], c = (extent - o[i]) / d[i];
            t0 = std::max(t0, std::min(a, c));
            t1 = std::min(t1, std::max(a, c));
        }
        LD dLen = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        bool refHit = false;
        LD tRef = 0;
        if (t0 < t1) {
            auto F = [&](LD s) {
                LD p[3] = {o[0] + s * d[0], o[1] + s * d[1], o[2] + s * d[2]};
                return fieldL(b, 2, p);
            };
            int n = int((t1 - t0) * dLen / 1e-3L) + 1;
            LD a = t0, fa = F(a);
            for (int i = 1; i <= n && !refHit; ++i) {
                LD c = t0 + (t1 - t0) * i / n, fc = F(c);
                if ((fa > 0) != (fc > 0)) {
                    for (int it = 0; it < 80; ++it) {
                        LD m = 0.5L * (a + c), fm = F(m);
                        if ((fm > 0) == (fa > 0)) {
                            a = m;
                            fa = fm;
                        } else {
                            c = m;
                        }
                    }
                    refHit = true;
                    tRef = 0.5L * (a + c);
                }
                a = c;
                fa = fc;
            }
        }
        ++tc.rays;
        tc.refHits += refHit;
        if (refHit && !got) ++tc.missed;
        if (got && !refHit) ++tc.falseHits;
        if (got && refHit)
            tc.maxError = std::max(tc.maxError, double(std::fabs(LD(t) - tRef) * dLen));
    }
    return tc;
}

/// Our PNG as 8-bit RGB (libpng's simplified reader).
bool readPng(const std::string& path, int& w, int& h, std::vector<unsigned char>& rgb) {
    png_image img;
    std::memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&img, path.c_str())) return false;
    img.format = PNG_FORMAT_RGB;
    rgb.resize(PNG_IMAGE_SIZE(img));
    if (!png_image_finish_read(&img, nullptr, rgb.data(), 0, nullptr)) return false;
    w = int(img.width);
    h = int(img.height);
    return true;
}

/// Pixels where the silhouettes of our PNG (pixels not of the background colour, that of the
/// top-left corner, which no ball covers) and of POV-Ray's PPM (non-black pixels) differ; -1 if
/// either cannot be read.
int silhouetteDiff(const std::string& ourPng, const std::string& povPpm) {
    int w1, h1, w2, h2;
    std::vector<unsigned char> a, b;
    if (!readPng(ourPng, w1, h1, a) || !bench::readPpm(povPpm, w2, h2, b)) return -1;
    if (w1 != w2 || h1 != h2) return -1;
    int diff = 0;
    for (std::size_t i = 0; i < a.size(); i += 3) {
        bool ours = a[i] != a[0] || a[i + 1] != a[1] || a[i + 2] != a[2];
        diff += ours != (b[i] + b[i + 1] + b[i + 2] > 0);
    }
    return diff;
}

struct VerifyStats {
    double maxVertex = -1, meanVertex = -1;
    long vertices = 0;
};

/// Reads "vertex_distance": {"count": .., "max": .., "mean": ..} from `blobtree verify`'s JSON.
VerifyStats verifyMesh(const std::string& cli, const std::string& scene, const std::string& mesh) {
    VerifyStats v;
    std::string log;
    runTimed("'" + cli + "' verify '" + scene + "' -m '" + mesh + "' --rays 1024 2>/dev/null", log);
    std::size_t k = log.find("\"vertex_distance\"");
    if (k == std::string::npos) return v;
    auto field = [&](const char* key) {
        std::size_t f = log.find(std::string("\"") + key + "\"", k);
        if (f == std::string::npos) return -1.0;
        std::size_t colon = log.find(':', f);
        return std::atof(log.c_str() + colon + 1);
    };
    v.vertices = long(field("count"));
    v.maxVertex = field("max");
    v.meanVertex = field("mean");
    return v;
}

std::string fmt(double x, const char* f = "%.3f") {
    if (x < 0) return "-";
    char buf[64];
    std::snprintf(buf, sizeof buf, f, x);
    return buf;
}
std::string ratio(double a, double b) {
    if (a <= 0 || b <= 0) return "-";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.2fx", a / b);
    return buf;
}

}  // namespace

int main(int argc, char** argv) {
    bool runPov = true, runBlender = true, quick = false;
    std::string cli = BLOBTREE_BENCH_CLI, dir = "/tmp/blobtree_bench_cli";
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--no-povray") == 0)
            runPov = false;
        else if (std::strcmp(argv[i], "--no-blender") == 0)
            runBlender = false;
        else if (std::strcmp(argv[i], "--quick") == 0)
            quick = true;
        else if (std::strcmp(argv[i], "--blobtree") == 0 && i + 1 < argc)
            cli = argv[++i];
        else if (std::strcmp(argv[i], "--dir") == 0 && i + 1 < argc)
            dir = argv[++i];
        else {
            std::fprintf(
                stderr,
                "usage: bench_cli [--no-povray] [--no-blender] [--quick] [--blobtree PATH] "
                "[--dir DIR]\n");
            return 2;
        }
    }
    if (std::system(("mkdir -p '" + dir + "'").c_str()) != 0) return 2;
    if (runPov) bench::preparePovrayDir(dir);
    std::string log;
    if (runPov && runTimed("povray --version > /dev/null", log) < 0 &&
        runTimed("command -v povray", log) < 0) {
        std::fprintf(stderr, "povray not found: apt-get install povray, or --no-povray\n");
        runPov = false;
    }
    if (runBlender && runTimed("command -v blender", log) < 0) {
        std::fprintf(stderr, "blender not found: apt-get install blender, or --no-blender\n");
        runBlender = false;
    }
    double start = now();
    std::vector<double> radii = quick ? std::vector<double>{0.2} : std::vector<double>{0.2, 0.3};

    std::printf("### The command line against POV-Ray 3.7 and Blender 3.4 (whole processes)\n\n");
    std::printf(
        "1000 balls in [-1, 1]^3, strength 1, iso 0.6; compiler and flags: %s; "
        "blobtree binary: %s\n\n",
        BLOBTREE_BENCH_FLAGS, cli.c_str());

    // Render
    std::printf(
        "**render** (`poly` 2, 640x480, one point light with shadows, default settings)\n\n");
    std::printf(
        "| R | threads | blobtree whole (s) | blobtree render (s) | POV-Ray whole (s) | "
        "POV-Ray trace (s) | POV whole / ours whole | POV trace / our render | "
        "silhouette pixels differing | `trace` max hit error (rays: missed / false) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
    for (double R : radii) {
        Balls b = makeBalls(R);
        std::string tag = "r" + std::to_string(int(std::lround(R * 10)));
        std::string scene = dir + "/render_" + tag + ".json";
        writeScene(b, 2, scene);
        writePov(b, dir + "/render_" + tag + ".pov");
        TraceCheck tc = checkTrace(cli, scene, b, dir);
        for (int threads : quick ? std::vector<int>{1} : std::vector<int>{1, 2}) {
            std::string png = dir + "/render_" + tag + ".png";
            double wall = -1, inside = -1;
            bestOf("'" + cli + "' render '" + scene + "' -o '" + png + "' --threads " +
                       std::to_string(threads),
                   wall, inside,
                   [](const std::string& l) { return reportedSeconds(l, "render:"); });
            double povWall = -1, povTrace = -1;
            int diff = -1;
            if (runPov) {
                std::string cmd = "cd '" + dir + "' && HOME='" + dir + "/home' povray +Irender_" +
                                  tag + ".pov +Orender_" + tag + ".ppm +W" +
                                  std::to_string(kWidth) + " +H" + std::to_string(kHeight) +
                                  " -A -D +WT" + std::to_string(threads) + " +FP -P +Q9";
                bestOf(cmd, povWall, povTrace,
                       [](const std::string& l) { return bench::povrayTraceTime(l); });
                diff = silhouetteDiff(png, dir + "/render_" + tag + ".ppm");
            }
            std::printf("| %.1f | %d | %s | %s | %s | %s | %s | %s | %s | %.2g (%d: %d / %d) |\n",
                        R, threads, fmt(wall).c_str(), fmt(inside).c_str(), fmt(povWall).c_str(),
                        fmt(povTrace).c_str(), ratio(povWall, wall).c_str(),
                        ratio(povTrace, inside).c_str(),
                        diff < 0 ? "-" : std::to_string(diff).c_str(), tc.maxError, tc.rays,
                        tc.missed, tc.falseHits);
            std::fflush(stdout);
        }
    }

    // Mesh
    std::printf(
        "\n**mesh** (`poly` 3, voxel 0.02, one thread; Blender: metaballs with the same "
        "field, resolution 0.02)\n\n");
    std::printf(
        "| R | output | whole (s) | inside (s) | Blender to_mesh (s) | Blender whole (s) | "
        "Blender to_mesh / our whole | vertices | max / mean vertex distance (voxels) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    for (double R : radii) {
        Balls b = makeBalls(R);
        std::string tag = "r" + std::to_string(int(std::lround(R * 10)));
        std::string scene = dir + "/mesh_" + tag + ".json";
        writeScene(b, 3, scene);
        double blenderToMesh = -1, blenderWall = -1;
        VerifyStats bv;
        if (runBlender) {
            std::string csv = dir + "/balls_" + tag + ".csv",
                        obj = dir + "/blender_" + tag + ".obj";
            {
                std::ofstream c(csv);
                c.precision(17);
                for (const Vec3& p : b.centres) c << p.x() << "," << p.y() << "," << p.z() << "\n";
            }
            std::string cmd = "blender -b --factory-startup --python-exit-code 3 --python '" +
                              std::string(BLOBTREE_BENCH_DIR) +
                              "/polygonize/blender_metaballs.py' -- '" + csv + "' " + num(R) +
                              " 1 " + num(kIso) + " " + num(kVoxel) + " '" + obj + "'";
            bestOf(cmd, blenderWall, blenderToMesh, [](const std::string& l) {
                std::size_t k = l.find("BLENDER_TO_MESH_SECONDS");
                return k == std::string::npos ? -1.0 : std::atof(l.c_str() + k + 24);
            });
            bv = verifyMesh(cli, scene, obj);
        }
        for (const char* ext : {"ply", "obj", "stl", "off"}) {
            std::string mesh = dir + "/mesh_" + tag + "." + ext;
            double wall = -1, inside = -1;
            bestOf("'" + cli + "' mesh '" + scene + "' -o '" + mesh + "' --voxel-size " +
                       num(kVoxel) + " --threads 1",
                   wall, inside, [](const std::string& l) { return reportedSeconds(l, "mesh:"); });
            VerifyStats v = verifyMesh(cli, scene, mesh);
            bool first = std::strcmp(ext, "ply") == 0;
            std::printf("| %.1f | %s | %s | %s | %s | %s | %s | %ld | %s / %s |\n", R, ext,
                        fmt(wall).c_str(), fmt(inside).c_str(),
                        first ? fmt(blenderToMesh).c_str() : "",
                        first ? fmt(blenderWall).c_str() : "", ratio(blenderToMesh, wall).c_str(),
                        v.vertices, fmt(v.maxVertex / kVoxel, "%.2g").c_str(),
                        fmt(v.meanVertex / kVoxel, "%.2g").c_str());
            std::fflush(stdout);
        }
        if (runBlender)
            std::printf("| %.1f | Blender's mesh | | | | | | %ld | %s / %s |\n", R, bv.vertices,
                        fmt(bv.maxVertex / kVoxel, "%.2g").c_str(),
                        fmt(bv.meanVertex / kVoxel, "%.2g").c_str());
    }

    // Start-up: the process alone, spawned without a shell, beside /bin/true (the cost of
    // spawning any process from this one)
    std::printf(
        "\n**start-up** (one-point scene, 20 runs each, spawned directly; `/bin/true`: the cost "
        "of spawning any process)\n\n| command | fastest (ms) | median (ms) |\n|---|---|---|\n");
    {
        std::string scene = dir + "/one.json", pts = dir + "/one.csv";
        std::ofstream(scene) << "{\"root\": {\"type\": \"point\", \"center\": [0, 0, 0], "
                                "\"radius\": 1}}\n";
        std::ofstream(pts) << "0.5,0,0\n";
        const std::pair<const char*, std::vector<std::string>> cmds[] = {
            {"`blobtree info`", {cli, "info", scene}},
            {"`blobtree eval` (one point)", {cli, "eval", scene, "-p", pts}},
            {"`/bin/true`", {"/bin/true"}}};
        for (const auto& c : cmds) {
            std::vector<double> t;
            for (int k = 0; k < 20; ++k) t.push_back(spawnTimed(c.second));
            std::sort(t.begin(), t.end());
            if (t.front() < 0) {
                std::printf("| %s | failed | |\n", c.first);
                continue;
            }
            std::printf("| %s | %.1f | %.1f |\n", c.first, 1e3 * t.front(), 1e3 * t[t.size() / 2]);
        }
    }
    std::printf(
        "\nwhole: wall clock of the process; render, inside: the time the command prints; "
        "POV-Ray's Trace Time from its log; Blender's to_mesh: the depsgraph evaluation "
        "and to_mesh() in its Python (the polygonization). Total run %.0f s.\n",
        now() - start);
    return 0;
}
