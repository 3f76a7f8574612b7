// Fuzz target: the bytes as a scene file, through everything a command does with one:
// parseScene (scene/) -> writeScene and parseScene again (the written text must read back and
// write the same text) -> compile (tree/) -> field values, analytic and central gradients
// and an interval bound at a few points (Evaluator) -> one ray (BlobIntersector) -> a mesh
// of at most 8 cells along the longest side (marchingCubes, one thread).
//
// The cost of one input is bounded here, so that an iteration takes milliseconds: the loader's
// limits (SceneLimits) allow a few thousand nodes, CompileOptions a tape of 2^16 clauses, the
// mesh a small region and memory budget. A refusal by the library (an Error of kind BadInput:
// SceneError, InvalidArgument, ResourceLimitError, IoError) is a normal outcome; any other
// exception, a crash, a sanitizer report, a leak or a hang is a finding.

#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/scene/scene.h>
#include <blobtree/tree/program.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

namespace {

using namespace blobtree;

[[noreturn]] void finding(const std::string& what) {
    std::fprintf(stderr, "fuzz_scene: %s\n", what.c_str());
    std::abort();
}

SceneLimits fuzzLimits() {
    SceneLimits limits;
    limits.maxDepth = 2000;
    limits.maxNodes = 4000;
    limits.maxExpandedLeaves = 20000;
    limits.maxExpandedNodes = 40000;
    limits.maxFileBytes = 1 << 20;
    limits.maxParticleFileBytes = 1 << 20;  // a "file" naming a device or a FIFO stops there
    return limits;
}

/// Reads @p text, writes it, reads that and writes it again: both texts must be equal.
Scene loadAndRoundTrip(const std::string& text) {
    Scene scene = parseScene(text, "fuzz.json", fuzzLimits());
    const std::string written = writeScene(scene);
    Scene again;
    try {
        again = parseScene(written, "written.json", fuzzLimits());
    } catch (const SceneError& e) {
        finding(std::string("the written scene does not read back: ") + e.what() + "\n" + written);
    }
    if (writeScene(again) != written) finding("the scene written twice differs:\n" + written);
    return scene;
}

/// A box to look at: the modelled features, else the solid's bounds, else the unit cube;
/// limited to the solid's bounds where they are finite.
AABB regionOf(const Program& program) {
    AABB region = program.extent();
    const AABB& bounds = program.bounds();
    if (region.empty() || !region.isFinite()) region = bounds;
    if (region.empty() || !region.isFinite()) region = AABB(Vec3::Constant(-1), Vec3::Constant(1));
    if (bounds.isFinite()) {
        AABB cut = region.intersection(bounds);
        if (!cut.empty()) region = cut;
    }
    return region;
}

/// Values, gradients and a bound at 8 points inside @p region. A NaN value at a finite
/// point of a scene the loader accepted is a finding.
void evaluate(const Program& program, const AABB& region) {
    Evaluator eval(program);
    const Vec3 c = region.center();
    for (int i = 0; i < 8; ++i) {
        const Vec3 corner((i & 1) ? 0.75 : 0.25, (i & 2) ? 0.75 : 0.25, (i & 4) ? 0.75 : 0.25);
        const Vec3 p = region.lo + corner.cwiseProduct(region.extent());
        Vec3 gradient = Vec3::Zero();
        if (std::isnan(eval.value(p)) || std::isnan(eval.valueAndGradient(p, gradient)))
            finding("the field is NaN at a finite point");
        Real central = 0;
        eval.centralGradient(p, &central);
        eval.bound(AABB(p.cwiseMin(c), p.cwiseMax(c)));
    }
}

void traceOneRay(const Program& program, const AABB& region) {
    BlobIntersector intersector(program);
    const Real r = 0.5 * region.diagonal() + 1;
    const Vec3 origin = region.center() + Vec3(0.3, 0.4, 1.0).normalized() * (2 * r);
    const Ray ray(origin, (region.center() - origin).normalized());
    BlobHit hit;
    intersector.closestHit(ray, 0, 4 * r, hit);
}

void meshSmall(const Program& program, const AABB& region) {
    MarchingCubesOptions options;
    options.grid.region = region;
    options.grid.resolution = 8;
    options.grid.maxMemory = std::size_t(64) << 20;
    options.grid.threads = 1;
    marchingCubes(program, options);
}

void run(const std::string& text) {
    Scene scene = loadAndRoundTrip(text);
    CompileOptions compileOptions;
    compileOptions.maxClauses = std::size_t(1) << 16;
    const Program program = compile(scene.root, scene.params, compileOptions);
    const AABB region = regionOf(program);
    evaluate(program, region);
    traceOneRay(program, region);
    meshSmall(program, region);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        run(text);
    } catch (const Error& e) {
        if (e.kind() != ErrorKind::BadInput) finding(std::string("internal error: ") + e.what());
    } catch (const std::exception& e) {
        finding(std::string("exception outside blobtree::Error: ") + e.what());
    }
    return 0;
}
