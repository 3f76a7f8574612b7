#pragma once
/// @file progress.h
/// Progress of the long subcommands (render, mesh, sample, verify) on standard error.

#include <blobtree/polygonize/errors.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <string>

namespace blobtree::cli {

/// Reports the stages of a long operation on standard error:
/// - on a terminal, a bar per stage, "\rSTAGE     [######                   ]  24%", redrawn
///   when the percentage changes and ended by a newline at 100%;
/// - otherwise (a log file, a pipe), one line per stage when it completes,
///   "STAGE: done in 1.234 s";
/// - quiet, nothing.
/// The callbacks of one operation are serialised (ProgressCallback's contract), so no lock is
/// needed here.
class ProgressReporter {
  public:
    /// Shows progress unless @p quiet; as a bar when standard error is a terminal.
    explicit ProgressReporter(bool quiet);
    ProgressReporter(bool quiet, bool terminal, std::FILE* out);

    /// Reports @p fraction (0..1) of @p stage done. Always true: the command line never cancels.
    bool report(const char* stage, double fraction);

    /// report() as the polygonize modules' callback.
    ProgressCallback callback() {
        return [this](const char* stage, double fraction) { return report(stage, fraction); };
    }
    /// report() for one stage, as the renderer's callback (fraction only).
    std::function<void(double)> stageCallback(const char* stage) {
        return [this, stage](double fraction) { report(stage, fraction); };
    }

  private:
    bool m_enabled;
    bool m_terminal;
    std::FILE* m_out;
    std::string m_stage;
    int m_percent = -1;
    bool m_finished = false;  ///< the stage reached 100%: later reports of it are ignored
    std::chrono::steady_clock::time_point m_start;
};

}  // namespace blobtree::cli
