#pragma once
/// @file particle_files.h
/// Particle files (legacy VTK, PLY, binary XYZ, CSV, PDB, mmCIF) read into a structure of
/// arrays, and written (VTK, PLY, XYZ, CSV). docs/PARTICLES.md ("Particle files") lists what
/// each reader accepts, the van der Waals radius table of the PDB and mmCIF readers and the
/// errors.
///
/// Every reader works on the whole file in memory: every count is checked against the bytes
/// left before anything is allocated for it, every binary read against the end, every number
/// is parsed by std::from_chars and refused unless finite. A refusal is one IoError whose
/// message is "NAME: line L: REASON" (text) or "NAME: byte B: REASON" (binary data; B counts
/// from 0), NAME being the file's path.

#include <blobtree/fields/math.h>
#include <blobtree/io/io_error.h>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace blobtree {

/// Particles as stored in a file: structure of arrays.
struct ParticleArrays {
    std::vector<Vec3> positions;  ///< the centres
    std::vector<Real> radius;     ///< empty, or one per particle
    std::vector<Real> strength;   ///< empty, or one per particle
};

enum class ParticleFormat : std::uint8_t { Vtk, Ply, Xyz, Csv, Pdb, Cif };

/// "vtk" "ply" "xyz" "csv" "pdb" "cif".
const char* particleFormatName(ParticleFormat f);
/// The format named @p name (the names of particleFormatName, and "mmcif" for Cif); false for
/// any other name.
bool particleFormatFromName(std::string_view name, ParticleFormat& f);
/// From the file name's extension (.vtk .ply .xyz .csv .pdb .ent .cif .mmcif, any case);
/// throws IoError "PATH: unknown particle file extension '...' (give \"format\")".
ParticleFormat particleFormatFromPath(const std::string& path);

/// Parses a whole file's bytes; @p name (the path) starts every message:
/// IoError "NAME: line L: REASON" for text, "NAME: byte B: REASON" for binary data.
ParticleArrays parseParticles(std::string_view bytes, ParticleFormat format,
                              const std::string& name);
/// readFile(path, maxBytes) + parseParticles.
ParticleArrays readParticles(const std::string& path, ParticleFormat format,
                             std::uint64_t maxBytes = std::uint64_t(1) << 40);

/// Encodings for the writers.
struct ParticleEncoding {
    bool binary = true;      ///< binary VTK and PLY (CSV is text, XYZ binary)
    bool bigEndian = false;  ///< binary PLY only
    bool doubles = false;    ///< double values (VTK, PLY, CSV text of doubles), else float
};

/// The file's bytes in @p format (Vtk, Ply, Xyz, Csv; Xyz is always little-endian float32;
/// Vtk binary is always big-endian, as the VTK legacy format defines). Values are written as
/// float (rounded once from the double) or, with doubles, as double; text holds the shortest
/// decimal that reads back as the same float or double. Throws InvalidArgument for Pdb and
/// Cif, for radius or strength arrays of a size other than the positions', for a value that is
/// not finite (or, written as float, overflows it), and for radius or strength in Xyz (which
/// holds positions only).
std::string formatParticles(const ParticleArrays& p, ParticleFormat format,
                            const ParticleEncoding& e = {});
/// formatParticles written through AtomicFile: the file appears complete or not at all.
void writeParticles(const std::string& path, const ParticleArrays& p, ParticleFormat format,
                    const ParticleEncoding& e = {});

}  // namespace blobtree
