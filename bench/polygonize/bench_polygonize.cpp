// Meshing: time against error for our marching cubes (straight from the field, sparse blocks)
// and OpenVDB's volumeToMesh on our sparse grid, against the baseline of sampling the bounding
// box densely and calling volumeToMesh, and optionally Blender 3.4's metaball polygonizer on
// the same scene (the same field: Blender's ball is s (1 - d^2 / R^2)^3, our `poly` kernel
// with exponent 3).
//
// Scene: N balls (default 1000), centres uniform in [-1, 1]^3 (seed 1), radius R = 0.2,
// strength 2, iso 0.6 (Blender's defaults for stiffness and threshold).
//
// For each voxel size h (default 0.08, 0.04, 0.02) and method:
//   triangles; time (best of --reps runs; sampling included) on all threads and on one thread;
//   distance of the vertices to the surface (projection along the gradient, max and mean);
//   Hausdorff distance to a fine reference (our marching cubes at h_min / 2, whose vertices lie
//   on the surface): max over the mesh's vertices and triangle centroids of the distance to the
//   reference mesh, and over the reference's vertices and centroids of the distance to the mesh.
// Prints a Markdown table and writes a CSV file.
//
// Usage: bench_polygonize [--quick] [--balls N] [--h a,b,c] [--reps n] [--csv FILE]
//                         [--blender] [--blender-exe PATH]

#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/polygonize/mesh_bvh.h>
#include <blobtree/polygonize/openmesh/mesh_io.h>
#include <blobtree/polygonize/sampling.h>
#include <blobtree/polygonize/verify.h>
#include <blobtree/polygonize/vdb/grid.h>
#include <blobtree/polygonize/vdb/vdb.h>
#include <blobtree/tree/tree.h>

#include <openvdb/tools/Dense.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using namespace blobtree;

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct BallScene {
    std::vector<Vec3> centres;
    Real radius = 0.2, strength = 2, iso = 0.6;
    Tree tree;
    Program program;
};

BallScene makeScene(int n) {
    BallScene s;
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<Real> u(-1, 1);
    std::vector<Tree> balls;
    for (int i = 0; i < n; ++i) {
        Vec3 c(u(rng), u(rng), u(rng));
        s.centres.push_back(c);
        balls.push_back(point(c, s.radius, s.strength, KernelSpec::poly(3)));
    }
    s.tree = sum(balls);
    FieldParams fp;
    fp.iso = s.iso;
    s.program = compile(s.tree, fp);
    return s;
}

struct Row {
    std::string method;
    Real h = 0;
    std::size_t triangles = 0, vertices = 0;
    double seconds = 0, secondsOneThread = 0;
    Real vertexMax = 0, vertexMean = 0;
    Real hausdorff = 0, toRef = 0, fromRef = 0;
    long long euler = 0;
    std::size_t boundary = 0, nonManifold = 0;
};

/// Best of @p reps runs of @p f on @p threads threads (0: all).
double timeIt(int reps, int threads, const std::function<void()>& f) {
    double best = 1e300;
    for (int r = 0; r < reps; ++r) {
        auto run = [&] {
            auto t = Clock::now();
            f();
            best = std::min(best, since(t));
        };
        if (threads > 0) tbb::task_arena(threads).execute(run);
        else run();
    }
    return best;
}

