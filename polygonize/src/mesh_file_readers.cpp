// The readers of mesh_files.h: the whole file in memory, every offset checked against its end,
// every count checked against the bytes left before anything is allocated for it, every
// number parsed by std::from_chars and refused unless finite.

#include <blobtree/io/ply_format.h>
#include <blobtree/io/text_cursor.h>
#include <blobtree/polygonize/atomic_file.h>
#include <blobtree/polygonize/errors.h>
#include <blobtree/polygonize/mesh_files.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

namespace blobtree {

namespace {

[[noreturn]] void fail(const std::string& name, const std::string& reason) {
    throwFileError(name, reason);
}

/// Appends the fan (c[0], c[i], c[i + 1]) of a polygon of @p count >= 3 corners.
void addFan(const std::vector<std::uint32_t>& corners, std::vector<MeshTriangle>& out) {
    for (std::size_t i = 1; i + 1 < corners.size(); ++i)
        out.push_back({corners[0], corners[i], corners[i + 1]});
}

// ----- PLY

/// The values of an ASCII PLY body: one token each, integers for the integer types.
class PlyAsciiSource {
  public:
    explicit PlyAsciiSource(TextCursor& text) : m_text(text) {}
    double value(PlyType type, const std::string& element) {
        (void)element;
        // A float property: the text's nearest float (not the float nearest its double)
        if (type == PlyType::Float32) return m_text.real<float>("a value", false);
        if (type == PlyType::Float64) return m_text.real("a value", false);
        return double(m_text.integer("an integer value", false));
    }
    /// The fewest bytes one value takes (a digit and a separator, but for the last).
    static constexpr std::size_t kMinValueBytes = 2;
    std::size_t remaining() const { return m_text.remaining() + 1; }
    [[noreturn]] void error(const std::string& reason) const { m_text.error(reason); }

  private:
    TextCursor& m_text;
};

/// The values of a binary PLY body, every read checked against the end.
class PlyBinarySource {
  public:
    PlyBinarySource(std::string_view data, std::size_t pos, bool swap, const std::string& name)
        : m_data(data), m_pos(pos), m_swap(swap), m_name(name) {}

    double value(PlyType type, const std::string& element) {
        std::size_t size = plySize(type);
        if (size > m_data.size() - m_pos) error("the file ends inside element " + element);
        double v = plyDecode(m_data.data() + m_pos, type, m_swap);
        m_pos += size;
        return v;
    }
    static constexpr std::size_t kMinValueBytes = 1;
    std::size_t remaining() const { return m_data.size() - m_pos; }
    std::size_t position() const { return m_pos; }
    [[noreturn]] void error(const std::string& reason) const {
        fail(m_name, "byte " + std::to_string(m_pos) + ": " + reason);
    }

