// Particle files (io/particle_files.h): every writer variant read back, small files written by
// hand (big-endian binary VTK, PLY of both byte orders, CSV, PDB, mmCIF) against their values,
// and malformed files refused with one line naming the file and the line or byte.

#include <blobtree/fields/error.h>
#include <blobtree/io/file.h>
#include <blobtree/io/particle_files.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "support/random.h"

using namespace blobtree;
namespace fs = std::filesystem;

namespace {

/// Random particles: coordinates of magnitudes 1e-3 to 1e3 of both signs, positive radii and
/// strengths of either sign.
ParticleArrays randomParticles(std::size_t n, bool radius, bool strength, std::uint64_t seed) {
    testing::Rng rng(seed);
    auto value = [&rng] {
        return (testing::uniform01(rng) < 0.5 ? -1 : 1) * testing::uniform(rng, 0.5, 1) *
               std::pow(10.0, testing::uniformInt(rng, -3, 3));
    };
    ParticleArrays p;
    for (std::size_t i = 0; i < n; ++i) {
        p.positions.push_back(testing::drawVec([&](int) { return value(); }));
        if (radius) p.radius.push_back(std::abs(value()));
        if (strength) p.strength.push_back(value());
    }
    return p;
}

/// How a file stores values: as doubles, as floats, or as the text of floats (CSV, which has
/// no types: read back as the double nearest the text, the same float once rounded).
enum class Stored { Doubles, Floats, FloatText };

/// Whether @p got is @p want as a file of kind @p s stores it.
bool same(double got, double want, Stored s) {
    if (s == Stored::Doubles) return got == want;
    if (s == Stored::Floats) return got == double(static_cast<float>(want));
    return static_cast<float>(got) == static_cast<float>(want);
}

void requireEqual(const std::vector<Real>& got, const std::vector<Real>& want, Stored s) {
    REQUIRE(got.size() == want.size());
    for (std::size_t i = 0; i < want.size(); ++i) REQUIRE(same(got[i], want[i], s));
}

void requireStored(const ParticleArrays& got, const ParticleArrays& want, Stored s) {
    REQUIRE(got.positions.size() == want.positions.size());
    for (std::size_t i = 0; i < want.positions.size(); ++i)
        for (int k = 0; k < 3; ++k) REQUIRE(same(got.positions[i][k], want.positions[i][k], s));
    requireEqual(got.radius, want.radius, s);
    requireEqual(got.strength, want.strength, s);
}

/// The message of the IoError that parsing @p bytes throws ("" if none).
std::string errorOf(const std::string& bytes, ParticleFormat format,
                    const std::string& name = "bad.file") {
    try {
        (void)parseParticles(bytes, format, name);
    } catch (const IoError& e) {
        CHECK(e.kind() == ErrorKind::BadInput);
        CHECK(e.path() == name);
        CHECK(std::string(e.what()).find('\n') == std::string::npos);
        return e.what();
    }
    return "";
}

/// Big-endian bytes of @p v.
template <typename T>
std::string bigEndian(T v) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof b);
    std::string s;
    for (std::size_t i = 0; i < sizeof b; ++i)
        s += char(b[__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__ ? sizeof b - 1 - i : i]);
    return s;
}

std::string bytes(std::initializer_list<int> list) {
    std::string s;
    for (int b : list) s += char(b);
    return s;
}

}  // namespace

TEST_CASE("particle format names and extensions") {
    for (ParticleFormat f : {ParticleFormat::Vtk, ParticleFormat::Ply, ParticleFormat::Xyz,
                             ParticleFormat::Csv, ParticleFormat::Pdb, ParticleFormat::Cif}) {
        ParticleFormat back = ParticleFormat::Vtk;
        REQUIRE(particleFormatFromName(particleFormatName(f), back));
        REQUIRE(back == f);
        REQUIRE(particleFormatFromPath(std::string("dir.x/frame.") + particleFormatName(f)) == f);
    }
    ParticleFormat f = ParticleFormat::Vtk;
    REQUIRE(particleFormatFromName("mmcif", f));
    REQUIRE(f == ParticleFormat::Cif);
    REQUIRE_FALSE(particleFormatFromName("VTK", f));
    REQUIRE(particleFormatFromPath("a/B.ENT") == ParticleFormat::Pdb);
    REQUIRE(particleFormatFromPath("a/b.mmCIF") == ParticleFormat::Cif);
    REQUIRE(particleFormatFromPath("F.Ply") == ParticleFormat::Ply);
    try {
        (void)particleFormatFromPath("run/frame.bgeo");
        FAIL("no error");
    } catch (const IoError& e) {
        REQUIRE(std::string(e.what()) ==
                "run/frame.bgeo: unknown particle file extension '.bgeo' (give \"format\")");
    }
    try {
        (void)particleFormatFromPath("run.d/frame");
        FAIL("no error");
    } catch (const IoError& e) {
        REQUIRE(std::string(e.what()) ==
                "run.d/frame: unknown particle file extension '' (give \"format\")");
    }
}