/// The baseline: every voxel of the bounding box evaluated (batched, no interval pruning, no
/// specialisation), copied into an OpenVDB grid, meshed by volumeToMesh.
IndexedMesh denseVolumeToMesh(const Program& p, Real h) {
    initializeOpenVdb();
    AABB region = p.bounds().inflated(2 * h);
    openvdb::Coord lo(int(std::floor(region.lo.x() / h)), int(std::floor(region.lo.y() / h)),
                      int(std::floor(region.lo.z() / h)));
    openvdb::Coord hi(int(std::ceil(region.hi.x() / h)), int(std::ceil(region.hi.y() / h)),
                      int(std::ceil(region.hi.z() / h)));
    openvdb::tools::Dense<float, openvdb::tools::LayoutZYX> dense(openvdb::CoordBBox(lo, hi), 0.f);
    const int nz = hi.z() - lo.z() + 1;
    tbb::enumerable_thread_specific<Evaluator> evals([&] { return Evaluator(p); });
    tbb::parallel_for(lo.x(), hi.x() + 1, [&](int i) {
        Evaluator& e = evals.local();
        std::vector<Vec3> pts(static_cast<std::size_t>(nz));
        std::vector<Real> vals(static_cast<std::size_t>(nz));
        for (int j = lo.y(); j <= hi.y(); ++j) {
            for (int k = 0; k < nz; ++k) pts[std::size_t(k)] = h * Vec3(i, j, lo.z() + k);
            e.values(pts.data(), pts.size(), vals.data());
            for (int k = 0; k < nz; ++k)
                dense.setValue(openvdb::Coord(i, j, lo.z() + k), float(vals[std::size_t(k)]));
        }
    });
    openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(0.f);
    openvdb::tools::copyFromDense(dense, *grid, 0.f);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(h));
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*grid, points, tris, quads, p.params().iso, 0.0);
    IndexedMesh m;
    for (const auto& q : points) m.points.emplace_back(q[0], q[1], q[2]);
    for (const auto& t : tris) m.triangles.push_back({t[0], t[2], t[1]});
    for (const auto& q : quads) {
        m.triangles.push_back({q[0], q[2], q[1]});
        m.triangles.push_back({q[0], q[3], q[2]});
    }
    return m;
}

/// Sample points of a mesh: vertices and triangle centroids (every @p stride-th).
std::vector<Vec3> samplePoints(const IndexedMesh& m, std::size_t stride) {
    std::vector<Vec3> pts;
    for (std::size_t i = 0; i < m.points.size(); i += stride) pts.push_back(m.points[i]);
    for (std::size_t i = 0; i < m.triangles.size(); i += stride) {
        const MeshTriangle& t = m.triangles[i];
        pts.push_back((m.points[t[0]] + m.points[t[1]] + m.points[t[2]]) / 3);
    }
    return pts;
}

Real maxDistanceTo(const TriangleBvh& bvh, const std::vector<Vec3>& pts) {
    tbb::enumerable_thread_specific<Real> worst(0);
    tbb::parallel_for(std::size_t(0), pts.size(), [&](std::size_t i) {
        Vec3 q;
        Real d = bvh.closestPoint(pts[i], q);
        Real& w = worst.local();
        w = std::max(w, d);
    });
    Real w = 0;
    for (Real v : worst) w = std::max(w, v);
    return w;
}

void measure(const Program& p, const IndexedMesh& mesh, const TriangleBvh& refBvh,
             const std::vector<Vec3>& refPoints, Row& row) {
    row.triangles = mesh.triangles.size();
    row.vertices = mesh.points.size();
    // Vertex distance to the surface
    tbb::enumerable_thread_specific<Evaluator> evals([&] { return Evaluator(p); });
    tbb::enumerable_thread_specific<std::pair<Real, long double>> acc(std::make_pair(Real(0), 0.0L));
    tbb::parallel_for(std::size_t(0), mesh.points.size(), [&](std::size_t i) {
        Real d = projectToSurface(evals.local(), mesh.points[i], 0.1 * p.scale());
        auto& a = acc.local();
        if (std::isfinite(d)) {
            a.first = std::max(a.first, d);
            a.second += d;
        } else {
            a.first = kInfinity;
        }
    });
    long double sum = 0;
    for (const auto& a : acc) {
        row.vertexMax = std::max(row.vertexMax, a.first);
        sum += a.second;
    }
    row.vertexMean = mesh.points.empty() ? 0 : Real(sum / mesh.points.size());
    // Hausdorff, both ways
    TriangleBvh bvh(mesh);
    row.toRef = maxDistanceTo(refBvh, samplePoints(mesh, 1));
    row.fromRef = maxDistanceTo(bvh, refPoints);
    row.hausdorff = std::max(row.toRef, row.fromRef);
    MeshTopology t = analyzeMesh(mesh);
    row.euler = t.eulerCharacteristic;
    row.boundary = t.boundaryEdges;
    row.nonManifold = t.nonManifoldEdges + t.nonManifoldVertices;
}

