/// `blobtree render SCENE -o FILE.png`: a shaded image of the isosurface.

#include <blobtree/raymarch/render.h>

#include <cstdio>
#include <memory>
#include <thread>

#include "cli_common.h"
#include "progress.h"
#include "render_settings.h"

namespace blobtree::cli {

namespace {

struct RenderOptions {
    std::string scene;
    std::string output;
    int width = -1, height = -1;  // -1: from the scene
    int threads = 0;
    int samples = 1;
    bool quiet = false;
    bool noShadows = false;
    std::string method = "auto";
};

int runRender(const RenderOptions& opt) {
    Scene scene = loadSceneArgument(opt.scene);
    int width = opt.width != -1 ? opt.width : scene.image.width;
    int height = opt.height != -1 ? opt.height : scene.image.height;
    if (width <= 0 || height <= 0 || width > 16384 || height > 16384)
        throw InputError("--width and --height must be between 1 and 16384");
    if (opt.threads < 0) throw InputError("--threads must be >= 0");
    if (opt.samples < 1 || opt.samples > 16) throw InputError("--samples must be between 1 and 16");
    // "-" names standard input or output elsewhere: never a file of that name
    if (opt.output == "-")
        throw InputError("render -o -: the PNG image is written to a file, not to standard output");
    checkWritable(opt.output);  // refuse an unwritable output before the work starts
    Program program = compileScene(scene, opt.scene);
    RenderSettings rs = renderSettingsFor(scene, program, width, height);
    rs.threads = opt.threads;
    rs.samples = opt.samples;
    rs.shadows = !opt.noShadows;
    rs.intersect.method = intersectMethodFromName(opt.method);
    ProgressReporter progress(opt.quiet);
    rs.progress = progress.stageCallback("render");
    RenderStats stats;
    Image img;
    try {
        img = render(program, rs, &stats);
    } catch (const std::invalid_argument& e) {
        throw InputError(displayName(opt.scene) + ": " + e.what());
    }
    writePng(img, opt.output);
    if (!opt.quiet)
        std::fprintf(stderr, "render: %dx%d, %zu rays, peak memory %.0f MiB, %.3f s -> %s\n",
                     width, height, stats.rays, peakMemoryMiB(), stats.seconds,
                     opt.output.c_str());
    return kExitOk;
}

}  // namespace

void addRenderCommand(CLI::App& parent, std::vector<Subcommand>& commands) {
    auto opt = std::make_shared<RenderOptions>();
    CLI::App* sub = parent.add_subcommand("render", "Render the isosurface to a PNG image");
    sub->footer("Camera, lights, material and image size come from the scene (defaults: a camera "
                "framing the solid, one light over the camera's shoulder). The image is written "
                "only on success.");
    addSceneArgument(*sub, opt->scene);
    sub->add_option("-o,--output", opt->output, "Output PNG file")->required();
    sub->add_option("--width", opt->width, "Image width in pixels (default: the scene's)");
    sub->add_option("--height", opt->height, "Image height in pixels (default: the scene's)");
    sub->add_option("--threads", opt->threads, "Threads (default 0: all cores)");
    sub->add_option("--samples", opt->samples, "Samples per pixel along each axis (1..16)");
    sub->add_flag("--no-shadows", opt->noShadows, "No shadow rays");
    sub->add_flag("--quiet,-q", opt->quiet, "No progress on standard error");
    addMethodOption(*sub, opt->method);
    commands.push_back(Subcommand{sub, [opt] { return runRender(*opt); }});
}

}  // namespace blobtree::cli
