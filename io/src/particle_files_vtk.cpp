// Legacy VTK particle files ("# vtk DataFile Version N.N"): the POINTS of a POLYDATA or an
// UNSTRUCTURED_GRID data set and the point data arrays named radius (r) and strength (weight);
// every other section is skipped by its counts. BINARY data is big-endian, as the legacy format
// defines; since version 5 cell sections hold OFFSETS and CONNECTIVITY arrays.

#include <blobtree/io/ply_format.h>

#include <cmath>
#include <limits>
#include <optional>

#include "particle_files_internal.h"

namespace blobtree::particle_files {

namespace {

/// A VTK scalar type: its size in binary data and how to decode it.
struct VtkType {
    const char* name;
    std::size_t size;
    bool isFloat;
    bool isSigned;
};

const VtkType kVtkTypes[] = {{"unsigned_char", 1, false, false},
                             {"char", 1, false, true},
                             {"unsigned_short", 2, false, false},
                             {"short", 2, false, true},
                             {"unsigned_int", 4, false, false},
                             {"int", 4, false, true},
                             {"vtkidtype", 4, false, true},
                             {"unsigned_long", 8, false, false},
                             {"long", 8, false, true},
                             {"vtktypeuint64", 8, false, false},
                             {"vtktypeint64", 8, false, true},
                             {"vtktypeuint32", 4, false, false},
                             {"vtktypeint32", 4, false, true},
                             {"vtktypeuint16", 2, false, false},
                             {"vtktypeint16", 2, false, true},
                             {"vtktypeuint8", 1, false, false},
                             {"vtktypeint8", 1, false, true},
                             {"float", 4, true, true},
                             {"double", 8, true, true},
                             {"vtktypefloat32", 4, true, true},
                             {"vtktypefloat64", 8, true, true}};

double decodeBigEndian(const char* p, const VtkType& t) {
    switch (t.size) {
        case 1:
            return t.isSigned ? double(static_cast<signed char>(*p))
                              : double(static_cast<unsigned char>(*p));
        case 2:
            return t.isSigned ? double(loadBinary<std::int16_t>(p, true))
                              : double(loadBinary<std::uint16_t>(p, true));
        case 4:
            if (t.isFloat) return double(loadBinary<float>(p, true));
            return t.isSigned ? double(loadBinary<std::int32_t>(p, true))
                              : double(loadBinary<std::uint32_t>(p, true));
        default:
            if (t.isFloat) return loadBinary<double>(p, true);
            return t.isSigned ? double(loadBinary<std::int64_t>(p, true))
                              : double(loadBinary<std::uint64_t>(p, true));
    }
}

bool isRadiusName(std::string_view s) { return s == "radius" || s == "r"; }
bool isStrengthName(std::string_view s) { return s == "strength" || s == "weight"; }

class VtkReader {
  public:
    VtkReader(std::string_view data, const std::string& name)
        : m_data(data), m_name(name), m_text(std::in_place, data, name) {}

