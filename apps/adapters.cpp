#include "adapters.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>
#include <vector>

#include "adapter_plugin.h"
#include "cli_common.h"

#ifndef BLOBTREE_PLUGIN_RELATIVE_DIR
#define BLOBTREE_PLUGIN_RELATIVE_DIR "../lib/blobtree"
#endif

namespace blobtree::cli {

namespace {

/// The error a plugin call reported, thrown again in the executable: main() prints it as it
/// would have printed the original (the message of an InvalidArgument has its field prefix).
void throwIfFailed(const PluginFailure& failure) {
    switch (failure.type) {
        case PluginFailure::Type::None:
            return;
        case PluginFailure::Type::Error:
            throw Error(failure.kind, failure.message);
        case PluginFailure::Type::OutOfMemory:
            throw std::bad_alloc();
        case PluginFailure::Type::Exception:
            throw std::runtime_error(failure.message);
    }
    throw std::runtime_error("plugin call failed");
}

#if BLOBTREE_HAVE_OPENMESH || BLOBTREE_HAVE_OPENVDB

/// The directory of the running executable (from /proc/self/exe, symbolic links resolved);
/// empty if it cannot be read.
std::string executableDirectory() {
    std::vector<char> buffer(4096);
    ssize_t n = ::readlink("/proc/self/exe", buffer.data(), buffer.size());
    if (n <= 0 || static_cast<std::size_t>(n) >= buffer.size()) return {};
    std::string path(buffer.data(), static_cast<std::size_t>(n));
    std::size_t slash = path.rfind('/');
    if (slash == std::string::npos) return {};
    return slash == 0 ? "/" : path.substr(0, slash);
}

/// Where plugins are looked for, in order (see adapters.h).
std::vector<std::string> pluginDirectories() {
    const char* dir = std::getenv("BLOBTREE_PLUGIN_DIR");
    if (dir != nullptr && *dir != '\0') return {dir};
    std::string exe = executableDirectory();
    if (exe.empty()) return {};
    return {exe, exe + "/" BLOBTREE_PLUGIN_RELATIVE_DIR};
}

/// Opens the plugin @p file (the first found in pluginDirectories(), which must then load)
/// and returns the address of its entry @p entry. Throws the InputError naming @p what,
/// @p package, the file and the reason.
void* openPlugin(const char* file, const char* entry, const std::string& what,
                 const char* package) {
    std::vector<std::string> dirs = pluginDirectories();
    std::string reason;
    for (const std::string& dir : dirs) {
        std::string path = dir + "/" + file;
        if (::access(path.c_str(), F_OK) != 0) continue;
        void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (handle == nullptr) {
            const char* err = ::dlerror();
            reason = err != nullptr ? err : path + ": dlopen failed";
            break;
        }
        void* symbol = ::dlsym(handle, entry);
        if (symbol != nullptr) return symbol;
        reason = path + ": no symbol " + entry;
        break;
    }
    if (reason.empty() && dirs.empty()) {
        reason =
            "the executable's directory is unknown (BLOBTREE_PLUGIN_DIR names the plugins' "
            "directory)";
    } else if (reason.empty()) {
        reason = "not found in ";
        for (std::size_t i = 0; i < dirs.size(); ++i) reason += (i > 0 ? ", " : "") + dirs[i];
        reason += " (BLOBTREE_PLUGIN_DIR names the plugins' directory)";
    }
    throw InputError(what + " needs " + package + ", and its plugin " + file +
                     " could not be loaded: " + reason);
}

/// Refuses a plugin of another build (see adapter_plugin.h).
void checkHeader(const PluginHeader& header, const char* file, const std::string& what,
                 const char* package) {
    if (header.abi == kPluginAbi && std::strcmp(header.version, BLOBTREE_VERSION_STRING) == 0 &&
        header.layoutKey == pluginLayoutKey()) {
        return;
    }
    throw InputError(what + " needs " + package + ", and its plugin " + file +
                     " could not be loaded: it was built for blobtree " + header.version +
                     " (plugin interface " + std::to_string(header.abi) + "), not " +
                     BLOBTREE_VERSION_STRING + " (" + std::to_string(kPluginAbi) +
                     ") or with other headers");
}

/// The table of the plugin @p file, opened on the first call.
template <typename Api>
const Api* loadPlugin(const char* file, const char* entry, const std::string& what,
                      const char* package) {
    using Entry = const Api* (*)();
    Entry function = reinterpret_cast<Entry>(openPlugin(file, entry, what, package));
    const Api* api = function();
    checkHeader(api->header, file, what, package);
    return api;
}

#endif

}  // namespace

MeshFiles::MeshFiles(const std::string& what) {
#if BLOBTREE_HAVE_OPENMESH
    static const OpenMeshPluginApi* api = nullptr;
    if (api == nullptr) {
        api = loadPlugin<OpenMeshPluginApi>("libblobtree_cli_openmesh.so", kOpenMeshPluginEntry,
                                            what, "OpenMesh");
    }
    m_api = api;
#else
    m_api = nullptr;
    throwMissingAdapter(what, "OpenMesh", "BLOBTREE_WITH_OPENMESH");
#endif
}

IndexedMesh MeshFiles::read(const std::string& path, OpenMeshReport* report, bool weld) const {
    PluginFailure failure;
    IndexedMesh mesh;
    m_api->readMesh(path, report, weld, mesh, failure);
    throwIfFailed(failure);
    return mesh;
}

VdbFiles::VdbFiles(const std::string& what) {
#if BLOBTREE_HAVE_OPENVDB
    static const VdbPluginApi* api = nullptr;
    if (api == nullptr) {
        api = loadPlugin<VdbPluginApi>("libblobtree_cli_vdb.so", kVdbPluginEntry, what, "OpenVDB");
    }
    m_api = api;
#else
    m_api = nullptr;
    throwMissingAdapter(what, "OpenVDB", "BLOBTREE_WITH_OPENVDB");
#endif
}

void VdbFiles::write(const SampledGrid& grid, const std::string& path,
                     const std::string& gridName) const {
    PluginFailure failure;
    m_api->writeVdb(grid, path, gridName, failure);
    throwIfFailed(failure);
}

IndexedMesh VdbFiles::volumeToMesh(const SampledGrid& grid, const VolumeMeshOptions& options,
                                   VolumeMeshStats* stats) const {
    PluginFailure failure;
    IndexedMesh mesh;
    m_api->volumeToMesh(grid, options, stats, mesh, failure);
    throwIfFailed(failure);
    return mesh;
}

}  // namespace blobtree::cli