  private:
    std::string_view m_data;
    std::size_t m_pos;
    bool m_swap;
    const std::string& m_name;
};

/// The shortest text of @p v.
std::string numberText(double v) {
    char buf[32];
    return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

/// An integral value in [0, @p limit), or the error naming @p what.
template <typename Source>
std::uint64_t plyIndex(Source& src, double v, std::uint64_t limit, const char* what) {
    if (!(v >= 0 && v < double(limit) && v == std::floor(v)))
        src.error(std::string(what) + " " + numberText(v) + " out of range [0, " +
                  std::to_string(limit) + ")");
    return std::uint64_t(v);
}

template <typename Source>
void readPlyBody(const PlyHeader& header, Source& src, IndexedMesh& mesh) {
    // One vertex element, of at most 2^32 - 1 points (32-bit indices)
    std::uint64_t vertexCount = 0;
    int vertexElements = 0;
    for (const PlyElement& e : header.elements) {
        if (e.name != "vertex") continue;
        vertexCount = e.count;
        ++vertexElements;
    }
    if (vertexElements > 1) src.error("more than one vertex element");
    if (vertexCount > std::numeric_limits<std::uint32_t>::max())
        src.error("more vertices than 32-bit indices hold");
    bool haveFaces = false;
    std::vector<std::uint32_t> corners;
    std::vector<double> values;
    for (const PlyElement& e : header.elements) {
        if (e.count > 0 && e.properties.empty())
            src.error("element " + e.name + " has no properties");
        // Each instance takes at least one value per property: bound the count by the bytes left
        std::uint64_t minBytes = Source::kMinValueBytes * e.properties.size();
        if (e.count > 0 && e.count > src.remaining() / minBytes)
            src.error("element " + e.name + ": " + std::to_string(e.count) +
                      " instances do not fit in the rest of the file");
        const bool isVertex = e.name == "vertex";
        const bool isFace = e.name == "face" && !haveFaces;
        int xyz[3] = {-1, -1, -1}, nxyz[3] = {-1, -1, -1}, indices = -1;
        for (std::size_t k = 0; k < e.properties.size(); ++k) {
            const PlyProperty& p = e.properties[k];
            static const char* kCoords[3] = {"x", "y", "z"};
            static const char* kNormals[3] = {"nx", "ny", "nz"};
            for (int c = 0; c < 3; ++c) {
                if (p.list) continue;
                if (p.name == kCoords[c]) xyz[c] = int(k);
                if (p.name == kNormals[c]) nxyz[c] = int(k);
            }
            if (p.list && (p.name == "vertex_indices" || p.name == "vertex_index"))
                indices = int(k);
        }
        if (isVertex && (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0))
            src.error("element vertex has no properties x, y and z");
        if (isFace && indices < 0) src.error("element face has no list vertex_indices");
        const bool normals = isVertex && nxyz[0] >= 0 && nxyz[1] >= 0 && nxyz[2] >= 0;
        if (isVertex) {
            mesh.points.reserve(std::size_t(e.count));
            if (normals) mesh.normals.reserve(std::size_t(e.count));
        }
        if (isFace) mesh.triangles.reserve(std::size_t(e.count));
        values.assign(e.properties.size(), 0);
        for (std::uint64_t i = 0; i < e.count; ++i) {
            for (std::size_t k = 0; k < e.properties.size(); ++k) {
                const PlyProperty& p = e.properties[k];
                if (!p.list) {
                    values[k] = src.value(p.type, e.name);
                    continue;
                }
                std::uint64_t n =
                    plyIndex(src, src.value(p.countType, e.name),
                             src.remaining() / Source::kMinValueBytes + 1, "list count");
                const bool keep = isFace && int(k) == indices;
                if (keep) {
                    if (n < 3) src.error("a face of " + std::to_string(n) + " < 3 vertices");
                    corners.clear();
                }
                for (std::uint64_t j = 0; j < n; ++j) {
                    double v = src.value(p.type, e.name);
                    if (keep)
                        corners.push_back(
                            std::uint32_t(plyIndex(src, v, vertexCount, "vertex index")));
                }
                if (keep) addFan(corners, mesh.triangles);
            }
            if (isVertex) {
                Vec3 q(values[std::size_t(xyz[0])], values[std::size_t(xyz[1])],
                       values[std::size_t(xyz[2])]);
                if (!allFinite(q)) src.error("vertex " + std::to_string(i) + " is not finite");
                mesh.points.push_back(q);
                if (normals) {
                    Vec3 m(values[std::size_t(nxyz[0])], values[std::size_t(nxyz[1])],
                           values[std::size_t(nxyz[2])]);
                    if (!allFinite(m))
                        src.error("the normal of vertex " + std::to_string(i) + " is not finite");
                    mesh.normals.push_back(m);
                }
            }
        }
        if (isFace) haveFaces = true;
    }
}

IndexedMesh readPly(std::string_view data, const std::string& name) {
    TextCursor text(data, name);
    PlyHeader header = readPlyHeader(text, name);
    IndexedMesh mesh;
    if (header.encoding == PlyEncoding::Ascii) {
        PlyAsciiSource src(text);
        readPlyBody(header, src, mesh);
    } else {
        bool swap = (header.encoding == PlyEncoding::BinaryBig) == kLittleEndian;
        PlyBinarySource src(data, text.position(), swap, name);
        readPlyBody(header, src, mesh);
    }
    return mesh;
}

// ----- OBJ

/// A 1-based or negative (relative to @p count so far) OBJ index, as a 0-based index.
std::uint32_t objIndex(TextCursor& text, long long v, std::size_t count, const char* what) {
    long long i = v < 0 ? static_cast<long long>(count) + v : v - 1;
    if (v == 0 || i < 0 || i >= static_cast<long long>(count))
        text.error(std::string(what) + " index " + std::to_string(v) + " out of range (" +
                   std::to_string(count) + " defined)");
    return std::uint32_t(i);
}

IndexedMesh readObj(std::string_view data, const std::string& name) {
    TextCursor text(data, name);
    IndexedMesh mesh;
    std::vector<Vec3> normals;
    // The normal each point was given through the faces' corners (-1: none)
    std::vector<long long> pointNormal;
    bool cornerNormals = false;
    std::vector<std::uint32_t> corners;
    while (!text.atEnd()) {
        std::string_view key = text.wordOnLine();
        if (key == "v" || key == "vn") {
            double x = text.real("a coordinate");
            double y = text.real("a coordinate");
            double z = text.real("a coordinate");
            std::vector<Vec3>& list = key == "v" ? mesh.points : normals;
            if (list.size() >= std::numeric_limits<std::uint32_t>::max())
                text.error("more vertices than 32-bit indices hold");
            list.emplace_back(x, y, z);
        } else if (key == "f") {
            corners.clear();
            while (!text.atLineEnd()) {
                std::uint32_t v = objIndex(text, text.integer("a vertex index", true, true),
                                           mesh.points.size(), "vertex");
                long long n = -1;
                if (text.peek() == '/') {
                    text.skip();
                    if (text.peek() != '/') {
                        (void)text.integer("a texture index", true, true);  // not kept
                    }
                    if (text.peek() == '/') {
                        text.skip();
                        n = objIndex(text, text.integer("a normal index"), normals.size(),
                                     "normal");
                    }
                }
                if (n >= 0) {
                    if (pointNormal.size() < mesh.points.size())
                        pointNormal.resize(mesh.points.size(), -1);
                    pointNormal[v] = n;
                    cornerNormals = true;
                }
                corners.push_back(v);
            }
            if (corners.size() < 3)
                text.error("a face of " + std::to_string(corners.size()) + " < 3 vertices");
            addFan(corners, mesh.triangles);
        }
        text.nextLine();
    }
    // Normals per point: from the corners when every point got one, else vn in v's order
    if (cornerNormals) {
        pointNormal.resize(mesh.points.size(), -1);
        if (std::find(pointNormal.begin(), pointNormal.end(), -1) == pointNormal.end()) {
            mesh.normals.reserve(mesh.points.size());
            for (long long n : pointNormal) mesh.normals.push_back(normals[std::size_t(n)]);
        }
    } else if (!normals.empty() && normals.size() == mesh.points.size()) {
        mesh.normals = std::move(normals);
    }
    return mesh;
}

// ----- OFF

IndexedMesh readOff(std::string_view data, const std::string& name) {
    TextCursor text(data, name);
    text.setComments(true);
    std::string_view key = text.word();
    bool normals = false;
    if (key.size() < 3 || key.substr(key.size() - 3) != "OFF")
        text.error("not an OFF file (no OFF keyword)");
    for (char c : key.substr(0, key.size() - 3)) {
        if (c == 'N') {
            normals = true;
        } else if (c != 'C') {
            text.error("the OFF variant '" + std::string(key) + "' is not supported");
        }
    }
    if (text.peek() != '\0' && !isSpace(text.peek())) text.error("not an OFF file");
    {
        TextCursor probe = text;
        if (equalsIgnoringCase(probe.wordOnLine(), "BINARY"))
            text.error("binary OFF is not supported");
    }
    // A vertex takes at least "0 0 0\n", a face "3 0 0 0\n"
    std::uint64_t nv = text.count("a vertex count", (text.remaining() + 1) / 6, false);
    std::uint64_t nf = text.count("a face count", (text.remaining() + 1) / 8, false);
    (void)text.count("an edge count", std::numeric_limits<std::uint32_t>::max(), false);
    text.nextLine();
    IndexedMesh mesh;
    mesh.points.reserve(std::size_t(nv));
    if (normals) mesh.normals.reserve(std::size_t(nv));
    for (std::uint64_t i = 0; i < nv; ++i) {
        double p[6];
        for (int k = 0; k < (normals ? 6 : 3); ++k) p[k] = text.real("a coordinate", k > 0);
        mesh.points.emplace_back(p[0], p[1], p[2]);
        if (normals) mesh.normals.emplace_back(p[3], p[4], p[5]);
        text.nextLine();  // colours, if any
    }
    mesh.triangles.reserve(std::size_t(nf));
    std::vector<std::uint32_t> corners;
    for (std::uint64_t i = 0; i < nf; ++i) {
        std::uint64_t n = text.count("a face's vertex count", text.remaining() / 2, false);
        if (n < 3) text.error("a face of " + std::to_string(n) + " < 3 vertices");
        corners.clear();
        for (std::uint64_t j = 0; j < n; ++j) {
            long long v = text.integer("a vertex index");
            if (v < 0 || std::uint64_t(v) >= nv)
                text.error("vertex index " + std::to_string(v) + " out of range [0, " +
                           std::to_string(nv) + ")");
            corners.push_back(std::uint32_t(v));
        }
        addFan(corners, mesh.triangles);
        text.nextLine();  // colours, if any
    }
    return mesh;
}

// ----- STL

IndexedMesh readStlBinary(std::string_view data, std::uint64_t count) {
    IndexedMesh mesh;
    mesh.points.reserve(std::size_t(3 * count));
    mesh.triangles.reserve(std::size_t(count));
    const char* p = data.data() + 84;
    for (std::uint64_t i = 0; i < count; ++i, p += 50) {
        std::uint32_t b = std::uint32_t(mesh.points.size());
        for (int k = 0; k < 3; ++k) {
            float c[3];
            std::memcpy(c, p + 12 + 12 * k, 12);
            if constexpr (!kLittleEndian) {
                for (float& f : c) {
                    auto* bytes = reinterpret_cast<unsigned char*>(&f);
                    std::reverse(bytes, bytes + 4);
                }
            }
            mesh.points.emplace_back(c[0], c[1], c[2]);
        }
        mesh.triangles.push_back({b, b + 1, b + 2});
    }
    return mesh;
}

IndexedMesh readStlAscii(std::string_view data, const std::string& name) {
    TextCursor text(data, name);
    if (!equalsIgnoringCase(text.word(), "solid")) text.error("not an STL file");
    text.nextLine();  // the solid's name
    IndexedMesh mesh;
    std::vector<std::uint32_t> corners;
    auto expect = [&](const char* word) {
        std::string_view w = text.word();
        if (!equalsIgnoringCase(w, word))
            text.error(std::string("expected '") + word + "', found '" +
                       std::string(w.substr(0, 40)) + "'");
    };
    while (true) {
        std::string_view w = text.word();
        if (w.empty()) text.error("no endsolid line");
        if (equalsIgnoringCase(w, "endsolid")) break;
        if (!equalsIgnoringCase(w, "facet"))
            text.error("expected 'facet' or 'endsolid', found '" + std::string(w.substr(0, 40)) +
                       "'");
        expect("normal");
        for (int k = 0; k < 3; ++k) (void)text.real("a normal coordinate");
        expect("outer");
        expect("loop");
        corners.clear();
        while (true) {
            w = text.word();
            if (equalsIgnoringCase(w, "endloop")) break;
            if (!equalsIgnoringCase(w, "vertex"))
                text.error("expected 'vertex' or 'endloop', found '" +
                           std::string(w.substr(0, 40)) + "'");
            double x = text.real("a coordinate");
            double y = text.real("a coordinate");
            double z = text.real("a coordinate");
            if (mesh.points.size() >= std::numeric_limits<std::uint32_t>::max())
                text.error("more points than 32-bit indices hold");
            corners.push_back(std::uint32_t(mesh.points.size()));
            mesh.points.emplace_back(x, y, z);
        }
        if (corners.size() < 3)
            text.error("a facet of " + std::to_string(corners.size()) + " < 3 vertices");
        addFan(corners, mesh.triangles);
        expect("endfacet");
    }
    return mesh;
}

IndexedMesh readStl(std::string_view data, const std::string& name) {
    if (data.size() >= 84) {
        std::uint32_t count = 0;
        std::memcpy(&count, data.data() + 80, 4);
        if constexpr (!kLittleEndian) count = __builtin_bswap32(count);
        if (84 + 50 * std::uint64_t(count) == data.size()) {
            IndexedMesh mesh = readStlBinary(data, count);
            for (std::size_t i = 0; i < mesh.points.size(); ++i)
                if (!allFinite(mesh.points[i]))
                    fail(name, "byte " + std::to_string(84 + 50 * (i / 3) + 12 + 12 * (i % 3)) +
                                   ": a vertex is not finite");
            return mesh;
        }
    }
    std::size_t start = 0;
    while (start < data.size() && isSpace(data[start])) ++start;
    if (data.size() - start >= 5 && equalsIgnoringCase(data.substr(start, 5), "solid"))
        return readStlAscii(data, name);
    if (data.size() < 84)
        fail(name,
             "too short for a binary STL file (" + std::to_string(data.size()) + " < 84 bytes)");
    std::uint32_t count = 0;
    std::memcpy(&count, data.data() + 80, 4);
    if constexpr (!kLittleEndian) count = __builtin_bswap32(count);
    fail(name, "byte 80: binary STL of " + std::to_string(count) + " triangles should have " +
                   std::to_string(84 + 50 * std::uint64_t(count)) + " bytes, the file has " +
                   std::to_string(data.size()));
}

}  // namespace

IndexedMesh parseMesh(std::string_view data, MeshFormat format, const std::string& name,
                      const MeshReadOptions& options) {
    IndexedMesh mesh;
    switch (format) {
        case MeshFormat::Ply:
            mesh = readPly(data, name);
            break;
        case MeshFormat::Obj:
            mesh = readObj(data, name);
            break;
        case MeshFormat::Off:
            mesh = readOff(data, name);
            break;
        case MeshFormat::Stl:
            mesh = readStl(data, name);
            break;
    }
    if (format == MeshFormat::Stl || options.weld) weldIdenticalPoints(mesh);
    return mesh;
}

IndexedMesh readMeshFile(const std::string& path, const MeshReadOptions& options) {
    MeshFormat format = meshFormatFromPath(path);
    std::string data = readFile(path, options.maxBytes);
    return parseMesh(data, format, path, options);
}

}  // namespace blobtree
