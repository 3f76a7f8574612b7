// Mesh files straight from IndexedMesh: one pass over the mesh into a 1 MiB buffer written in
// whole chunks (AtomicFile), numbers by std::to_chars; readers over the whole file in memory
// with every offset checked against its end.

#include <blobtree/polygonize/atomic_file.h>
#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/mesh_files.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <vector>

namespace blobtree {

MeshFormat meshFormatFromPath(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".obj") return MeshFormat::Obj;
    if (ext == ".ply") return MeshFormat::Ply;
    if (ext == ".stl") return MeshFormat::Stl;
    if (ext == ".off") return MeshFormat::Off;
    throw InvalidArgument("path", "unknown mesh format '" + ext + "' of '" + path +
                                      "': use .obj, .ply, .stl or .off");
}

const char* meshFormatName(MeshFormat f) {
    switch (f) {
        case MeshFormat::Obj:
            return "obj";
        case MeshFormat::Ply:
            return "ply";
        case MeshFormat::Stl:
            return "stl";
        case MeshFormat::Off:
            return "off";
    }
    return "?";
}

namespace {

// ---------------------------------------------------------------------------------------------
// Writing

constexpr bool kLittleEndian = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;

/// Bytes collected in a fixed buffer and handed to @c flush whenever it fills.
class ByteSink {
  public:
    static constexpr std::size_t kCapacity = std::size_t(1) << 20;
    /// The largest request of room(): one line of any writer below.
    static constexpr std::size_t kMaxRoom = 512;

    explicit ByteSink(std::function<void(const char*, std::size_t)> flush)
        : m_buffer(new char[kCapacity]), m_flush(std::move(flush)) {}

    /// At least @p bytes (<= kMaxRoom) writable bytes at the returned pointer; advance() says
    /// how many were used.
    char* room(std::size_t bytes) {
        if (m_size + bytes > kCapacity) flush();
        return m_buffer.get() + m_size;
    }
    void advance(char* end) { m_size = std::size_t(end - m_buffer.get()); }
    void put(std::string_view s) {
        while (!s.empty()) {
            std::size_t n = std::min(s.size(), kCapacity - m_size);
            std::memcpy(m_buffer.get() + m_size, s.data(), n);
            m_size += n;
            s.remove_prefix(n);
            if (m_size == kCapacity) flush();
        }
    }
    void flush() {
        if (m_size > 0) m_flush(m_buffer.get(), m_size);
        m_size = 0;
    }

  private:
    std::unique_ptr<char[]> m_buffer;
    std::size_t m_size = 0;
    std::function<void(const char*, std::size_t)> m_flush;
};

constexpr std::size_t kMaxLine = ByteSink::kMaxRoom;

bool writable(const MeshTriangle& t, std::size_t n) {
    return t[0] < n && t[1] < n && t[2] < n && t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
}

char* putText(char* p, std::string_view s) {
    std::memcpy(p, s.data(), s.size());
    return p + s.size();
}

/// Doubles as text: the shortest round trip (precision 17) or @p precision significant
/// digits, by std::to_chars. The shortest texts are remembered in 4096 slots chosen by a hash
/// of the bits (the last value of each slot): the coordinates of a marching cubes mesh repeat,
/// two of each vertex's three lying on grid planes, and an ASCII STL file repeats every
/// vertex for each of its triangles; a remembered text costs a copy instead of about 550
/// instructions of std::to_chars.
class RealFormatter {
  public:
    explicit RealFormatter(int precision) : m_precision(precision) {
        if (precision >= 17) m_slots.reset(new Slot[kSlots]);
    }

    char* put(char* p, double v) {
        if (!m_slots) {
            return std::to_chars(p, p + 32, v, std::chars_format::general, m_precision).ptr;
        }
        std::uint64_t bits;
        std::memcpy(&bits, &v, sizeof bits);
        Slot& slot = m_slots[(bits * 0x9E3779B97F4A7C15ull) >> (64 - kSlotBits)];
        if (slot.bits != bits) {
            // 32 bytes hold any double ("-2.2250738585072014e-308" is 24)
            char* end = std::to_chars(slot.text, slot.text + sizeof slot.text, v).ptr;
            slot.bits = bits;
            slot.length = static_cast<std::uint8_t>(end - slot.text);
        }
        std::memcpy(p, slot.text, sizeof slot.text);  // all of it: one fixed-size copy
        return p + slot.length;
    }
    char* put(char* p, const Vec3& v) {
        p = put(p, v.x());
        *p++ = ' ';
        p = put(p, v.y());
        *p++ = ' ';
        return put(p, v.z());
    }

