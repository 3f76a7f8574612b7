// Atom files: PDB (ATOM and HETATM records) and mmCIF (the _atom_site loop), the first model
// only; each atom's radius is its element's van der Waals radius from kElementRadii.

#include <array>
#include <charconv>
#include <cmath>

#include "particle_files_internal.h"

namespace blobtree::particle_files {

namespace {

/// Van der Waals radii in ångström (docs/PARTICLES.md, "Radius table"):
///  - Bondi, "van der Waals Volumes and Radii", J. Phys. Chem. 68, 441 (1964), table I;
///  - Mantina, Chamberlin, Valero, Cramer, Truhlar, "Consistent van der Waals Radii for the
///    Whole Main Group", J. Phys. Chem. A 113, 5806 (2009): the 16 main-group elements Bondi
///    gives none for;
///  - 2.00 for the transition metals of metalloproteins that neither gives (Ti, V, Cr, Mn, Fe,
///    Co, Mo, Ru, Rh, W, Re, Os, Ir): the value the Cambridge Structural Database assigns to
///    an element without a van der Waals radius of its own, a convention, not a measurement.
/// D (deuterium) has hydrogen's radius.
struct ElementRadius {
    const char* symbol;
    double radius;
};

const ElementRadius kElementRadii[] = {
    // Bondi (1964)
    {"H", 1.20},
    {"D", 1.20},
    {"He", 1.40},
    {"Li", 1.82},
    {"C", 1.70},
    {"N", 1.55},
    {"O", 1.52},
    {"F", 1.47},
    {"Ne", 1.54},
    {"Na", 2.27},
    {"Mg", 1.73},
    {"Si", 2.10},
    {"P", 1.80},
    {"S", 1.80},
    {"Cl", 1.75},
    {"Ar", 1.88},
    {"K", 2.75},
    {"Ni", 1.63},
    {"Cu", 1.40},
    {"Zn", 1.39},
    {"Ga", 1.87},
    {"As", 1.85},
    {"Se", 1.90},
    {"Br", 1.85},
    {"Kr", 2.02},
    {"Pd", 1.63},
    {"Ag", 1.72},
    {"Cd", 1.58},
    {"In", 1.93},
    {"Sn", 2.17},
    {"Te", 2.06},
    {"I", 1.98},
    {"Xe", 2.16},
    {"Pt", 1.72},
    {"Au", 1.66},
    {"Hg", 1.55},
    {"Tl", 1.96},
    {"Pb", 2.02},
    {"U", 1.86},
    // Mantina et al. (2009)
    {"Be", 1.53},
    {"B", 1.92},
    {"Al", 1.84},
    {"Ca", 2.31},
    {"Ge", 2.11},
    {"Rb", 3.03},
    {"Sr", 2.50},
    {"Sb", 2.06},
    {"Cs", 3.43},
    {"Ba", 2.68},
    {"Bi", 2.07},
    {"Po", 1.97},
    {"At", 2.02},
    {"Rn", 2.20},
    {"Fr", 3.48},
    {"Ra", 2.83},
    // The Cambridge Structural Database's 2.00 for elements without a radius
    {"Ti", 2.00},
    {"V", 2.00},
    {"Cr", 2.00},
    {"Mn", 2.00},
    {"Fe", 2.00},
    {"Co", 2.00},
    {"Mo", 2.00},
    {"Ru", 2.00},
    {"Rh", 2.00},
    {"W", 2.00},
    {"Re", 2.00},
    {"Os", 2.00},
    {"Ir", 2.00}};

/// @p s as an element symbol (its letters, the first upper case and the second lower case).
std::string elementSymbol(std::string_view s) {
    std::string e;
    for (char c : s) {
        if (!std::isalpha(static_cast<unsigned char>(c))) break;
        e += char(e.empty() ? std::toupper(static_cast<unsigned char>(c))
                            : std::tolower(static_cast<unsigned char>(c)));
    }
    return e;
}

/// The radius of element @p symbol, or < 0 if it is not in the table.
double elementRadius(std::string_view symbol) {
    for (const ElementRadius& e : kElementRadii)
        if (symbol == e.symbol) return e.radius;
    return -1;
}

std::string_view trimmedField(std::string_view s) {
    while (!s.empty() && isBlank(s.front())) s.remove_prefix(1);
    while (!s.empty() && isBlank(s.back())) s.remove_suffix(1);
    return s;
}

/// The whole of @p field (trimmed) as a finite number, or false.
bool finiteNumber(std::string_view field, double& v) {
    field = trimmedField(field);
    if (!field.empty() && field.front() == '+') field.remove_prefix(1);
    std::from_chars_result r = std::from_chars(field.data(), field.data() + field.size(), v);
    return !field.empty() && r.ec == std::errc() && r.ptr == field.data() + field.size() &&
           std::isfinite(v);
}

[[noreturn]] void lineError(const std::string& name, std::size_t line, const std::string& reason) {
    throwFileError(name, "line " + std::to_string(line) + ": " + reason);
}

void addAtom(ParticleArrays& p, const Vec3& q, const std::string& element, const std::string& name,
             std::size_t line) {
    const double r = elementRadius(element);
    if (r < 0)
        lineError(name, line, "element '" + element + "' is not in the van der Waals radius table");
    p.positions.push_back(q);
    p.radius.push_back(r);
}

// ----- PDB

/// The element of a PDB atom name (columns 13-16) without an element field: a name that
/// starts in column 14 (column 13 blank or a digit) is a one-letter element; a four-letter name
/// starting with H is a hydrogen ("HG12"); otherwise the two letters of columns 13-14 when they
/// name an element of the table ("FE", "ZN"), else the letter of column 13.
std::string elementOfAtomName(std::string_view atom) {
    if (atom.empty()) return {};
    const unsigned char first = static_cast<unsigned char>(atom[0]);
    if (first == ' ' || std::isdigit(first))
        return elementSymbol(trimmedField(atom.substr(1)).substr(0, 1));
    if (atom.size() == 4 && atom[3] != ' ' && std::toupper(first) == 'H') return "H";
    const std::string two = elementSymbol(atom.substr(0, 2));
    if (two.size() == 2 && elementRadius(two) >= 0) return two;
    return elementSymbol(atom.substr(0, 1));
}

}  // namespace

ParticleArrays readPdb(std::string_view data, const std::string& name) {
    ParticleArrays p;
    std::size_t pos = 0, line = 0;
    bool model = false;
    while (pos < data.size()) {
        std::size_t end = data.find('\n', pos);
        if (end == std::string_view::npos) end = data.size();
        std::string_view record = data.substr(pos, end - pos);
        if (!record.empty() && record.back() == '\r') record.remove_suffix(1);
        pos = end + 1;
        ++line;
        const std::string_view key = trimmedField(record.substr(0, 6));
        if (key == "MODEL") model = true;
        // Only the first model: its ENDMDL ends the atoms read
        if ((key == "ENDMDL" && model) || key == "END") break;
        if (key != "ATOM" && key != "HETATM") continue;
        if (record.size() < 54)
            lineError(name, line,
                      std::string(key) + " record of " + std::to_string(record.size()) +
                          " characters: the coordinates take columns 31-54");
        Vec3 q;
        for (int k = 0; k < 3; ++k) {
            const std::string_view field = record.substr(30 + 8 * std::size_t(k), 8);
            if (!finiteNumber(field, q[k]))
                lineError(name, line,
                          std::string(1, "xyz"[k]) + " (columns " + std::to_string(31 + 8 * k) +
                              "-" + std::to_string(38 + 8 * k) + ") " + excerpt(field) +
                              " is not a finite number");
        }
        std::string element;
        if (record.size() > 76) element = elementSymbol(trimmedField(record.substr(76, 2)));
        if (element.empty()) element = elementOfAtomName(record.substr(12, 4));
        if (element.empty())
            lineError(name, line, "no element (columns 77-78) and no atom name (columns 13-16)");
        addAtom(p, q, element, name, line);
    }
    return p;
}

// ----- mmCIF

namespace {

/// The tokens of a CIF file: bare words, 'quoted' or "quoted" strings (a quote ends one only
/// when white space or the end follows), ;text fields; (a line starting with ';' up to the next
/// such line); '#' comments.
class CifTokens {
  public:
    CifTokens(std::string_view data, const std::string& name) : m_data(data), m_name(name) {}