TEST_CASE("every particle writer variant reads back") {
    struct Variant {
        ParticleFormat format;
        ParticleEncoding encoding;
    };
    std::vector<Variant> variants;
    for (bool binary : {false, true})
        for (bool doubles : {false, true}) {
            variants.push_back({ParticleFormat::Vtk, {binary, true, doubles}});
            for (bool big : {false, true})
                if (binary || !big)
                    variants.push_back({ParticleFormat::Ply, {binary, big, doubles}});
        }
    for (bool doubles : {false, true})
        variants.push_back({ParticleFormat::Csv, {false, false, doubles}});
    variants.push_back({ParticleFormat::Xyz, {true, false, false}});
    std::uint64_t seed = 1;
    for (const Variant& v : variants) {
        for (int arrays = 0; arrays < 4; ++arrays) {
            const bool radius = (arrays & 1) != 0, strength = (arrays & 2) != 0;
            if (v.format == ParticleFormat::Xyz && arrays != 0) continue;
            for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(257)}) {
                INFO(particleFormatName(v.format)
                     << " binary " << v.encoding.binary << " big " << v.encoding.bigEndian
                     << " doubles " << v.encoding.doubles << " radius " << radius << " strength "
                     << strength << " n " << n);
                const ParticleArrays p = randomParticles(n, radius, strength, seed++);
                const std::string file = formatParticles(p, v.format, v.encoding);
                const ParticleArrays back = parseParticles(file, v.format, "round.trip");
                const Stored s = v.encoding.doubles && v.format != ParticleFormat::Xyz
                                     ? Stored::Doubles
                                 : v.format == ParticleFormat::Csv ? Stored::FloatText
                                                                   : Stored::Floats;
                requireStored(back, p, s);
            }
        }
    }
}

TEST_CASE("writeParticles writes the file whole and refuses what no format holds") {
    const fs::path dir =
        fs::temp_directory_path() / ("blobtree_particles_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const ParticleArrays p = randomParticles(50, true, true, 99);
    const std::string path = (dir / "p.ply").string();
    writeParticles(path, p, ParticleFormat::Ply, {true, true, true});
    requireStored(readParticles(path, ParticleFormat::Ply), p, Stored::Doubles);
    REQUIRE(readFile(path, 1 << 20) == formatParticles(p, ParticleFormat::Ply, {true, true, true}));

    ParticleArrays bad = p;
    bad.radius.pop_back();
    REQUIRE_THROWS_AS(writeParticles((dir / "bad.vtk").string(), bad, ParticleFormat::Vtk),
                      InvalidArgument);
    bad = p;
    bad.strength[3] = std::nan("");
    REQUIRE_THROWS_AS(formatParticles(bad, ParticleFormat::Csv), InvalidArgument);
    bad = p;
    bad.positions[7].y() = 1e300;  // finite, but not as a float
    REQUIRE_THROWS_AS(formatParticles(bad, ParticleFormat::Ply), InvalidArgument);
    REQUIRE_NOTHROW(formatParticles(bad, ParticleFormat::Ply, {true, false, true}));
    REQUIRE_THROWS_AS(formatParticles(p, ParticleFormat::Xyz), InvalidArgument);
    REQUIRE_THROWS_AS(formatParticles(p, ParticleFormat::Pdb), InvalidArgument);
    REQUIRE_THROWS_AS(formatParticles(p, ParticleFormat::Cif), InvalidArgument);
    REQUIRE_FALSE(fs::exists(dir / "bad.vtk"));
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename());
    REQUIRE(names == std::vector<std::string>{"p.ply"});
    fs::remove_all(dir);
    REQUIRE_THROWS_AS(readParticles((dir / "p.ply").string(), ParticleFormat::Ply), IoError);
}