  private:
    static constexpr int kSlotBits = 12;
    static constexpr std::size_t kSlots = std::size_t(1) << kSlotBits;
    struct Slot {
        std::uint64_t bits = 0x7FF8DEADBEEF0000ull;  // a NaN: never a written value
        std::uint8_t length = 0;
        char text[32] = {};
    };
    int m_precision;
    std::unique_ptr<Slot[]> m_slots;
};

char* putIndex(char* p, std::uint64_t v) { return std::to_chars(p, p + 24, v).ptr; }

template <typename T>
char* putBinary(char* p, T v) {
    std::memcpy(p, &v, sizeof v);
    if constexpr (!kLittleEndian) std::reverse(p, p + sizeof v);
    return p + sizeof v;
}

char* putFloats(char* p, const Vec3& v) {
    p = putBinary(p, static_cast<float>(v.x()));
    p = putBinary(p, static_cast<float>(v.y()));
    return putBinary(p, static_cast<float>(v.z()));
}

Vec3 faceNormal(const IndexedMesh& mesh, const MeshTriangle& t) {
    const Vec3& a = mesh.points[t[0]];
    Vec3 n = (mesh.points[t[1]] - a).cross(mesh.points[t[2]] - a);
    Real len = n.norm();
    return len > 0 && std::isfinite(len) ? Vec3(n / len) : Vec3::Zero();
}

/// What every writer checks first: the precision, the points and the index range.
void checkMesh(const IndexedMesh& mesh, MeshFormat format, const MeshWriteOptions& options,
               bool normals) {
    if (options.precision < 1 || options.precision > 17)
        throw InvalidArgument("precision", "the precision must lie in [1, 17] digits");
    // PLY's indices are int (signed 32 bits)
    if (format == MeshFormat::Ply &&
        mesh.points.size() > std::size_t(std::numeric_limits<std::int32_t>::max()))
        throw InvalidArgument("mesh", "more points than a PLY file's int indices hold");
    for (std::size_t i = 0; i < mesh.points.size(); ++i) {
        if (!allFinite(mesh.points[i]))
            throw InvalidArgument("mesh", "point " + std::to_string(i) + " is not finite");
        if (normals && !allFinite(mesh.normals[i]))
            throw InvalidArgument("mesh",
                                  "the normal of point " + std::to_string(i) + " is not finite");
    }
}

/// "3 a b c" lines (0-based) of the writable triangles: the faces of ASCII PLY and OFF.
void putCountedTriangles(const IndexedMesh& mesh, ByteSink& out) {
    const std::size_t n = mesh.points.size();
    for (const MeshTriangle& t : mesh.triangles) {
        if (!writable(t, n)) continue;
        char* p = putText(out.room(kMaxLine), "3");
        for (std::uint32_t v : t) {
            *p++ = ' ';
            p = putIndex(p, v);
        }
        *p++ = '\n';
        out.advance(p);
    }
}

void writePly(const IndexedMesh& mesh, bool normals, std::size_t faces,
              const MeshWriteOptions& options, ByteSink& out) {
    const std::size_t n = mesh.points.size();
    std::string header = std::string("ply\nformat ") +
                         (options.binary ? "binary_little_endian" : "ascii") + " 1.0\n" +
                         "element vertex " + std::to_string(n) +
                         "\nproperty float x\nproperty float y\nproperty float z\n";
    if (normals) header += "property float nx\nproperty float ny\nproperty float nz\n";
    header += "element face " + std::to_string(faces) +
              "\nproperty list uchar int vertex_indices\nend_header\n";
    out.put(header);
    if (options.binary) {
        for (std::size_t i = 0; i < n; ++i) {
            char* p = putFloats(out.room(24), mesh.points[i]);
            if (normals) p = putFloats(p, mesh.normals[i]);
            out.advance(p);
        }
        for (const MeshTriangle& t : mesh.triangles) {
            if (!writable(t, n)) continue;
            char* p = out.room(13);
            *p++ = 3;
            for (std::uint32_t v : t) p = putBinary(p, static_cast<std::int32_t>(v));
            out.advance(p);
        }
        return;
    }
    // ASCII: the float values the binary file holds, as the shortest text of each
    for (std::size_t i = 0; i < n; ++i) {
        char* p = out.room(kMaxLine);
        for (int k = 0; k < (normals ? 6 : 3); ++k) {
            float v = static_cast<float>(k < 3 ? mesh.points[i][k] : mesh.normals[i][k - 3]);
            if (k > 0) *p++ = ' ';
            p = options.precision >= 17
                    ? std::to_chars(p, p + 32, v).ptr
                    : std::to_chars(p, p + 32, v, std::chars_format::general, options.precision)
                          .ptr;
        }
        *p++ = '\n';
        out.advance(p);
    }
    putCountedTriangles(mesh, out);
}

void writeObj(const IndexedMesh& mesh, bool normals, std::size_t faces,
              const MeshWriteOptions& options, ByteSink& out) {
    const std::size_t n = mesh.points.size();
    out.put("# " + std::to_string(n) + " vertices, " + std::to_string(faces) + " faces\n");
    RealFormatter real(options.precision);
    for (std::size_t i = 0; i < n; ++i) {
        char* p = real.put(putText(out.room(kMaxLine), "v "), mesh.points[i]);
        if (normals) p = real.put(putText(p, "\nvn "), mesh.normals[i]);
        *p++ = '\n';
        out.advance(p);
    }
    for (const MeshTriangle& t : mesh.triangles) {
        if (!writable(t, n)) continue;
        char* p = putText(out.room(kMaxLine), "f");
        for (std::uint32_t v : t) {
            *p++ = ' ';
            char* index = p;
            p = putIndex(p, std::uint64_t(v) + 1);
            if (normals) {
                // "a//a": the digits once, copied
                std::size_t digits = std::size_t(p - index);
                p = putText(p, "//");
                std::memmove(p, index, digits);
                p += digits;
            }
        }
        *p++ = '\n';
        out.advance(p);
    }
}

void writeOff(const IndexedMesh& mesh, bool normals, std::size_t faces,
              const MeshWriteOptions& options, ByteSink& out) {
    const std::size_t n = mesh.points.size();
    out.put(std::string(normals ? "NOFF\n" : "OFF\n") + std::to_string(n) + " " +
            std::to_string(faces) + " 0\n");
    RealFormatter real(options.precision);
    for (std::size_t i = 0; i < n; ++i) {
        char* p = real.put(out.room(kMaxLine), mesh.points[i]);
        if (normals) p = real.put(putText(p, " "), mesh.normals[i]);
        *p++ = '\n';
        out.advance(p);
    }
    putCountedTriangles(mesh, out);
}

void writeStl(const IndexedMesh& mesh, std::size_t faces, const MeshWriteOptions& options,
              ByteSink& out) {
    const std::size_t n = mesh.points.size();
    if (options.binary) {
        if (faces > std::numeric_limits<std::uint32_t>::max())
            throw InvalidArgument("mesh", "more triangles than a binary STL file holds");
        std::string header = "binary stl file";
        header.resize(80, ' ');
        out.put(header);
        char* p = putBinary(out.room(4), static_cast<std::uint32_t>(faces));
        out.advance(p);
        for (const MeshTriangle& t : mesh.triangles) {
            if (!writable(t, n)) continue;
            p = putFloats(out.room(50), faceNormal(mesh, t));
            for (std::uint32_t v : t) p = putFloats(p, mesh.points[v]);
            p = putBinary(p, std::uint16_t(0));
            out.advance(p);
        }
        return;
    }
    out.put("solid blobtree\n");
    RealFormatter real(options.precision);
    for (const MeshTriangle& t : mesh.triangles) {
        if (!writable(t, n)) continue;
        char* p = putText(out.room(kMaxLine), "facet normal ");
        p = putText(real.put(p, faceNormal(mesh, t)), "\nouter loop\n");
        out.advance(p);
        for (std::uint32_t v : t) {
            p = putText(out.room(kMaxLine), "vertex ");
            p = putText(real.put(p, mesh.points[v]), "\n");
            out.advance(p);
        }
        out.advance(putText(out.room(kMaxLine), "endloop\nendfacet\n"));
    }
    out.put("endsolid blobtree\n");
}

void encode(const IndexedMesh& mesh, MeshFormat format, const MeshWriteOptions& options,
            MeshWriteReport* report, ByteSink& out) {
    const std::size_t n = mesh.points.size();
    std::size_t faces = 0;
    for (const MeshTriangle& t : mesh.triangles) faces += writable(t, n) ? 1 : 0;
    const bool normals = options.normals && mesh.hasNormals() && format != MeshFormat::Stl;
    switch (format) {
        case MeshFormat::Ply:
            writePly(mesh, normals, faces, options, out);
            break;
        case MeshFormat::Obj:
            writeObj(mesh, normals, faces, options, out);
            break;
        case MeshFormat::Off:
            writeOff(mesh, normals, faces, options, out);
            break;
        case MeshFormat::Stl:
            writeStl(mesh, faces, options, out);
            break;
    }
    out.flush();
    if (report) {
        report->triangles = faces;
        report->skippedTriangles = mesh.triangles.size() - faces;
    }
}

}  // namespace

std::string encodeMesh(const IndexedMesh& mesh, MeshFormat format, const MeshWriteOptions& options,
                       MeshWriteReport* report) {
    checkMesh(mesh, format, options,
              options.normals && mesh.hasNormals() && format != MeshFormat::Stl);
    std::string bytes;
    ByteSink sink([&](const char* data, std::size_t size) { bytes.append(data, size); });
    encode(mesh, format, options, report, sink);
    return bytes;
}

void writeMeshFile(const IndexedMesh& mesh, const std::string& path,
                   const MeshWriteOptions& options, MeshWriteReport* report) {
    MeshFormat format = meshFormatFromPath(path);
    checkMesh(mesh, format, options,
              options.normals && mesh.hasNormals() && format != MeshFormat::Stl);
    AtomicFileOptions fileOptions;
    fileOptions.allowEmpty = true;  // an empty OBJ file is a valid empty mesh
    AtomicFile file(path, fileOptions);
    ByteSink sink([&](const char* data, std::size_t size) { file.write(data, size); });
    encode(mesh, format, options, report, sink);
    file.commit();
}

}  // namespace blobtree
