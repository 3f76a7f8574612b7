/// `blobtree mesh SCENE -o FILE.{obj,ply,stl,off}`: a triangle mesh of the isosurface.

#include "cli_common.h"

#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/marching_cubes.h>
#include <blobtree/polygonize/mesh_files.h>
#include <blobtree/polygonize/sampling.h>

#include <chrono>
#include <memory>
#include <optional>

#include "adapters.h"
#include "progress.h"

namespace blobtree::cli {

namespace {

struct MeshOptions {
    std::string scene, output;
    double voxelSize = 0;
    double cubeSize = 0;
    int resolution = 0;
    std::string method = "mc";
    double adaptivity = 0;
    int threads = 0;
    bool quiet = false;
};

int runMesh(const MeshOptions& opt) {
    std::optional<VdbFiles> vdb;
    if (opt.method == "vdb") vdb.emplace("mesh --method vdb");
    Scene scene = loadSceneArgument(opt.scene);
    if (opt.voxelSize < 0 || opt.resolution < 0 || opt.cubeSize < 0)
        throw InputError("--voxel-size, --cube-size and --resolution must be positive");
    double voxelSize = opt.voxelSize;
    if (opt.cubeSize > 0) {
        if (opt.voxelSize > 0) throw InputError("give --voxel-size or --cube-size, not both");
        Real r = sceneParticleRadius(scene.root);
        if (!(r > 0))
            throw InputError("--cube-size is in units of a particle set's \"particle_radius\", "
                             "which " + displayName(opt.scene) + " does not give");
        voxelSize = opt.cubeSize * r;
    }
    if (!(opt.adaptivity >= 0 && opt.adaptivity <= 1)) throw InputError("--adaptivity must be in [0, 1]");
    // "-" names standard input or output elsewhere: never a file of that name
    if (opt.output == "-")
        throw InputError("mesh -o -: the mesh is written to a file, not to standard output");
    meshFormatFromPath(opt.output);  // refuses an unknown extension
    checkWritable(opt.output);
    Program program = compileScene(scene, opt.scene);
    GridOptions grid;
    grid.voxelSize = voxelSize;
    grid.resolution = voxelSize > 0 ? 0 : (opt.resolution > 0 ? opt.resolution : 128);
    grid.threads = opt.threads;
    ProgressReporter reporter(opt.quiet);
    ProgressCallback progress = reporter.callback();
    auto start = std::chrono::steady_clock::now();
    IndexedMesh mesh;
    if (opt.method == "mc") {
        MarchingCubesOptions mo;
        mo.grid = grid;
        mesh = marchingCubes(program, mo, nullptr, progress);
    } else {
        SampleOptions so;
        so.grid = grid;
        so.bandWidth = 1;
        SampledGrid sampled = sample(program, so, progress);
        VolumeMeshOptions vo;
        vo.adaptivity = opt.adaptivity;
        vo.normalsFrom = &program;
        mesh = vdb->volumeToMesh(sampled, vo);
    }
    writeMeshFile(mesh, opt.output);
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!opt.quiet) {
        MeshTopology topo = analyzeMesh(mesh);
        std::fprintf(stderr,
                     "mesh: %zu vertices, %zu triangles, %zu boundary and %zu non-manifold edges, "
                     "Euler characteristic %lld, peak memory %.0f MiB, %.3f s -> %s\n",
                     topo.vertices, topo.triangles, topo.boundaryEdges, topo.nonManifoldEdges,
                     topo.eulerCharacteristic, peakMemoryMiB(), seconds, opt.output.c_str());
    }
    return kExitOk;
}

}  // namespace

void addMeshCommand(CLI::App& parent, std::vector<Subcommand>& commands) {
    auto opt = std::make_shared<MeshOptions>();
    CLI::App* sub = parent.add_subcommand("mesh", "Polygonize the isosurface into a triangle mesh");
    sub->footer("Methods: mc (default), marching cubes straight from the field over sparse 8^3 "
                "blocks, vertices placed on the surface by root search, watertight where the "
                "surface is closed; vdb, OpenVDB's volumeToMesh on a sparse sampled grid. The "
                "format follows the extension (.obj .ply .stl .off); the file is written only on "
                "success.");
    addSceneArgument(*sub, opt->scene);
    sub->add_option("-o,--output", opt->output, "Output mesh file (.obj, .ply, .stl, .off)")->required();
    sub->add_option("--voxel-size", opt->voxelSize, "Cell size in scene units");
    sub->add_option("--cube-size", opt->cubeSize,
                    "Cell size in units of the scene's particle radius (\"particle_radius\" of "
                    "its particle sets; 1.5 is splashsurf's example)");
    sub->add_option("--resolution", opt->resolution,
                    "Cells along the longest side of the bounds (default 128)");
    sub->add_option("--method", opt->method, "mc (default) or vdb")->check(CLI::IsMember({"mc", "vdb"}));
    sub->add_option("--adaptivity", opt->adaptivity, "vdb method: OpenVDB adaptivity in [0, 1]");
    sub->add_option("--threads", opt->threads, "Threads (default 0: all cores)");
    sub->add_flag("--quiet,-q", opt->quiet, "No progress on standard error");
    commands.push_back(Subcommand{sub, [opt] { return runMesh(*opt); }});
}

}  // namespace blobtree::cli