    ParticleArrays read() {
        readPreamble();
        while (true) {
            m_text->skipSpace();
            if (m_text->atEnd()) break;
            const std::string_view key = m_text->wordOnLine();
            if (key == "DATASET") {
                readDataset();
            } else if (key == "POINTS") {
                readPoints();
            } else if (key == "VERTICES" || key == "LINES" || key == "POLYGONS" ||
                       key == "TRIANGLE_STRIPS" || key == "CELLS") {
                readCells(key);
            } else if (key == "CELL_TYPES") {
                const std::uint64_t n = count("a cell count", 4);
                m_text->nextLine();
                skipValues(n, type("int"), "CELL_TYPES");
            } else if (key == "POINT_DATA" || key == "CELL_DATA") {
                readAttributeCount(key == "POINT_DATA");
            } else if (key == "SCALARS") {
                readScalars();
            } else if (key == "LOOKUP_TABLE") {
                name("a lookup table name");
                const std::uint64_t n = count("a lookup table size", 4);
                m_text->nextLine();
                if (m_binary) {
                    skipValues(4 * n, type("unsigned_char"), "LOOKUP_TABLE");
                } else {
                    skipValues(4 * n, type("float"), "LOOKUP_TABLE");
                }
            } else if (key == "COLOR_SCALARS") {
                name("an array name");
                const std::uint64_t components = count("a component count", 1);
                m_text->nextLine();
                skipValues(multiply(components, attributeCount("COLOR_SCALARS")),
                           type(m_binary ? "unsigned_char" : "float"), "COLOR_SCALARS");
            } else if (key == "VECTORS" || key == "NORMALS" || key == "TENSORS" ||
                       key == "TENSORS6") {
                name("an array name");
                const VtkType& t = type();
                m_text->nextLine();
                const std::uint64_t per = key == "TENSORS" ? 9 : key == "TENSORS6" ? 6 : 3;
                skipValues(multiply(per, attributeCount(key)), t, key);
            } else if (key == "TEXTURE_COORDINATES") {
                name("an array name");
                const std::uint64_t dim = count("a dimension", 1);
                const VtkType& t = type();
                m_text->nextLine();
                skipValues(multiply(dim, attributeCount(key)), t, key);
            } else if (key == "FIELD") {
                readField();
            } else if (key == "METADATA") {
                skipMetadata();
            } else {
                m_text->error("unknown keyword " + excerpt(key));
            }
        }
        if (!m_points) m_text->error("no POINTS section");
        return std::move(m_particles);
    }

  private:
    void readPreamble() {
        constexpr std::string_view kMagic = "# vtk DataFile Version";
        if (m_data.substr(0, kMagic.size()) != kMagic)
            m_text->error("not a legacy VTK file (no '# vtk DataFile Version' line)");
        m_text.emplace(m_data, m_name, kMagic.size());
        const std::string_view version = m_text->wordOnLine();
        int major = 0;
        std::from_chars_result r =
            std::from_chars(version.data(), version.data() + version.size(), major);
        if (r.ec != std::errc() || major < 1) m_text->error("bad version " + excerpt(version));
        m_version = major;
        m_text->nextLine();
        if (m_text->atEnd()) m_text->error("no title line");
        m_text->nextLine();  // the title
        const std::string_view encoding = m_text->wordOnLine();
        if (equalsIgnoringCase(encoding, "BINARY")) {
            m_binary = true;
        } else if (!equalsIgnoringCase(encoding, "ASCII")) {
            m_text->error("expected ASCII or BINARY, found " + excerpt(encoding));
        }
        m_text->nextLine();
    }

    void readDataset() {
        const std::string_view kind = m_text->wordOnLine();
        if (m_dataset) m_text->error("a second DATASET");
        if (kind != "POLYDATA" && kind != "UNSTRUCTURED_GRID")
            m_text->error("DATASET " + excerpt(kind) +
                          " is not supported (POLYDATA or UNSTRUCTURED_GRID)");
        m_dataset = true;
    }

    void readPoints() {
        if (!m_dataset) m_text->error("POINTS before DATASET");
        if (m_points) m_text->error("a second POINTS section");
        const std::uint64_t n = count("a point count", 12);
        const VtkType& t = type();
        if (!t.isFloat)
            m_text->error("POINTS of type '" + std::string(t.name) + "' (float or double)");
        m_text->nextLine();
        if (3 * n > limit(t)) tooMany(3 * n, t, "POINTS");
        m_points = n;
        resizeLarge(m_particles.positions, std::size_t(n));
        std::size_t i = 0;
        int k = 0;
        readValues(3 * n, t, "POINTS", [&](double v, const char* where) {
            if (!std::isfinite(v)) valueError(where, "a coordinate is not finite");
            m_particles.positions[i][k] = v;
            if (++k == 3) {
                k = 0;
                ++i;
            }
        });
    }

