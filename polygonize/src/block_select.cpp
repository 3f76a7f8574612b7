#include "block_select.h"

#include <blobtree/tree/tree.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>

namespace blobtree {

namespace {

std::string num(Real v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

}  // namespace

Real resolveVoxelSize(const Program& program, const GridOptions& options) {
    if (!program.valid()) throw InvalidArgument("program", "empty program");
    if (!options.region.empty() && !options.region.isFinite())
        throw InvalidArgument("region", "the region must be a finite box");
    if (options.voxelSize != 0) {
        if (!(std::isfinite(options.voxelSize) && options.voxelSize > 0))
            throw InvalidArgument("voxelSize", "the voxel size must be a finite number > 0, got " +
                                                   num(options.voxelSize));
        return options.voxelSize;
    }
    if (options.resolution <= 0)
        throw InvalidArgument("resolution",
                              "give a voxel size > 0 or a resolution >= 1 (cells along the "
                              "longest side of the bounds), got resolution " +
                                  std::to_string(options.resolution));
    AABB box = options.region.empty() ? program.bounds() : options.region;
    if (box.empty()) box = program.extent();
    if (box.empty()) return program.scale() / options.resolution;
    if (!box.isFinite())
        throw InvalidArgument("region",
                              "the solid is unbounded (its bounds are infinite): give a region "
                              "to derive the voxel size from the resolution");
    Real longest = box.extent().maxCoeff();
    if (!(longest > 0)) longest = program.scale();
    return longest / options.resolution;
}

namespace detail {

std::string formatBytes(double bytes) {
    char buf[64];
    if (bytes >= double(1 << 30)) std::snprintf(buf, sizeof buf, "%.1f GiB", bytes / double(1 << 30));
    else if (bytes >= double(1 << 20)) std::snprintf(buf, sizeof buf, "%.1f MiB", bytes / double(1 << 20));
    else std::snprintf(buf, sizeof buf, "%.0f KiB", bytes / 1024.0);
    return buf;
}

GridSetup setupGrid(const Program& program, const GridOptions& options, Real marginVoxels) {
    GridSetup g;
    g.xf.voxelSize = resolveVoxelSize(program, options);
    g.xf.origin = options.origin;
    if (!allFinite(options.origin))
        throw InvalidArgument("origin", "the grid origin must be finite");
    if (options.threads < 0)
        throw InvalidArgument("threads", "the thread count must be >= 0 (0: all cores)");
    const Real h = g.xf.voxelSize;

    // Region: given, or the solid's bounds with a margin
    if (!options.region.empty()) {
        g.region = options.region;
    } else {
        AABB b = program.bounds();
        if (b.empty()) return g;  // no solid: nothing to sample or mesh
        if (!b.isFinite())
            throw InvalidArgument("region",
                                  "the solid is unbounded (its bounds are infinite): give a "
                                  "region to sample or mesh");
        g.region = b.inflated(marginVoxels * h);
    }

    // Index range of the region, checked before anything depends on it
    Vec3 lo = g.xf.indexFromWorld(g.region.lo), hi = g.xf.indexFromWorld(g.region.hi);
    for (int a = 0; a < 3; ++a) {
        Real m = std::max(std::fabs(std::floor(lo[a])), std::fabs(std::ceil(hi[a])));
        if (!(m <= Real(kMaxVoxelIndex - 16))) {
            std::ostringstream os;
            os << "voxel size " << num(h) << " puts the region [" << num(g.region.lo[a]) << ", "
               << num(g.region.hi[a]) << "] along " << "xyz"[a] << " at voxel indices up to "
               << num(m) << ", beyond the limit of " << kMaxVoxelIndex
               << " (2^23) either side of the origin: use a larger voxel size";
            throw ResourceLimitError(os.str());
        }
    }
    Coord ilo(std::int32_t(std::floor(lo.x())), std::int32_t(std::floor(lo.y())),
              std::int32_t(std::floor(lo.z())));
    Coord ihi(std::int32_t(std::ceil(hi.x())), std::int32_t(std::ceil(hi.y())),
              std::int32_t(std::ceil(hi.z())));
    g.blocks.lo = blockOf(ilo);
    g.blocks.hi = blockOf(ihi);
    g.empty = false;
    return g;
}

BlockSelection selectBlocks(const Program& program, const GridSetup& grid,
                            const SelectParams& params, const ProgressCallback& progress) {
    BlockSelection sel;
    if (grid.empty) return sel;
    const BlockBox region = grid.blocks;
    const std::size_t regionCount = region.count();
    const std::size_t maxBlocks = std::max<std::size_t>(1, params.maxMemory / params.bytesPerBlock);
    const Real iso = program.params().iso;
    const GridTransform xf = grid.xf;

    auto limitError = [&](std::size_t atLeast) {
        std::ostringstream os;
        os << params.what << " at voxel size " << num(xf.voxelSize) << " needs "
           << (atLeast > maxBlocks ? "more than " : "") << std::min(atLeast, maxBlocks + 1)
           << " blocks of 8^3 voxels (" << formatBytes(double(atLeast) * double(params.bytesPerBlock))
           << "), over the memory budget of " << formatBytes(double(params.maxMemory))
           << ": use a larger voxel size or a smaller region (or raise the budget)";
        return ResourceLimitError(os.str());
    };

    StageProgress stage(progress, "select", regionCount);
    if (params.dense) {
        // Every block of the region: refuse before allocating anything
        if (regionCount > maxBlocks) throw limitError(regionCount);
        sel.blocks.reserve(regionCount);
        for (std::int32_t x = region.lo.x(); x <= region.hi.x(); ++x)
            for (std::int32_t y = region.lo.y(); y <= region.hi.y(); ++y)
                for (std::int32_t z = region.lo.z(); z <= region.hi.z(); ++z)
                    sel.blocks.emplace_back(x, y, z);
        stage.finish();
        return sel;
    }

    // Octree descent from a cube of 2^k blocks holding the region
    Coord ext = region.hi - region.lo + Coord::Ones();
    std::int32_t size = 1;
    while (size < ext.maxCoeff()) size *= 2;

    ThreadLocal<Evaluator> evaluators([&] { return Evaluator(program); });
    ThreadLocal<std::vector<Coord>> selected;
    ThreadLocal<std::vector<BlockBox>> interior;
    ThreadLocal<std::size_t> bounds;  // value-initialised: 0
    std::atomic<std::size_t> count{0};
    std::atomic<bool> overflow{false};

    // Test box of the blocks lo..hi: their voxels, widened by the pads
    auto testBox = [&](const Coord& lo, const Coord& hi) {
        Vec3 a = (kBlockDim * lo).cast<Real>() - Vec3::Constant(params.padLo);
        Vec3 b = (kBlockDim * (hi + Coord::Ones()) - Coord::Ones()).cast<Real>() +
                 Vec3::Constant(params.padHi);
        return indexBox(xf, a, b);
    };

    std::function<void(const Coord&, std::int32_t)> descend = [&](const Coord& o,
                                                                  std::int32_t s) {
        if (overflow.load(std::memory_order_relaxed) || stage.cancelled()) return;
        Coord hi = (o + Coord::Constant(s - 1)).cwiseMin(region.hi);
        BlockBox node{o, hi};
        const std::size_t nodeBlocks = node.count();
        Interval b;
        {
            Evaluator& e = evaluators.local();
            b = e.bound(testBox(o, hi));
            ++bounds.local();
        }
        if (b.hi <= iso) {  // wholly outside (f == iso counts as outside)
            stage.add(nodeBlocks);
            return;
        }
        if (b.lo > iso) {  // wholly inside
            interior.local().push_back(node);
            stage.add(nodeBlocks);
            return;
        }
        if (s == 1) {
            selected.local().push_back(o);
            if (count.fetch_add(1) + 1 > maxBlocks) overflow.store(true);
            stage.add(1);
            return;
        }
        std::int32_t half = s / 2;
        Coord children[8];
        int n = 0;
        for (int i = 0; i < 8; ++i) {
            Coord c = o + half * Coord(i & 1, (i >> 1) & 1, (i >> 2) & 1);
            if ((c.array() <= region.hi.array()).all()) children[n++] = c;
        }
        if (s >= 8) {
            parallelFor(0, n, [&](int i) { descend(children[i], half); });
        } else {
            for (int i = 0; i < n; ++i) descend(children[i], half);
        }
    };
    descend(region.lo, size);

    if (overflow.load()) throw limitError(count.load());
    stage.finish();

    for (auto& v : selected) sel.blocks.insert(sel.blocks.end(), v.begin(), v.end());
    for (auto& v : interior) sel.interior.insert(sel.interior.end(), v.begin(), v.end());
    for (std::size_t n : bounds) sel.boundsEvaluated += n;
    std::sort(sel.blocks.begin(), sel.blocks.end(), coordLess);
    std::sort(sel.interior.begin(), sel.interior.end(),
              [](const BlockBox& a, const BlockBox& b) { return coordLess(a.lo, b.lo); });
    for (const BlockBox& bb : sel.interior) sel.interiorBlocks += bb.count();
    return sel;
}

}  // namespace detail
}  // namespace blobtree
