#pragma once
/// @file progress.h
/// A progress bar on standard error for the long subcommands.

#include <cstdio>
#include <string>

namespace blobtree::cli {

/// Prints "\rSTAGE [#####     ]  42%" when the percentage changes; a newline at 100%.
class ProgressBar {
public:
    explicit ProgressBar(bool enabled) : m_enabled(enabled) {}
    bool operator()(const char* stage, double fraction) {
        if (!m_enabled) return true;
        int pct = int(fraction * 100);
        if (pct == m_last && stage == m_stage) return true;
        m_last = pct;
        m_stage = stage;
        int bars = pct / 4;
        std::fprintf(stderr, "\r%-9s [%.*s%*s] %3d%%", stage, bars, "#########################",
                     25 - bars, "", pct);
        if (pct >= 100) std::fprintf(stderr, "\n");
        std::fflush(stderr);
        return true;
    }

private:
    bool m_enabled;
    int m_last = -1;
    std::string m_stage;
};

}  // namespace blobtree::cli
