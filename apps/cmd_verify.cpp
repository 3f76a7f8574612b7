/// `blobtree verify SCENE --mesh FILE`: how well a mesh matches the field, as JSON.

#include "cli_common.h"

#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/verify.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <memory>

#include "adapters.h"
#include "progress.h"

namespace blobtree::cli {

namespace {

struct VerifyCmdOptions {
    std::string scene, mesh;
    std::size_t rays = 4096;
    std::uint64_t seed = 1;
    int threads = 0;
    bool progress = false;
    bool quiet = false;
};

nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

int runVerify(const VerifyCmdOptions& opt) {
    if (opt.threads < 0) throw InputError("--threads must be >= 0");
    MeshFiles meshFiles("verify: reading mesh files");
    Scene scene = loadSceneArgument(opt.scene);
    OpenMeshReport om;
    IndexedMesh mesh = meshFiles.read(opt.mesh, &om);
    Program program = compileScene(scene, opt.scene);
    VerifyOptions vo;
    vo.rays = opt.rays;
    vo.seed = opt.seed;
    vo.threads = opt.threads;
    ProgressReporter progress(opt.quiet || !opt.progress);
    VerifyReport r = verifyMesh(program, mesh, vo, progress.callback());
    nlohmann::json j;
    j["scene"] = opt.scene;
    j["mesh"] = opt.mesh;
    j["scale"] = number(r.scale);
    j["vertices"] = r.topology.vertices;
    j["triangles"] = r.topology.triangles;
    j["vertex_distance"] = {{"max", number(r.vertexDistance.max)},
                            {"mean", number(r.vertexDistance.mean)},
                            {"rms", number(r.vertexDistance.rms)},
                            {"count", r.vertexDistance.count},
                            {"failed", r.vertexDistance.failed}};
    j["centroid_distance"] = {{"max", number(r.centroidDistance.max)},
                              {"mean", number(r.centroidDistance.mean)},
                              {"count", r.centroidDistance.count}};
    j["rays"] = {{"count", r.rays},
                 {"agree", r.raysAgree},
                 {"agreement", number(r.rayAgreement)},
                 {"both_hit", r.raysBothHit},
                 {"mesh_only", r.raysMeshOnly},
                 {"field_only", r.raysFieldOnly},
                 {"max_hit_distance", number(r.maxHitDistance)},
                 {"mean_hit_distance", number(r.meanHitDistance)}};
    j["normals"] = {{"from_mesh", r.meshHasNormals},
                    {"compared", r.normalsCompared},
                    {"max_angle_rad", number(r.maxNormalAngle)},
                    {"mean_angle_rad", number(r.meanNormalAngle)},
                    {"flipped_triangles", r.flippedTriangles}};
    j["topology"] = {{"boundary_edges", r.topology.boundaryEdges},
                     {"non_manifold_edges", r.topology.nonManifoldEdges},
                     {"non_manifold_vertices", r.topology.nonManifoldVertices},
                     {"misoriented_edges", r.topology.misorientedEdges},
                     {"components", r.topology.components},
                     {"euler_characteristic", r.topology.eulerCharacteristic},
                     {"closed_manifold", r.topology.closedManifold()},
                     {"area", number(r.topology.area)},
                     {"volume", number(r.topology.volume)}};
    j["openmesh"] = {{"failed_add_face", om.failedFaces},
                     {"importer_complex_faces", om.importerComplexFaces},
                     {"boundary_edges", om.boundaryEdges},
                     {"non_manifold_vertices", om.nonManifoldVertices}};
    OutputFile out("-");
    out.write(j.dump(2) + "\n");
    out.commit();
    return kExitOk;
}

}  // namespace

void addVerifyCommand(CLI::App& parent, std::vector<Subcommand>& commands) {
    auto opt = std::make_shared<VerifyCmdOptions>();
    CLI::App* sub = parent.add_subcommand("verify", "Check a mesh against the field (JSON report)");
    sub->footer("Reports the distance of the mesh's vertices (and triangle centroids) to the "
                "surface, the agreement of rays traced against the mesh (watertight triangle "
                "test) and against the field, the normal angle error, boundary and non-manifold "
                "edges and the Euler characteristic.");
    addSceneArgument(*sub, opt->scene);
    sub->add_option("--mesh,-m", opt->mesh, "Mesh file (.obj, .ply, .stl, .off)")->required();
    sub->add_option("--rays", opt->rays, "Rays traced against both (default 4096)");
    sub->add_option("--seed", opt->seed, "Seed of the rays");
    sub->add_option("--threads", opt->threads, "Threads (default 0: all cores)");
    sub->add_flag("--progress", opt->progress, "Show progress on standard error");
    sub->add_flag("--quiet,-q", opt->quiet, "No progress on standard error (the default)");
    commands.push_back(Subcommand{sub, [opt] { return withThreads(opt->threads, [&] { return runVerify(*opt); }); }});
}

}  // namespace blobtree::cli
