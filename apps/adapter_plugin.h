#pragma once
/// @file adapter_plugin.h
/// The interface between the `blobtree` executable and its adapter plugins: the modules
/// libblobtree_cli_openmesh.so (reading mesh files for `verify`, through blobtree::openmesh) and
/// libblobtree_cli_vdb.so (.vdb files and volumeToMesh, through blobtree::vdb). The executable
/// links neither OpenMesh nor OpenVDB; it opens a plugin (dlopen) only when a command needs it,
/// so that the commands which need neither start without loading them (apps/adapters.h).
///
/// Each plugin exports one C symbol, a function returning its table of functions. The tables
/// pass the core's C++ types (IndexedMesh, SampledGrid, std::string) by reference: plugin and
/// executable are built together, from the same headers, against the same libstdc++, and the
/// executable refuses a plugin whose abi, version or layout key differs from its own. A plugin
/// carries its own copy of the core code it calls (static libraries, symbols hidden), so no
/// exception crosses the boundary: a plugin function catches everything and fills a
/// PluginFailure, which the executable throws again as the error it describes.

#include <blobtree/fields/error.h>
#include <blobtree/polygonize/indexed_mesh.h>
#include <blobtree/polygonize/openmesh/mesh_io.h>
#include <blobtree/polygonize/sampling.h>
#include <blobtree/polygonize/vdb/vdb.h>

#include <cstddef>
#include <new>
#include <string>

namespace blobtree::cli {

/// The revision of the tables below; changed with any change of their layout or meaning.
constexpr int kPluginAbi = 2;

/// The sizes of the types that cross the boundary, in one number: a plugin built from other
/// headers than the executable is refused instead of misreading them.
constexpr std::size_t pluginLayoutKey() {
    std::size_t key = 0;
    for (std::size_t size :
         {sizeof(std::string), sizeof(IndexedMesh), sizeof(SampledGrid), sizeof(OpenMeshReport),
          sizeof(VolumeMeshOptions), sizeof(ErrorKind)}) {
        key = key * 1000003u + size;
    }
    return key;
}

/// The outcome of a plugin call: nothing, or the exception it threw, as plain data.
struct PluginFailure {
    enum class Type {
        None,         ///< the call succeeded
        Error,        ///< a blobtree::Error of @c kind; @c message as the command line prints it
        OutOfMemory,  ///< std::bad_alloc
        Exception,    ///< another std::exception (@c message is its what()) or an unknown one
    };
    Type type = Type::None;
    ErrorKind kind = ErrorKind::Internal;
    std::string message;
};

/// The first members of every table, the same in every revision.
struct PluginHeader {
    int abi;              ///< kPluginAbi of the plugin's build
    const char* version;  ///< the project version of the plugin's build
    std::size_t layoutKey;
};

/// libblobtree_cli_openmesh.so: blobtree::openmesh's mesh reader (mesh_io.h). The command line
/// writes mesh files with the core's writers (mesh_files.h).
struct OpenMeshPluginApi {
    PluginHeader header;
    /// readMesh, into @p mesh.
    void (*readMesh)(const std::string& path, OpenMeshReport* report, bool weld, IndexedMesh& mesh,
                     PluginFailure& failure);
};

/// libblobtree_cli_vdb.so: blobtree::vdb's .vdb files and volumeToMesh (vdb.h).
struct VdbPluginApi {
    PluginHeader header;
    /// writeVdb.
    void (*writeVdb)(const SampledGrid& grid, const std::string& path, const std::string& gridName,
                     PluginFailure& failure);
    /// vdbVolumeToMesh, into @p mesh. options.normalsFrom, if set, is read by the plugin.
    void (*volumeToMesh)(const SampledGrid& grid, const VolumeMeshOptions& options,
                         VolumeMeshStats* stats, IndexedMesh& mesh, PluginFailure& failure);
};

/// The exported entry points (extern "C", no arguments, returning the table).
constexpr const char* kOpenMeshPluginEntry = "blobtree_cli_openmesh_plugin";
constexpr const char* kVdbPluginEntry = "blobtree_cli_vdb_plugin";

/// Plugin side: runs @p body, turning whatever it throws into @p failure.
template <typename Body>
void runGuarded(PluginFailure& failure, Body&& body) noexcept {
    failure = PluginFailure{};
    try {
        try {
            body();
        } catch (const InvalidArgument& e) {
            failure.type = PluginFailure::Type::Error;
            failure.kind = e.kind();
            failure.message = e.message();
        } catch (const Error& e) {
            failure.type = PluginFailure::Type::Error;
            failure.kind = e.kind();
            failure.message = e.what();
        } catch (const std::bad_alloc&) {
            failure.type = PluginFailure::Type::OutOfMemory;
        } catch (const std::exception& e) {
            failure.type = PluginFailure::Type::Exception;
            failure.message = e.what();
        } catch (...) {
            failure.type = PluginFailure::Type::Exception;
            failure.message = "unknown exception";
        }
    } catch (...) {  // copying a message ran out of memory
        failure.type = PluginFailure::Type::OutOfMemory;
        failure.message.clear();
    }
}

}  // namespace blobtree::cli