TEST_CASE("binary VTK written byte by byte: big-endian double and float") {
    // Points (1.5, -2, 0.25) and (3, 0.5, -0.125); radius 0.75 and 2 (double and int)
    const std::string header = "# vtk DataFile Version 3.0\nparticles\nBINARY\nDATASET ";
    SECTION("POLYDATA of doubles with VERTICES and a SCALARS radius") {
        std::string f = header + "POLYDATA\nPOINTS 2 double\n";
        for (double v : {1.5, -2.0, 0.25, 3.0, 0.5, -0.125}) f += bigEndian(v);
        REQUIRE(f.substr(f.size() - 48, 8) == bytes({0x3f, 0xf8, 0, 0, 0, 0, 0, 0}));
        f += "\nVERTICES 2 4\n";
        for (std::int32_t v : {1, 0, 1, 1}) f += bigEndian(v);
        f += "\nPOINT_DATA 2\nSCALARS radius double 1\nLOOKUP_TABLE default\n";
        f += bigEndian(0.75) + bigEndian(2.0);
        f += "\nSCALARS density float\nLOOKUP_TABLE default\n" + bigEndian(1000.0f) +
             bigEndian(999.0f) + "\n";
        // Without its LOOKUP_TABLE line, and binary data of white space bytes: floats of the
        // bits 0x0a0b0c0d ("\n\v\f\r") and 0x20202020 ("    ")
        f += "SCALARS strength float 1\n" + bytes({10, 11, 12, 13, 32, 32, 32, 32}) + "\n";
        const ParticleArrays p = parseParticles(f, ParticleFormat::Vtk, "a.vtk");
        REQUIRE(p.positions.size() == 2);
        REQUIRE(p.positions[0] == Vec3(1.5, -2, 0.25));
        REQUIRE(p.positions[1] == Vec3(3, 0.5, -0.125));
        REQUIRE(p.radius == std::vector<Real>{0.75, 2});
        const std::uint32_t bits[2] = {0x0a0b0c0d, 0x20202020};
        float strength[2];
        std::memcpy(strength, bits, sizeof strength);
        REQUIRE(p.strength == std::vector<Real>{strength[0], strength[1]});
    }
    SECTION("UNSTRUCTURED_GRID of floats with CELLS, CELL_TYPES and FIELD arrays") {
        std::string f = header + "UNSTRUCTURED_GRID\nPOINTS 2 float\n";
        f += bytes({0x3f, 0xc0, 0, 0, 0xc0, 0, 0, 0, 0x3e, 0x80, 0, 0});  // 1.5 -2 0.25
        f += bigEndian(3.0f) + bigEndian(0.5f) + bigEndian(-0.125f);
        f += "\nCELLS 2 4\n";
        for (std::int32_t v : {1, 0, 1, 1}) f += bigEndian(v);
        f += "\nCELL_TYPES 2\n" + bigEndian(std::int32_t(1)) + bigEndian(std::int32_t(1));
        f += "\nCELL_DATA 2\nSCALARS radius float 1\nLOOKUP_TABLE default\n" + bigEndian(9.0f) +
             bigEndian(9.0f);
        f += "\nPOINT_DATA 2\nFIELD FieldData 3\nvelocity 3 2 float\n";
        for (int i = 0; i < 6; ++i) f += bigEndian(float(i));
        f += "\nr 1 2 int\n" + bigEndian(std::int32_t(2)) + bigEndian(std::int32_t(-1));
        f += "\nweight 1 2 double\n" + bigEndian(0.5) + bigEndian(-4.0) + "\n";
        const ParticleArrays p = parseParticles(f, ParticleFormat::Vtk, "b.vtk");
        REQUIRE(p.positions.size() == 2);
        REQUIRE(p.positions[0] == Vec3(1.5, -2, 0.25));
        REQUIRE(p.positions[1] == Vec3(3, 0.5, -0.125));
        REQUIRE(p.radius == std::vector<Real>{2, -1});  // the POINT_DATA r, not the cell radius
        REQUIRE(p.strength == std::vector<Real>{0.5, -4});
    }
}

