/// `blobtree sample SCENE -o FILE.vdb`: the field in a sparse OpenVDB FloatGrid.

#include "cli_common.h"

#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/sampling.h>

#include <memory>

#include "adapters.h"
#include "progress.h"

namespace blobtree::cli {

namespace {

struct SampleCmdOptions {
    std::string scene, output;
    double voxelSize = 0;
    int resolution = 0;
    double band = 3;
    int threads = 0;
    bool quiet = false;
};

int runSample(const SampleCmdOptions& opt) {
    VdbFiles vdb("sample");
    Scene scene = loadSceneArgument(opt.scene);
    if (opt.voxelSize < 0 || opt.resolution < 0)
        throw InputError("--voxel-size and --resolution must be positive");
    // "-" names standard input or output elsewhere: never a file of that name
    if (opt.output == "-")
        throw InputError("sample -o -: the grid is written to a .vdb file, not to standard output");
    checkWritable(opt.output);
    Program program = compileScene(scene, opt.scene);
    SampleOptions so;
    so.grid.voxelSize = opt.voxelSize;
    so.grid.resolution = opt.voxelSize > 0 ? 0 : (opt.resolution > 0 ? opt.resolution : 128);
    so.grid.threads = opt.threads;
    so.bandWidth = opt.band;
    ProgressReporter progress(opt.quiet);
    SampledGrid grid = sample(program, so, progress.callback());
    vdb.write(grid, opt.output, "field");
    if (!opt.quiet)
        std::fprintf(stderr, "sample: %zu blocks of 8^3 voxels, voxel size %.6g -> %s\n",
                     grid.stats.blocks, grid.transform.voxelSize, opt.output.c_str());
    return kExitOk;
}

}  // namespace

void addSampleCommand(CLI::App& parent, std::vector<Subcommand>& commands) {
    auto opt = std::make_shared<SampleCmdOptions>();
    CLI::App* sub = parent.add_subcommand("sample", "Sample the field into a sparse OpenVDB grid");
    sub->footer("Only the 8^3 blocks that the interval bounds say may hold the surface (within "
                "the narrow band) are evaluated. The FloatGrid is named \"field\"; its metadata "
                "hold iso, voxel_size, band_width_voxels and scene_scale. Written only on success.");
    addSceneArgument(*sub, opt->scene);
    sub->add_option("-o,--output", opt->output, "Output .vdb file")->required();
    sub->add_option("--voxel-size", opt->voxelSize, "Voxel size in scene units");
    sub->add_option("--resolution", opt->resolution,
                    "Voxels along the longest side of the bounds (default 128)");
    sub->add_option("--band", opt->band, "Narrow band half width in voxels (default 3)");
    sub->add_option("--threads", opt->threads, "Threads (default 0: all cores)");
    sub->add_flag("--quiet,-q", opt->quiet, "No progress on standard error");
    commands.push_back(Subcommand{sub, [opt] { return withThreads(opt->threads, [&] { return runSample(*opt); }); }});
}

}  // namespace blobtree::cli
