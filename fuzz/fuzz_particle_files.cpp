// Fuzz target: the particle file readers (io/particle_files.h) and, for what they accept, the
// writers. The first input byte chooses how the rest is read:
//   bits 0-2: the format (VTK, PLY, XYZ, CSV, PDB, mmCIF: the order of ParticleFormat; 6 and 7
//             are VTK and PLY again);
//   bits 3-5: the encoding the particles read are written back in (binary, big-endian,
//             doubles), in the formats that have writers.
// Accepted input must give finite positions and radius and strength arrays that are empty or
// of one value per particle (finite too); the particles are then written with the chosen
// encoding and read back, and must come back as written (exactly with doubles, as floats
// otherwise). A refusal must be one IoError of kind BadInput whose message is one line starting
// with the file's name; any other exception, a crash, a sanitizer report, a leak or a hang is a
// finding.

#include <blobtree/fields/error.h>
#include <blobtree/io/particle_files.h>

#include <cmath>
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
    std::fprintf(stderr, "fuzz_particle_files: %s\n", what.c_str());
    std::abort();
}

void checkArray(const std::vector<Real>& a, std::size_t n, const char* what) {
    if (!a.empty() && a.size() != n)
        finding(std::to_string(a.size()) + " " + what + " values for " + std::to_string(n) +
                " particles");
    for (Real v : a)
        if (!std::isfinite(v)) finding(std::string(what) + " value not finite");
}

void check(const ParticleArrays& p) {
    for (const Vec3& q : p.positions)
        if (!allFinite(q)) finding("a position is not finite");
    checkArray(p.radius, p.positions.size(), "radius");
    checkArray(p.strength, p.positions.size(), "strength");
}

/// @p v as a file of @p doubles stores it.
double stored(double v, bool doubles) { return doubles ? v : double(static_cast<float>(v)); }

bool sameArray(const std::vector<Real>& got, const std::vector<Real>& want, bool doubles) {
    if (got.size() != want.size()) return false;
    for (std::size_t i = 0; i < want.size(); ++i)
        if (got[i] != stored(want[i], doubles)) return false;
    return true;
}

/// Writes @p p in @p format and reads it back.
void roundTrip(ParticleArrays p, ParticleFormat format, const ParticleEncoding& e) {
    // Float files hold what fits in a float; XYZ positions only
    if (format == ParticleFormat::Xyz) p.radius.clear(), p.strength.clear();
    const bool doubles = e.doubles && format != ParticleFormat::Xyz;
    std::string bytes;
    try {
        bytes = formatParticles(p, format, e);
    } catch (const InvalidArgument&) {
        if (doubles) finding("the writer refused finite doubles");
        return;  // a value that overflows a float
    }
    const ParticleArrays back = parseParticles(bytes, format, "written");
    if (back.positions.size() != p.positions.size()) finding("a written file reads back short");
    for (std::size_t i = 0; i < p.positions.size(); ++i)
        for (int k = 0; k < 3; ++k)
            if (format == ParticleFormat::Csv && !doubles
                    ? static_cast<float>(back.positions[i][k]) !=
                          static_cast<float>(p.positions[i][k])
                    : back.positions[i][k] != stored(p.positions[i][k], doubles))
                finding("a written position reads back changed");
    if (format != ParticleFormat::Csv || doubles) {
        if (!sameArray(back.radius, p.radius, doubles) ||
            !sameArray(back.strength, p.strength, doubles))
            finding("a written radius or strength reads back changed");
    } else if (back.radius.size() != p.radius.size() || back.strength.size() != p.strength.size()) {
        finding("written radius or strength arrays read back of another size");
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    static const ParticleFormat kFormats[8] = {
        ParticleFormat::Vtk, ParticleFormat::Ply, ParticleFormat::Xyz, ParticleFormat::Csv,
        ParticleFormat::Pdb, ParticleFormat::Cif, ParticleFormat::Vtk, ParticleFormat::Ply};
    const ParticleFormat format = kFormats[data[0] & 7];
    ParticleEncoding encoding;
    encoding.binary = (data[0] & 8) != 0;
    encoding.bigEndian = (data[0] & 16) != 0;
    encoding.doubles = (data[0] & 32) != 0;
    const std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
    const std::string name = std::string("fuzz.") + particleFormatName(format);
    ParticleArrays p;
    try {
        p = parseParticles(bytes, format, name);
    } catch (const IoError& e) {
        const std::string what = e.what();
        if (e.kind() != ErrorKind::BadInput) finding("internal error: " + what);
        if (what.compare(0, name.size() + 2, name + ": ") != 0)
            finding("a message that does not start with the name: " + what);
        if (what.find('\n') != std::string::npos) finding("a message of several lines: " + what);
        return 0;
    } catch (const std::exception& e) {
        finding(std::string("exception outside IoError: ") + e.what());
    }
    check(p);
    try {
        const ParticleFormat out = format == ParticleFormat::Pdb || format == ParticleFormat::Cif
                                       ? ParticleFormat::Csv
                                       : format;
        roundTrip(p, out, encoding);
    } catch (const std::exception& e) {
        finding(std::string("writing and reading back failed: ") + e.what());
    }
    return 0;
}
