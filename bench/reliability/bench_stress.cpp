// Stress figures of the library and the command line: counts of what was tried and what
// failed, printed as Markdown tables (docs/RELIABILITY.md holds a full run).
//
// Sections (--only NAME runs one):
//   rays      first hits of BlobIntersector against a long double reference (dense sampling of
//             the plain tree along the ray and bisection, csg_reference.h), blob scenes and
//             analytic CSG leaves at scales 1e-6 .. 1e6, origins up to 1e5 x scale away;
//   meshes    marching cubes of seeded random trees (random_trees.h): closed manifold meshes
//             and the worst vertex distance to the surface, by verifyMesh and by an
//             independent long double search along the reference gradient;
//   lipschitz |grad f| at random points against Program::lipschitz and Evaluator::lipschitz
//             (per box), analytic gradients and long double central differences;
//   offsets   secondary rays from hit points, offset as the renderer offsets shadow rays
//             (BlobIntersector::offsetOrigin): hits next to the origin;
//   badinput  the blobtree executable over bad scenes, CSV rows, options and outputs: exit
//             status 2, one line on stderr, no output file, no signal;
//   large     a 10^5-deep tree, 10^7 primitives and the largest image the command line renders,
//             each in a child process, with wall time and the child's peak resident memory.
//
// Usage: bench_stress [--quick] [--only SECTION] [--case NAME] [--threads N] [--blobtree PATH]
//                     [--dir DIR] [--rays N]
//   --case: the rays and offsets sections run only the cases whose name contains NAME.
//   --rays: the rays section's rays per case (default 200000, over the five scales; a fifth
//   of that for the superellipsoids).
//   --quick: about 1/100 of the counts (a smoke run). DIR (default /tmp) holds the scratch
//   files of the command-line sections.

#include <blobtree/polygonize/grid.h>
#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/polygonize/verify.h>
#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/tree/program.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <functional>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../../tests/raymarch/csg_reference.h"
#include "../../tests/raymarch/reference.h"
#include "../../tests/scene/bad_cases.h"
#include "../../tests/support/random_trees.h"

extern char** environ;

using namespace blobtree;
using testing::CsgReference;
using testing::Dual;
using testing::LD;
using testing::RefCrossing;
using StressRng = blobtree::test::Rng;

namespace {

#ifndef BLOBTREE_BENCH_FLAGS
#define BLOBTREE_BENCH_FLAGS "unknown"
#endif
#ifndef BLOBTREE_BENCH_CLI
#define BLOBTREE_BENCH_CLI "blobtree"
#endif

struct Options {
    bool quick = false;
    std::string only;
    int threads = 2;
    std::string cli = BLOBTREE_BENCH_CLI;
    std::string dir = "/tmp";
    std::string only_case;  ///< rays and offsets: only the cases whose name contains this
    std::size_t raysPerCase = 200000;  ///< the rays section, over its five scales
};

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* f, ...) {
    char buf[1024];
    va_list ap;
    va_start(ap, f);
    std::vsnprintf(buf, sizeof buf, f, ap);
    va_end(ap);
    return buf;
}

std::string num17(double x) { return fmt("%.17g", x); }
std::string vec17(const Vec3& v) {
    return "(" + num17(v.x()) + ", " + num17(v.y()) + ", " + num17(v.z()) + ")";
}

/// Count scaled for --quick (at least 1).
std::size_t count(const Options& o, std::size_t full) {
    return o.quick ? std::max<std::size_t>(1, full / 100) : full;
}

/// Runs work(thread) on @p threads threads and joins them.
void runThreads(int threads, const std::function<void(int)>& work) {
    std::vector<std::thread> ts;
    for (int t = 0; t < threads; ++t) ts.emplace_back(work, t);
    for (std::thread& t : ts) t.join();
}

/// Hands out [begin, end) chunks of 0 .. n to threads.
class Chunks {
  public:
    Chunks(std::size_t n, std::size_t chunk) : m_n(n), m_chunk(chunk) {}
    bool take(std::size_t& b, std::size_t& e) {
        b = m_next.fetch_add(m_chunk);
        if (b >= m_n) return false;
        e = std::min(m_n, b + m_chunk);
        return true;
    }

  private:
    std::atomic<std::size_t> m_next{0};
    std::size_t m_n, m_chunk;
};

/// Failure descriptions, the first few of each section, printed under its table.
class FailureLog {
  public:
    void add(const std::string& s) {
        std::lock_guard<std::mutex> lock(m_mutex);
        ++m_total;
        if (m_lines.size() < 12) m_lines.push_back(s);
    }
    void print() const {
        if (m_lines.empty()) return;
        std::printf("\nFailures (%zu in all; the first %zu):\n\n", m_total, m_lines.size());
        for (const std::string& s : m_lines) std::printf("- %s\n", s.c_str());
    }

  private:
    std::mutex m_mutex;
    std::vector<std::string> m_lines;
    std::size_t m_total = 0;
};

AABB grown(const AABB& b, Real relative) {
    Vec3 m = Vec3::Constant(relative * b.diagonal());
    return AABB(b.lo - m, b.hi + m);
}

/// A box holding the solid: the program's bounds if finite, else its extent.
AABB solidBox(const Program& p) {
    if (p.bounds().isFinite()) return p.bounds();
    return grown(p.extent(), 0.25);
}

// ---------------------------------------------------------------------------------------
// Scenes at unit scale

Vec3 rvec(StressRng& g, double r) {
    return Vec3(g.uniform(-r, r), g.uniform(-r, r), g.uniform(-r, r));
}

Tree pointsScene(const KernelSpec& k, std::uint64_t seed, int n = 8) {
    StressRng g(seed, 0);
    std::vector<Tree> c;
    Real s = k.type == KernelType::InverseSquare ? 0.05 : 1.0;
    for (int i = 0; i < n; ++i) c.push_back(point(rvec(g, 1), g.uniform(0.5, 1.0), s, k));
    return sum(c);
}

Tree segmentsScene(std::uint64_t seed) {
    StressRng g(seed, 0);
    std::vector<Tree> c;
    for (int i = 0; i < 6; ++i) {
        Vec3 a = rvec(g, 1);
        c.push_back(segment(a, a + rvec(g, 0.8) + Vec3(0.3, 0, 0), g.uniform(0.4, 0.8), 1,
                            KernelSpec::wyvill()));
    }
    return sum(c);
}

Tree trianglesScene(std::uint64_t seed) {
    StressRng g(seed, 0);
    std::vector<Tree> c;
    for (int i = 0; i < 5; ++i) {
        Vec3 a = rvec(g, 1);
        c.push_back(triangle(a, a + Vec3(0.7, 0.1, 0), a + Vec3(0.2, 0.6, 0.3), g.uniform(0.3, 0.7),
                             1, KernelSpec::poly(3)));
    }
    return sum(c);
}

Tree polygonsScene(std::uint64_t seed) {
    StressRng g(seed, 0);
    std::vector<Tree> c;
    const Real pts[6][2] = {{0, 0}, {1, 0}, {1, 0.4}, {0.4, 0.4}, {0.4, 1}, {0, 1}};
    for (int i = 0; i < 4; ++i) {
        Vec3 o = rvec(g, 1), u = g.unitVector(), v = u.unitOrthogonal();
        std::vector<Vec3> vs;
        Real a = g.uniform(0.5, 1.0);
        for (const auto& q : pts) vs.push_back(o + a * (q[0] * u + q[1] * v));
        c.push_back(polygon(vs, g.uniform(0.3, 0.6), 1, KernelSpec::metaball()));
    }
    return sum(c);
}

struct NamedTree {
    std::string name;
    Tree tree;
};

std::vector<NamedTree> rayCases() {
    std::vector<NamedTree> c;
    c.push_back({"points, wyvill", pointsScene(KernelSpec::wyvill(), 11)});
    c.push_back({"points, poly 3", pointsScene(KernelSpec::poly(3), 12)});
    c.push_back({"points, metaball", pointsScene(KernelSpec::metaball(), 13)});
    c.push_back({"points, blinn 3", pointsScene(KernelSpec::blinn(3), 14)});
    c.push_back({"points, inverse square", pointsScene(KernelSpec::inverseSquare(), 15)});
    c.push_back({"segments, wyvill", segmentsScene(16)});
    c.push_back({"triangles, poly 3", trianglesScene(17)});
    c.push_back({"polygons, metaball", polygonsScene(18)});
    Tree a = pointsScene(KernelSpec::wyvill(), 19, 5), b = segmentsScene(20);
    c.push_back({"max(points, segments)", max({a, b})});
    c.push_back({"min(points, segments)", min({a, b.translated(Vec3(0.3, 0, 0))})});
    c.push_back({"difference(points, segments)", difference(a, b.scaled(0.7))});
    c.push_back({"sphere", implicit(ImplicitShape::sphere(Vec3(0.1, -0.2, 0.3), 0.9))});
    c.push_back({"box", implicit(ImplicitShape::cube(Vec3(-0.7, -0.4, -0.5), Vec3(0.6, 0.8, 0.5)))
                            .rotated(Vec3(1, 2, 3), 25)});
    c.push_back({"torus", implicit(ImplicitShape::torus(0.8, 0.25)).rotated(Vec3(1, 0, 0), 60)});
    c.push_back(
        {"cylinder in a box", min({implicit(ImplicitShape::cylinder(0.5)),
                                   implicit(ImplicitShape::cube(Vec3(-1, -1, -1), Vec3(1, 1, 1)))})
                                  .rotated(Vec3(0, 1, 1), 40)});
    c.push_back({"superellipsoid 0.4, 1.6",
                 implicit(ImplicitShape::superellipsoid(0.4, 1.6)).scaled(Vec3(1, 0.7, 0.5))});
    c.push_back({"superellipsoid 2.5, 0.3", implicit(ImplicitShape::superellipsoid(2.5, 0.3))});
    // Last, so that the cases before it keep their indices and with them their random rays
    c.push_back({"points, cubic spline", pointsScene(KernelSpec::cubicSpline(), 21)});
    return c;
}