    void readCells(std::string_view key) {
        const std::uint64_t cells = count("a cell count", m_version >= 5 ? 1 : 4);
        const std::uint64_t size = count("a size", m_version >= 5 ? 1 : 4);
        m_text->nextLine();
        if (m_version < 5) {
            skipValues(size, type("int"), key);
            return;
        }
        // OFFSETS TYPE, `cells` values, CONNECTIVITY TYPE, `size` values
        for (const char* array : {"OFFSETS", "CONNECTIVITY"}) {
            m_text->skipSpace();
            const std::string_view word = m_text->wordOnLine();
            if (word != array)
                m_text->error(std::string(key) + ": expected " + array + ", found " +
                              excerpt(word));
            const VtkType& t = type();
            m_text->nextLine();
            skipValues(array[0] == 'O' ? cells : size, t, array);
        }
    }

    void readAttributeCount(bool points) {
        const std::uint64_t n = count("a count", 1);
        if (points) {
            if (!m_points) m_text->error("POINT_DATA before POINTS");
            if (n != *m_points)
                m_text->error("POINT_DATA " + std::to_string(n) + " for " +
                              std::to_string(*m_points) + " points");
        }
        m_pointData = points;
        m_attributeCount = n;
        m_haveAttributes = true;
    }

    void readScalars() {
        const std::string array = name("an array name");
        const VtkType& t = type();
        std::uint64_t components = 1;
        if (!m_text->atLineEnd()) components = count("a component count", 1);
        if (components < 1 || components > 4)
            m_text->error("SCALARS " + excerpt(array) + ": " + std::to_string(components) +
                          " components (1 to 4)");
        m_text->nextLine();
        // LOOKUP_TABLE NAME (the legacy format requires it; some writers leave it out). Binary
        // data starts right after the line end: nothing is skipped before it.
        if (!m_binary) m_text->skipSpace();
        if (m_data.substr(m_text->position(), 12) == "LOOKUP_TABLE") m_text->nextLine();
        const std::uint64_t n = attributeCount("SCALARS");
        readArray(array, components, n, t, "SCALARS " + excerpt(array));
    }

    void readField() {
        name("a field name");
        const std::uint64_t arrays = count("an array count", 1);
        m_text->nextLine();
        for (std::uint64_t a = 0; a < arrays; ++a) {
            m_text->skipSpace();
            const std::string array = name("an array name");
            if (array == "NULL_ARRAY") {
                m_text->nextLine();
                continue;
            }
            const std::uint64_t components = count("a component count", 1);
            const std::uint64_t tuples = count("a tuple count", 1);
            const VtkType& t = type();
            const std::string what = "FIELD array " + excerpt(array);
            const bool wanted =
                m_haveAttributes && m_pointData && (isRadiusName(array) || isStrengthName(array));
            if (wanted && tuples != m_attributeCount)
                m_text->error(what + ": " + std::to_string(tuples) + " tuples for " +
                              std::to_string(m_attributeCount) + " points");
            m_text->nextLine();
            readArray(array, components, tuples, t, what);
            m_text->skipSpace();
            TextCursor probe = *m_text;
            if (probe.wordOnLine() == "METADATA") {
                m_text->wordOnLine();
                skipMetadata();
            }
        }
    }

    /// An array of point data: radius or strength (one component), or skipped.
    void readArray(const std::string& array, std::uint64_t components, std::uint64_t tuples,
                   const VtkType& t, const std::string& what) {
        std::vector<Real>* out = nullptr;
        if (m_haveAttributes && m_pointData) {
            if (isRadiusName(array)) out = &m_particles.radius;
            if (isStrengthName(array)) out = &m_particles.strength;
        }
        if (!out) {
            skipValues(multiply(components, tuples), t, what);
            return;
        }
        if (components != 1)
            m_text->error(what + ": " + std::to_string(components) +
                          " components (a radius or strength array has 1)");
        if (!out->empty()) m_text->error("a second " + array + " array");
        if (tuples > 0 && tuples > limit(t) / components) tooMany(tuples, t, what);
        resizeLarge(*out, std::size_t(tuples));
        std::size_t i = 0;
        readValues(tuples, t, what, [&](double v, const char* where) {
            if (!std::isfinite(v)) valueError(where, what + ": a value is not finite");
            (*out)[i++] = v;
        });
    }

