// The OpenMesh adapter: OpenMesh headers are included here (and in trimesh.h) only.

#include <blobtree/io/atomic_streambuf.h>
#include <blobtree/polygonize/atomic_file.h>
#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/openmesh/trimesh.h>
#include <blobtree/tree/tree.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <ostream>
#include <string>

namespace blobtree {

namespace {

/// Silences OpenMesh's error and log streams while it exists: refused faces ("complex edge")
/// are counted in the reports instead of printed.
class QuietOpenMesh {
public:
    QuietOpenMesh() : m_err(::omerr().is_enabled()), m_log(::omlog().is_enabled()) {
        ::omerr().disable();
        ::omlog().disable();
    }
    ~QuietOpenMesh() {
        if (m_err) ::omerr().enable();
        if (m_log) ::omlog().enable();
    }

private:
    bool m_err, m_log;
};

}  // namespace

TriMesh toTriMesh(const IndexedMesh& mesh, OpenMeshReport* report) {
    QuietOpenMesh quiet;
    OpenMeshReport rep;
    TriMesh tm;
    const std::size_t n = mesh.points.size();
    const bool normals = mesh.hasNormals();
    tm.reserve(n, 3 * mesh.triangles.size() / 2, mesh.triangles.size());
    std::vector<TriMesh::VertexHandle> vh(n);
    for (std::size_t i = 0; i < n; ++i) {
        const Vec3& p = mesh.points[i];
        vh[i] = tm.add_vertex(TriMesh::Point(p.x(), p.y(), p.z()));
        if (normals) {
            const Vec3& q = mesh.normals[i];
            tm.set_normal(vh[i], TriMesh::Normal(q.x(), q.y(), q.z()));
        }
    }
    for (const MeshTriangle& t : mesh.triangles) {
        if (t[0] >= n || t[1] >= n || t[2] >= n || t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
            ++rep.skippedFaces;
            continue;
        }
        TriMesh::FaceHandle fh = tm.add_face(vh[t[0]], vh[t[1]], vh[t[2]]);
        if (fh.is_valid()) continue;
        // Refused (complex edge or vertex): add it on copies of its vertices
        ++rep.failedFaces;
        TriMesh::VertexHandle copy[3];
        for (int k = 0; k < 3; ++k) {
            // Copies first: add_vertex may move the property arrays point() refers into
            const TriMesh::Point p = tm.point(vh[t[std::size_t(k)]]);
            const TriMesh::Normal nrm = tm.normal(vh[t[std::size_t(k)]]);
            copy[k] = tm.add_vertex(p);
            tm.set_normal(copy[k], nrm);
            tm.status(copy[k]).set_fixed_nonmanifold(true);
        }
        fh = tm.add_face(copy[0], copy[1], copy[2]);
        if (fh.is_valid()) tm.status(fh).set_fixed_nonmanifold(true);
    }
    if (report) {
        OpenMeshReport r = inspectTriMesh(tm);
        r.failedFaces = rep.failedFaces;
        r.skippedFaces = rep.skippedFaces;
        *report = r;
    }
    return tm;
}

IndexedMesh fromTriMesh(const TriMesh& tm, bool withNormals) {
    IndexedMesh mesh;
    std::vector<std::uint32_t> index(tm.n_vertices(), 0);
    withNormals = withNormals && tm.has_vertex_normals();
    for (auto v : tm.vertices()) {
        if (tm.status(v).deleted()) continue;
        index[std::size_t(v.idx())] = std::uint32_t(mesh.points.size());
        const TriMesh::Point& p = tm.point(v);
        mesh.points.emplace_back(p[0], p[1], p[2]);
        if (withNormals) {
            const TriMesh::Normal& q = tm.normal(v);
            mesh.normals.emplace_back(q[0], q[1], q[2]);
        }
    }
    for (auto f : tm.faces()) {
        if (tm.status(f).deleted()) continue;
        MeshTriangle t{};
        int k = 0;
        for (auto v : tm.fv_range(f)) {
            if (k < 3) t[std::size_t(k)] = index[std::size_t(v.idx())];
            ++k;
        }
        if (k == 3) mesh.triangles.push_back(t);
    }
    return mesh;
}

OpenMeshReport inspectTriMesh(const TriMesh& tm) {
    OpenMeshReport r;
    r.vertices = tm.n_vertices();
    r.faces = tm.n_faces();
    for (auto e : tm.edges())
        if (tm.is_boundary(e)) ++r.boundaryEdges;
    for (auto v : tm.vertices())
        if (!tm.is_isolated(v) && !tm.is_manifold(v)) ++r.nonManifoldVertices;
    return r;
}

OpenMeshReport checkWithOpenMesh(const IndexedMesh& mesh) {
    OpenMeshReport r;
    toTriMesh(mesh, &r);
    return r;
}

void writeMesh(const IndexedMesh& mesh, const std::string& path, const MeshWriteOptions& options,
               OpenMeshReport* report) {
    MeshFormat format = meshFormatFromPath(path);
    if (options.precision < 1 || options.precision > 17)
        throw InvalidArgument("precision", "the precision must lie in [1, 17] digits");
    OpenMeshReport rep;
    TriMesh tm = toTriMesh(mesh, &rep);
    OpenMesh::IO::Options opt;
    bool binary = options.binary && (format == MeshFormat::Ply || format == MeshFormat::Stl);
    if (binary) opt += OpenMesh::IO::Options::Binary;
    if (options.normals && mesh.hasNormals() && format != MeshFormat::Stl)
        opt += OpenMesh::IO::Options::VertexNormal;
    if (format == MeshFormat::Stl) {
        tm.update_face_normals();
        opt += OpenMesh::IO::Options::FaceNormal;
    }
    // Through a stream over the AtomicFile: OpenMesh's writers by file name do not check their
    // stream, so a file cut short (a full disk, the file size limit) would pass
    AtomicFile out(path);
    AtomicFileBuf buffer(out);
    std::ostream os(&buffer);
    QuietOpenMesh quiet;
    std::string failed = "OpenMesh's " + std::string(meshFormatName(format)) + " writer failed";
    if (!OpenMesh::IO::write_mesh(tm, os, "." + std::string(meshFormatName(format)), opt,
                                  options.precision)) {
        if (buffer.error() == 0) throw IoError(path, "cannot write '" + path + "': " + failed);
    }
    buffer.check(os, failed);
    out.commit();
    if (report) *report = rep;
}

IndexedMesh readMesh(const std::string& path, OpenMeshReport* report, bool weld) {
    const MeshFormat format = meshFormatFromPath(path);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
        throw IoError(path, "cannot read '" + path + "': no such file");
    // OpenMesh's readers do not check everything they read (its PLY reader loops forever on
    // a header without end_header): only a file the core's reader accepts is handed to it.
    readMeshFile(path);
    TriMesh tm;
    OpenMesh::IO::Options opt;
    // STL holds facet normals only: the vertex normals OpenMesh would report for it are unset
    if (format != MeshFormat::Stl) opt += OpenMesh::IO::Options::VertexNormal;
    QuietOpenMesh quiet;
    if (!OpenMesh::IO::read_mesh(tm, path, opt))
        throw IoError(path, "cannot read '" + path + "': OpenMesh could not parse it");
    OpenMeshReport rep = inspectTriMesh(tm);
    for (auto f : tm.faces())
        if (tm.status(f).fixed_nonmanifold()) ++rep.importerComplexFaces;
    IndexedMesh mesh = fromTriMesh(tm, opt.check(OpenMesh::IO::Options::VertexNormal));
    if (weld) weldIdenticalPoints(mesh);
    if (report) *report = rep;
    return mesh;
}

}  // namespace blobtree
