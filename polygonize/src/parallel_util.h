#pragma once
// Threads (the threading layer), progress reporting and timing shared by the samplers, the
// polygonizer and the checker (not installed).

#include <blobtree/detail/parallel.h>
#include <blobtree/polygonize/errors.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <mutex>

namespace blobtree::detail {

/// Counts finished work items of one stage and calls the callback whenever another percent is
/// done (serialised). Once the callback returns false, cancelled() is true.
class StageProgress {
public:
    StageProgress(const ProgressCallback& cb, const char* stage, std::size_t total)
        : m_cb(cb), m_stage(stage), m_total(total) {}

    void add(std::size_t n) {
        if (!m_cb || m_total == 0) return;
        std::size_t done = m_done.fetch_add(n) + n;
        int percent = int(100.0 * double(done) / double(m_total));
        int last = m_reported.load();
        if (percent <= last) return;
        std::lock_guard<std::mutex> lock(m_mutex);
        if (percent <= m_reported.load()) return;
        m_reported.store(percent);
        if (percent >= 100) return;  // finish() reports the end
        if (!m_cb(m_stage, double(done) / double(m_total))) m_cancelled.store(true);
    }
    /// Reports the end of the stage (unless cancelled); throws CancelledError once cancelled.
    void finish() {
        if (m_cb && !m_cancelled.load() && !m_cb(m_stage, 1.0)) m_cancelled.store(true);
        if (cancelled()) throw CancelledError();
    }
    bool cancelled() const { return m_cancelled.load(); }

private:
    const ProgressCallback& m_cb;
    const char* m_stage;
    std::size_t m_total;
    std::atomic<std::size_t> m_done{0};
    std::atomic<int> m_reported{-1};
    std::atomic<bool> m_cancelled{false};
    std::mutex m_mutex;
};

class Stopwatch {
public:
    Stopwatch() : m_start(std::chrono::steady_clock::now()) {}
    double seconds() const {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - m_start).count();
    }
    double lap() {
        auto now = std::chrono::steady_clock::now();
        double s = std::chrono::duration<double>(now - m_start).count();
        m_start = now;
        return s;
    }

private:
    std::chrono::steady_clock::time_point m_start;
};

}  // namespace blobtree::detail