    /// How many values of type @p t the rest of the file can hold at most.
    std::uint64_t limit(const VtkType& t) const {
        const std::size_t left = m_text->remaining();
        return m_binary ? left / t.size : left / 2 + 1;
    }

    /// @p n values of @p what do not fit: in binary data, a truncated block at its first byte.
    [[noreturn]] void tooMany(std::uint64_t n, const VtkType& t, std::string_view what) const {
        if (m_binary)
            byteError(m_name, m_text->position(),
                      "truncated: " + std::string(what) + ": " + std::to_string(n) + " values of " +
                          std::to_string(t.size) + " bytes, " +
                          std::to_string(m_text->remaining()) + " bytes are left");
        m_text->error(std::string(what) + ": " + std::to_string(n) +
                      " values do not fit in the rest of the file");
    }

    /// Reads @p n values of type @p t, calling @p f(value, where) for each; where is the value's
    /// text (ASCII) or null (binary), for valueError.
    template <typename F>
    void readValues(std::uint64_t n, const VtkType& t, std::string_view what, F&& f) {
        if (n > limit(t)) tooMany(n, t, what);
        if (!m_binary) {
            // A float array: the text's nearest float, as a binary file would hold
            const bool single = t.isFloat && t.size == 4;
            for (std::uint64_t i = 0; i < n; ++i) {
                m_valueLine = m_text->line();
                f(single ? m_text->real<float>("a value", false) : m_text->real("a value", false),
                  "");
            }
            return;
        }
        const std::size_t start = m_text->position();
        const char* p = m_data.data() + start;
        for (std::uint64_t i = 0; i < n; ++i) {
            m_valueByte = start + std::size_t(i) * t.size;
            f(decodeBigEndian(p + std::size_t(i) * t.size, t), nullptr);
        }
        skipBinary(std::size_t(n) * t.size);
    }

    void skipValues(std::uint64_t n, const VtkType& t, std::string_view what) {
        if (n > limit(t)) tooMany(n, t, what);
        if (m_binary) {
            skipBinary(std::size_t(n) * t.size);
            return;
        }
        for (std::uint64_t i = 0; i < n; ++i)
            if (m_text->word().empty())
                m_text->error(std::string(what) + ": expected " + std::to_string(n) +
                              " values, found the end of the file after " + std::to_string(i));
    }

    /// Moves past @p bytes of binary data (checked to fit), counting its line ends so that the
    /// line numbers of the text after it are the file's.
    void skipBinary(std::size_t bytes) {
        const std::size_t start = m_text->position();
        const char* p = m_data.data() + start;
        const std::size_t lines = m_text->line() + std::size_t(std::count(p, p + bytes, '\n'));
        m_text.emplace(m_data, m_name, start + bytes, lines);
    }

    [[noreturn]] void valueError(const char* where, const std::string& reason) const {
        if (where == nullptr) byteError(m_name, m_valueByte, reason);
        throwFileError(m_name, "line " + std::to_string(m_valueLine) + ": " + reason);
    }

    /// The number of points (POINT_DATA) or cells (CELL_DATA) of the data arrays that follow.
    std::uint64_t attributeCount(std::string_view key) const {
        if (!m_haveAttributes)
            m_text->error(std::string(key) + " outside POINT_DATA and CELL_DATA");
        return m_attributeCount;
    }

    std::uint64_t multiply(std::uint64_t a, std::uint64_t b) const {
        if (a != 0 && b > std::numeric_limits<std::uint64_t>::max() / a)
            m_text->error(std::to_string(a) + " x " + std::to_string(b) + " values overflow");
        return a * b;
    }

