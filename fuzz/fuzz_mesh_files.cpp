// Fuzz target: the mesh file readers and what `blobtree verify` does with the mesh read.
// The first input byte chooses how the rest is read:
//   bits 0-1: the format (OBJ, PLY, STL, OFF: the order of MeshFormat);
//   bit 2:    weld identical points;
//   bit 3:    read through the OpenMesh adapter (readMesh in polygonize/openmesh, what
//             `verify` reads with, from a temporary file) instead of the core's parseMesh
//             (polygonize/src/mesh_file_readers.cpp); the core reader in a build without it.
// The mesh read must index only its points and have one normal per point or none; it is then
// analysed (analyzeMesh, meshVolume) and verified against a point blob with a few rays on one
// thread (verifyMesh). A refusal (IoError, InvalidArgument: kind BadInput) is a normal
// outcome; any other exception, a crash, a sanitizer report, a leak or a hang is a finding.

#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/indexed_mesh.h>
#include <blobtree/polygonize/mesh_files.h>
#include <blobtree/polygonize/verify.h>
#include <blobtree/tree/program.h>
#include <blobtree/tree/tree.h>

#if BLOBTREE_FUZZ_OPENMESH
#include <blobtree/polygonize/openmesh/mesh_io.h>
#endif

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <string_view>

namespace {

using namespace blobtree;

[[noreturn]] void finding(const std::string& what) {
    std::fprintf(stderr, "fuzz_mesh_files: %s\n", what.c_str());
    std::abort();
}

#if BLOBTREE_FUZZ_OPENMESH
/// The temporary file of this process for @p format, removed at exit.
std::string temporaryPath(MeshFormat format) {
    static std::string base;
    if (base.empty()) {
        const char* dir = std::getenv("TMPDIR");
        base = std::string(dir != nullptr && *dir != '\0' ? dir : "/tmp") + "/blobtree_fuzz_" +
               std::to_string(::getpid()) + ".";
        std::atexit([] {
            for (const char* ext : {"obj", "ply", "stl", "off"}) std::remove((base + ext).c_str());
        });
    }
    return base + meshFormatName(format);
}

IndexedMesh readWithOpenMesh(std::string_view bytes, MeshFormat format, bool weld) {
    const std::string path = temporaryPath(format);
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) finding("cannot write " + path);
    if (std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size() || std::fclose(f) != 0)
        finding("cannot write " + path);
    OpenMeshReport report;
    return readMesh(path, &report, weld);
}
#endif

/// A point blob: a sphere of radius 1.5 sqrt(1 - sqrt(0.5)) at the default iso 0.5.
Program sphereProgram() { return compile(point(Vec3::Zero(), 1.5)); }

void check(const IndexedMesh& mesh) {
    const std::size_t n = mesh.points.size();
    for (const MeshTriangle& t : mesh.triangles)
        if (t[0] >= n || t[1] >= n || t[2] >= n) finding("a triangle indexes past the points");
    if (!mesh.normals.empty() && mesh.normals.size() != n)
        finding(std::to_string(mesh.normals.size()) + " normals for " + std::to_string(n) +
                " points");
    analyzeMesh(mesh);
    meshVolume(mesh);
    static const Program program = sphereProgram();
    VerifyOptions options;
    options.rays = 8;
    options.threads = 1;
    verifyMesh(program, mesh, options);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    const MeshFormat format = static_cast<MeshFormat>(data[0] & 3);
    const bool weld = (data[0] & 4) != 0;
    const bool openMesh = (data[0] & 8) != 0;
    const std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
    try {
        IndexedMesh mesh;
#if BLOBTREE_FUZZ_OPENMESH
        if (openMesh) {
            mesh = readWithOpenMesh(bytes, format, weld);
        } else
#endif
        {
            (void)openMesh;
            MeshReadOptions options;
            options.weld = weld;
            mesh = parseMesh(bytes, format, std::string("fuzz.") + meshFormatName(format), options);
        }
        check(mesh);
    } catch (const Error& e) {
        if (e.kind() != ErrorKind::BadInput) finding(std::string("internal error: ") + e.what());
    } catch (const std::exception& e) {
        finding(std::string("exception outside blobtree::Error: ") + e.what());
    }
    return 0;
}
