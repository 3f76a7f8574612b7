/// `blobtree info SCENE`: node counts, depth, bounds, Lipschitz bound and program sizes as JSON.

#include <cmath>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli_common.h"

namespace blobtree::cli {

namespace {

using ojson = nlohmann::ordered_json;

/// A number, or null if it is not finite.
ojson finiteOrNull(Real v) { return std::isfinite(v) ? ojson(v) : ojson(nullptr); }

ojson vecOrNull(const Vec3& v) {
    return ojson::array({finiteOrNull(v.x()), finiteOrNull(v.y()), finiteOrNull(v.z())});
}

/// {"min": [...], "max": [...]} with null for infinite sides; null for an empty box.
ojson boxJson(const AABB& box) {
    if (box.empty()) return nullptr;
    return ojson{{"min", vecOrNull(box.lo)}, {"max", vecOrNull(box.hi)}};
}

struct InfoOptions {
    std::string scene;
};

int runInfo(const InfoOptions& opt) {
    Scene scene = loadSceneArgument(opt.scene);
    TreeInfo info = describe(scene.root);
    Program program = compileScene(scene, opt.scene);
    ProgramStats stats = program.stats();

    ojson out;
    out["scene"] = displayName(opt.scene);
    ojson counts = ojson::object();
    for (const auto& c : info.counts) counts[c.first] = c.second;
    out["counts"] = counts;
    out["nodes"] = {{"unique", info.uniqueNodes},
                    {"expanded", info.expandedNodes},
                    {"shared", info.sharedNodes}};
    out["depth"] = info.depth;
    out["particles"] = info.particles;
    out["definitions"] = scene.definitions.size();
    out["bounds"] = boxJson(program.bounds());
    out["support"] = boxJson(program.support());
    out["extent"] = boxJson(program.extent());
    out["lipschitz"] = finiteOrNull(program.lipschitz());
    out["iso"] = scene.params.iso;
    out["cutoff"] = scene.params.cutoff;
    out["scale"] = finiteOrNull(program.scale());
    out["program"] = {{"tapes", stats.tapes},           {"clauses", stats.clauses},
                      {"primitives", stats.primitives}, {"instances", stats.instances},
                      {"groups", stats.groups},         {"bvh_nodes", stats.bvhNodes},
                      {"frames", stats.frames},         {"bytes", stats.bytes}};
    OutputFile stdoutFile("-");
    stdoutFile.write(out.dump(2) + "\n");
    stdoutFile.commit();
    return kExitOk;
}

}  // namespace

void addInfoCommand(CLI::App& parent, std::vector<Subcommand>& commands) {
    auto opt = std::make_shared<InfoOptions>();
    CLI::App* sub = parent.add_subcommand(
        "info", "Print node counts, depth, bounds, Lipschitz bound and program sizes as JSON");
    sub->footer(
        "Output: JSON with counts (per node kind, instances counted per use), nodes (unique, "
        "expanded, shared), depth, particles (in the particle sets, per use), definitions, bounds, support and extent ({min, max}, null for "
        "an infinite side, null if empty), lipschitz (null if unbounded), iso, cutoff, scale and "
        "program (tapes, clauses, primitives, instances, groups, bvh_nodes, frames, bytes).");
    addSceneArgument(*sub, opt->scene);
    commands.push_back(Subcommand{sub, [opt] { return runInfo(*opt); }});
}

}  // namespace blobtree::cli