/// A ray at the box @p box of size L: from inside it (20%) or from a distance of L 10^U(0, 5)
/// from its centre, aimed at a uniform point of the box (80%) or in a random direction; half
/// the directions scaled by 10^U(-3, 3).
Ray stressRay(StressRng& g, const AABB& box, Real L) {
    Ray r;
    if (g.chance(0.2)) {
        r.o = g.inBox(box.lo, box.hi);
        r.d = g.unitVector();
    } else {
        r.o = box.center() + L * std::pow(10.0, g.uniform(0, 5)) * g.unitVector();
        r.d = g.chance(0.8) ? Vec3((g.inBox(box.lo, box.hi) - r.o).normalized()) : g.unitVector();
    }
    if (g.chance(0.5)) r.d *= std::pow(10.0, g.uniform(-3, 3));
    return r;
}

/// True if g changes sign on the ray within dt of t (long double): g at t - dt against g at
/// t +- dt 2^-k, k = 0 .. 60, so that a chord shorter than dt is found too.
bool signChangeNear(const CsgReference& ref, const Ray& r, LD t, LD dt) {
    bool in0 = ref.onRay(r, t - dt) > 0;
    for (int k = 0; k <= 60; ++k) {
        LD e = ldexpl(dt, -k);
        if ((ref.onRay(r, t + e) > 0) != in0 || (ref.onRay(r, t - e) > 0) != in0) return true;
    }
    return false;
}

/// A case at a scale: its program, reference and the box rays are aimed at.
struct ScaledCase {
    Tree tree;
    Program prog;
    CsgReference ref;
    AABB box;
    ScaledCase(const Tree& unit, double scale)
        : tree(scale == 1 ? unit : unit.scaled(scale)),
          prog(compile(tree)),
          ref(tree, prog.params()),
          box(grown(solidBox(prog), 1e-6)) {}
};

// ---------------------------------------------------------------------------------------
// 1. Rays

struct RayTally {
    std::size_t rays = 0, refHits = 0, hits = 0, matched = 0, missed = 0, falseHits = 0;
    std::size_t grazes = 0;     ///< reference crossings within the graze margin of another
    std::size_t thinFound = 0;  ///< hits the dense sampling missed, confirmed by a sign change
    LD maxError = 0;            ///< over matched hits, distance / scale
    void add(const RayTally& o) {
        rays += o.rays, refHits += o.refHits, hits += o.hits, matched += o.matched;
        missed += o.missed, falseHits += o.falseHits, grazes += o.grazes;
        thinFound += o.thinFound;
        maxError = std::max(maxError, o.maxError);
    }
};

const int kRefSamples = 256;
const LD kMatch = 1e-6L;  ///< a hit within this distance (x scale) of a reference crossing
const LD kGraze = 2e-5L;  ///< crossings closer than this (x scale) to a neighbour are grazes

