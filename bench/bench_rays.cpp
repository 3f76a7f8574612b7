// Ray intersection: time against error. The generic path (interval bisection) at tolerances
// from 1e-3 to 1e-12, the exact path, and as baselines sphere tracing with the global Lipschitz
// bound and fixed-step marching with bisection, on the same rays of the same scene.
//
// Usage: bench_rays [--csv FILE]
// Prints a Markdown table: rays per second, field evaluations per ray, median and maximum
// error of t (times |d|, relative to the scene size) against a reference, and missed hits.
// Reference: dense sampling of the compiled field along each ray, bisected to the last bit.

#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/tree/program.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

using namespace blobtree;

namespace {

struct Result {
    std::string method;
    double tolerance;
    double raysPerSecond, evalsPerRay, medianError, maxError;
    int missed, extra;
};

}  // namespace

int main(int argc, char** argv) {
    const char* csvPath = nullptr;
    for (int i = 1; i + 1 < argc; ++i)
        if (std::strcmp(argv[i], "--csv") == 0) csvPath = argv[i + 1];

    // Scene: 300 wyvill points (polynomial kernel: the exact path applies) in a unit cube.
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<Real> u(-1, 1);
    std::vector<Tree> blobs;
    for (int i = 0; i < 300; ++i) blobs.push_back(point(Vec3(u(rng), u(rng), u(rng)), 0.35, 1));
    Program program = compile(sum(blobs));
    const Real size = program.bounds().diagonal();
    const Real iso = program.params().iso;

    // Rays from a sphere around the scene towards random points of its bounds.
    std::vector<Ray> rays;
    for (int i = 0; i < 4000; ++i) {
        Vec3 target(u(rng), u(rng), u(rng));
        Vec3 dir = Vec3(u(rng), u(rng), u(rng)).normalized();
        rays.emplace_back(target - 3 * dir, dir);
    }
    // Reference first hits
    std::vector<Real> tRef(rays.size(), kInfinity);
    {
        Evaluator e(program);
        for (std::size_t k = 0; k < rays.size(); ++k) {
            const Ray& r = rays[k];
            int n = 20000;
            Real t0 = 0, t1 = 6;
            Real a = t0, fa = e.value(r.at(a)) - iso;
            for (int i = 1; i <= n; ++i) {
                Real b = t0 + (t1 - t0) * i / n, fb = e.value(r.at(b)) - iso;
                if ((fa < 0) != (fb < 0)) {
                    for (int it = 0; it < 200; ++it) {
                        Real m = 0.5 * (a + b);
                        if (m == a || m == b) break;
                        Real fm = e.value(r.at(m)) - iso;
                        if ((fm < 0) == (fa < 0)) { a = m; fa = fm; } else { b = m; }
                    }
                    tRef[k] = 0.5 * (a + b);
                    break;
                }
                a = b;
                fa = fb;
            }
        }
    }

    auto measure = [&](const std::string& name, IntersectOptions o, double tolerance) {
        BlobIntersector bi(program, o);
        std::vector<Real> t(rays.size(), kInfinity);
        auto start = std::chrono::steady_clock::now();
        for (std::size_t k = 0; k < rays.size(); ++k) {
            BlobHit h;
            if (bi.closestHit(rays[k], 0, kInfinity, h)) t[k] = h.t;
        }
        double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        std::vector<double> errs;
        int missed = 0, extra = 0;
        for (std::size_t k = 0; k < rays.size(); ++k) {
            bool ref = std::isfinite(tRef[k]), got = std::isfinite(t[k]);
            if (ref && !got) ++missed;
            if (got && !ref) ++extra;
            if (ref && got) errs.push_back(std::fabs(t[k] - tRef[k]) / size);
        }
        std::sort(errs.begin(), errs.end());
        Result r{name, tolerance, rays.size() / s, double(bi.stats().evaluations) / rays.size(),
                 errs.empty() ? 0 : errs[errs.size() / 2], errs.empty() ? 0 : errs.back(), missed, extra};
        return r;
    };

    std::vector<Result> results;
    for (double tol : {1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12}) {
        IntersectOptions o;
        o.method = IntersectMethod::Generic;
        o.tolerance = tol;
        o.analyticNormals = true;
        results.push_back(measure("generic (interval bisection)", o, tol));
    }
    {
        IntersectOptions o;
        o.method = IntersectMethod::Exact;
        o.analyticNormals = true;
        results.push_back(measure("exact (piecewise polynomial)", o, o.tolerance));
    }
    for (double tol : {1e-3, 1e-6}) {
        IntersectOptions o;
        o.method = IntersectMethod::SphereTrace;
        o.tolerance = tol;
        o.analyticNormals = true;
        results.push_back(measure("sphere tracing (global Lipschitz)", o, tol));
    }
    for (double step : {1e-2, 1e-3}) {
        IntersectOptions o;
        o.method = IntersectMethod::FixedStep;
        o.fixedStep = step;
        o.tolerance = 1e-12;
        o.analyticNormals = true;
        Result r = measure("fixed step " + std::to_string(step).substr(0, 5) + " + bisection", o, 1e-12);
        results.push_back(r);
    }

    int refHits = 0;
    for (Real t : tRef) refHits += std::isfinite(t);
    std::printf("# Ray intersection, time against error (one thread)\n\n");
    std::printf("compiler and flags: %s\n", BLOBTREE_BENCH_FLAGS);
    std::printf("scene: 300 wyvill points, R = 0.35; %zu rays, %d hit in the reference; errors are "
                "|t - t_ref| |d| / scene size (%.3g)\n\n", rays.size(), refHits, size);
    std::printf("| method | tolerance | rays/s | evaluations/ray | median error | max error | missed | extra |\n");
    std::printf("|---|---|---|---|---|---|---|---|\n");
    for (const Result& r : results)
        std::printf("| %s | %.0e | %.3g | %.1f | %.2g | %.2g | %d | %d |\n", r.method.c_str(), r.tolerance,
                    r.raysPerSecond, r.evalsPerRay, r.medianError, r.maxError, r.missed, r.extra);
    if (csvPath) {
        FILE* f = std::fopen(csvPath, "w");
        if (f) {
            std::fprintf(f, "method,tolerance,rays_per_s,evals_per_ray,median_error,max_error,missed,extra\n");
            for (const Result& r : results)
                std::fprintf(f, "\"%s\",%.3g,%.6g,%.4g,%.4g,%.4g,%d,%d\n", r.method.c_str(), r.tolerance,
                             r.raysPerSecond, r.evalsPerRay, r.medianError, r.maxError, r.missed, r.extra);
            std::fclose(f);
        }
    }
    return 0;
}
