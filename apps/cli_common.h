#pragma once
/// @file cli_common.h
/// Shared pieces of the `blobtree` subcommands: error kinds and exit codes, input reading,
/// output files that are never left half written, number formatting.

#include <blobtree/scene/scene.h>
#include <blobtree/tree/program.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace blobtree::cli {

/// Exit statuses of the command line.
constexpr int kExitOk = 0;
constexpr int kExitInternal = 1;
constexpr int kExitBadInput = 2;

/// Bad input or usage (exit status 2). The message is one line and names the file.
class InputError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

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

/// All of @p path ("-": standard input). Throws InputError if it cannot be read.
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

/// An output file written to a temporary file in the same directory and renamed onto its
/// path by commit(); destroyed without commit, it removes the temporary file. The path "-"
/// (or an empty one) is standard output.
class OutputFile {
  public:
    /// Throws InputError if the file cannot be created.
    explicit OutputFile(const std::string& path);
    ~OutputFile();
    OutputFile(const OutputFile&) = delete;
    OutputFile& operator=(const OutputFile&) = delete;

    std::FILE* stream() { return m_stream; }
    void write(const char* data, std::size_t size);
    void write(const std::string& s) { write(s.data(), s.size()); }
    /// Flushes and moves the file into place. Throws InputError on a write error.
    void commit();

  private:
    std::string m_path;
    std::string m_tmp;
    std::FILE* m_stream = nullptr;
    bool m_isStdout = false;
    bool m_committed = false;
};

/// Appends @p v with 17 significant digits ("%.17g"), which reads back to the same double.
void appendReal17(std::string& out, double v);

/// Appends the three components of @p v as CSV columns, each preceded by a comma.
void appendReal17Columns(std::string& out, const Vec3& v);

/// Adds the required positional SCENE argument (a JSON file, "-" for standard input).
void addSceneArgument(CLI::App& sub, std::string& scene);

}  // namespace blobtree::cli
