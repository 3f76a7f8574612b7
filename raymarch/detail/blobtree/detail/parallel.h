#pragma once
// The threading layer of the threaded stages (the renderer, block selection, sampling, marching
// cubes, mesh checks): a parallel loop over an index range, per-thread scratch, a thread count
// for a region of code and the default concurrency. Internal, not installed: the target
// blobtree_parallel (raymarch/CMakeLists.txt) puts it on the include path of the libraries and
// tests that link it and selects the backend for all of them alike.
//
// Backends (CMake option BLOBTREE_THREADS):
//  - tbb (default): oneTBB, each call forwarding to tbb::parallel_for, tbb::task_arena and
//    tbb::enumerable_thread_specific.
//  - std (BLOBTREE_THREADS_STD): std::thread only, for sanitizer builds. ThreadSanitizer sees
//    every synchronisation in it (thread start and join, atomics, mutexes); it does not see the
//    one inside an uninstrumented libtbb and would report false races there. Each loop starts
//    its workers and joins them before it returns; the workers take chunks of the range from
//    an atomic counter (dynamic load balancing). A loop started inside a loop body runs on the
//    calling thread.
//
// Both backends: the body is called once per index; the first exception a body throws is
// rethrown by parallelFor once every worker has stopped (the remaining indices are skipped).

#if defined(BLOBTREE_THREADS_STD) && BLOBTREE_THREADS_STD
#include <algorithm>
#include <atomic>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>
#if defined(__linux__)
#include <sched.h>
#endif
#else
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <optional>
#endif

#include <cstddef>
#include <type_traits>

namespace blobtree::detail {

#if defined(BLOBTREE_THREADS_STD) && BLOBTREE_THREADS_STD

/// The number of threads a loop uses by default: the processors this process may run on.
inline int defaultConcurrency() {
#if defined(__linux__)
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof(set), &set) == 0) {
        int n = CPU_COUNT(&set);
        if (n > 0) return n;
    }
#endif
    unsigned n = std::thread::hardware_concurrency();
    return n > 0 ? int(n) : 1;
}

namespace parallel_std {
/// The thread count of the innermost runWithThreads on this thread (0: the default).
inline thread_local int t_threads = 0;
/// True while this thread runs a body of a parallelFor.
inline thread_local bool t_inLoop = false;

struct LoopScope {
    explicit LoopScope(int threads) : m_threads(t_threads), m_inLoop(t_inLoop) {
        t_threads = threads;
        t_inLoop = true;
    }
    ~LoopScope() {
        t_threads = m_threads;
        t_inLoop = m_inLoop;
    }
    LoopScope(const LoopScope&) = delete;
    LoopScope& operator=(const LoopScope&) = delete;

  private:
    int m_threads;
    bool m_inLoop;
};
}  // namespace parallel_std

/// Runs @p f with loops on @p threads threads (0 or less: defaultConcurrency()).
template <typename F>
void runWithThreads(int threads, F&& f) {
    if (threads <= 0) {
        f();
        return;
    }
    struct Scope {
        int saved = parallel_std::t_threads;
        ~Scope() { parallel_std::t_threads = saved; }
    } scope;
    parallel_std::t_threads = threads;
    f();
}

/// Calls @p body(i) for every i in [begin, end), in chunks of @p grain indices, on up to the
/// current thread count of threads (the calling thread is one of them).
template <typename Index, typename Body>
void parallelFor(Index begin, Index end, const Body& body, Index grain = 1) {
    static_assert(std::is_integral<Index>::value, "parallelFor: integral index");
    if (!(begin < end)) return;
    const std::size_t n = std::size_t(end - begin);
    const std::size_t g = grain > 0 ? std::size_t(grain) : 1;
    const std::size_t chunks = (n + g - 1) / g;
    const int threads =
        parallel_std::t_threads > 0 ? parallel_std::t_threads : defaultConcurrency();
    const std::size_t workers = std::min<std::size_t>(std::size_t(threads), chunks);
    if (workers <= 1 || parallel_std::t_inLoop) {
        for (Index i = begin; i < end; ++i) body(i);
        return;
    }

    std::atomic<std::size_t> next{0};
    std::atomic<bool> failed{false};
    std::mutex errorMutex;
    std::exception_ptr error;
    const int inherited = parallel_std::t_threads;
    auto work = [&] {
        parallel_std::LoopScope scope(inherited);
        while (!failed.load(std::memory_order_relaxed)) {
            const std::size_t c = next.fetch_add(1, std::memory_order_relaxed);
            if (c >= chunks) break;
            const Index lo = Index(begin + Index(c * g));
            const Index hi = Index(begin + Index(std::min(n, (c + 1) * g)));
            try {
                for (Index i = lo; i < hi; ++i) body(i);
            } catch (...) {
                std::lock_guard<std::mutex> lock(errorMutex);
                if (!error) error = std::current_exception();
                failed.store(true, std::memory_order_relaxed);
            }
        }
    };
    std::vector<std::thread> pool;
    pool.reserve(workers - 1);
    try {
        for (std::size_t k = 1; k < workers; ++k) pool.emplace_back(work);
    } catch (...) {
        // No more threads: the ones started and this one share the range
    }
    work();
    for (std::thread& t : pool) t.join();
    if (error) std::rethrow_exception(error);
}