TEST_CASE("ASCII VTK: version 5 cells, FIELD arrays, METADATA") {
    const std::string f =
        "# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET UNSTRUCTURED_GRID\n"
        "FIELD FieldData 1\nTIME 1 1 double\n0.25\n"
        "POINTS 3 float\n0.1 0.2 0.3\n1 2 3\n-4e-3 5 +6\n"
        "METADATA\nINFORMATION 0\n\n"
        "CELLS 4 3\nOFFSETS vtktypeint64\n0 1 2 3\nCONNECTIVITY vtktypeint64\n0 1 2\n"
        "CELL_TYPES 3\n1\n1\n1\n"
        "POINT_DATA 3\nSCALARS strength double 1\nLOOKUP_TABLE default\n0.5 1.5 2.5\n"
        "NORMALS n float\n0 0 1 0 0 1 0 0 1\n"
        "FIELD FieldData 2\nid 1 3 int\n7 8 9\nradius 1 3 float\n0.1 0.2 0.3\n";
    const ParticleArrays p = parseParticles(f, ParticleFormat::Vtk, "c.vtk");
    REQUIRE(p.positions.size() == 3);
    // float data: the nearest float of each number, as a binary file would hold
    REQUIRE(p.positions[0] == Vec3(double(0.1f), double(0.2f), double(0.3f)));
    REQUIRE(p.positions[1] == Vec3(1, 2, 3));
    REQUIRE(p.positions[2] == Vec3(double(-4e-3f), 5, 6));
    REQUIRE(p.strength == std::vector<Real>{0.5, 1.5, 2.5});
    REQUIRE(p.radius == std::vector<Real>{double(0.1f), double(0.2f), double(0.3f)});
}

