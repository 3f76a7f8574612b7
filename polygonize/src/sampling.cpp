#include <blobtree/polygonize/sampling.h>
#include <blobtree/tree/tree.h>

#include "block_select.h"

#include <algorithm>
#include <cmath>

namespace blobtree {

void SampledGrid::Block::setActive(int off, bool on) {
    std::uint64_t bit = std::uint64_t(1) << (off & 63);
    if (on) active[off >> 6] |= bit;
    else active[off >> 6] &= ~bit;
}

void SampledGrid::buildIndex() {
    m_index.clear();
    m_index.reserve(blocks.size());
    for (std::uint32_t i = 0; i < blocks.size(); ++i) m_index[detail::blockKey(blocks[i].coord)] = i;
}

const SampledGrid::Block* SampledGrid::findBlock(const Coord& b) const {
    auto it = m_index.find(detail::blockKey(b));
    return it == m_index.end() ? nullptr : &blocks[it->second];
}

float SampledGrid::value(const Coord& v) const {
    Coord b = blockOf(v);
    if (const Block* blk = findBlock(b)) {
        Coord l = v - kBlockDim * b;
        return blk->values[std::size_t(offset(l.x(), l.y(), l.z()))];
    }
    for (const BlockBox& box : interior)
        if (box.contains(b)) return insideValue;
    return outsideValue;
}

bool SampledGrid::isActive(const Coord& v) const {
    Coord b = blockOf(v);
    const Block* blk = findBlock(b);
    if (!blk) return false;
    Coord l = v - kBlockDim * b;
    return blk->isActive(offset(l.x(), l.y(), l.z()));
}

std::size_t SampledGrid::activeVoxelCount() const {
    std::size_t n = 0;
    for (const Block& b : blocks)
        for (std::uint64_t w : b.active) n += std::size_t(__builtin_popcountll(w));
    return n;
}

SampledGrid sample(const Program& program, const SampleOptions& options,
                   const ProgressCallback& progress) {
    if (!program.valid()) throw InvalidArgument("program", "empty program");
    if (!(options.bandWidth >= 1 && std::isfinite(options.bandWidth)))
        throw InvalidArgument("bandWidth", "the narrow band must be at least 1 voxel wide");

    detail::Stopwatch clock;
    SampledGrid grid;
    grid.iso = program.params().iso;
    grid.bandWidth = options.bandWidth;
    grid.sceneScale = program.scale();
    grid.units = options.units;

    detail::GridSetup setup = detail::setupGrid(program, options.grid, options.bandWidth + 1);
    grid.transform = setup.xf;
    grid.stats.regionBlocks = setup.blocks.count();
    const Real h = setup.xf.voxelSize;
    const Real band = options.bandWidth;
    const Real iso = grid.iso;

    detail::runWithThreads(options.grid.threads, [&] {
        // Select the blocks the surface may come within the band of
        detail::SelectParams sp;
        sp.padLo = sp.padHi = band;
        sp.dense = options.dense;
        sp.bytesPerBlock = sizeof(SampledGrid::Block) + 64;
        sp.maxMemory = options.grid.maxMemory;
        sp.what = "sampling";
        detail::BlockSelection sel = detail::selectBlocks(program, setup, sp, progress);
        grid.stats.boundsEvaluated = sel.boundsEvaluated;
        grid.stats.interiorBlocks = sel.interiorBlocks;
        grid.interior = std::move(sel.interior);
        grid.stats.selectSeconds = clock.lap();

        // Evaluate each block on the program specialised to it
        grid.blocks.resize(sel.blocks.size());
        detail::StageProgress stage(progress, "sample", grid.blocks.size());
        detail::ThreadLocal<Evaluator> evaluators([&] { return Evaluator(program); });
        detail::ThreadLocal<Real> maxDev;  // value-initialised: 0
        detail::parallelFor(std::size_t(0), grid.blocks.size(), [&](std::size_t i) {
            if (stage.cancelled()) return;
            SampledGrid::Block& blk = grid.blocks[i];
            blk.coord = sel.blocks[i];
            const Coord base = kBlockDim * blk.coord;
            Vec3 points[kBlockVoxels];
            Real values[kBlockVoxels];
            for (int x = 0; x < kBlockDim; ++x)
                for (int y = 0; y < kBlockDim; ++y)
                    for (int z = 0; z < kBlockDim; ++z)
                        points[SampledGrid::offset(x, y, z)] =
                            setup.xf.worldFromIndex(Coord(base + Coord(x, y, z)));
            AABB box(points[0], points[kBlockVoxels - 1]);
            Evaluator& e = evaluators.local();
            e.valuesInBox(box, points, kBlockVoxels, values);
            // Active: possibly within the band (|f - iso| <= L band h)
            Real lip = e.lipschitz(box.inflated(band * h));
            Real threshold = std::isfinite(lip) ? lip * band * h : kInfinity;
            Real& dev = maxDev.local();
            for (int k = 0; k < kBlockVoxels; ++k) {
                Real d = std::fabs(values[k] - iso);
                blk.values[std::size_t(k)] = float(values[k]);
                blk.setActive(k, d <= threshold || !std::isfinite(d));
                if (std::isfinite(d)) dev = std::max(dev, d);
            }
            stage.add(1);
        });
        stage.finish();

        // Placeholders beyond every sample, strictly on their side of iso (as floats)
        Real delta = 0;
        for (Real d : maxDev) delta = std::max(delta, d);
        if (!(delta > 0)) delta = std::max(std::fabs(iso), Real(1));
        float out = float(iso - delta), in = float(iso + delta);
        if (!(Real(out) < iso)) out = std::nextafter(float(iso), -HUGE_VALF);
        if (!(Real(in) > iso)) in = std::nextafter(float(iso), HUGE_VALF);
        grid.outsideValue = out;
        grid.insideValue = in;
    });

    grid.buildIndex();
    grid.stats.blocks = grid.blocks.size();
    grid.stats.evaluations = grid.blocks.size() * std::size_t(kBlockVoxels);
    grid.stats.activeVoxels = grid.activeVoxelCount();
    grid.stats.sampleSeconds = clock.lap();
    return grid;
}

}  // namespace blobtree
