// Particle files: the format names, the dispatch, the binary XYZ and CSV readers and writers,
// and the checks and number texts every writer shares. VTK, PLY and the atom files (PDB,
// mmCIF) have their own sources.

#include <blobtree/fields/error.h>
#include <blobtree/io/file.h>
#include <sys/mman.h>

#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>

#include "particle_files_internal.h"

namespace blobtree {

namespace particle_files {

void byteError(const std::string& name, std::size_t byte, const std::string& reason) {
    throwFileError(name, "byte " + std::to_string(byte) + ": " + reason);
}

void adviseHugePages(void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    constexpr std::uintptr_t kHuge = std::uintptr_t(1) << 21;
    if (p == nullptr || bytes < 2 * kHuge) return;
    const std::uintptr_t start = (reinterpret_cast<std::uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1);
    const std::uintptr_t end = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(kHuge - 1);
    if (end > start) (void)::madvise(reinterpret_cast<void*>(start), end - start, MADV_HUGEPAGE);
#else
    (void)p;
    (void)bytes;
#endif
}

std::string excerpt(std::string_view s) {
    std::string q = "'";
    for (char c : s.substr(0, 40)) q += static_cast<unsigned char>(c) < 0x20 || c == 0x7f ? '?' : c;
    return q + (s.size() > 40 ? "...'" : "'");
}

void appendNumber(std::string& out, double v, bool doubles) {
    char buf[40];
    std::to_chars_result r = doubles ? std::to_chars(buf, buf + sizeof buf, v)
                                     : std::to_chars(buf, buf + sizeof buf, static_cast<float>(v));
    out.append(buf, r.ptr);
}

void appendBinary(std::string& out, double v, bool doubles, bool bigEndian) {
    unsigned char b[8];
    std::size_t size = doubles ? 8 : 4;
    if (doubles) {
        std::memcpy(b, &v, 8);
    } else {
        float f = static_cast<float>(v);
        std::memcpy(b, &f, 4);
    }
    if (bigEndian == kLittleEndian) std::reverse(b, b + size);
    out.append(reinterpret_cast<const char*>(b), size);
}

void appendInt32(std::string& out, std::int32_t v, bool bigEndian) {
    unsigned char b[4];
    std::memcpy(b, &v, 4);
    if (bigEndian == kLittleEndian) std::reverse(b, b + 4);
    out.append(reinterpret_cast<const char*>(b), 4);
}

}  // namespace particle_files

using namespace particle_files;

namespace {

[[noreturn]] void invalid(const std::string& what) { throw InvalidArgument("particles", what); }

/// A value the writer can store: finite and, as a float, not overflowing.
void checkValue(double v, bool doubles, const char* array, std::size_t i) {
    if (!std::isfinite(v) || (!doubles && !std::isfinite(static_cast<float>(v))))
        invalid(std::string(array) + "[" + std::to_string(i) + "] = " + std::to_string(v) +
                (doubles ? " is not finite" : " is not a finite float"));
}

void checkArrays(const ParticleArrays& p, bool doubles) {
    const std::size_t n = p.positions.size();
    for (const std::vector<Real>* a : {&p.radius, &p.strength}) {
        if (!a->empty() && a->size() != n)
            invalid(std::string(a == &p.radius ? "radius" : "strength") + " has " +
                    std::to_string(a->size()) + " values for " + std::to_string(n) + " particles");
    }
    for (std::size_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) checkValue(p.positions[i][k], doubles, "positions", i);
    for (std::size_t i = 0; i < p.radius.size(); ++i) checkValue(p.radius[i], doubles, "radius", i);
    for (std::size_t i = 0; i < p.strength.size(); ++i)
        checkValue(p.strength[i], doubles, "strength", i);
}

// ----- binary XYZ: little-endian float32 x y z, 12 bytes a particle, nothing else

/// Whether @p data is text: printable ASCII and white space only, with a line end. Float32
/// data almost never is (each of its bytes would have to be one of 100 of the 256 values).
bool looksLikeText(std::string_view data) {
    bool lineEnd = false;
    for (char c : data) {
        const unsigned char u = static_cast<unsigned char>(c);
        if (u == '\n') lineEnd = true;
        if ((u < 0x20 && !isSpace(c)) || u > 0x7e) return false;
    }
    return lineEnd;
}

ParticleArrays readXyz(std::string_view data, const std::string& name) {
    if (looksLikeText(data))
        byteError(name, 0,
                  "a text file, not binary XYZ (little-endian float32 x y z triples); give a text "
                  "file of x,y,z rows as csv");
    if (data.size() % 12 != 0)
        byteError(name, data.size() - data.size() % 12,
                  "truncated: " + std::to_string(data.size()) +
                      " bytes is not a whole number of 12-byte particles");
    ParticleArrays p;
    const std::size_t n = data.size() / 12;
    resizeLarge(p.positions, n);
    const char* bytes = data.data();
    for (std::size_t i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) {
            const float v = loadBinary<float>(bytes + 12 * i + 4 * k, false);
            if (!std::isfinite(v))
                byteError(name, 12 * i + 4 * std::size_t(k),
                          "particle " + std::to_string(i) + ": " + "xyz"[k] + " is not finite");
            p.positions[i][k] = v;
        }
    }
    return p;
}

std::string writeXyz(const ParticleArrays& p) {
    if (!p.radius.empty() || !p.strength.empty())
        invalid("the xyz format holds positions only: radius and strength cannot be written");
    std::string out;
    out.reserve(12 * p.positions.size());
    for (const Vec3& q : p.positions)
        for (int k = 0; k < 3; ++k) appendBinary(out, q[k], false, false);
    return out;
}

// ----- CSV: x,y,z[,radius[,strength]]

std::string_view trimmed(std::string_view s) {
    while (!s.empty() && isBlank(s.front())) s.remove_prefix(1);
    while (!s.empty() && isBlank(s.back())) s.remove_suffix(1);
    return s;
}

/// A whole field as a number (an optional leading '+').
bool csvNumber(std::string_view s, double& v) {
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    std::from_chars_result r = std::from_chars(s.data(), s.data() + s.size(), v);
    return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size();
}

/// The role of a CSV column (0, 1, 2: x, y, z; 3: radius; 4: strength) named @p field in a
/// header, -1 for a name that is not one.
int csvColumnRole(std::string_view field) {
    if (field.size() >= 2 && (field.front() == '"' || field.front() == '\'') &&
        field.back() == field.front())
        field = trimmed(field.substr(1, field.size() - 2));
    static const std::pair<const char*, int> kNames[] = {
        {"x", 0}, {"y", 1}, {"z", 2}, {"radius", 3}, {"r", 3}, {"strength", 4}, {"weight", 4}};
    for (const auto& entry : kNames)
        if (equalsIgnoringCase(field, entry.first)) return entry.second;
    return -1;
}

ParticleArrays readCsv(std::string_view data, const std::string& name) {
    constexpr std::size_t kMaxColumns = 5;
    ParticleArrays p;
    // The roles of the columns: x, y, z, then radius and strength (a header may swap them)
    std::array<int, kMaxColumns> roles = {0, 1, 2, 3, 4};
    std::size_t columns = 0, headerColumns = 0, firstRow = 0, headerLine = 0;
    bool content = false;
    std::array<std::string_view, kMaxColumns> fields;
    // A UTF-8 byte order mark (spreadsheets write one) is not part of the first field
    std::size_t pos = data.substr(0, 3) == "\xEF\xBB\xBF" ? 3 : 0, line = 0;
    auto error = [&](const std::string& reason) {
        throwFileError(name, "line " + std::to_string(line) + ": " + reason);
    };
    while (pos < data.size()) {
        std::size_t end = data.find('\n', pos);
        if (end == std::string_view::npos) end = data.size();
        std::string_view text = trimmed(data.substr(pos, end - pos));
        pos = end + 1;
        ++line;
        if (text.empty() || text.front() == '#') continue;
        std::size_t count = 0, start = 0;
        while (true) {
            std::size_t comma = text.find(',', start);
            if (count == kMaxColumns)
                error("more than 5 fields (a row is x,y,z[,radius[,strength]])");
            fields[count++] = trimmed(text.substr(start, comma - start));
            if (comma == std::string_view::npos) break;
            start = comma + 1;
        }
        double values[kMaxColumns];
        std::size_t numbers = 0;
        for (std::size_t i = 0; i < count; ++i) numbers += csvNumber(fields[i], values[i]);
        if (!content && numbers == 0) {
            // A header of names: x, y, z, then radius (r) and strength (weight) in either order
            content = true;
            headerLine = line;
            headerColumns = count;
            bool seen[kMaxColumns] = {};
            for (std::size_t i = 0; i < count; ++i) {
                int role = csvColumnRole(fields[i]);
                if (i < 3 ? role != int(i) : role < 3 || seen[role])
                    error("header column " + std::to_string(i + 1) + " is " + excerpt(fields[i]) +
                          (i < 3 ? std::string(", expected ") + "xyz"[i]
                                 : std::string(", expected radius (r) or strength (weight)")));
                roles[i] = role;
                seen[role] = true;
            }
            continue;
        }
        content = true;
        if (columns == 0) {
            if (count < 3)
                error(std::to_string(count) + " field" + (count == 1 ? "" : "s") +
                      " (a row is x,y,z[,radius[,strength]])");
            if (headerColumns != 0 && count != headerColumns)
                error(std::to_string(count) + " fields, the header (line " +
                      std::to_string(headerLine) + ") names " + std::to_string(headerColumns));
            columns = count;
            firstRow = line;
            // Rows take at least 6 bytes ("0,0,0\n"): reserve for the rows the rest can hold
            const std::string_view rest = data.substr(std::min(pos, data.size()));
            const std::size_t lines = std::size_t(std::count(rest.begin(), rest.end(), '\n')) + 2;
            const std::size_t rows = std::min(lines, rest.size() / 6 + 2);
            reserveLarge(p.positions, rows);
            for (std::size_t i = 3; i < columns; ++i)
                reserveLarge(roles[i] == 3 ? p.radius : p.strength, rows);
        } else if (count != columns) {
            error(std::to_string(count) + " fields, the first data row (line " +
                  std::to_string(firstRow) + ") has " + std::to_string(columns));
        }
        for (std::size_t i = 0; i < count; ++i) {
            if (!csvNumber(fields[i], values[i]))
                error("field " + std::to_string(i + 1) + " " + excerpt(fields[i]) +
                      " is not a number");
            if (!std::isfinite(values[i]))
                error("field " + std::to_string(i + 1) + " " + excerpt(fields[i]) +
                      " is not finite");
        }
        p.positions.emplace_back(values[0], values[1], values[2]);
        for (std::size_t i = 3; i < count; ++i)
            (roles[i] == 3 ? p.radius : p.strength).push_back(values[i]);
    }
    return p;
}

std::string writeCsv(const ParticleArrays& p, const ParticleEncoding& e) {
    const bool radius = !p.radius.empty(), strength = !p.strength.empty();
    std::string out = "x,y,z";
    if (radius) out += ",radius";
    if (strength) out += ",strength";
    out += '\n';
    out.reserve(out.size() + p.positions.size() * (e.doubles ? 60 : 36));
    for (std::size_t i = 0; i < p.positions.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
            if (k > 0) out += ',';
            appendNumber(out, p.positions[i][k], e.doubles);
        }
        if (radius) {
            out += ',';
            appendNumber(out, p.radius[i], e.doubles);
        }
        if (strength) {
            out += ',';
            appendNumber(out, p.strength[i], e.doubles);
        }
        out += '\n';
    }
    return out;
}

}  // namespace