TEST_CASE("PLY of both byte orders with a double x") {
    // Vertices (0.1, 2, -3) radius 0.5 and (-1e-3, 0, 7) radius 4; a red uchar and a face list
    auto header = [](const char* encoding) {
        return std::string("ply\nformat ") + encoding +
               " 1.0\ncomment hand written\nelement vertex 2\nproperty double x\n"
               "property float32 y\nproperty int16 z\nproperty uchar red\nproperty float r\n"
               "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    };
    auto swapped = [](std::string s) { return std::string(s.rbegin(), s.rend()); };
    for (bool big : {false, true}) {
        INFO("big-endian " << big);
        auto put = [&](auto v) { return big ? bigEndian(v) : swapped(bigEndian(v)); };
        std::string f = header(big ? "binary_big_endian" : "binary_little_endian");
        f += put(0.1) + put(2.0f) + put(std::int16_t(-3)) + char(200) + put(0.5f);
        f += put(-1e-3) + put(0.0f) + put(std::int16_t(7)) + char(1) + put(4.0f);
        f += char(3) + put(std::int32_t(0)) + put(std::int32_t(1)) + put(std::int32_t(1));
        const ParticleArrays p = parseParticles(f, ParticleFormat::Ply, "v.ply");
        REQUIRE(p.positions.size() == 2);
        REQUIRE(p.positions[0] == Vec3(0.1, 2, -3));
        REQUIRE(p.positions[1] == Vec3(-1e-3, 0, 7));
        REQUIRE(p.radius == std::vector<Real>{0.5, 4});
        REQUIRE(p.strength.empty());
        // The last face byte missing: the list runs past the end
        REQUIRE(errorOf(f.substr(0, f.size() - 1), ParticleFormat::Ply, "v.ply") ==
                "v.ply: byte " + std::to_string(f.size() - 13) +
                    ": element face: list count 3 runs past the end");
        // The last radius byte missing: the vertices do not fit
        REQUIRE(errorOf(f.substr(0, f.size() - 14), ParticleFormat::Ply, "v.ply") ==
                "v.ply: byte " + std::to_string(f.size() - 51) +
                    ": truncated: element vertex of 2 instances needs at least 19 bytes each, 37 "
                    "are left");
    }
    const std::string ascii = header("ascii") + "0.1 2 -3 200 0.5\n-1e-3 0 7 1 4\n3 0 1 1\n";
    const ParticleArrays p = parseParticles(ascii, ParticleFormat::Ply, "a.ply");
    REQUIRE(p.positions[0] == Vec3(0.1, double(2.0f), -3));
    REQUIRE(p.positions[1] == Vec3(-1e-3, 0, 7));
    REQUIRE(p.radius == std::vector<Real>{0.5, 4});
}

TEST_CASE("binary XYZ") {
    std::string f;
    for (float v : {1.5f, -2.0f, 0.25f, 3.0f, 0.5f, -0.125f}) {
        const std::string b = bigEndian(v);
        f += std::string(b.rbegin(), b.rend());
    }
    REQUIRE(f.substr(0, 4) == bytes({0, 0, 0xc0, 0x3f}));
    const ParticleArrays p = parseParticles(f, ParticleFormat::Xyz, "f.xyz");
    REQUIRE(p.positions.size() == 2);
    REQUIRE(p.positions[0] == Vec3(1.5, -2, 0.25));
    REQUIRE(p.positions[1] == Vec3(3, 0.5, -0.125));
    REQUIRE(p.radius.empty());
    REQUIRE(parseParticles("", ParticleFormat::Xyz, "e.xyz").positions.empty());
    REQUIRE(errorOf(f + "abcd", ParticleFormat::Xyz, "f.xyz") ==
            "f.xyz: byte 24: truncated: 28 bytes is not a whole number of 12-byte particles");
    // A text file (as molecule .xyz files are) is refused, whatever its size
    REQUIRE(errorOf("3\nwater\nO 0 0 0\nH 0.757 0.586 0\nH -0.757 0.586 0\n", ParticleFormat::Xyz,
                    "w.xyz") ==
            "w.xyz: byte 0: a text file, not binary XYZ (little-endian float32 x y z triples); "
            "give a text file of x,y,z rows as csv");
    REQUIRE(errorOf("1.5 2.5 3.5\n", ParticleFormat::Xyz, "t.xyz").find("t.xyz: byte 0: a text") ==
            0);
    std::string nan = f;
    nan.replace(16, 4, bytes({0, 0, 0xc0, 0x7f}));
    REQUIRE(errorOf(nan, ParticleFormat::Xyz, "f.xyz") ==
            "f.xyz: byte 16: particle 1: y is not finite");
}

TEST_CASE("CSV with a header, comments and blank lines") {
    const std::string f =
        "# particles\r\nx, y, z, weight, radius\r\n\r\n1,2,3,0.5,0.25\r\n  -1e2 ,+4, 5e-1 ,7,8\n"
        "# the end\n";
    const ParticleArrays p = parseParticles(f, ParticleFormat::Csv, "p.csv");
    REQUIRE(p.positions.size() == 2);
    REQUIRE(p.positions[0] == Vec3(1, 2, 3));
    REQUIRE(p.positions[1] == Vec3(-100, 4, 0.5));
    REQUIRE(p.strength == std::vector<Real>{0.5, 7});
    REQUIRE(p.radius == std::vector<Real>{0.25, 8});
    const ParticleArrays q = parseParticles("0,0,0,2\n1,1,1,3\n", ParticleFormat::Csv, "q.csv");
    REQUIRE(q.radius == std::vector<Real>{2, 3});
    REQUIRE(q.strength.empty());
    REQUIRE(parseParticles("x,y,z\n", ParticleFormat::Csv, "h.csv").positions.empty());
    REQUIRE(parseParticles("", ParticleFormat::Csv, "e.csv").positions.empty());
    // A UTF-8 byte order mark before the header
    REQUIRE(parseParticles("\xEF\xBB\xBFx,y,z,r\n1,2,3,4\n", ParticleFormat::Csv, "b.csv").radius ==
            std::vector<Real>{4});
    // The last row without a line end
    const ParticleArrays last = parseParticles("1,2,3\n4,5,6", ParticleFormat::Csv, "l.csv");
    REQUIRE(last.positions.size() == 2);
    REQUIRE(last.positions[1] == Vec3(4, 5, 6));
}

TEST_CASE("PDB atoms: elements from columns 77-78 or the atom name, first model only") {
    const std::string f =
        "HEADER    TEST\n"
        "MODEL        1\n"
        "ATOM      1  N   ALA A   1      11.104   6.134  -6.504  1.00  0.00           N\n"
        "ATOM      2  CA  ALA A   1      11.639   6.071  -5.147  1.00  0.00           C\n"
        "ATOM      3 HG12 VAL A   2      -1.000   2.500   3.000  1.00  0.00\n"
        "ATOM      4  OXT ALA A   2         1.5   -2.25   0.125  1.00  0.00\n"
        "HETATM    5 FE   HEM A 201       0.000   0.000   0.000  1.00  0.00          FE\r\n"
        "HETATM    6 ZN    ZN A 202      10.000  20.000  30.000  1.00  0.00\n"
        "HETATM    7  S   SO4 A 203       1.000   1.000   1.000  1.00  0.00           S2-\n"
        "TER\n"
        "ENDMDL\n"
        "MODEL        2\n"
        "ATOM      1  N   ALA A   1      99.999  99.999  99.999  1.00  0.00           N\n"
        "ENDMDL\n";
    const ParticleArrays p = parseParticles(f, ParticleFormat::Pdb, "m.pdb");
    REQUIRE(p.positions.size() == 7);
    REQUIRE(p.positions[0] == Vec3(11.104, 6.134, -6.504));
    REQUIRE(p.positions[1] == Vec3(11.639, 6.071, -5.147));
    REQUIRE(p.positions[2] == Vec3(-1, 2.5, 3));
    REQUIRE(p.positions[3] == Vec3(1.5, -2.25, 0.125));
    REQUIRE(p.positions[5] == Vec3(10, 20, 30));
    // Bondi: N 1.55, C 1.70, H 1.20, O 1.52, Zn 1.39, S 1.80; Fe the CSD's 2.00
    REQUIRE(p.radius == std::vector<Real>{1.55, 1.70, 1.20, 1.52, 2.00, 1.39, 1.80});
    REQUIRE(p.strength.empty());
    REQUIRE(
        parseParticles("REMARK nothing\nEND\n", ParticleFormat::Pdb, "e.pdb").positions.empty());
}

TEST_CASE("mmCIF atom_site loop with quoted tokens, first model only") {
    const std::string f =
        "data_TEST\n#\n_entry.id TEST\nloop_\n_audit_author.name\n'O''Brien, A.' \"Smith, B.\"\n"
        "#\nloop_\n_atom_site.group_PDB\n_atom_site.id\n_atom_site.type_symbol\n"
        "_atom_site.label_atom_id\n_atom_site.Cartn_x\n_atom_site.Cartn_y\n_atom_site.Cartn_z\n"
        "_atom_site.pdbx_PDB_model_num\n"
        "ATOM 1 N N 11.104 6.134 -6.504 1\n"
        "ATOM 2 C \"C4'\" 1.5 -2.25 0.125 1 # a comment\n"
        "HETATM 3 MG 'MG A' 0 0 0 1\n"
        "HETATM 4 Ca\n;a text\nfield\n;\n 1 2 3 1\n"
        "ATOM 5 N N 9 9 9 2\n"
        "#\nloop_\n_atom_type.symbol\nC\nN\n";
    const ParticleArrays p = parseParticles(f, ParticleFormat::Cif, "m.cif");
    REQUIRE(p.positions.size() == 4);
    REQUIRE(p.positions[0] == Vec3(11.104, 6.134, -6.504));
    REQUIRE(p.positions[1] == Vec3(1.5, -2.25, 0.125));
    REQUIRE(p.positions[2] == Vec3(0, 0, 0));
    REQUIRE(p.positions[3] == Vec3(1, 2, 3));
    // Bondi N 1.55, C 1.70, Mg 1.73; Mantina Ca 2.31
    REQUIRE(p.radius == std::vector<Real>{1.55, 1.70, 1.73, 2.31});
}

TEST_CASE("malformed particle files: one line naming the file and the line or byte") {
    struct Case {
        ParticleFormat format;
        std::string bytes;
        std::string message;
    };
    const std::string vtk = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\n";
    const std::string vtkBinary = "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET POLYDATA\n";
    const std::string ply =
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
        "property float y\nproperty float z\n";
    const std::string plyBinary =
        "ply\nformat binary_little_endian 1.0\nelement vertex 1\n"
        "property float x\nproperty float y\nproperty float z\n";
    const std::string pdbAtom =
        "ATOM      1  N   ALA A   1      11.104   6.134  -6.504  1.00  0.00";
    const std::string cif =
        "data_x\nloop_\n_atom_site.type_symbol\n_atom_site.Cartn_x\n"
        "_atom_site.Cartn_y\n_atom_site.Cartn_z\n";
    const std::vector<Case> cases = {
        // VTK
        {ParticleFormat::Vtk, "# vtk DataFile\n",
         "f: line 1: not a legacy VTK file (no '# vtk DataFile Version' line)"},
        {ParticleFormat::Vtk, vtk + "POINTS 2 float\n0 0 0\n1 1\n",
         "f: line 8: expected a value, found the end of the file"},
        {ParticleFormat::Vtk, vtk + "POINTS 1 float\n0 nan 0\n",
         "f: line 6: a value 'nan' is not a finite number"},
        {ParticleFormat::Vtk, vtk + "POINTS 1000000000000 float\n0 0 0\n",
         "f: line 5: a point count 1000000000000 is more than the file holds"},
        {ParticleFormat::Vtk, vtk + "POINTS 1 int\n0 0 0\n",
         "f: line 5: POINTS of type 'int' (float or double)"},
        {ParticleFormat::Vtk, vtk + "POINTS 1 half\n0 0 0\n",
         "f: line 5: unknown data type 'half'"},
        {ParticleFormat::Vtk, vtk + "POINTS 1 float\n0 0 0\nPOINT_DATA 2\n",
         "f: line 7: POINT_DATA 2 for 1 points"},
        {ParticleFormat::Vtk,
         vtk + "POINTS 1 float\n0 0 0\nPOINT_DATA 1\nFIELD f 1\nradius 1 2 float\n1 2\n",
         "f: line 9: FIELD array 'radius': 2 tuples for 1 points"},
        {ParticleFormat::Vtk,
         vtk + "POINTS 1 float\n0 0 0\nPOINT_DATA 1\nSCALARS radius float 2\n"
               "LOOKUP_TABLE default\n1 2\n",
         "f: line 10: SCALARS 'radius': 2 components (a radius or strength array has 1)"},
        {ParticleFormat::Vtk, "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n",
         "f: line 4: DATASET 'STRUCTURED_POINTS' is not supported (POLYDATA or UNSTRUCTURED_GRID)"},
        {ParticleFormat::Vtk, vtk, "f: line 5: no POINTS section"},
        {ParticleFormat::Vtk, vtkBinary + "POINTS 2 float\n" + std::string(20, '\0'),
         "f: byte " + std::to_string(vtkBinary.size() + 15) +
             ": truncated: POINTS: 6 values of 4 bytes, 20 bytes are left"},
        {ParticleFormat::Vtk,
         vtkBinary + "POINTS 1 double\n" + bigEndian(1.0) + bigEndian(std::nan("")) +
             bigEndian(0.0),
         "f: byte " + std::to_string(vtkBinary.size() + 24) + ": a coordinate is not finite"},
        {ParticleFormat::Vtk,
         vtkBinary + "POINTS 1 float\n" + std::string(12, '\0') + "\nVERTICES 1 3\n" +
             std::string(8, '\0'),
         "f: byte " + std::to_string(vtkBinary.size() + 15 + 13 + 13) +
             ": truncated: VERTICES: 3 values of 4 bytes, 8 bytes are left"},
        {ParticleFormat::Vtk,
         vtkBinary + "POINTS 1 float\n" + std::string(12, '\0') + "\nVERTICES 1 2000\n" +
             std::string(8, '\0'),
         "f: line 7: a size 2000 is more than the file holds"},
        {ParticleFormat::Vtk, vtk + "POINTS 3 double\n0 0 0\n",
         "f: line 6: POINTS: 9 values do not fit in the rest of the file"},
        // PLY
        {ParticleFormat::Ply, ply + "property half r\nend_header\n",
         "f: line 7: PLY header: unknown property type 'half'"},
        {ParticleFormat::Ply, ply + "end_header\n0 0 0\n10 10\n",
         "f: line 10: expected z, found the end of the file"},
        {ParticleFormat::Ply, ply + "end_header\n0 0 0\n1 inf 1\n",
         "f: line 9: y 'inf' is not a finite number"},
        {ParticleFormat::Ply,
         "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n0 0 0\n",
         "f: line 8: element vertex: 1000000000000 instances do not fit in the rest of the file"},
        {ParticleFormat::Ply,
         "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n",
         "f: line 6: element vertex has no properties x, y and z"},
        {ParticleFormat::Ply, plyBinary + "end_header\n" + std::string(11, '\0'),
         "f: byte " + std::to_string(plyBinary.size() + 11) +
             ": truncated: element vertex of 1 instances needs at least 12 bytes each, 11 are "
             "left"},
        {ParticleFormat::Ply,
         plyBinary + "end_header\n" + std::string(4, '\0') + bytes({0, 0, 0xc0, 0x7f}) +
             std::string(4, '\0'),
         "f: byte " + std::to_string(plyBinary.size() + 15) + ": vertex 0: y is not finite"},
        // XYZ
        {ParticleFormat::Xyz, std::string(13, '\0'),
         "f: byte 12: truncated: 13 bytes is not a whole number of 12-byte particles"},
        // CSV
        {ParticleFormat::Csv, "x,y,z\n1,2,3\n4,5\n",
         "f: line 3: 2 fields, the first data row (line 2) has 3"},
        {ParticleFormat::Csv, "1,2,3\n4,5,nan\n", "f: line 2: field 3 'nan' is not finite"},
        {ParticleFormat::Csv, "1,2,3\n4,5,six\n", "f: line 2: field 3 'six' is not a number"},
        {ParticleFormat::Csv, "1,2\n", "f: line 1: 2 fields (a row is x,y,z[,radius[,strength]])"},
        {ParticleFormat::Csv, "1,2,3,4,5,6\n",
         "f: line 1: more than 5 fields (a row is x,y,z[,radius[,strength]])"},
        {ParticleFormat::Csv, "x,y,z,velocity\n1,2,3,4\n",
         "f: line 1: header column 4 is 'velocity', expected radius (r) or strength (weight)"},
        {ParticleFormat::Csv, "x,y,z,r\n1,2,3\n",
         "f: line 2: 3 fields, the header (line 1) names 4"},
        // PDB
        {ParticleFormat::Pdb, "REMARK\n" + pdbAtom.substr(0, 50) + "\n",
         "f: line 2: ATOM record of 50 characters: the coordinates take columns 31-54"},
        {ParticleFormat::Pdb, pdbAtom.substr(0, 38) + "     nan" + pdbAtom.substr(46) + "\n",
         "f: line 1: y (columns 39-46) '     nan' is not a finite number"},
        {ParticleFormat::Pdb, "\n" + pdbAtom + "          XX\n",
         "f: line 2: element 'Xx' is not in the van der Waals radius table"},
        // mmCIF
        {ParticleFormat::Cif, cif + "C 1 2 3\nQq 1 2 3\n",
         "f: line 8: element 'Qq' is not in the van der Waals radius table"},
        {ParticleFormat::Cif, cif + "C 1 2 ?\n",
         "f: line 7: _atom_site.Cartn_z '?' is not a finite number"},
        {ParticleFormat::Cif, cif + "C 1 2 3\nN 1\n",
         "f: line 8: the _atom_site loop ends inside a row (2 of 4 values)"},
        {ParticleFormat::Cif, cif + "C 'unclosed 2 3\n",
         "f: line 7: a string (') that is never closed"},
        {ParticleFormat::Cif, "data_x\nloop_\n_atom_site.type_symbol\n_atom_site.Cartn_x\nC 1\n",
         "f: line 5: the _atom_site loop has no _atom_site.Cartn_y"},
        {ParticleFormat::Cif, "data_x\n_cell.length_a 1\n", "f: line 3: no _atom_site loop"},
    };
    for (const Case& c : cases) {
        INFO(particleFormatName(c.format) << ": " << c.bytes);
        CHECK(errorOf(c.bytes, c.format, "f") == c.message);
    }
}

// Run by hand: test_io "[.bench]" (BLOBTREE_PARTICLE_BENCH_N particles, 10^7 by default).
// Prints each reader's speed (the fastest of 3 reads) over a file of random particles;
// asserts only how many particles it read.
TEST_CASE("particle file read speed", "[.bench]") {
    const char* env = std::getenv("BLOBTREE_PARTICLE_BENCH_N");
    const std::size_t n = env ? std::size_t(std::strtoull(env, nullptr, 10)) : 10000000;
    testing::Rng rng(7);
    ParticleArrays p;
    p.positions.reserve(n);
    for (std::size_t i = 0; i < n; ++i)
        p.positions.push_back(testing::drawVec([&](int) { return testing::uniform(rng, -1, 1); }));
    struct Variant {
        const char* label;
        ParticleFormat format;
        ParticleEncoding encoding;
    };
    const Variant variants[] = {
        {"binary XYZ (float32)", ParticleFormat::Xyz, {}},
        {"binary PLY (float, little-endian)", ParticleFormat::Ply, {true, false, false}},
        {"binary PLY (double, big-endian)", ParticleFormat::Ply, {true, true, true}},
        {"binary VTK (float, big-endian)", ParticleFormat::Vtk, {true, true, false}},
        {"ASCII CSV (shortest float text)", ParticleFormat::Csv, {false, false, false}},
        {"ASCII PLY (shortest float text)", ParticleFormat::Ply, {false, false, false}},
    };
    for (const Variant& v : variants) {
        const std::string file = formatParticles(p, v.format, v.encoding);
        // The fastest of 3 reads (the build machine is shared)
        double seconds = kInfinity, cpu = 0;
        std::size_t count = 0;
        for (int run = 0; run < 3; ++run) {
            const std::clock_t cpuStart = std::clock();
            const auto start = std::chrono::steady_clock::now();
            const ParticleArrays back = parseParticles(file, v.format, "bench");
            const double wall =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            count = back.positions.size();
            if (wall < seconds) {
                seconds = wall;
                cpu = double(std::clock() - cpuStart) / CLOCKS_PER_SEC;
            }
        }
        REQUIRE(count == n);
        std::printf(
            "%-34s %zu particles, %6.1f MB: %6.3f s (CPU %6.3f s), %7.1f MB/s, %6.2f M "
            "particles/s\n",
            v.label, n, double(file.size()) * 1e-6, seconds, cpu,
            double(file.size()) * 1e-6 / seconds, double(n) * 1e-6 / seconds);
    }
}
