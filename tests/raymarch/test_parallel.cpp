// The threading layer (blobtree/detail/parallel.h) in the backend of the build: every index
// visited once, per-thread scratch, nested loops, exceptions from a body, thread counts. The
// references are serial loops and counts.

#include <blobtree/detail/parallel.h>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <stdexcept>
#include <vector>

using namespace blobtree::detail;

namespace {
struct CustomError {
    int index;
};
}  // namespace

TEST_CASE("parallel: every index of the range exactly once", "[parallel][threads]") {
    for (int threads : {1, 2, 3, 5}) {
        for (int grain : {1, 3, 7, 1000}) {
            for (int n : {0, 1, 2, 17, 1000}) {
                INFO("threads " << threads << " grain " << grain << " n " << n);
                const int begin = -5;
                std::vector<std::atomic<int>> visits(static_cast<std::size_t>(n));
                for (auto& v : visits) v.store(0);
                std::atomic<int> outside{0};  // (Catch's assertions are not for worker threads)
                runWithThreads(threads, [&] {
                    parallelFor(
                        begin, begin + n,
                        [&](int i) {
                            if (i < begin || i >= begin + n)
                                outside.fetch_add(1);
                            else
                                visits[std::size_t(i - begin)].fetch_add(1);
                        },
                        grain);
                });
                REQUIRE(outside.load() == 0);
                for (int i = 0; i < n; ++i) REQUIRE(visits[std::size_t(i)].load() == 1);
            }
        }
    }
    // An empty and a reversed range call nothing
    int calls = 0;
    parallelFor(std::size_t(4), std::size_t(4), [&](std::size_t) { ++calls; });
    parallelFor(9, 3, [&](int) { ++calls; });
    CHECK(calls == 0);
}

TEST_CASE("parallel: per-thread scratch sums to the serial result", "[parallel][threads]") {
    const std::size_t n = 20000;
    for (int threads : {1, 2, 4}) {
        INFO("threads " << threads);
        std::atomic<int> made{0};
        ThreadLocal<long long> sums([&] {
            made.fetch_add(1);
            return 0LL;
        });
        ThreadLocal<std::vector<std::size_t>> seen;
        runWithThreads(threads, [&] {
            parallelFor(std::size_t(0), n, [&](std::size_t i) {
                sums.local() += (long long)(i * i % 1009);
                seen.local().push_back(i);
            });
        });
        long long expected = 0;
        for (std::size_t i = 0; i < n; ++i) expected += (long long)(i * i % 1009);
        long long total = 0;
        for (long long s : sums) total += s;
        CHECK(total == expected);
        // One value per thread that took part, made by the factory
        CHECK(made.load() == int(sums.size()));
        CHECK(sums.size() >= 1);
        CHECK(sums.size() <= std::size_t(threads));
        // The indices each thread saw are disjoint and cover the range
        std::vector<int> count(n, 0);
        const ThreadLocal<std::vector<std::size_t>>& cseen = seen;
        for (const std::vector<std::size_t>& v : cseen)
            for (std::size_t i : v) ++count[i];
        CHECK(std::all_of(count.begin(), count.end(), [](int c) { return c == 1; }));
    }
}

TEST_CASE("parallel: nested loops", "[parallel][threads]") {
    const int outer = 12, inner = 50;
    std::vector<std::atomic<int>> visits(std::size_t(outer * inner));
    for (auto& v : visits) v.store(0);
    ThreadLocal<int> calls;
    runWithThreads(3, [&] {
        parallelFor(0, outer, [&](int i) {
            parallelFor(0, inner, [&](int j) {
                ++calls.local();
                visits[std::size_t(i * inner + j)].fetch_add(1);
            });
        });
    });
    for (auto& v : visits) REQUIRE(v.load() == 1);
    int total = 0;
    for (int c : calls) total += c;
    CHECK(total == outer * inner);
}

TEST_CASE("parallel: an exception from a body reaches the caller", "[parallel][threads]") {
    for (int threads : {1, 2, 4}) {
        INFO("threads " << threads);
        std::atomic<int> calls{0};
        try {
            runWithThreads(threads, [&] {
                parallelFor(0, 10000, [&](int i) {
                    calls.fetch_add(1);
                    if (i == 137) throw CustomError{i};
                });
            });
            FAIL("no exception");
        } catch (const CustomError& e) {
            CHECK(e.index == 137);
        }
        CHECK(calls.load() >= 1);
        // Only one of several throwing bodies is reported; the loop still returns
        CHECK_THROWS_AS(runWithThreads(threads,
                                       [&] {
                                           parallelFor(0, 64, [&](int i) {
                                               if (i % 2) throw std::runtime_error("odd index");
                                           });
                                       }),
                        std::runtime_error);
        // A loop after the failure runs normally
        std::atomic<int> after{0};
        runWithThreads(threads, [&] { parallelFor(0, 100, [&](int) { after.fetch_add(1); }); });
        CHECK(after.load() == 100);
    }
}

TEST_CASE("parallel: default concurrency", "[parallel]") {
    CHECK(defaultConcurrency() >= 1);
    // The thread count of a region does not outlive it (also when the region throws)
    CHECK_THROWS_AS(runWithThreads(2, [] { throw std::runtime_error("x"); }), std::runtime_error);
    std::atomic<int> n{0};
    runWithThreads(0, [&] { parallelFor(0, 10, [&](int) { n.fetch_add(1); }); });
    CHECK(n.load() == 10);
}
