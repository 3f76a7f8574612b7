// PLY particle files: the vertex element's x, y, z and optional radius (r) and strength
// (weight), in ascii, binary_little_endian or binary_big_endian; every other property and
// element (faces, lists) is skipped.

#include <blobtree/io/ply_format.h>

#include <cmath>
#include <limits>

#include "particle_files_internal.h"

namespace blobtree::particle_files {

namespace {

/// What a vertex property fills: 0, 1, 2 (x, y, z), 3 (radius), 4 (strength), -1 (nothing).
int vertexRole(const PlyProperty& p) {
    if (p.list) return -1;
    if (p.name == "x") return 0;
    if (p.name == "y") return 1;
    if (p.name == "z") return 2;
    if (p.name == "radius" || p.name == "r") return 3;
    if (p.name == "strength" || p.name == "weight") return 4;
    return -1;
}

const char* kRoleNames[] = {"x", "y", "z", "radius", "strength"};

struct VertexLayout {
    std::vector<int> roles;  ///< one per property
    bool radius = false, strength = false;
};

VertexLayout vertexLayout(const PlyElement& e, TextCursor& text) {
    VertexLayout layout;
    int seen[5] = {};
    for (const PlyProperty& p : e.properties) {
        const int role = vertexRole(p);
        layout.roles.push_back(role);
        if (role < 0) continue;
        if (seen[role]++) text.error("element vertex has two properties " + p.name);
    }
    if (!seen[0] || !seen[1] || !seen[2]) text.error("element vertex has no properties x, y and z");
    layout.radius = seen[3] != 0;
    layout.strength = seen[4] != 0;
    return layout;
}

void prepare(ParticleArrays& p, const VertexLayout& layout, std::uint64_t n) {
    resizeLarge(p.positions, std::size_t(n));
    if (layout.radius) resizeLarge(p.radius, std::size_t(n));
    if (layout.strength) resizeLarge(p.strength, std::size_t(n));
}

void store(ParticleArrays& p, std::size_t i, int role, double v) {
    if (role < 3) {
        p.positions[i][role] = v;
    } else {
        (role == 3 ? p.radius : p.strength)[i] = v;
    }
}

void readAsciiBody(const PlyHeader& header, TextCursor& text, ParticleArrays& p,
                   const VertexLayout& layout) {
    for (const PlyElement& e : header.elements) {
        const bool vertex = e.name == "vertex";
        // An instance takes at least a value and a separator per property
        if (e.count > 0 &&
            (e.properties.empty() || e.count > (text.remaining() + 1) / (2 * e.properties.size())))
            text.error("element " + e.name + ": " + std::to_string(e.count) +
                       " instances do not fit in the rest of the file");
        if (vertex) prepare(p, layout, e.count);
        for (std::uint64_t i = 0; i < e.count; ++i) {
            for (std::size_t k = 0; k < e.properties.size(); ++k) {
                const PlyProperty& prop = e.properties[k];
                const int role = vertex ? layout.roles[k] : -1;
                if (role >= 0) {
                    // A float property: the text's nearest float, as a binary file would hold
                    const double v = prop.type == PlyType::Float32
                                         ? text.real<float>(kRoleNames[role], false)
                                         : text.real(kRoleNames[role], false);
                    store(p, std::size_t(i), role, v);
                    continue;
                }
                std::uint64_t n = 1;
                if (prop.list) n = text.count("a list count", (text.remaining() + 1) / 2, false);
                for (std::uint64_t j = 0; j < n; ++j)
                    if (text.word().empty()) text.error("the file ends inside element " + e.name);
            }
        }
    }
}

void readBinaryBody(const PlyHeader& header, std::string_view data, std::size_t pos, bool big,
                    const std::string& name, ParticleArrays& p, const VertexLayout& layout) {
    const bool swap = big == kLittleEndian;
    auto ends = [&](const PlyElement& e) {
        byteError(name, pos, "truncated: the file ends inside element " + e.name);
    };
    for (const PlyElement& e : header.elements) {
        const bool vertex = e.name == "vertex";
        std::size_t minBytes = 0;
        for (const PlyProperty& prop : e.properties)
            minBytes += plySize(prop.list ? prop.countType : prop.type);
        if (e.count > 0 && (minBytes == 0 || e.count > (data.size() - pos) / minBytes))
            byteError(name, pos,
                      "truncated: element " + e.name + " of " + std::to_string(e.count) +
                          " instances needs at least " + std::to_string(minBytes) +
                          " bytes each, " + std::to_string(data.size() - pos) + " are left");
        if (vertex) prepare(p, layout, e.count);
        for (std::uint64_t i = 0; i < e.count; ++i) {
            for (std::size_t k = 0; k < e.properties.size(); ++k) {
                const PlyProperty& prop = e.properties[k];
                if (prop.list) {
                    const std::size_t size = plySize(prop.countType);
                    if (size > data.size() - pos) ends(e);
                    const double n = plyDecode(data.data() + pos, prop.countType, swap);
                    const std::size_t each = plySize(prop.type);
                    if (n < 0 || n > double((data.size() - pos - size) / each))
                        byteError(name, pos,
                                  "element " + e.name + ": list count " +
                                      std::to_string(std::int64_t(n)) +
                                      (n < 0 ? " is negative" : " runs past the end"));
                    pos += size + std::size_t(n) * each;
                    continue;
                }
                const std::size_t size = plySize(prop.type);
                if (size > data.size() - pos) ends(e);
                const int role = vertex ? layout.roles[k] : -1;
                if (role >= 0) {
                    const double v = plyDecode(data.data() + pos, prop.type, swap);
                    if (!std::isfinite(v))
                        byteError(name, pos,
                                  "vertex " + std::to_string(i) + ": " + kRoleNames[role] +
                                      " is not finite");
                    store(p, std::size_t(i), role, v);
                }
                pos += size;
            }
        }
    }
}

const char* plyTypeName(bool doubles) { return doubles ? "double" : "float"; }

}  // namespace

ParticleArrays readPly(std::string_view data, const std::string& name) {
    TextCursor text(data, name);
    const PlyHeader header = readPlyHeader(text, name);
    const PlyElement* vertex = nullptr;
    for (const PlyElement& e : header.elements) {
        if (e.name != "vertex") continue;
        if (vertex) text.error("more than one element vertex");
        vertex = &e;
    }
    if (!vertex) text.error("no element vertex");
    const VertexLayout layout = vertexLayout(*vertex, text);
    ParticleArrays p;
    if (header.encoding == PlyEncoding::Ascii) {
        readAsciiBody(header, text, p, layout);
    } else {
        readBinaryBody(header, data, text.position(), header.encoding == PlyEncoding::BinaryBig,
                       name, p, layout);
    }
    return p;
}

std::string writePly(const ParticleArrays& p, const ParticleEncoding& e) {
    const std::size_t n = p.positions.size();
    const bool radius = !p.radius.empty(), strength = !p.strength.empty();
    const std::string type = plyTypeName(e.doubles);
    std::string out = "ply\nformat ";
    out += !e.binary ? "ascii" : e.bigEndian ? "binary_big_endian" : "binary_little_endian";
    out += " 1.0\ncomment blobtree particles\nelement vertex " + std::to_string(n) + "\n";
    for (const char* c : {"x", "y", "z"}) out += "property " + type + " " + c + "\n";
    if (radius) out += "property " + type + " radius\n";
    if (strength) out += "property " + type + " strength\n";
    out += "end_header\n";
    out.reserve(out.size() + n * (e.binary ? 40 : 80));
    auto put = [&](double v, bool first) {
        if (e.binary) {
            appendBinary(out, v, e.doubles, e.bigEndian);
            return;
        }
        if (!first) out += ' ';
        appendNumber(out, v, e.doubles);
    };
    for (std::size_t i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) put(p.positions[i][k], k == 0);
        if (radius) put(p.radius[i], false);
        if (strength) put(p.strength[i], false);
        if (!e.binary) out += '\n';
    }
    return out;
}

}  // namespace blobtree::particle_files
