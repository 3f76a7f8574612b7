#pragma once
/// @file cli_common.h
/// Shared pieces of the `blobtree` subcommands: exit codes, input reading, output files that
/// are never left half written, number formatting, the adapters this build has.

#include <blobtree/fields/error.h>
#include <blobtree/io/file.h>
#include <blobtree/raymarch/blob_intersector.h>
#include <blobtree/scene/scene.h>
#include <blobtree/tree/program.h>

#include <CLI/CLI.hpp>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace blobtree::cli {

/// Exit statuses of the command line (those of ErrorKind for an Error).
constexpr int kExitOk = 0;
constexpr int kExitInternal = static_cast<int>(ErrorKind::Internal);
constexpr int kExitBadInput = static_cast<int>(ErrorKind::BadInput);

/// Bad input or usage (exit status 2). The message is one line and names the file.
class InputError : public Error {
  public:
    explicit InputError(const std::string& what) : Error(ErrorKind::BadInput, what) {}
};

/// Whether this build has the OpenVDB and OpenMesh adapters (CMake options
/// BLOBTREE_WITH_OPENVDB and BLOBTREE_WITH_OPENMESH).
#ifndef BLOBTREE_HAVE_OPENVDB
#define BLOBTREE_HAVE_OPENVDB 0
#endif
#ifndef BLOBTREE_HAVE_OPENMESH
#define BLOBTREE_HAVE_OPENMESH 0
#endif

/// Throws the InputError for a command or option that needs an adapter this build lacks:
/// "WHAT needs PACKAGE, and this blobtree was built without it (OPTION=OFF)".
[[noreturn]] void throwMissingAdapter(const std::string& what, const char* package,
                                      const char* option);

/// A subcommand: its CLI11 app and what runs when it was chosen (returns the exit status).
struct Subcommand {
    CLI::App* app = nullptr;
    std::function<int()> run;
};

/// Registration of the subcommands (one file each: cmd_<name>.cpp).
void addInfoCommand(CLI::App& parent, std::vector<Subcommand>& commands);
void addEvalCommand(CLI::App& parent, std::vector<Subcommand>& commands);
void addTraceCommand(CLI::App& parent, std::vector<Subcommand>& commands);
void addRenderCommand(CLI::App& parent, std::vector<Subcommand>& commands);
void addMeshCommand(CLI::App& parent, std::vector<Subcommand>& commands);
void addSampleCommand(CLI::App& parent, std::vector<Subcommand>& commands);
void addVerifyCommand(CLI::App& parent, std::vector<Subcommand>& commands);

/// The name of an input in messages: "<stdin>" for "-".
std::string displayName(const std::string& path);

/// This process's peak resident memory so far, in MiB (getrusage's ru_maxrss).
double peakMemoryMiB();

/// The smallest "particle_radius" of the scene's particle sets (0 if none gives one): the unit
/// of `mesh --cube-size`.
Real sceneParticleRadius(const Tree& root);

/// All of @p path ("-": standard input), at most kMaxInputBytes. Throws IoError
/// "NAME: REASON" if it cannot be read.
constexpr std::uint64_t kMaxInputBytes = std::uint64_t(1) << 31;
std::string readInput(const std::string& path);

/// Numbers from CSV @p text, @p columns per row, row after row. Blank lines are skipped;
/// spaces and tabs around a field are ignored; the first non-blank line is a header, and
/// skipped, if none of its fields is a number. Any other line that is not @p columns finite
/// decimal numbers is refused with an InputError "NAME:LINE: ..." (@p name is the input's
/// name, @p columnNames how the columns are called, e.g. "x,y,z").
std::vector<double> parseCsvRows(const std::string& text, const std::string& name,
                                 std::size_t columns, const std::string& columnNames);

/// Loads the scene at @p path ("-": standard input); SceneError passes through.
Scene loadSceneArgument(const std::string& path);

/// Compiles the scene's tree; a refusal (too large) becomes an InputError naming @p path.
Program compileScene(const Scene& scene, const std::string& path);

/// An output file: an AtomicFile (written under a unique temporary name beside @p path,
/// renamed onto it by commit(), removed if never committed), or standard output for the path
/// "-" (or an empty one). Errors are IoError "cannot write PATH: REASON".
class OutputFile {
  public:
    explicit OutputFile(const std::string& path);

    void write(const char* data, std::size_t size);
    void write(const std::string& s) { write(s.data(), s.size()); }
    /// Flushes and moves the file into place.
    void commit();

  private:
    std::optional<AtomicFile> m_file;  ///< empty: standard output
};

/// Appends @p v with 17 significant digits ("%.17g"), which reads back to the same double.
void appendReal17(std::string& out, double v);

/// Appends the three components of @p v as CSV columns, each preceded by a comma.
void appendReal17Columns(std::string& out, const Vec3& v);

/// Adds the required positional SCENE argument (a JSON file, "-" for standard input).
void addSceneArgument(CLI::App& sub, std::string& scene);

/// Adds `--method auto|exact|generic` (the ray intersection path) to @p sub.
void addMethodOption(CLI::App& sub, std::string& method);
/// The IntersectMethod of a `--method` value checked by addMethodOption.
IntersectMethod intersectMethodFromName(const std::string& method);

}  // namespace blobtree::cli
