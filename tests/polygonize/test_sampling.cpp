// Sparse block sampling: every voxel near the surface is sampled with the field's value and
// marked active; everything else is classified correctly; the descent is hierarchical.

#include "scenes.h"

#include <blobtree/polygonize/sampling.h>

#include <catch2/catch.hpp>

#include <set>

using namespace blobtree;
using namespace blobtree::testing;

TEST_CASE("sampling covers the narrow band and classifies the rest", "[sample]") {
    const Vec3 c = kSphereCentre;
    Scene s = sphereScene(c);
    const Real r = s.feature;
    Program p = s.compile();
    ReferenceEvaluator ref(s.tree, FieldParams{kIso});
    for (Real band : {1.0, 3.0}) {
        INFO("band " << band);
        SampleOptions o;
        o.grid.voxelSize = r / 7;
        o.bandWidth = band;
        SampledGrid g = sample(p, o);
        const Real h = g.transform.voxelSize;
        CHECK(g.iso == kIso);
        CHECK(g.bandWidth == band);
        CHECK(Real(g.outsideValue) < kIso);
        CHECK(Real(g.insideValue) > kIso);
        // Brute force over the box around the sphere
        int n = int(std::ceil((r + (band + 2) * h) / h)) + 1;
        std::size_t inBand = 0;
        for (int i = -n; i <= n; ++i)
            for (int j = -n; j <= n; ++j)
                for (int k = -n; k <= n; ++k) {
                    Coord v(i, j, k);
                    Vec3 x = g.transform.worldFromIndex(v);
                    Real f = ref.value(x);
                    Real dist = std::fabs((x - c).norm() - r);  // distance to the sphere
                    const SampledGrid::Block* b = g.findBlock(blockOf(v));
                    if (dist <= band * h) {
                        ++inBand;
                        INFO("voxel " << i << " " << j << " " << k);
                        REQUIRE(b != nullptr);
                        CHECK(g.isActive(v));
                    }
                    if (b) {
                        CHECK(Real(g.value(v)) == Approx(f).margin(1e-7));
                    } else {
                        // Outside every block: the placeholder is on the right side of iso
                        CHECK((Real(g.value(v)) > kIso) == (f > kIso));
                    }
                }
        CHECK(inBand > 0);
        CHECK(g.stats.blocks == g.blocks.size());
        CHECK(g.stats.evaluations == g.blocks.size() * 512);
        CHECK(g.stats.activeVoxels == g.activeVoxelCount());
    }
}

TEST_CASE("sampling descends hierarchically", "[sample]") {
    Scene s = sphereScene(Vec3::Zero());
    Program p = s.compile();
    SampleOptions o;
    o.grid.voxelSize = s.feature / 100;
    SampledGrid g = sample(p, o);
    // About (2r / 8h)^3 = 16^3 region blocks; the surface meets ~ 4 pi 6.25^2 of them
    INFO("region blocks " << g.stats.regionBlocks << ", sampled " << g.stats.blocks
                          << ", bounds " << g.stats.boundsEvaluated << ", interior "
                          << g.stats.interiorBlocks);
    CHECK(g.stats.blocks < g.stats.regionBlocks / 4);
    CHECK(g.stats.boundsEvaluated < g.stats.regionBlocks / 2);
    CHECK(g.stats.interiorBlocks > 0);
    // Sampled, interior and outside blocks do not overlap, and interior boxes are inside
    std::set<std::tuple<int, int, int>> sampled;
    for (const SampledGrid::Block& b : g.blocks) sampled.insert({b.coord.x(), b.coord.y(), b.coord.z()});
    CHECK(sampled.size() == g.blocks.size());
    for (const BlockBox& bb : g.interior) {
        CHECK(!sampled.count({bb.lo.x(), bb.lo.y(), bb.lo.z()}));
        // The box's far corner voxel is inside the sphere
        Vec3 x = g.transform.worldFromIndex(Coord(kBlockDim * (bb.hi + Coord::Ones()) - Coord::Ones()));
        CHECK(x.norm() < s.feature);
    }
    // Dense: every block of the region
    SampleOptions d = o;
    d.grid.voxelSize = s.feature / 10;
    d.dense = true;
    SampledGrid gd = sample(p, d);
    CHECK(gd.stats.blocks == gd.stats.regionBlocks);
    CHECK(gd.stats.boundsEvaluated == 0);
}