const char* particleFormatName(ParticleFormat f) {
    switch (f) {
        case ParticleFormat::Vtk:
            return "vtk";
        case ParticleFormat::Ply:
            return "ply";
        case ParticleFormat::Xyz:
            return "xyz";
        case ParticleFormat::Csv:
            return "csv";
        case ParticleFormat::Pdb:
            return "pdb";
        case ParticleFormat::Cif:
            return "cif";
    }
    return "?";
}

bool particleFormatFromName(std::string_view name, ParticleFormat& f) {
    static const std::pair<const char*, ParticleFormat> kNames[] = {
        {"vtk", ParticleFormat::Vtk},  {"ply", ParticleFormat::Ply}, {"xyz", ParticleFormat::Xyz},
        {"csv", ParticleFormat::Csv},  {"pdb", ParticleFormat::Pdb}, {"cif", ParticleFormat::Cif},
        {"mmcif", ParticleFormat::Cif}};
    for (const auto& entry : kNames) {
        if (name == entry.first) {
            f = entry.second;
            return true;
        }
    }
    return false;
}

ParticleFormat particleFormatFromPath(const std::string& path) {
    const std::size_t slash = path.find_last_of('/');
    const std::size_t dot = path.find_last_of('.');
    std::string ext;
    if (dot != std::string::npos && (slash == std::string::npos || dot > slash))
        ext = path.substr(dot + 1);
    std::string lower = ext;
    for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
    ParticleFormat f = ParticleFormat::Vtk;
    if (lower == "ent") return ParticleFormat::Pdb;
    if (particleFormatFromName(lower, f)) return f;
    const std::string reason = "unknown particle file extension '" +
                               (ext.empty() ? "" : "." + ext) + "' (give \"format\")";
    throw IoError(path, path + ": " + reason, reason);
}