    struct Token {
        std::string_view text;
        std::size_t line = 0;
        bool quoted = false;
    };

    /// The next token; false at the end.
    bool next(Token& t) {
        while (m_pos < m_data.size()) {
            const char c = m_data[m_pos];
            if (c == '\n') {
                ++m_line;
                ++m_pos;
            } else if (isBlank(c)) {
                ++m_pos;
            } else if (c == '#') {
                while (m_pos < m_data.size() && m_data[m_pos] != '\n') ++m_pos;
            } else {
                break;
            }
        }
        if (m_pos >= m_data.size()) return false;
        t.line = m_line;
        const char c = m_data[m_pos];
        const bool lineStart = m_pos == 0 || m_data[m_pos - 1] == '\n';
        if (c == ';' && lineStart) {
            const std::size_t start = m_pos + 1;
            std::size_t end = start;
            while (true) {
                end = m_data.find('\n', end);
                if (end == std::string_view::npos)
                    lineError(m_name, t.line, "a text field (;) that is never closed");
                ++m_line;
                ++end;
                if (end < m_data.size() && m_data[end] == ';') break;
            }
            t.text = m_data.substr(start, end - start);
            t.quoted = true;
            m_pos = end + 1;
            return true;
        }
        if (c == '\'' || c == '"') {
            std::size_t end = m_pos + 1;
            while (true) {
                if (end >= m_data.size() || m_data[end] == '\n')
                    lineError(m_name, t.line,
                              std::string("a string (") + c + ") that is never closed");
                if (m_data[end] == c && (end + 1 == m_data.size() || isSpace(m_data[end + 1])))
                    break;
                ++end;
            }
            t.text = m_data.substr(m_pos + 1, end - m_pos - 1);
            t.quoted = true;
            m_pos = end + 1;
            return true;
        }
        const std::size_t start = m_pos;
        while (m_pos < m_data.size() && !isSpace(m_data[m_pos])) ++m_pos;
        t.text = m_data.substr(start, m_pos - start);
        t.quoted = false;
        return true;
    }

