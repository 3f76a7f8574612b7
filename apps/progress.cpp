#include "progress.h"

#include <unistd.h>

namespace blobtree::cli {

ProgressReporter::ProgressReporter(bool quiet)
    : ProgressReporter(quiet, ::isatty(STDERR_FILENO) == 1, stderr) {}

ProgressReporter::ProgressReporter(bool quiet, bool terminal, std::FILE* out)
    : m_enabled(!quiet), m_terminal(terminal), m_out(out) {}

bool ProgressReporter::report(const char* stage, double fraction) {
    if (!m_enabled) return true;
    int percent = fraction >= 1 ? 100 : fraction > 0 ? static_cast<int>(fraction * 100) : 0;
    bool newStage = stage != m_stage;
    if (newStage) {
        m_stage = stage;
        m_percent = -1;
        m_finished = false;
        m_start = std::chrono::steady_clock::now();
    }
    if (percent == m_percent || m_finished) return true;
    bool finished = percent == 100;
    m_percent = percent;
    m_finished = finished;
    if (m_terminal) {
        int bars = percent / 4;
        std::fprintf(m_out, "\r%-9s [%.*s%*s] %3d%%", stage, bars, "#########################",
                     25 - bars, "", percent);
        if (finished) std::fprintf(m_out, "\n");
        std::fflush(m_out);
    } else if (finished) {
        double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - m_start).count();
        std::fprintf(m_out, "%s: done in %.3f s\n", stage, seconds);
        std::fflush(m_out);
    }
    return true;
}

}  // namespace blobtree::cli
