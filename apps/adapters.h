#pragma once
/// @file adapters.h
/// The OpenMesh and OpenVDB adapters as the commands use them, loaded on first use from their
/// plugins (adapter_plugin.h). A plugin is looked for in the directory named by the
/// environment variable BLOBTREE_PLUGIN_DIR if it is set (and only there), otherwise beside the
/// executable (the build tree) and in the install's plugin directory relative to it
/// (BLOBTREE_PLUGIN_RELATIVE_DIR, e.g. ../lib/blobtree). It is opened once and stays loaded.
///
/// The constructors throw the InputError (exit status 2, one line) for a command that cannot
/// run: "WHAT needs PACKAGE, and this blobtree was built without it (OPTION=OFF)" in a build
/// without the adapter, "WHAT needs PACKAGE, and its plugin FILE could not be loaded: REASON"
/// when the plugin is missing or broken. The other functions throw what the adapter throws.

#include <blobtree/polygonize/indexed_mesh.h>
#include <blobtree/polygonize/openmesh/mesh_io.h>
#include <blobtree/polygonize/sampling.h>
#include <blobtree/polygonize/vdb/vdb.h>

#include <string>

namespace blobtree::cli {

struct OpenMeshPluginApi;
struct VdbPluginApi;

/// Mesh files read through OpenMesh (blobtree::openmesh, mesh_io.h), with OpenMesh's report on
/// them. (Mesh files are written by the core's writers, mesh_files.h.)
class MeshFiles {
  public:
    /// @p what names the command or option in the message if the adapter is missing.
    explicit MeshFiles(const std::string& what);

    IndexedMesh read(const std::string& path, OpenMeshReport* report = nullptr,
                     bool weld = true) const;

  private:
    const OpenMeshPluginApi* m_api;
};

/// .vdb files and OpenVDB's volumeToMesh (blobtree::vdb, vdb.h).
class VdbFiles {
  public:
    explicit VdbFiles(const std::string& what);

    void write(const SampledGrid& grid, const std::string& path,
               const std::string& gridName = "field") const;
    IndexedMesh volumeToMesh(const SampledGrid& grid, const VolumeMeshOptions& options = {},
                             VolumeMeshStats* stats = nullptr) const;

  private:
    const VdbPluginApi* m_api;
};

}  // namespace blobtree::cli