    /// A count of items of at least @p binaryBytes bytes each in binary data (2 in text: a
    /// digit and a separator), checked to fit in the rest of the file.
    std::uint64_t count(const char* what, std::uint64_t binaryBytes) {
        return m_text->count(what, m_text->remaining() / (m_binary ? binaryBytes : 2) + 1);
    }

    std::string name(const char* what) {
        const std::string_view word = m_text->wordOnLine();
        if (word.empty()) m_text->error(std::string("expected ") + what);
        return std::string(word);
    }

    const VtkType& type() {
        const std::string_view word = m_text->wordOnLine();
        if (word.empty()) m_text->error("expected a data type");
        for (const VtkType& t : kVtkTypes)
            if (equalsIgnoringCase(word, t.name)) return t;
        m_text->error("unknown data type " + excerpt(word));
    }

    static const VtkType& type(std::string_view name) {
        for (const VtkType& t : kVtkTypes)
            if (name == t.name) return t;
        return kVtkTypes[0];
    }

    /// METADATA: lines up to the next blank line.
    void skipMetadata() {
        m_text->nextLine();
        while (!m_text->atEnd()) {
            const bool blank = m_text->atLineEnd();
            m_text->nextLine();
            if (blank) break;
        }
    }

    std::string_view m_data;
    const std::string& m_name;
    std::optional<TextCursor> m_text;
    int m_version = 0;
    bool m_binary = false;
    bool m_dataset = false;
    std::optional<std::uint64_t> m_points;
    bool m_haveAttributes = false, m_pointData = false;
    std::uint64_t m_attributeCount = 0;
    std::size_t m_valueLine = 0, m_valueByte = 0;
    ParticleArrays m_particles;
};

void appendValues(std::string& out, const std::vector<Real>& values, const ParticleEncoding& e) {
    for (Real v : values) {
        if (e.binary) {
            appendBinary(out, v, e.doubles, true);
        } else {
            appendNumber(out, v, e.doubles);
            out += '\n';
        }
    }
    if (e.binary) out += '\n';
}

}  // namespace

ParticleArrays readVtk(std::string_view data, const std::string& name) {
    return VtkReader(data, name).read();
}

std::string writeVtk(const ParticleArrays& p, const ParticleEncoding& e) {
    const std::size_t n = p.positions.size();
    const char* type = e.doubles ? "double" : "float";
    std::string out = "# vtk DataFile Version 3.0\nblobtree particles\n";
    out += e.binary ? "BINARY\n" : "ASCII\n";
    out += "DATASET POLYDATA\nPOINTS " + std::to_string(n) + " " + type + "\n";
    out.reserve(out.size() + n * (e.binary ? 40 : 80));
    for (const Vec3& q : p.positions) {
        for (int k = 0; k < 3; ++k) {
            if (e.binary) {
                appendBinary(out, q[k], e.doubles, true);
            } else {
                if (k > 0) out += ' ';
                appendNumber(out, q[k], e.doubles);
            }
        }
        if (!e.binary) out += '\n';
    }
    if (e.binary) out += '\n';
    // One vertex cell per point, so that viewers draw the points
    if (n > 0 && n <= std::size_t(std::numeric_limits<std::int32_t>::max() / 2)) {
        out += "VERTICES " + std::to_string(n) + " " + std::to_string(2 * n) + "\n";
        for (std::size_t i = 0; i < n; ++i) {
            if (e.binary) {
                appendInt32(out, 1, true);
                appendInt32(out, std::int32_t(i), true);
            } else {
                out += "1 " + std::to_string(i) + "\n";
            }
        }
        if (e.binary) out += '\n';
    }
    if (p.radius.empty() && p.strength.empty()) return out;
    out += "POINT_DATA " + std::to_string(n) + "\n";
    for (const std::vector<Real>* a : {&p.radius, &p.strength}) {
        if (a->empty()) continue;
        out += std::string("SCALARS ") + (a == &p.radius ? "radius " : "strength ") + type +
               " 1\nLOOKUP_TABLE default\n";
        appendValues(out, *a, e);
    }
    return out;
}

}  // namespace blobtree::particle_files
