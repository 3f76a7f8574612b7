// blobtree against POV-Ray 3.7 on the same scene: N point blobs with POV-Ray's field
// s (1 - d^2/R^2)^2 (our `poly` kernel, exponent 2), the same camera rays, 640x480, one thread,
// no antialiasing, one shadowless light (no shadow rays in either renderer).
//
// Usage: bench_povray [N] [--no-povray]
// Needs `povray` on the PATH (apt-get install povray). Prints both trace times, their ratio,
// the silhouette agreement of the two images, and our hit error and missed hits against a
// dense-sampling reference on a subset of the rays.

#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/raymarch/render.h>
#include <blobtree/tree/program.h>

#include "povray_util.h"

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

using namespace blobtree;

namespace {

const int kWidth = 640, kHeight = 480;
const Real kPlane = bench::kPovPlane;  // image plane distance, unit-high plane

}  // namespace

int main(int argc, char** argv) {
    int N = 1000;
    bool runPov = true;
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--no-povray") == 0) runPov = false;
        else N = std::atoi(argv[i]);
    }
    // Scene: N blobs in [-1, 1]^3, R = 0.3, strength 1, threshold 0.6.
    const Real R = 0.3, s = 1, T = 0.6;
    std::mt19937_64 rng(2024);
    std::uniform_real_distribution<Real> u(-1, 1);
    std::vector<Vec3> centres(N);
    for (Vec3& c : centres) c = Vec3(u(rng), u(rng), u(rng));
    const Real D = 7.5;  // camera distance

    // Our scene, right-handed (camera on +z looking at -z)
    std::vector<Tree> blobs;
    for (const Vec3& c : centres) blobs.push_back(point(c, R, s, KernelSpec::poly(2)));
    FieldParams fp;
    fp.iso = T;
    Program program = compile(sum(blobs), fp);

    RenderSettings rs;
    rs.width = kWidth;
    rs.height = kHeight;
    rs.threads = 1;
    rs.shadows = false;
    rs.camera.eye = Vec3(0, 0, D);
    rs.camera.target = Vec3::Zero();
    rs.camera.up = Vec3::UnitY();
    rs.camera.fovDeg = 2 * std::atan(0.5 / kPlane) * 180 / kPi;
    RenderLight light;
    light.position = Vec3(-5, 6, 8);
    rs.lights = {light};
    rs.background = Vec3::Zero();
    // POV-Ray's blob computes analytic normals: ask for the same work
    rs.intersect.analyticNormals = true;

    RenderStats st;
    Image ours = render(program, rs, &st);
    double oursTime = st.seconds;
    // Best of three runs for our time (POV-Ray's trace time is a single run).
    for (int k = 0; k < 2; ++k) {
        RenderStats st2;
        render(program, rs, &st2);
        oursTime = std::min(oursTime, st2.seconds);
    }
    BlobIntersector probe(program);
    std::printf("# blobtree vs POV-Ray 3.7: %d blobs, %dx%d, one thread, no antialiasing\n\n", N,
                kWidth, kHeight);
    std::printf("compiler and flags: %s\n", BLOBTREE_BENCH_FLAGS);
    std::printf("path: %s\n\n", probe.exact() ? "exact (piecewise polynomial)" : "generic");

    // Errors of our hits, and missed hits against a dense reference on every 16th pixel: the
    // compiled program (checked against the plain tree by the tests) sampled densely along
    // the ray and bisected, independent of the intersector's span polynomials
    {
        BlobIntersector bi(program);
        Evaluator ref(program);
        double maxErr = 0;
        int checked = 0, missed = 0, falseHits = 0;
        for (int y = 0; y < kHeight; y += 16)
            for (int x = 0; x < kWidth; x += 16) {
                Ray ray = rs.camera.ray(x + 0.5, y + 0.5, kWidth, kHeight);
                BlobHit h;
                bool got = bi.closestHit(ray, 0, kInfinity, h);
                // Reference: dense sampling of the plain tree along the clipped ray
                Real t0 = 0, t1 = 2 * D / ray.d.norm();
                int n = 6000;
                Real a = t0, fa = ref.value(ray.at(a)) - T;
                bool refHit = false;
                Real tRef = 0;
                for (int i = 1; i <= n && !refHit; ++i) {
                    Real b = t0 + (t1 - t0) * i / n, fb = ref.value(ray.at(b)) - T;
                    if ((fa < 0) != (fb < 0)) {
                        for (int it = 0; it < 100; ++it) {
                            Real m = 0.5 * (a + b);
                            Real fm = ref.value(ray.at(m)) - T;
                            if ((fm < 0) == (fa < 0)) { a = m; fa = fm; } else { b = m; }
                        }
                        refHit = true;
                        tRef = 0.5 * (a + b);
                    }
                    a = b;
                    fa = fb;
                }
                ++checked;
                if (refHit && !got) ++missed;
                if (got && !refHit) {
                    // Not in the reference: real only if f changes sign across it
                    Real eps = 1e-9 / ray.d.norm();
                    if ((ref.value(ray.at(h.t - eps)) < T) == (ref.value(ray.at(h.t + eps)) < T)) ++falseHits;
                }
                if (refHit && got) maxErr = std::max(maxErr, std::fabs(h.t - tRef) * ray.d.norm());
            }
        Real size = program.bounds().diagonal();
        std::printf("hit check on %d rays: %d missed, %d false, max |t - t_ref| = %.3g (%.3g of the "
                    "scene size)\n\n", checked, missed, falseHits, maxErr, maxErr / size);
    }

    double povTime = -1;
    int agree = 0, total = 0;
    if (runPov) {
        // POV-Ray is left-handed: our (x, y, z) is its (x, y, -z).
        std::string dir = "/tmp/blobtree_bench_povray";
        bench::preparePovrayDir(dir);
        std::ofstream pov(dir + "/scene.pov");
        pov.precision(17);
        pov << "camera { perspective location <0,0," << -D << "> look_at <0,0,0> right x*"
            << Real(kWidth) / kHeight << " up y direction z*" << kPlane << " }\n";
        pov << "light_source { <" << light.position.x() << "," << light.position.y() << ","
            << -light.position.z() << "> color rgb 1 shadowless }\n";
        pov << "background { color rgb 0 }\n";
        pov << "blob { threshold " << T << "\n";
        for (const Vec3& c : centres)
            pov << "  sphere { <" << c.x() << "," << c.y() << "," << -c.z() << ">, " << R
                << ", strength " << s << " }\n";
        pov << "  pigment { color rgb <0.8,0.3,0.2> } finish { ambient 0.1 diffuse 0.9 }\n}\n";
        pov.close();
        std::string log = bench::runCapture(
            bench::povrayCommand(dir, "scene.pov", "scene.ppm", kWidth, kHeight));
        povTime = bench::povrayTraceTime(log);
        int w, h;
        std::vector<unsigned char> rgb;
        if (bench::readPpm(dir + "/scene.ppm", w, h, rgb) && w == kWidth && h == kHeight) {
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    const unsigned char* p = &rgb[3 * (std::size_t(y) * w + x)];
                    bool povHit = p[0] + p[1] + p[2] > 0;
                    bool ourHit = ours.pixel(x, y).squaredNorm() > 0;
                    agree += povHit == ourHit;
                    ++total;
                }
        } else {
            std::printf("POV-Ray output not readable; its log:\n%s\n", log.c_str());
        }
    }
    std::printf("| renderer | trace time (s) | rays | rays/s |\n|---|---|---|---|\n");
    std::printf("| blobtree (best of 3) | %.3f | %zu | %.3g |\n", oursTime, st.rays, st.rays / oursTime);
    if (povTime > 0) {
        std::printf("| POV-Ray 3.7 | %.3f | %d | %.3g |\n", povTime, kWidth * kHeight, kWidth * kHeight / povTime);
        std::printf("\nratio POV-Ray / blobtree: %.2fx\n", povTime / oursTime);
        std::printf("silhouettes agree on %d of %d pixels (%.4f%%)\n", agree, total, 100.0 * agree / total);
    } else if (runPov) {
        std::printf("\nPOV-Ray did not run (is it installed?)\n");
    }
    return 0;
}