/// One T for each thread that calls local(), made on its first call (by @p make, or T()), and
/// iteration over them all once the loops that use them have returned.
template <typename T>
class ThreadLocal {
    using Values = std::vector<std::unique_ptr<T>>;

    template <typename It, typename V>
    class Iterator {
      public:
        explicit Iterator(It it) : m_it(it) {}
        V& operator*() const { return **m_it; }
        V* operator->() const { return m_it->get(); }
        Iterator& operator++() {
            ++m_it;
            return *this;
        }
        bool operator==(const Iterator& o) const { return m_it == o.m_it; }
        bool operator!=(const Iterator& o) const { return m_it != o.m_it; }

      private:
        It m_it;
    };

  public:
    using iterator = Iterator<typename Values::iterator, T>;
    using const_iterator = Iterator<typename Values::const_iterator, const T>;

    ThreadLocal() : m_make([] { return std::unique_ptr<T>(new T()); }) {}
    template <typename F, typename = std::enable_if_t<std::is_invocable_r_v<T, F&>>>
    explicit ThreadLocal(F make)
        : m_make([make = std::move(make)]() mutable { return std::unique_ptr<T>(new T(make())); }) {
    }
    ThreadLocal(const ThreadLocal&) = delete;
    ThreadLocal& operator=(const ThreadLocal&) = delete;

    /// This thread's T.
    T& local() {
        const std::thread::id self = std::this_thread::get_id();
        std::lock_guard<std::mutex> lock(m_mutex);
        for (std::size_t k = 0; k < m_owners.size(); ++k)
            if (m_owners[k] == self) return *m_values[k];
        m_values.push_back(m_make());
        m_owners.push_back(self);
        return *m_values.back();
    }

    iterator begin() { return iterator(m_values.begin()); }
    iterator end() { return iterator(m_values.end()); }
    const_iterator begin() const { return const_iterator(m_values.begin()); }
    const_iterator end() const { return const_iterator(m_values.end()); }
    std::size_t size() const { return m_values.size(); }

  private:
    std::function<std::unique_ptr<T>()> m_make;
    std::mutex m_mutex;
    Values m_values;
    std::vector<std::thread::id> m_owners;
};

#else  // oneTBB

/// The number of threads a loop uses by default (TBB's default concurrency).
inline int defaultConcurrency() { return int(tbb::info::default_concurrency()); }

/// Runs @p f in an arena of @p threads threads (0 or less: TBB's default). More threads than
/// the default concurrency raise TBB's limit on workers for the time (global_control): an
/// arena alone would get no more than the default, and TBB would print a warning.
template <typename F>
void runWithThreads(int threads, F&& f) {
    if (threads <= 0) {
        f();
        return;
    }
    std::optional<tbb::global_control> raise;
    if (threads > defaultConcurrency())
        raise.emplace(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    tbb::task_arena arena(threads);
    arena.execute([&] { f(); });
}

/// Calls @p body(i) for every i in [begin, end) in parallel; @p grain: the smallest chunk TBB
/// splits the range into.
template <typename Index, typename Body>
void parallelFor(Index begin, Index end, const Body& body, Index grain = 1) {
    static_assert(std::is_integral<Index>::value, "parallelFor: integral index");
    if (grain <= 1) {
        tbb::parallel_for(begin, end, body);
        return;
    }
    tbb::parallel_for(tbb::blocked_range<Index>(begin, end, std::size_t(grain)),
                      [&](const tbb::blocked_range<Index>& r) {
                          for (Index i = r.begin(); i < r.end(); ++i) body(i);
                      });
}

/// One T for each thread that calls local(), made on its first call (by @p make, or T()), and
/// iteration over them all once the loops that use them have returned.
template <typename T>
class ThreadLocal {
    using Ets = tbb::enumerable_thread_specific<T>;

  public:
    using iterator = typename Ets::iterator;
    using const_iterator = typename Ets::const_iterator;

    ThreadLocal() = default;
    template <typename F, typename = std::enable_if_t<std::is_invocable_r_v<T, F&>>>
    explicit ThreadLocal(F make) : m_ets(std::move(make)) {}
    ThreadLocal(const ThreadLocal&) = delete;
    ThreadLocal& operator=(const ThreadLocal&) = delete;

    /// This thread's T.
    T& local() { return m_ets.local(); }

    iterator begin() { return m_ets.begin(); }
    iterator end() { return m_ets.end(); }
    const_iterator begin() const { return m_ets.begin(); }
    const_iterator end() const { return m_ets.end(); }
    std::size_t size() const { return m_ets.size(); }

  private:
    Ets m_ets;
};

#endif

}  // namespace blobtree::detail