TEST_CASE("sampling options, limits and progress", "[sample]") {
    Program p = sphereScene().compile();
    SampleOptions o;
    CHECK_THROWS_AS(sample(p, o), InvalidArgument);
    o.grid.voxelSize = std::nan("");
    CHECK_THROWS_AS(sample(p, o), InvalidArgument);
    o.grid.voxelSize = 0.05;
    o.bandWidth = 0.5;
    try {
        sample(p, o);
        FAIL("no exception");
    } catch (const InvalidArgument& e) {
        CHECK(e.field() == "bandWidth");
    }
    o.bandWidth = 3;
    o.grid.voxelSize = 1e-8;
    CHECK_THROWS_AS(sample(p, o), ResourceLimitError);
    o.grid.voxelSize = 2e-4;
    o.grid.maxMemory = 8 << 20;
    CHECK_THROWS_AS(sample(p, o), ResourceLimitError);
    o.grid.maxMemory = GridOptions().maxMemory;

    // Resolution: cells along the longest side of the bounds
    o.grid.voxelSize = 0;
    o.grid.resolution = 20;
    SampledGrid g = sample(p, o);
    CHECK(g.transform.voxelSize == Approx(p.bounds().extent().maxCoeff() / 20).epsilon(1e-15));

    // Progress: each stage ends with 1, fractions never decrease within a stage
    std::vector<std::pair<std::string, double>> calls;
    sample(p, o, [&](const char* stage, double f) {
        calls.emplace_back(stage, f);
        return true;
    });
    REQUIRE(!calls.empty());
    CHECK(calls.back().first == "sample");
    CHECK(calls.back().second == 1.0);
    for (std::size_t i = 1; i < calls.size(); ++i)
        if (calls[i].first == calls[i - 1].first) CHECK(calls[i].second >= calls[i - 1].second);
    CHECK_THROWS_AS(sample(p, o, [](const char*, double) { return false; }), CancelledError);

    // Unbounded solid: a region is required
    Program cyl = compile(implicit(ImplicitShape::cylinder(0.3)));
    o.grid.resolution = 0;
    o.grid.voxelSize = 0.05;
    try {
        sample(cyl, o);
        FAIL("no exception");
    } catch (const InvalidArgument& e) {
        CHECK(e.field() == "region");
    }
    o.grid.region = AABB(Vec3::Constant(-0.5), Vec3::Constant(0.5));
    CHECK(sample(cyl, o).blocks.size() > 0);
}

TEST_CASE("sampling does not depend on the thread count", "[sample][threads]") {
    SampleOptions o;
    o.grid.resolution = 60;  // cells along the longest side of the bounds
    o.grid.threads = 1;
    const Program p = torusScene().compile();
    const SampledGrid a = sample(p, o);
    REQUIRE(a.blocks.size() > 8);
    for (int threads : {2, 3}) {
        INFO("threads " << threads);
        o.grid.threads = threads;
        SampledGrid b = sample(p, o);
        REQUIRE(b.blocks.size() == a.blocks.size());
        for (std::size_t i = 0; i < a.blocks.size(); ++i) {
            REQUIRE(b.blocks[i].coord == a.blocks[i].coord);
            REQUIRE(b.blocks[i].values == a.blocks[i].values);
            REQUIRE(b.blocks[i].active == a.blocks[i].active);
        }
        REQUIRE(b.interior.size() == a.interior.size());
        for (std::size_t i = 0; i < a.interior.size(); ++i) {
            CHECK(b.interior[i].lo == a.interior[i].lo);
            CHECK(b.interior[i].hi == a.interior[i].hi);
        }
        CHECK(b.outsideValue == a.outsideValue);
        CHECK(b.insideValue == a.insideValue);
        CHECK(b.stats.boundsEvaluated == a.stats.boundsEvaluated);
    }
}