std::vector<Real> parseList(const char* s) {
    std::vector<Real> v;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ',')) v.push_back(std::stod(item));
    return v;
}

}  // namespace

int main(int argc, char** argv) {
    int balls = 1000, reps = 3;
    std::vector<Real> hs = {0.08, 0.04, 0.02};
    std::string csvPath = "bench_polygonize.csv";
    bool blender = false;
    std::string blenderExe = "blender";
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--quick") {
            balls = 100;
            hs = {0.08, 0.04};
            reps = 1;
        } else if (a == "--balls" && i + 1 < argc) balls = std::atoi(argv[++i]);
        else if (a == "--h" && i + 1 < argc) hs = parseList(argv[++i]);
        else if (a == "--reps" && i + 1 < argc) reps = std::atoi(argv[++i]);
        else if (a == "--csv" && i + 1 < argc) csvPath = argv[++i];
        else if (a == "--blender") blender = true;
        else if (a == "--blender-exe" && i + 1 < argc) {
            blender = true;
            blenderExe = argv[++i];
        } else {
            std::fprintf(stderr, "usage: %s [--quick] [--balls N] [--h a,b,c] [--reps n] [--csv FILE] "
                                 "[--blender] [--blender-exe PATH]\n", argv[0]);
            return 2;
        }
    }
    std::sort(hs.begin(), hs.end(), std::greater<Real>());

    BallScene scene = makeScene(balls);
    const Program& p = scene.program;
    std::printf("# Meshing: time against error\n\n");
    std::printf("scene: %d balls, centres uniform in [-1, 1]^3 (seed 1), R = %g, strength %g, "
                "iso %g, kernel poly 3\n", balls, scene.radius, scene.strength, scene.iso);
    std::printf("threads: %d (TBB default concurrency); compiler and flags: %s\n\n",
                int(tbb::info::default_concurrency()), BLOBTREE_BENCH_FLAGS);

    // Fine reference: our marching cubes at h_min / 2
    const Real hRef = hs.back() / 2;
    auto t0 = Clock::now();
    MarchingCubesOptions ro;
    ro.grid.voxelSize = hRef;
    IndexedMesh ref = marchingCubes(p, ro);
    TriangleBvh refBvh(ref);
    std::size_t stride = std::max<std::size_t>(1, (ref.points.size() + ref.triangles.size()) / 1500000);
    std::vector<Vec3> refPoints = samplePoints(ref, stride);
    std::printf("reference: marching cubes at h = %g, %zu triangles (%.2f s with its BVH); "
                "%zu of its points sampled\n\n", hRef, ref.triangles.size(), since(t0),
                refPoints.size());

    std::vector<Row> rows;
    // A row: the best of r runs of make on all threads and on one, then its mesh's errors
    auto addRow = [&](const char* method, Real h, int r, const std::function<IndexedMesh()>& make) {
        Row row;
        row.method = method;
        row.h = h;
        IndexedMesh mesh;
        row.seconds = timeIt(r, 0, [&] { mesh = make(); });
        row.secondsOneThread = timeIt(r, 1, [&] { mesh = make(); });
        measure(p, mesh, refBvh, refPoints, row);
        rows.push_back(row);
    };
    for (Real h : hs) {
        // Ours
        MarchingCubesOptions o;
        o.grid.voxelSize = h;
        addRow("marching cubes (ours)", h, reps, [&] { return marchingCubes(p, o); });
        // OpenVDB's volumeToMesh on the sparse grid
        SampleOptions so;
        so.grid.voxelSize = h;
        so.bandWidth = 1;
        addRow("sparse sample + volumeToMesh", h, reps, [&] { return vdbVolumeToMesh(sample(p, so)); });
        // Baseline: dense sampling + volumeToMesh
        addRow("dense sample + volumeToMesh (baseline)", h, h < 0.03 ? 1 : reps,
               [&] { return denseVolumeToMesh(p, h); });
    }

    // Blender 3.4's metaballs on the same balls, timed around to_mesh() inside Blender
    if (blender) {
        std::string dir = "bench_polygonize_blender";
        std::system(("mkdir -p " + dir).c_str());
        std::ofstream ballFile(dir + "/balls.csv");
        ballFile.precision(17);
        for (const Vec3& c : scene.centres) ballFile << c.x() << "," << c.y() << "," << c.z() << "\n";
        ballFile.close();
        for (Real h : hs) {
            std::ostringstream obj, cmd, out;
            obj << dir << "/blender_" << h << ".obj";
            out << dir << "/blender_" << h << ".txt";
            cmd << blenderExe << " -b --factory-startup --python-exit-code 3 --python "
                << BLOBTREE_BENCH_DIR << "/blender_metaballs.py -- " << dir << "/balls.csv "
                << scene.radius << " " << scene.strength << " " << scene.iso << " " << h << " "
                << obj.str() << " > " << out.str() << " 2>&1";
            int rc = std::system(cmd.str().c_str());
            std::ifstream in(out.str());
            std::string line, timing;
            while (std::getline(in, line))
                if (line.rfind("BLENDER_TO_MESH_SECONDS", 0) == 0) timing = line;
            if (rc != 0 || timing.empty()) {
                std::printf("Blender failed at h = %g (exit %d); see %s\n", h, rc, out.str().c_str());
                continue;
            }
            Row row;
            row.method = "Blender 3.4 metaballs";
            row.h = h;
            double secs = 0;
            std::sscanf(timing.c_str(), "BLENDER_TO_MESH_SECONDS %lf", &secs);
            row.seconds = row.secondsOneThread = secs;
            IndexedMesh mesh = readMesh(obj.str());
            measure(p, mesh, refBvh, refPoints, row);
            rows.push_back(row);
            std::printf("%s\n", timing.c_str());
        }
    }

    // Markdown and CSV
    std::printf("| h | method | triangles | time (s) | time, 1 thread (s) | vertex distance max | "
                "mean | Hausdorff to reference | mesh to ref | ref to mesh | chi | boundary / "
                "non-manifold |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    std::ofstream csv(csvPath);
    csv << "h,method,triangles,vertices,seconds,seconds_one_thread,vertex_distance_max,"
           "vertex_distance_mean,hausdorff,mesh_to_reference,reference_to_mesh,euler,"
           "boundary_edges,non_manifold\n";
    csv.precision(6);
    for (const Row& r : rows) {
        std::printf("| %g | %s | %zu | %.3f | %.3f | %.2e | %.2e | %.2e | %.2e | %.2e | %lld | %zu / %zu |\n",
                    r.h, r.method.c_str(), r.triangles, r.seconds, r.secondsOneThread, r.vertexMax,
                    r.vertexMean, r.hausdorff, r.toRef, r.fromRef, r.euler, r.boundary,
                    r.nonManifold);
        csv << r.h << ",\"" << r.method << "\"," << r.triangles << "," << r.vertices << ","
            << r.seconds << "," << r.secondsOneThread << "," << r.vertexMax << "," << r.vertexMean
            << "," << r.hausdorff << "," << r.toRef << "," << r.fromRef << "," << r.euler << ","
            << r.boundary << "," << r.nonManifold << "\n";
    }
    // Ratios against the baseline at each h
    std::printf("\n| h | ours vs dense baseline (time) | sparse volumeToMesh vs dense baseline | "
                "ours: vertex error / volumeToMesh's |\n|---|---|---|---|\n");
    for (Real h : hs) {
        const Row *mc = nullptr, *sv = nullptr, *dv = nullptr;
        for (const Row& r : rows) {
            if (r.h != h) continue;
            if (r.method.rfind("marching", 0) == 0) mc = &r;
            if (r.method.rfind("sparse", 0) == 0) sv = &r;
            if (r.method.rfind("dense", 0) == 0) dv = &r;
        }
        if (mc && sv && dv)
            std::printf("| %g | %.1fx faster | %.1fx faster | %.1e |\n", h, dv->seconds / mc->seconds,
                        dv->seconds / sv->seconds, mc->vertexMax / sv->vertexMax);
    }
    std::printf("\nCSV written to %s\n", csvPath.c_str());
    return 0;
}