  private:
    std::string_view m_data;
    const std::string& m_name;
    std::size_t m_pos = 0;
    std::size_t m_line = 1;
};

bool startsWithIgnoringCase(std::string_view s, std::string_view prefix) {
    return s.size() >= prefix.size() && equalsIgnoringCase(s.substr(0, prefix.size()), prefix);
}

/// A token that ends a loop's values: a tag, loop_, data_, save_, global_, stop_.
bool endsLoop(const CifTokens::Token& t) {
    if (t.quoted) return false;
    return t.text.front() == '_' || equalsIgnoringCase(t.text, "loop_") ||
           startsWithIgnoringCase(t.text, "data_") || startsWithIgnoringCase(t.text, "save_") ||
           equalsIgnoringCase(t.text, "global_") || equalsIgnoringCase(t.text, "stop_");
}

}  // namespace

ParticleArrays readCif(std::string_view data, const std::string& name) {
    CifTokens tokens(data, name);
    CifTokens::Token t;
    bool have = tokens.next(t);
    while (have) {
        if (t.quoted || !equalsIgnoringCase(t.text, "loop_")) {
            have = tokens.next(t);
            continue;
        }
        // The loop's tags
        std::vector<std::string_view> tags;
        while ((have = tokens.next(t)) && !t.quoted && t.text.front() == '_')
            tags.push_back(t.text);
        const bool atoms = !tags.empty() && startsWithIgnoringCase(tags[0], "_atom_site.");
        if (!atoms) {
            while (have && !endsLoop(t)) have = tokens.next(t);
            continue;
        }
        // The columns read: x, y, z, type_symbol, pdbx_PDB_model_num
        static const char* kColumns[] = {"Cartn_x", "Cartn_y", "Cartn_z", "type_symbol",
                                         "pdbx_PDB_model_num"};
        int column[5] = {-1, -1, -1, -1, -1};
        constexpr std::string_view kCategory = "_atom_site.";
        for (std::size_t i = 0; i < tags.size(); ++i) {
            if (!startsWithIgnoringCase(tags[i], kCategory)) continue;
            for (int c = 0; c < 5; ++c)
                if (equalsIgnoringCase(tags[i].substr(kCategory.size()), kColumns[c]))
                    column[c] = int(i);
        }
        for (int c = 0; c < 4; ++c)
            if (column[c] < 0)
                lineError(name, t.line,
                          std::string("the _atom_site loop has no _atom_site.") + kColumns[c]);
        ParticleArrays p;
        std::vector<CifTokens::Token> row(tags.size());
        std::size_t filled = 0;
        std::string firstModel;
        bool haveModel = false;
        for (; have && !endsLoop(t); have = tokens.next(t)) {
            row[filled++] = t;
            if (filled < row.size()) continue;
            filled = 0;
            if (column[4] >= 0) {
                const std::string_view model = row[std::size_t(column[4])].text;
                if (!haveModel) {
                    firstModel = std::string(model);
                    haveModel = true;
                } else if (model != firstModel) {
                    continue;  // only the first model
                }
            }
            Vec3 q;
            for (int k = 0; k < 3; ++k) {
                const CifTokens::Token& v = row[std::size_t(column[k])];
                if (!finiteNumber(v.text, q[k]))
                    lineError(name, v.line,
                              std::string("_atom_site.") + kColumns[k] + " " + excerpt(v.text) +
                                  " is not a finite number");
            }
            const CifTokens::Token& symbol = row[std::size_t(column[3])];
            addAtom(p, q, elementSymbol(symbol.text), name, symbol.line);
        }
        if (filled != 0)
            lineError(name, row[filled - 1].line,
                      "the _atom_site loop ends inside a row (" + std::to_string(filled) + " of " +
                          std::to_string(row.size()) + " values)");
        return p;
    }
    lineError(name, std::size_t(std::count(data.begin(), data.end(), '\n')) + 1,
              "no _atom_site loop");
}

}  // namespace blobtree::particle_files
