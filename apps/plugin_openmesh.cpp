/// The plugin libblobtree_cli_openmesh.so: blobtree::openmesh's mesh reader for the command
/// line's `verify` (adapter_plugin.h).

#include <blobtree/polygonize/openmesh/mesh_io.h>

#include "adapter_plugin.h"

namespace blobtree::cli {

namespace {

void readMeshFile(const std::string& path, OpenMeshReport* report, bool weld, IndexedMesh& mesh,
                  PluginFailure& failure) {
    runGuarded(failure, [&] { mesh = readMesh(path, report, weld); });
}

const OpenMeshPluginApi kApi = {{kPluginAbi, BLOBTREE_VERSION_STRING, pluginLayoutKey()},
                                readMeshFile};

}  // namespace

}  // namespace blobtree::cli

extern "C" __attribute__((visibility("default"))) const blobtree::cli::OpenMeshPluginApi*
blobtree_cli_openmesh_plugin() {
    return &blobtree::cli::kApi;
}