void sectionRays(const Options& o) {
    const double scales[] = {1e-6, 1e-3, 1, 1e3, 1e6};
    const std::size_t perScale = count(o, std::max<std::size_t>(1, o.raysPerCase / 5));
    std::printf("\n### 1. Rays\n\n");
    std::printf(
        "%zu rays per case and scale (%zu per case; a fifth of that for the superellipsoids, "
        "whose reference costs ten times more). Reference: the plain tree in long double "
        "(csg_reference.h: implicit shapes from their formulas, transforms inverted in long "
        "double, skeletal primitives by the double primitiveField), sampled at %d equal steps "
        "of the ray's chord of the solid's bounds, each sign change bisected 60 times. A hit "
        "matches a reference crossing within %.0Le x scale; crossings within %.0Le x scale of a "
        "neighbour are grazes (the intersector's minFeature is 1e-5 x scale), which it may "
        "report or not. A hit the sampling missed counts as found if g changes sign within "
        "%.0Le x scale of it (g at hit - that against g at hit +- that x 2^-k, k = 0 .. 60), "
        "else as false. Missed: a non-graze reference crossing before the "
        "first hit (or no hit). Error: |hit - reference| along the ray / Program::scale().\n\n",
        perScale, perScale * 5, kRefSamples, kMatch, kGraze, kMatch);
    std::printf(
        "| case | scale | rays | reference hits | hits | matched | missed | false hits "
        "| grazes | thin hits found | max error / scale | seconds |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    FailureLog failures;
    RayTally all;
    std::vector<NamedTree> cases = rayCases();
    for (std::size_t ci = 0; ci < cases.size(); ++ci) {
        if (cases[ci].name.find(o.only_case) == std::string::npos) continue;
        for (double scale : scales) {
            double t0 = now();
            ScaledCase sc(cases[ci].tree, scale);
            const Program& prog = sc.prog;
            const CsgReference& ref = sc.ref;
            const AABB& box = sc.box;
            const Real L = prog.scale();
            RayTally total;
            std::mutex mutex;
            // Superellipsoids cost the reference ten times more (powl): a fifth of the rays
            bool costly = cases[ci].name.rfind("superellipsoid", 0) == 0;
            std::size_t rays = costly ? std::max<std::size_t>(1, perScale / 5) : perScale;
            Chunks chunks(rays, 512);
            runThreads(o.threads, [&](int) {
                BlobIntersector isect(prog);
                RayTally t;
                std::size_t b, e;
                while (chunks.take(b, e)) {
                    for (std::size_t i = b; i < e; ++i) {
                        StressRng g(1000 + ci * 10 + std::size_t(std::log10(scale) + 6), i);
                        Ray r = stressRay(g, box, L);
                        ++t.rays;
                        LD dn = sqrtl(LD(r.d.x()) * r.d.x() + LD(r.d.y()) * r.d.y() +
                                      LD(r.d.z()) * r.d.z());
                        LD lo, hi;
                        testing::clipToBox(r, box, lo, hi);
                        lo = std::max(lo, LD(0));
                        std::vector<RefCrossing> cr;
                        if (lo < hi) cr = testing::denseCrossings(ref, r, lo, hi, kRefSamples);
                        // First non-graze crossing
                        int first = -1;
                        for (std::size_t k = 0; k < cr.size(); ++k) {
                            if (testing::isGraze(cr, k, kGraze * L, dn)) {
                                ++t.grazes;
                                continue;
                            }
                            first = int(k);
                            break;
                        }
                        if (first >= 0) ++t.refHits;
                        BlobHit h;
                        bool got = isect.closestHit(r, 0, kInfinity, h);
                        if (got) ++t.hits;
                        auto describe = [&](const char* what) {
                            std::string s = fmt("%s: %s at scale %g, ray o = ", what,
                                                cases[ci].name.c_str(), scale) +
                                            vec17(r.o) + ", d = " + vec17(r.d);
                            s += got ? ", hit t = " + num17(h.t) : ", no hit";
                            s += first >= 0 ? ", reference t = " + num17(double(cr[first].t))
                                            : ", no reference crossing";
                            failures.add(s);
                        };
                        if (!got) {
                            if (first >= 0) {
                                ++t.missed;
                                describe("missed");
                            }
                            continue;
                        }
                        // A reference crossing (graze or not) at the hit, up to the first
                        LD best = -1;
                        std::size_t upto = first >= 0 ? std::size_t(first) + 1 : cr.size();
                        for (std::size_t k = 0; k < upto; ++k) {
                            LD d = fabsl(cr[k].t - LD(h.t)) * dn;
                            if (d <= kMatch * L && (best < 0 || d < best)) best = d;
                        }
                        if (best >= 0) {
                            ++t.matched;
                            t.maxError = std::max(t.maxError, best / L);
                            continue;
                        }
                        if (first >= 0 && LD(h.t) > cr[first].t) {
                            ++t.missed;
                            describe("missed (hit beyond the first crossing)");
                            continue;
                        }
                        // Before the first crossing, or no crossing: a thin piece or false
                        if (signChangeNear(ref, r, LD(h.t), kMatch * L / dn)) {
                            ++t.thinFound;
                        } else {
                            ++t.falseHits;
                            describe("false hit");
                        }
                    }
                }
                std::lock_guard<std::mutex> lock(mutex);
                total.add(t);
            });
            all.add(total);
            std::printf(
                "| %s | %g | %zu | %zu | %zu | %zu | %zu | %zu | %zu | %zu | %.2Le | %.1f |\n",
                cases[ci].name.c_str(), scale, total.rays, total.refHits, total.hits, total.matched,
                total.missed, total.falseHits, total.grazes, total.thinFound, total.maxError,
                now() - t0);
            std::fflush(stdout);
        }
    }
    std::printf("| **all** | | %zu | %zu | %zu | %zu | %zu | %zu | %zu | %zu | %.2Le | |\n",
                all.rays, all.refHits, all.hits, all.matched, all.missed, all.falseHits, all.grazes,
                all.thinFound, all.maxError);
    failures.print();
}

// ---------------------------------------------------------------------------------------
// 2. Meshes of random trees

/// Distance from @p p to {g = 0} (an upper bound of it): the nearest sign change of g on the
/// lines p + s u, |s| <= limit, for u the reference gradient direction and the three axes
/// (marching cubes puts a vertex on a grid edge whose ends the samples put on either side),
/// found by steps of limit / 64 and bisected 40 times in long double; -1 if there is none.
LD referenceDistance(const CsgReference& ref, const Vec3& p, LD limit) {
    Dual d = ref.gradient(p);
    if (d.v == 0) return 0;
    bool in0 = d.v > 0;
    LD gn = sqrtl(d.g[0] * d.g[0] + d.g[1] * d.g[1] + d.g[2] * d.g[2]);
    std::vector<Vec3> dirs = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
    if (gn > 0)
        dirs.insert(dirs.begin(),
                    Vec3(double(d.g[0] / gn), double(d.g[1] / gn), double(d.g[2] / gn)));
    const int steps = 64;
    LD best = -1;
    for (const Vec3& u : dirs) {
        Ray r(p, u);
        for (int k = 1; k <= steps; ++k) {
            LD s = limit * k / steps;
            if (best >= 0 && s - limit / steps >= best) break;
            bool found = false;
            for (int sign = -1; sign <= 1 && !found; sign += 2) {
                if ((ref.onRay(r, sign * s) > 0) == in0) continue;
                LD a = sign * (s - limit / steps), b = sign * s;
                for (int it = 0; it < 40; ++it) {
                    LD m = 0.5L * (a + b);
                    if ((ref.onRay(r, m) > 0) == in0)
                        a = m;
                    else
                        b = m;
                }
                LD dist = fabsl(0.5L * (a + b));
                if (best < 0 || dist < best) best = dist;
                found = true;
            }
            if (found) break;
        }
    }
    return best;
}

struct MeshTally {
    std::size_t trees = 0, unbounded = 0, empty = 0, closed = 0, watertight = 0;
    std::size_t nonManifoldVertices = 0, misoriented = 0, flipped = 0;
    std::size_t verts = 0, checked = 0, verifyFailed = 0, refFailed = 0, refused = 0;
    std::size_t crashed = 0;
    double maxVerify = 0;
    LD maxRef = 0;
};

/// Meshes and checks RandomTrees(seed).tree(3); failures are appended to @p fails.
MeshTally meshTree(std::uint64_t seed, int resolution, std::vector<std::string>& fails) {
    testing::RandomTrees rt(seed);
    Tree tree = rt.tree(3);
    MeshTally t;
    t.trees = 1;
    try {
        Program prog = compile(tree);
        if (!prog.bounds().isFinite()) {
            t.unbounded = 1;
        } else {
            MarchingCubesOptions mo;
            mo.grid.resolution = resolution;
            mo.grid.threads = 1;
            Real h = resolveVoxelSize(prog, mo.grid);
            IndexedMesh mesh = marchingCubes(prog, mo);
            if (mesh.empty()) {
                t.empty = 1;
            } else {
                t.closed = 1;
                MeshTopology topo = analyzeMesh(mesh);
                bool tight = topo.boundaryEdges == 0 && topo.nonManifoldEdges == 0;
                t.watertight = tight;
                t.nonManifoldVertices = topo.nonManifoldVertices;
                t.misoriented = topo.misorientedEdges;
                if (!tight)
                    fails.push_back(fmt("seed %llu: %zu boundary, %zu non-manifold edges",
                                        (unsigned long long)seed, topo.boundaryEdges,
                                        topo.nonManifoldEdges));
                VerifyOptions vo;
                vo.rays = 64;
                vo.centroids = false;
                vo.threads = 1;
                VerifyReport vr = verifyMesh(prog, mesh, vo);
                t.verts = mesh.points.size();
                t.verifyFailed = vr.vertexDistance.failed;
                t.flipped = vr.flippedTriangles;
                t.maxVerify = vr.vertexDistance.max / h;
                CsgReference ref(tree, prog.params());
                std::size_t stride = std::max<std::size_t>(1, mesh.points.size() / 2000);
                for (std::size_t k = 0; k < mesh.points.size(); k += stride) {
                    ++t.checked;
                    LD d = referenceDistance(ref, mesh.points[k], 2 * LD(h));
                    if (d < 0) {
                        Dual gd = ref.gradient(mesh.points[k]);
                        LD gn = sqrtl(gd.g[0] * gd.g[0] + gd.g[1] * gd.g[1] + gd.g[2] * gd.g[2]);
                        Evaluator ev(prog);
                        Vec3 gl;
                        Real fl = ev.valueAndGradient(mesh.points[k], gl);
                        ++t.refFailed;
                        fails.push_back(fmt("seed %llu: vertex %zu ", (unsigned long long)seed, k) +
                                        vec17(mesh.points[k]) +
                                        fmt(": no reference surface within 2 voxels "
                                            "(reference g %.3Le, |grad g| %.3Le; "
                                            "library f - iso %.3e, |grad f| %.3e)",
                                            gd.v, gn, fl - prog.params().iso, gl.norm()));
                    } else {
                        t.maxRef = std::max(t.maxRef, d / LD(h));
                    }
                }
            }
        }
    } catch (const std::exception& ex) {
        t.refused = 1;
        fails.push_back(fmt("seed %llu: %s", (unsigned long long)seed, ex.what()));
    }
    return t;
}

/// meshTree in a forked child (a crash there is counted, not fatal): the tally and the
/// failure lines come back through a pipe.
MeshTally meshTreeInChild(std::uint64_t seed, int resolution, std::vector<std::string>& fails) {
    int fds[2];
    MeshTally t;
    t.trees = 1;
    if (pipe(fds) != 0) {
        t.crashed = 1;
        fails.push_back(fmt("seed %llu: pipe failed", (unsigned long long)seed));
        return t;
    }
    pid_t pid = fork();
    if (pid == 0) {
        ::close(fds[0]);
        std::vector<std::string> f;
        MeshTally r = meshTree(seed, resolution, f);
        std::string out(reinterpret_cast<const char*>(&r), sizeof r);
        for (const std::string& line : f) out += line + "\n";
        const char* p = out.data();
        std::size_t left = out.size();
        while (left > 0) {
            ssize_t k = ::write(fds[1], p, left);
            if (k <= 0) break;
            p += k, left -= std::size_t(k);
        }
        _exit(0);
    }
    ::close(fds[1]);
    std::string in;
    char buf[4096];
    ssize_t k;
    while ((k = ::read(fds[0], buf, sizeof buf)) > 0) in.append(buf, std::size_t(k));
    ::close(fds[0]);
    int st = 0;
    waitpid(pid, &st, 0);
    if (WIFSIGNALED(st) || in.size() < sizeof t) {
        t.crashed = 1;
        fails.push_back(fmt("seed %llu: the child crashed (signal %d)", (unsigned long long)seed,
                            WIFSIGNALED(st) ? WTERMSIG(st) : 0));
        return t;
    }
    std::memcpy(&t, in.data(), sizeof t);
    std::istringstream rest(in.substr(sizeof t));
    for (std::string line; std::getline(rest, line);) fails.push_back(line);
    return t;
}

void sectionMeshes(const Options& o) {
    const std::size_t trees = count(o, 1000);
    const int resolution = 40;
    std::printf("\n### 2. Meshes of random trees\n\n");
    std::printf(
        "%zu trees of RandomTrees(seed).tree(3) (tests/support/random_trees.h: every primitive, "
        "kernel, implicit shape and operator, instancing, non-uniform transforms), seeds 1 .. "
        "%zu, meshed by marchingCubes at resolution %d (cells along the longest side of the "
        "bounds). Closed: the solid's bounds are finite (the surface closes inside the "
        "region). Watertight: no boundary and no non-manifold edge. Distances in voxels: "
        "verifyMesh's vertexDistance (projection along the gradient, the library's code) and "
        "an independent check: the nearest sign change of the long double reference on the "
        "lines through the vertex along its gradient and the three axes (search to 2 voxels, "
        "40 bisections; at most 2000 vertices a mesh, evenly strided).\n\n",
        trees, trees, resolution);
    MeshTally total;
    std::mutex mutex;
    FailureLog failures;
    Chunks chunks(trees, 1);
    double t0 = now();
    runThreads(o.threads, [&](int) {
        std::size_t b, e;
        while (chunks.take(b, e)) {
            std::uint64_t seed = b + 1;
            std::vector<std::string> fails;
            MeshTally t = meshTreeInChild(seed, resolution, fails);
            for (const std::string& f : fails) failures.add(f);
            std::lock_guard<std::mutex> lock(mutex);
            total.trees += t.trees, total.unbounded += t.unbounded, total.empty += t.empty;
            total.closed += t.closed, total.watertight += t.watertight;
            total.nonManifoldVertices += t.nonManifoldVertices;
            total.misoriented += t.misoriented, total.flipped += t.flipped;
            total.verts += t.verts, total.checked += t.checked;
            total.verifyFailed += t.verifyFailed, total.refFailed += t.refFailed;
            total.refused += t.refused, total.crashed += t.crashed;
            total.maxVerify = std::max(total.maxVerify, t.maxVerify);
            total.maxRef = std::max(total.maxRef, t.maxRef);
        }
    });
    std::printf("| what | count |\n|---|---|\n");
    std::printf("| trees | %zu |\n| unbounded solid (skipped) | %zu |\n| empty mesh | %zu |\n",
                total.trees, total.unbounded, total.empty);
    std::printf("| exceptions | %zu |\n| crashes (each tree runs in a child process) | %zu |\n",
                total.refused, total.crashed);
    std::printf("| closed surfaces meshed | %zu |\n| watertight | %zu |\n", total.closed,
                total.watertight);
    std::printf("| non-manifold vertices (all meshes) | %zu |\n", total.nonManifoldVertices);
    std::printf("| misoriented edges (all meshes) | %zu |\n", total.misoriented);
    std::printf("| flipped triangles (verifyMesh) | %zu |\n", total.flipped);
    std::printf("| vertices | %zu |\n", total.verts);
    std::printf("| vertices verifyMesh could not project | %zu |\n", total.verifyFailed);
    std::printf("| worst vertex distance, verifyMesh (voxels) | %.3g |\n", total.maxVerify);
    std::printf("| vertices checked by the reference | %zu |\n", total.checked);
    std::printf("| of which no reference surface within 2 voxels | %zu |\n", total.refFailed);
    std::printf("| worst vertex distance, reference (voxels) | %.3Lg |\n", total.maxRef);
    std::printf("| seconds | %.1f |\n", now() - t0);
    failures.print();
}

// ---------------------------------------------------------------------------------------
// 3. Lipschitz audit

std::vector<NamedTree> lipschitzCases() {
    std::vector<NamedTree> c;
    const Vec3 o = Vec3::Zero();
    struct K {
        const char* name;
        KernelSpec k;
    };
    const K kernels[] = {{"wyvill", KernelSpec::wyvill()},
                         {"poly 1", KernelSpec::poly(1)},
                         {"poly 2", KernelSpec::poly(2)},
                         {"poly 3", KernelSpec::poly(3)},
                         {"poly 8", KernelSpec::poly(8)},
                         {"metaball", KernelSpec::metaball()},
                         {"blinn 1", KernelSpec::blinn(1)},
                         {"blinn 6", KernelSpec::blinn(6)},
                         {"inverse square", KernelSpec::inverseSquare()},
                         {"cubic spline", KernelSpec::cubicSpline()}};
    for (const K& k : kernels)
        c.push_back({std::string("point, ") + k.name, point(o, 0.8, 1, k.k)});
    const std::vector<Vec3> poly = {{0, 0, 0},     {1, 0, 0},   {1, 0.4, 0},
                                    {0.4, 0.4, 0}, {0.4, 1, 0}, {0, 1, 0}};
    c.push_back({"segment, wyvill", segment(Vec3(-0.5, 0, 0), Vec3(0.7, 0.2, 0), 0.6)});
    c.push_back({"triangle, poly 3",
                 triangle(o, Vec3(1, 0.1, 0), Vec3(0.2, 0.8, 0.3), 0.5, 1, KernelSpec::poly(3))});
    c.push_back({"polygon (L), metaball", polygon(poly, 0.4, 1, KernelSpec::metaball())});
    c.push_back({"circle, blinn 3", circle(o, Vec3(0, 1, 0.2), 0.7, 0.3, 1, KernelSpec::blinn(3))});
    c.push_back({"box, wyvill", box(Vec3(-0.5, -0.3, -0.2), Vec3(0.4, 0.3, 0.2), 0.4)});
    c.push_back({"point, negative strength", point(o, 0.8, -1.5)});
    c.push_back({"sphere", implicit(ImplicitShape::sphere(Vec3(0.1, 0, 0), 0.8))});
    c.push_back(
        {"cube", implicit(ImplicitShape::cube(Vec3(-0.6, -0.5, -0.4), Vec3(0.5, 0.4, 0.6)))});
    c.push_back({"torus", implicit(ImplicitShape::torus(0.8, 0.25))});
    c.push_back({"cylinder", implicit(ImplicitShape::cylinder(0.5))});
    c.push_back({"superellipsoid 0.4, 1.6", implicit(ImplicitShape::superellipsoid(0.4, 1.6))});
    c.push_back({"superellipsoid 2.5, 0.3", implicit(ImplicitShape::superellipsoid(2.5, 0.3))});
    c.push_back({"supertoroid", implicit(ImplicitShape::supertoroid(0.8, 0.3, 0.6, 1.5))});
    c.push_back({"ratioquadric", implicit(ImplicitShape::ratioquadric(0.3, 0.6, 0.9))});
    Tree a = point(Vec3(-0.3, 0, 0), 0.8),
         b = segment(Vec3(0, -0.4, 0), Vec3(0.5, 0.5, 0.1), 0.5, 1, KernelSpec::poly(2));
    c.push_back({"sum", sum({a, b, point(Vec3(0.2, 0.3, 0), 0.4, -0.7)})});
    c.push_back({"max", max({a, b})});
    c.push_back({"min", min({a, b})});
    c.push_back({"difference", difference(a, b)});
    c.push_back({"max(sphere, cube)",
                 max({implicit(ImplicitShape::sphere(o, 0.6)),
                      implicit(ImplicitShape::cube(Vec3(0, 0, 0), Vec3(0.8, 0.8, 0.8)))})});
    c.push_back(
        {"transform, scale (0.2, 1, 4), point",
         a.transformed(Affine::rotation(Vec3(1, 1, 0), 30) * Affine::scaling(Vec3(0.2, 1, 4)))});
    c.push_back(
        {"transform, scale (5, 0.3, 1), segment",
         b.transformed(Affine::scaling(Vec3(5, 0.3, 1)) * Affine::rotation(Vec3(0, 1, 2), 70))});
    c.push_back(
        {"transform, scale (0.1, 2, 1), torus",
         implicit(ImplicitShape::torus(0.8, 0.25)).transformed(Affine::scaling(Vec3(0.1, 2, 1)))});
    c.push_back(
        {"nested transforms, sum",
         sum({a.scaled(Vec3(3, 1, 0.5)), b.scaled(Vec3(0.25, 2, 1)).rotated(Vec3(0, 0, 1), 45)})
             .transformed(Affine::scaling(Vec3(1, 0.3, 2)))});
    return c;
}

void sectionLipschitz(const Options& o) {
    const std::size_t n = count(o, 1000000);
    std::printf("\n### 3. Lipschitz audit\n\n");
    std::printf(
        "%zu points per row. Global: points uniform in the support box (the field is 0 outside; "
        "grown by 10%%) or, without compact support, in the solid's bounds (finite bounds only; "
        "Program::lipschitz() holds there; rows without either have no finite global bound and are "
        "audited per box in [-2, 2]^3 or their extent), |grad f| by Evaluator::valueAndGradient "
        "against "
        "Program::lipschitz(). Central differences: every 16th of those points, the long double "
        "reference (csg_reference.h) at +-1e-6 x scale on each axis. Per box: boxes of side "
        "10^U(-4, 0) x scale at uniform points (64 points in each), |grad f| against "
        "Evaluator::lipschitz(box). A violation is a ratio above 1 + 1e-9 (analytic) or 1 + "
        "1e-4 (differences).\n\n",
        n);
    std::printf(
        "| node | global bound | max ratio (analytic) | max ratio (differences) | per-box "
        "max ratio | violations | seconds |\n|---|---|---|---|---|---|---|\n");
    FailureLog failures;
    std::size_t allViolations = 0;
    for (const NamedTree& c : lipschitzCases()) {
        double t0 = now();
        Program prog = compile(c.tree);
        CsgReference ref(c.tree, prog.params());
        Real L = prog.lipschitz(), S = prog.scale();
        AABB dom = prog.support().isFinite()  ? grown(prog.support(), 0.1)
                   : prog.bounds().isFinite() ? prog.bounds()
                   : prog.extent().isFinite() ? grown(prog.extent(), 0.25)
                                              : AABB::around(Vec3::Zero(), 2);
        bool global = std::isfinite(L) && (prog.support().isFinite() || prog.bounds().isFinite());
        struct T {
            double ratio = 0, cdRatio = 0, boxRatio = 0;
            std::size_t violations = 0;
        } total;
        std::mutex mutex;
        Chunks chunks(n / 2, 4096);
        runThreads(o.threads, [&](int) {
            Evaluator ev(prog);
            T t;
            std::size_t b, e;
            while (chunks.take(b, e)) {
                for (std::size_t i = b; i < e; ++i) {
                    StressRng g(77, i);
                    Vec3 grad;
                    if (global) {
                        Vec3 p = g.inBox(dom.lo, dom.hi);
                        ev.valueAndGradient(p, grad);
                        double r = grad.norm() / L;
                        t.ratio = std::max(t.ratio, r);
                        if (!(r <= 1 + 1e-9)) {
                            ++t.violations;
                            failures.add(c.name + ": |grad f| = " + num17(grad.norm()) + " at " +
                                         vec17(p) + ", Program::lipschitz() = " + num17(L));
                        }
                        if (i % 16 == 0) {
                            LD h = 1e-6L * S, gc[3];
                            for (int k = 0; k < 3; ++k) {
                                Vec3 dk = Vec3::Zero();
                                dk[k] = 1;
                                Ray r2(p, dk);
                                gc[k] = (ref.onRay(r2, h) - ref.onRay(r2, -h)) / (2 * h);
                            }
                            double rc =
                                double(sqrtl(gc[0] * gc[0] + gc[1] * gc[1] + gc[2] * gc[2])) / L;
                            t.cdRatio = std::max(t.cdRatio, rc);
                            if (!(rc <= 1 + 1e-4)) {
                                ++t.violations;
                                failures.add(c.name + ": central differences " + num17(rc * L) +
                                             " at " + vec17(p) +
                                             ", Program::lipschitz() = " + num17(L));
                            }
                        }
                    }
                    // Per box: a box for every 64 points, drawn from the block's own stream
                    StressRng gb(78, i / 64);
                    Vec3 c0 = gb.inBox(dom.lo, dom.hi);
                    Real side = S * std::pow(10.0, gb.uniform(-4, 0));
                    AABB bx = AABB::around(c0, side / 2);
                    Real Lb = ev.lipschitz(bx);
                    Vec3 q = g.inBox(bx.lo, bx.hi);
                    ev.valueAndGradient(q, grad);
                    double rb = grad.norm() / Lb;
                    t.boxRatio = std::max(t.boxRatio, std::isfinite(rb) ? rb : 0.0);
                    if (!(grad.norm() <= Lb * (1 + 1e-9))) {
                        ++t.violations;
                        failures.add(c.name + ": |grad f| = " + num17(grad.norm()) + " at " +
                                     vec17(q) + " in box " + vec17(bx.lo) + " .. " + vec17(bx.hi) +
                                     ", Evaluator::lipschitz(box) = " + num17(Lb));
                    }
                }
            }
            std::lock_guard<std::mutex> lock(mutex);
            total.ratio = std::max(total.ratio, t.ratio);
            total.cdRatio = std::max(total.cdRatio, t.cdRatio);
            total.boxRatio = std::max(total.boxRatio, t.boxRatio);
            total.violations += t.violations;
        });
        allViolations += total.violations;
        if (global)
            std::printf("| %s | %.4g | %.6f | %.6f | %.6f | %zu | %.1f |\n", c.name.c_str(), L,
                        total.ratio, total.cdRatio, total.boxRatio, total.violations, now() - t0);
        else
            std::printf("| %s | %g (unbounded) | - | - | %.6f | %zu | %.1f |\n", c.name.c_str(), L,
                        total.boxRatio, total.violations, now() - t0);
        std::fflush(stdout);
    }
    std::printf("\nViolations in all: %zu.\n", allViolations);
    failures.print();
}

// ---------------------------------------------------------------------------------------
// 4. Secondary rays from offset origins

void sectionOffsets(const Options& o) {
    const double scales[] = {1e-6, 1e-3, 1, 1e3, 1e6};
    const std::size_t perScale = count(o, 40000);
    const LD kNear = 1e-4L;
    std::printf("\n### 4. Secondary rays from offset origins\n\n");
    std::printf(
        "Primary rays as in section 1 (%zu per case and scale); at each hit, 4 secondary rays "
        "with origin BlobIntersector::offsetOrigin(hit, d) (the renderer's shadow-ray origin): "
        "3 towards random directions with d.n > 0 (shadow rays, anyHit and closestHit), 1 with "
        "d.n < 0 (into the solid, closestHit). Near hits: a secondary hit within %.0Le x scale "
        "of its origin; real if the reference g changes sign within 1e-6 x scale of it (as "
        "in section 1), else a self-hit. Any-hit near: anyHit on (0, that distance), outward "
        "rays only. Wrong side: the reference g at the offset origin has the sign of the "
        "side the ray leaves.\n\n",
        perScale, kNear);
    std::printf(
        "| case | scale | primary hits | secondary rays | near hits, real | self-hits | "
        "any-hit near | wrong side |\n|---|---|---|---|---|---|---|---|\n");
    FailureLog failures;
    std::size_t allSelf = 0, allSecondary = 0;
    std::vector<NamedTree> cases = rayCases();
    for (std::size_t ci = 0; ci < cases.size(); ++ci) {
        if (cases[ci].name.find(o.only_case) == std::string::npos) continue;
        for (double scale : scales) {
            ScaledCase sc(cases[ci].tree, scale);
            const Program& prog = sc.prog;
            const CsgReference& ref = sc.ref;
            const AABB& box = sc.box;
            const Real L = prog.scale();
            std::size_t hits = 0, secondary = 0, self = 0, anyNear = 0, wrong = 0, real = 0;
            std::mutex mutex;
            Chunks chunks(perScale, 512);
            runThreads(o.threads, [&](int) {
                BlobIntersector isect(prog);
                std::size_t th = 0, ts = 0, tself = 0, tany = 0, twrong = 0, treal = 0;
                std::size_t b, e;
                while (chunks.take(b, e)) {
                    for (std::size_t i = b; i < e; ++i) {
                        StressRng g(5000 + ci * 10 + std::size_t(std::log10(scale) + 6), i);
                        Ray r = stressRay(g, box, L);
                        BlobHit h;
                        if (!isect.closestHit(r, 0, kInfinity, h)) continue;
                        ++th;
                        for (int k = 0; k < 4; ++k) {
                            Vec3 d = g.unitVector();
                            bool outward = k < 3;
                            if ((d.dot(h.n) > 0) != outward) d = -d;
                            if (d.dot(h.n) == 0) continue;
                            Ray s(BlobIntersector::offsetOrigin(h, d), d);
                            ++ts;
                            LD g0 = ref.g(s.o);
                            // Outward rays leave the solid: their origin must be outside (g < 0)
                            if (outward ? g0 > 0 : g0 < 0) ++twrong;
                            BlobHit h2;
                            bool got = isect.closestHit(s, 0, kInfinity, h2);
                            bool near = got && LD(h2.t) <= kNear * L;
                            if (near && signChangeNear(ref, s, LD(h2.t), kMatch * L / s.d.norm())) {
                                ++treal;  // a real crossing next to the origin
                            } else if (near) {
                                ++tself;
                                failures.add(
                                    fmt("%s at scale %g: primary o = ", cases[ci].name.c_str(),
                                        scale) +
                                    vec17(r.o) + ", d = " + vec17(r.d) +
                                    "; secondary o = " + vec17(s.o) + ", d = " + vec17(d) +
                                    ", hit t = " + num17(h2.t) + fmt(", g(origin) = %.3Le", g0));
                            }
                            if (outward && isect.anyHit(s, 0, double(kNear * L))) ++tany;
                        }
                    }
                }
                std::lock_guard<std::mutex> lock(mutex);
                hits += th, secondary += ts, self += tself, anyNear += tany, wrong += twrong;
                real += treal;
            });
            allSelf += self, allSecondary += secondary;
            std::printf("| %s | %g | %zu | %zu | %zu | %zu | %zu | %zu |\n", cases[ci].name.c_str(),
                        scale, hits, secondary, real, self, anyNear, wrong);
            std::fflush(stdout);
        }
    }
    std::printf("\nSecondary rays %zu, self-hits %zu.\n", allSecondary, allSelf);
    failures.print();
}

// ---------------------------------------------------------------------------------------
// Child processes

struct RunResult {
    int status = 0;  ///< exit status, or -1 if killed by a signal
    int signal = 0;
    double seconds = 0;
    long maxRssKb = 0;
    std::string err;  ///< standard error
};

/// Runs @p args (argv[0] the program) with stdin from @p in (or /dev/null), stdout to
/// @p out (or /dev/null), stderr captured.
RunResult runProcess(const std::vector<std::string>& args, const std::string& dir,
                     const std::string& in = "", const std::string& out = "") {
    std::string errPath = dir + "/stress_stderr.txt";
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, in.empty() ? "/dev/null" : in.c_str(), O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 1, out.empty() ? "/dev/null" : out.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    RunResult r;
    double t0 = now();
    pid_t pid;
    if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) {
        r.status = 127;
        posix_spawn_file_actions_destroy(&fa);
        return r;
    }
    posix_spawn_file_actions_destroy(&fa);
    int st = 0;
    struct rusage ru;
    wait4(pid, &st, 0, &ru);
    r.seconds = now() - t0;
    r.maxRssKb = ru.ru_maxrss;
    if (WIFSIGNALED(st)) {
        r.status = -1;
        r.signal = WTERMSIG(st);
    } else {
        r.status = WEXITSTATUS(st);
    }
    std::ifstream f(errPath, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    r.err = ss.str();
    return r;
}

bool exists(const std::string& path) {
    struct stat st;
    return ::stat(path.c_str(), &st) == 0;
}

void writeFile(const std::string& path, const std::string& text) {
    std::ofstream f(path, std::ios::binary);
    f << text;
}

std::size_t lineCount(const std::string& s) {
    if (s.empty()) return 0;
    std::size_t n = std::size_t(std::count(s.begin(), s.end(), '\n'));
    return s.back() == '\n' ? n : n + 1;
}

// ---------------------------------------------------------------------------------------
// 5. Bad inputs through the command line

struct BadCase {
    std::string group, name;
    std::vector<std::string> args;  ///< after the executable
    std::string stdinPath;
    std::string output;  ///< must not exist afterwards ("" : none)
};

void sectionBadInput(const Options& o) {
    std::printf("\n### 5. Bad inputs through the command line\n\n");
    const std::string d = o.dir + "/stress_bad";
    ::mkdir(d.c_str(), 0755);
    const std::string good = d + "/good.json";
    writeFile(
        good,
        R"({"root": {"type": "sum", "children": [{"type": "point", "center": [0,0,0], "radius": 1}, {"type": "point", "center": [0.6,0,0], "radius": 0.8}]}})");
    std::vector<BadCase> cases;
    const std::string out = d + "/out.ply";
    // Scenes of tests/scene/bad_cases.h, meshed
    int idx = 0;
#define BLOBTREE_STRESS_BAD(name, json, path, reason)                            \
    {                                                                            \
        std::string f = d + "/bad_" + std::to_string(idx++) + ".json";           \
        writeFile(f, json);                                                      \
        cases.push_back({"scene (bad_cases.h)",                                  \
                         name,                                                   \
                         {"mesh", f, "-o", out, "--resolution", "8", "--quiet"}, \
                         "",                                                     \
                         out});                                                  \
    }
    BLOBTREE_BAD_SCENES(BLOBTREE_STRESS_BAD)
#undef BLOBTREE_STRESS_BAD
    // Values and structure
    const std::pair<const char*, std::string> scenes[] = {
        {"negative radius in a deep child",
         R"({"root": {"type": "max", "children": [{"type": "sum", "children": [{"type": "point", "center": [0,0,0], "radius": -0.5}]}]}})"},
        {"negative torus minor", R"({"root": {"type": "torus", "major": 1, "minor": -0.2}})"},
        {"negative sphere radius",
         R"({"root": {"type": "sphere", "center": [0,0,0], "radius": -1}})"},
        {"NaN string as number",
         R"({"root": {"type": "point", "center": [0,0,0], "radius": "NaN"}})"},
        {"-Infinity literal",
         R"({"root": {"type": "point", "center": [0,0,-Infinity], "radius": 1}})"},
        {"huge exponent", R"({"root": {"type": "point", "center": [0,0,0], "radius": 1e-400}})"},
        {"cube lo above hi", R"({"root": {"type": "cube", "lo": [1,1,1], "hi": [0,0,0]}})"},
        {"non-coplanar polygon",
         R"({"root": {"type": "polygon", "vertices": [[0,0,0],[1,0,0],[1,1,0],[0,1,1]], "radius": 0.5}})"},
        {"polygon with 2 vertices",
         R"({"root": {"type": "polygon", "vertices": [[0,0,0],[1,0,0]], "radius": 0.5}})"},
        {"collinear polygon",
         R"({"root": {"type": "polygon", "vertices": [[0,0,0],[1,0,0],[2,0,0],[3,0,0]], "radius": 0.5}})"},
        {"circle zero normal",
         R"({"root": {"type": "circle", "center": [0,0,0], "normal": [0,0,0], "circle_radius": 1, "radius": 0.3}})"},
        {"three-ref cycle",
         R"({"definitions": {"a": {"type": "ref", "name": "b"}, "b": {"type": "ref", "name": "c"}, "c": {"type": "max", "children": [{"type": "ref", "name": "a"}]}}, "root": {"type": "ref", "name": "a"}})"},
        {"ref to itself at the root",
         R"({"definitions": {"a": {"type": "ref", "name": "a"}}, "root": {"type": "ref", "name": "a"}})"},
        {"scale NaN string",
         R"({"root": {"type": "transform", "scale": [1,"nan",1], "child": {"type": "sphere", "center": [0,0,0], "radius": 1}}})"},
        {"nearly singular scale 1e-300",
         R"({"root": {"type": "transform", "scale": [1,1e-300,1], "child": {"type": "sphere", "center": [0,0,0], "radius": 1}}})"},
        {"image width 0",
         R"({"root": {"type": "sphere", "center": [0,0,0], "radius": 1}, "image": {"width": 0, "height": 10}})"},
        {"camera eye at target",
         R"({"root": {"type": "sphere", "center": [0,0,0], "radius": 1}, "camera": {"eye": [0,0,0], "target": [0,0,0], "up": [0,1,0], "fov_deg": 40}})"},
        {"fov 180",
         R"({"root": {"type": "sphere", "center": [0,0,0], "radius": 1}, "camera": {"eye": [0,0,5], "target": [0,0,0], "up": [0,1,0], "fov_deg": 180}})"},
        {"root is null", R"({"root": null})"},
        {"nesting 2000 arrays", std::string(2000, '[') + std::string(2000, ']')},
        {"binary garbage", std::string("\x00\x01\x02\xff\xfe{", 6)},
    };
    for (const auto& s : scenes) {
        std::string f = d + "/bad_" + std::to_string(idx++) + ".json";
        writeFile(f, s.second);
        cases.push_back(
            {"scene (values, refs)",
             s.first,
             {"render", f, "-o", d + "/out.png", "--width", "16", "--height", "16", "--quiet"},
             "",
             d + "/out.png"});
    }
    // Truncated JSON: every example scene cut at 8 places
    for (const char* ex :
         {"bracket.json", "csg_instances.json", "default.json", "figure.json", "molecule.json"}) {
        std::ifstream in(std::string(BLOBTREE_BENCH_DIR) + "/../../examples/scenes/" + ex,
                         std::ios::binary);
        std::stringstream ss;
        ss << in.rdbuf();
        std::string text = ss.str();
        if (text.empty()) continue;
        for (int k = 1; k <= 8; ++k) {
            std::size_t cut = text.size() * k / 9;
            std::string f = d + "/bad_" + std::to_string(idx++) + ".json";
            writeFile(f, text.substr(0, cut));
            cases.push_back({"truncated JSON",
                             fmt("%s cut at byte %zu", ex, cut),
                             {"mesh", f, "-o", out, "--resolution", "8", "--quiet"},
                             "",
                             out});
        }
    }
    // CSV rows of eval and trace
    const std::pair<const char*, const char*> pointRows[] = {
        {"two columns", "1,2\n"},
        {"four columns", "1,2,3,4\n"},
        {"letters after a good row", "0,0,0\na,b,c\n"},
        {"nan", "nan,0,0\n"},
        {"inf", "0,inf,0\n"},
        {"overflow", "1e400,0,0\n"},
        {"empty field", "1,,3\n"},
        {"trailing comma", "1,2,3,\n"},
        {"garbage after a number", "1x,2,3\n"},
        {"good row then bad row", "0,0,0\n1,2\n"},
        {"semicolons after a good row", "0,0,0\n1;2;3\n"},
        {"row of spaces after a good row", "0,0,0\n  ,  ,  \n"}};
    for (const auto& row : pointRows) {
        std::string f = d + "/points_" + std::to_string(idx++) + ".csv";
        writeFile(f, row.second);
        std::string o1 = d + "/eval_out.csv";
        cases.push_back({"eval CSV", row.first, {"eval", good, "--points", f, "-o", o1}, "", o1});
        cases.push_back({"eval CSV (stdin)", row.first, {"eval", good, "--points", "-"}, f, ""});
    }
    const std::pair<const char*, const char*> rayRows[] = {
        {"five columns", "0,0,5,0,0\n"},
        {"seven columns", "0,0,5,0,0,-1,0\n"},
        {"zero direction", "0,0,5,0,0,0\n"},
        {"nan direction", "0,0,5,0,nan,-1\n"},
        {"inf origin", "inf,0,5,0,0,-1\n"},
        {"letters after a good row", "0,0,5,0,0,-1\no,o,o,d,d,d\n"},
        {"bad second row", "0,0,5,0,0,-1\n0,0,5\n"},
        {"1e400", "0,0,1e400,0,0,-1\n"}};
    for (const auto& row : rayRows) {
        std::string f = d + "/rays_" + std::to_string(idx++) + ".csv";
        writeFile(f, row.second);
        std::string o1 = d + "/trace_out.csv";
        cases.push_back({"trace CSV", row.first, {"trace", good, "--rays", f, "-o", o1}, "", o1});
    }
    // Options and outputs
    const std::string png = d + "/o.png", ply = d + "/o.ply";
    ::mkdir((d + "/adir").c_str(), 0755);
    ::mkdir((d + "/readonly").c_str(), 0555);
    std::vector<std::pair<std::string, std::vector<std::string>>> opts = {
        {"missing scene file", {"render", d + "/nonexistent.json", "-o", png, "--quiet"}},
        {"scene is a directory", {"render", d, "-o", png, "--quiet"}},
        {"output in a missing directory",
         {"render", good, "-o", d + "/missing/o.png", "--width", "8", "--height", "8", "--quiet"}},
        {"output is a directory",
         {"mesh", good, "-o", d + "/adir", "--resolution", "8", "--quiet"}},
        {"output under /proc", {"mesh", good, "-o", "/proc/o.ply", "--resolution", "8", "--quiet"}},
        {"unknown mesh extension",
         {"mesh", good, "-o", d + "/o.xyz", "--resolution", "8", "--quiet"}},
        {"render width 0", {"render", good, "-o", png, "--width", "0", "--height", "8", "--quiet"}},
        {"render width -5",
         {"render", good, "-o", png, "--width", "-5", "--height", "8", "--quiet"}},
        {"render width 1e9",
         {"render", good, "-o", png, "--width", "1000000000", "--height", "8", "--quiet"}},
        {"render threads -1", {"render", good, "-o", png, "--threads", "-1", "--quiet"}},
        {"mesh voxel size nan", {"mesh", good, "-o", ply, "--voxel-size", "nan", "--quiet"}},
        {"mesh voxel size -1", {"mesh", good, "-o", ply, "--voxel-size", "-1", "--quiet"}},
        {"mesh voxel size 1e-9 (too many voxels)",
         {"mesh", good, "-o", ply, "--voxel-size", "1e-9", "--quiet"}},
        {"mesh resolution -3", {"mesh", good, "-o", ply, "--resolution", "-3", "--quiet"}},
        {"mesh resolution letters", {"mesh", good, "-o", ply, "--resolution", "ten", "--quiet"}},
        {"unknown option", {"mesh", good, "-o", ply, "--resolutoin", "8", "--quiet"}},
        {"unknown subcommand", {"polish", good}},
        {"verify missing mesh file", {"verify", good, "--mesh", d + "/nonexistent.ply"}},
        {"verify mesh is a scene file", {"verify", good, "--mesh", good}},
        {"verify truncated PLY", {"verify", good, "--mesh", d + "/trunc.ply"}},
        {"verify OBJ face index 0", {"verify", good, "--mesh", d + "/zero.obj"}},
        {"verify OBJ face index out of range", {"verify", good, "--mesh", d + "/range.obj"}},
        {"verify OFF negative count", {"verify", good, "--mesh", d + "/neg.off"}},
        {"verify STL empty", {"verify", good, "--mesh", d + "/empty.stl"}},
        {"time not a number", {"info", good, "--time", "soon"}},
    };
    // Permissions do not stop root: the read-only directory case runs only for other users
    if (::geteuid() != 0)
        opts.push_back(
            {"output in a read-only directory",
             {"mesh", good, "-o", d + "/readonly/o.ply", "--resolution", "8", "--quiet"}});
    writeFile(d + "/trunc.ply",
              "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty "
              "float y\nproperty float z\nelement face 1\nproperty list uchar int "
              "vertex_indices\nend_header\n\x01\x02");
    writeFile(d + "/zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
    writeFile(d + "/range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
    writeFile(d + "/neg.off", "OFF\n-3 1 0\n");
    writeFile(d + "/empty.stl", "");
    for (auto& op : opts) {
        std::string output;
        for (std::size_t k = 0; k + 1 < op.second.size(); ++k)
            if (op.second[k] == "-o") output = op.second[k + 1];
        if (output == d + "/adir") output.clear();  // the directory itself stays
        cases.push_back({"options and outputs", op.first, op.second, "", output});
    }

    struct Group {
        std::string name;
        std::size_t tried = 0, refused = 0;
    };
    std::vector<Group> groups;
    std::vector<std::string> bad;
    double t0 = now();
    for (const BadCase& c : cases) {
        if (!c.output.empty()) ::unlink(c.output.c_str());
        std::vector<std::string> args = {o.cli};
        args.insert(args.end(), c.args.begin(), c.args.end());
        RunResult r = runProcess(args, d, c.stdinPath);
        bool noFile = c.output.empty() || !exists(c.output);
        std::size_t lines = lineCount(r.err);
        bool ok = r.status == 2 && lines == 1 && noFile;
        auto gi = std::find_if(groups.begin(), groups.end(),
                               [&](const Group& g) { return g.name == c.group; });
        if (gi == groups.end()) gi = groups.insert(groups.end(), Group{c.group});
        ++gi->tried;
        if (ok) {
            ++gi->refused;
        } else {
            std::string e = r.err.substr(0, 300);
            for (char& ch : e)
                if (ch == '\n')
                    ch = ' ';
                else if (ch == '|')
                    ch = '/';
            bad.push_back(fmt("%s / %s: ", c.group.c_str(), c.name.c_str()) +
                          (r.status < 0 ? fmt("signal %d", r.signal) : fmt("exit %d", r.status)) +
                          fmt(", %zu stderr lines", lines) + (noFile ? "" : ", output file left") +
                          ": `" + e + "`");
        }
        if (!c.output.empty()) ::unlink(c.output.c_str());
    }
    ::chmod((d + "/readonly").c_str(), 0755);
    std::printf(
        "Each case runs `%s` as a child process (stdin /dev/null unless the case reads it). "
        "Refused properly: exit status 2, exactly one line on stderr, no file at the output "
        "path, no signal. Scenes are meshed (`mesh -o out.ply --resolution 8`) or rendered "
        "(`render -o out.png --width 16 --height 16`); the good scene of the CSV and option "
        "cases is two points.\n\n",
        o.cli.c_str());
    if (::geteuid() == 0)
        std::printf(
            "Run as root, which permissions do not stop: the read-only directory case "
            "is left out.\n\n");
    std::printf("| inputs | tried | refused properly | not |\n|---|---|---|---|\n");
    std::size_t tried = 0, refused = 0;
    for (const Group& g : groups) {
        std::printf("| %s | %zu | %zu | %zu |\n", g.name.c_str(), g.tried, g.refused,
                    g.tried - g.refused);
        tried += g.tried, refused += g.refused;
    }
    std::printf("| **all** | %zu | %zu | %zu |\n", tried, refused, tried - refused);
    std::printf("\n%.1f s.\n", now() - t0);
    if (!bad.empty()) {
        std::printf("\nNot refused properly:\n\n");
        for (const std::string& s : bad) std::printf("- %s\n", s.c_str());
    }
}

// ---------------------------------------------------------------------------------------
// 6. Large inputs

/// Runs @p work in a forked child; its lines (written to the pipe fd given to it) are
/// returned with the child's peak resident memory.
struct ForkResult {
    std::string text;
    long maxRssKb = 0;
    int status = 0;
    double seconds = 0;
};
ForkResult inChild(const std::function<void(FILE*)>& work) {
    int fds[2];
    ForkResult r;
    if (pipe(fds) != 0) return r;
    std::fflush(stdout);
    double t0 = now();
    pid_t pid = fork();
    if (pid == 0) {
        ::close(fds[0]);
        FILE* f = fdopen(fds[1], "w");
        try {
            work(f);
        } catch (const std::exception& e) {
            std::fprintf(f, "exception: %s\n", e.what());
        }
        std::fclose(f);
        _exit(0);
    }
    ::close(fds[1]);
    char buf[4096];
    ssize_t k;
    while ((k = ::read(fds[0], buf, sizeof buf)) > 0) r.text.append(buf, std::size_t(k));
    ::close(fds[0]);
    int st = 0;
    struct rusage ru;
    wait4(pid, &st, 0, &ru);
    r.seconds = now() - t0;
    r.maxRssKb = ru.ru_maxrss;
    r.status = WIFSIGNALED(st) ? -WTERMSIG(st) : WEXITSTATUS(st);
    return r;
}

long selfRssKb() {
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_maxrss;
}

/// Stage lines of a child: name | seconds | peak RSS so far.
void stage(FILE* f, const char* name, double t0, const std::string& result) {
    std::fprintf(f, "| %s | %.2f | %.0f | %s |\n", name, now() - t0, selfRssKb() / 1024.0,
                 result.c_str());
    std::fflush(f);
}

void libraryStages(FILE* f, const Tree& tree, int meshResolution, std::size_t evals) {
    double t = now();
    Program prog = compile(tree);
    stage(f, "compile", t,
          fmt("%zu clauses, %zu primitives", prog.stats().clauses, prog.stats().primitives));
    t = now();
    Evaluator ev(prog);
    AABB box = solidBox(prog);
    StressRng g(9, 0);
    double s = 0;
    for (std::size_t i = 0; i < evals; ++i) s += ev.value(g.inBox(box.lo, box.hi));
    stage(f, fmt("evaluate %zu points", evals).c_str(), t, fmt("mean f %.4g", s / double(evals)));
    t = now();
    BlobIntersector isect(prog);
    std::size_t hits = 0;
    for (int i = 0; i < 100; ++i) {
        Ray r(box.center() + box.diagonal() * g.unitVector(), Vec3::Zero());
        r.d = (g.inBox(box.lo, box.hi) - r.o).normalized();
        BlobHit h;
        hits += isect.closestHit(r, 0, kInfinity, h);
    }
    stage(f, "trace 100 rays", t, fmt("%zu hits", hits));
    t = now();
    MarchingCubesOptions mo;
    mo.grid.resolution = meshResolution;
    mo.grid.threads = 2;
    IndexedMesh m = marchingCubes(prog, mo);
    MeshTopology topo = analyzeMesh(m);
    stage(f, fmt("mesh, resolution %d", meshResolution).c_str(), t,
          fmt("%zu triangles, %zu boundary edges", m.triangles.size(), topo.boundaryEdges));
}

/// The exit status of @p r, or the signal that ended it.
std::string statusText(const RunResult& r) {
    return r.status < 0 ? fmt("signal %d", r.signal) : fmt("%d", r.status);
}

/// The first 200 characters of @p err on one line.
std::string oneLine(const std::string& err) {
    std::string e = err.substr(0, 200);
    std::replace(e.begin(), e.end(), '\n', ' ');
    return e;
}

/// Runs each of @p cmds (blobtree's arguments) and prints a row of a table: exit, wall time,
/// the child's peak resident memory and its standard error.
void commandTable(const Options& o, const std::string& dir,
                  const std::vector<std::vector<std::string>>& cmds) {
    std::printf("| command | exit | seconds | peak RSS (MiB) | stderr |\n|---|---|---|---|---|\n");
    for (const auto& c : cmds) {
        std::vector<std::string> args = {o.cli};
        args.insert(args.end(), c.begin(), c.end());
        RunResult r = runProcess(args, dir);
        std::printf("| `blobtree %s` | %s | %.2f | %.0f | %s |\n", c[0].c_str(),
                    statusText(r).c_str(), r.seconds, r.maxRssKb / 1024.0, oneLine(r.err).c_str());
    }
}

void sectionLarge(const Options& o) {
    std::printf("\n### 6. Large inputs\n\n");
    const std::string d = o.dir + "/stress_large";
    ::mkdir(d.c_str(), 0755);
    const std::size_t depth = o.quick ? 1000 : 100000;
    const std::size_t prims = o.quick ? 100000 : 10000000;
    std::printf(
        "Each block runs in a child process; peak RSS is the child's (getrusage / "
        "wait4), in MiB, cumulative over its stages.\n\n");
    // (a) deep tree, library
    std::printf(
        "**A %zu-deep tree** (alternating sum(point, ...) and transform(translate "
        "1e-7, ...) nodes, %zu points in [-1, 1]^3, R 0.1), library:\n\n",
        depth, depth / 2);
    std::printf("| stage | seconds | peak RSS (MiB) | result |\n|---|---|---|---|\n");
    ForkResult fr = inChild([&](FILE* f) {
        double t = now();
        StressRng g(3, 0);
        Tree tree = point(Vec3::Zero(), 0.3);
        for (std::size_t i = 1; i < depth; ++i) {
            if (i % 2)
                tree = sum({point(rvec(g, 1), 0.1, 1), tree});
            else
                tree = tree.translated(Vec3(1e-7, 0, 0));
        }
        stage(f, "build", t, fmt("depth %llu", (unsigned long long)describe(tree).depth));
        libraryStages(f, tree, 32, 1000);
    });
    std::printf("%s", fr.text.c_str());
    std::printf("| **child** | %.2f | %.0f | exit %d |\n\n", fr.seconds, fr.maxRssKb / 1024.0,
                fr.status);
    // (a') deep tree, command line
    {
        std::string path = d + "/deep.json";
        {
            std::ofstream f(path);
            StressRng g(3, 0);
            f << "{\"root\": ";
            for (std::size_t i = 1; i < depth; ++i) {
                if (i % 2) {
                    Vec3 c = rvec(g, 1);
                    f << "{\"type\": \"sum\", \"children\": [{\"type\": \"point\", \"center\": ["
                      << c.x() << "," << c.y() << "," << c.z() << "], \"radius\": 0.1}, ";
                } else {
                    f << "{\"type\": \"transform\", \"translate\": [1e-7,0,0], \"child\": ";
                }
            }
            f << "{\"type\": \"point\", \"center\": [0,0,0], \"radius\": 0.3}";
            for (std::size_t i = 1; i < depth; ++i) f << (i % 2 ? "]}" : "}");
            f << "}\n";
        }
        std::printf("The same tree as a scene file through the command line:\n\n");
        commandTable(o, d,
                     {{"info", path},
                      {"mesh", path, "-o", d + "/deep.ply", "--resolution", "32", "--quiet",
                       "--threads", "2"},
                      {"render", path, "-o", d + "/deep.png", "--width", "64", "--height", "64",
                       "--quiet", "--threads", "2"}});
        ::unlink(path.c_str());
        ::unlink((d + "/deep.ply").c_str());
        ::unlink((d + "/deep.png").c_str());
    }
    // (b) many primitives
    std::printf(
        "\n**%zu primitives** (points with the wyvill kernel, centres uniform in [-1, "
        "1]^3, R 0.02 x (10^7 / n)^(1/3), strength 0.05, under one sum), library:\n\n",
        prims);
    std::printf("| stage | seconds | peak RSS (MiB) | result |\n|---|---|---|---|\n");
    fr = inChild([&](FILE* f) {
        double t = now();
        StressRng g(4, 0);
        Real R = 0.02 * std::cbrt(1e7 / double(prims));
        std::vector<Tree> c;
        c.reserve(prims);
        for (std::size_t i = 0; i < prims; ++i) c.push_back(point(rvec(g, 1), R, 0.05));
        Tree tree = sum(std::move(c));
        stage(f, "build", t, fmt("%zu points", prims));
        libraryStages(f, tree, 64, 100000);
    });
    std::printf("%s", fr.text.c_str());
    std::printf("| **child** | %.2f | %.0f | exit %d |\n", fr.seconds, fr.maxRssKb / 1024.0,
                fr.status);
    // (b') loading many primitives from a file
    {
        std::size_t n = prims / 100;
        std::string path = d + "/many.json";
        {
            std::ofstream f(path);
            StressRng g(4, 0);
            f.precision(9);
            f << "{\"root\": {\"type\": \"sum\", \"children\": [";
            Real R = 0.02 * std::cbrt(1e7 / double(n));
            for (std::size_t i = 0; i < n; ++i) {
                Vec3 c = rvec(g, 1);
                f << (i ? ",\n" : "") << "{\"type\": \"point\", \"center\": [" << c.x() << ","
                  << c.y() << "," << c.z() << "], \"radius\": " << R << ", \"strength\": 0.05}";
            }
            f << "]}}\n";
        }
        std::printf("\n%zu points as a scene file (%.0f MB) through the command line:\n\n", n,
                    double(std::ifstream(path, std::ios::ate | std::ios::binary).tellg()) / 1e6);
        commandTable(o, d,
                     {{"info", path},
                      {"mesh", path, "-o", d + "/many.ply", "--resolution", "64", "--quiet",
                       "--threads", "2"}});
        ::unlink(path.c_str());
        ::unlink((d + "/many.ply").c_str());
    }
    // (c) large images
    {
        std::string path = d + "/sphere.json";
        writeFile(
            path,
            R"({"root": {"type": "sphere", "center": [0,0,0], "radius": 1}, "camera": {"eye": [0,0,4], "target": [0,0,0], "up": [0,1,0], "fov_deg": 40}, "lights": [{"type": "point", "position": [5,5,5], "intensity": 1.0}]})");
        std::printf(
            "\n**Large images**: `blobtree render` of one implicit sphere with a point "
            "light (shadows), --threads 2:\n\n");
        std::printf(
            "| size | exit | seconds | peak RSS (MiB) | PNG (MB) | stderr "
            "|\n|---|---|---|---|---|---|\n");
        std::vector<std::pair<int, int>> sizes = {{4096, 4096}, {16384, 16384}};
        if (o.quick) sizes = {{1024, 1024}, {4096, 4096}};
        for (auto wh : sizes) {
            std::string png = d + "/big.png";
            ::unlink(png.c_str());
            RunResult r =
                runProcess({o.cli, "render", path, "-o", png, "--width", std::to_string(wh.first),
                            "--height", std::to_string(wh.second), "--threads", "2", "--quiet"},
                           d);
            double mb =
                exists(png)
                    ? double(std::ifstream(png, std::ios::ate | std::ios::binary).tellg()) / 1e6
                    : 0;
            std::printf("| %d x %d | %s | %.2f | %.0f | %.1f | %s |\n", wh.first, wh.second,
                        statusText(r).c_str(), r.seconds, r.maxRssKb / 1024.0, mb,
                        oneLine(r.err).c_str());
            std::fflush(stdout);
            ::unlink(png.c_str());
        }
        ::unlink(path.c_str());
    }
}

}  // namespace

int main(int argc, char** argv) {
    // Line-buffered, so that the rows printed so far survive a crash of a later section
    std::setvbuf(stdout, nullptr, _IOLBF, 0);
    Options o;
    std::string cmdline = "bench_stress";
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        cmdline += " " + a;
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "bench_stress: %s needs a value\n", a.c_str());
                std::exit(2);
            }
            cmdline += std::string(" ") + argv[i + 1];
            return argv[++i];
        };
        if (a == "--quick")
            o.quick = true;
        else if (a == "--only")
            o.only = value();
        else if (a == "--threads")
            o.threads = std::max(1, std::atoi(value().c_str()));
        else if (a == "--blobtree")
            o.cli = value();
        else if (a == "--dir")
            o.dir = value();
        else if (a == "--case")
            o.only_case = value();
        else if (a == "--rays") {
            std::string v = value();
            char* end = nullptr;
            unsigned long long n = std::strtoull(v.c_str(), &end, 10);
            if (*end || n < 5 || v[0] == '-') {
                std::fprintf(stderr, "bench_stress: --rays needs a count of at least 5, not \"%s\"\n",
                             v.c_str());
                return 2;
            }
            o.raysPerCase = std::size_t(n);
        }
        else {
            std::fprintf(
                stderr,
                "usage: bench_stress [--quick] [--only rays|meshes|lipschitz|offsets|"
                "badinput|large] [--case NAME] [--threads N] [--blobtree PATH] [--dir DIR] "
                "[--rays N]\n");
            return 2;
        }
    }
    const char* sections[] = {"rays", "meshes", "lipschitz", "offsets", "badinput", "large"};
    if (!o.only.empty() &&
        std::find(std::begin(sections), std::end(sections), o.only) == std::end(sections)) {
        std::fprintf(stderr, "bench_stress: unknown section \"%s\"\n", o.only.c_str());
        return 2;
    }
    std::time_t tt = std::time(nullptr);
    char date[64];
    std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&tt));
    std::printf("Command: `%s` (%d threads)\n\nBuild: %s\n\nDate: %s\n", cmdline.c_str(), o.threads,
                BLOBTREE_BENCH_FLAGS, date);
    double t0 = now();
    auto want = [&](const char* s) { return o.only.empty() || o.only == s; };
    if (want("rays")) sectionRays(o);
    if (want("meshes")) sectionMeshes(o);
    if (want("lipschitz")) sectionLipschitz(o);
    if (want("offsets")) sectionOffsets(o);
    if (want("badinput")) sectionBadInput(o);
    if (want("large")) sectionLarge(o);
    std::printf("\nTotal: %.0f s.\n", now() - t0);
    return 0;
}