ParticleArrays parseParticles(std::string_view bytes, ParticleFormat format,
                              const std::string& name) {
    switch (format) {
        case ParticleFormat::Vtk:
            return readVtk(bytes, name);
        case ParticleFormat::Ply:
            return readPly(bytes, name);
        case ParticleFormat::Xyz:
            return readXyz(bytes, name);
        case ParticleFormat::Csv:
            return readCsv(bytes, name);
        case ParticleFormat::Pdb:
            return readPdb(bytes, name);
        case ParticleFormat::Cif:
            return readCif(bytes, name);
    }
    throwFileError(name, "unknown particle format");
}

ParticleArrays readParticles(const std::string& path, ParticleFormat format,
                             std::uint64_t maxBytes) {
    const std::string data = readFile(path, maxBytes);
    return parseParticles(data, format, path);
}

std::string formatParticles(const ParticleArrays& p, ParticleFormat format,
                            const ParticleEncoding& e) {
    if (format == ParticleFormat::Pdb || format == ParticleFormat::Cif)
        invalid(std::string("no writer for the ") + particleFormatName(format) + " format");
    // XYZ and binary float data hold floats; CSV and ASCII the text of floats unless doubles
    checkArrays(p, e.doubles && format != ParticleFormat::Xyz);
    switch (format) {
        case ParticleFormat::Vtk:
            return writeVtk(p, e);
        case ParticleFormat::Ply:
            return writePly(p, e);
        case ParticleFormat::Xyz:
            return writeXyz(p);
        default:
            return writeCsv(p, e);
    }
}

void writeParticles(const std::string& path, const ParticleArrays& p, ParticleFormat format,
                    const ParticleEncoding& e) {
    const std::string bytes = formatParticles(p, format, e);
    writeFileAtomically(path, bytes);
}

}  // namespace blobtree
