#pragma once
// The size of the heaviest tests. BLOBTREE_TEST_STRIDE=k (a positive integer, default 1) makes
// each of them run every k-th of its random scenes or rays (the same ones a full run makes, by
// the same seeds) and divides its minimum counts of decidable cases by k. The instrumented
// builds set it (scripts/test-sanitizers.sh, scripts/test-tsan.sh): there the code runs 10 to 50
// times slower, and what they look for (a bad access, undefined behaviour, a race) shows on a
// share of the cases; every other build runs the full counts.

#include <cstdio>
#include <cstdlib>

namespace blobtree::testing {

/// BLOBTREE_TEST_STRIDE, read once; a value that is not a positive integer ends the run.
inline long testStride() {
    static const long stride = [] {
        const char* e = std::getenv("BLOBTREE_TEST_STRIDE");
        if (!e || !*e) return 1L;
        char* end = nullptr;
        long v = std::strtol(e, &end, 10);
        if (*end || v < 1) {
            std::fprintf(stderr, "BLOBTREE_TEST_STRIDE must be a positive integer, not '%s'\n", e);
            std::exit(2);
        }
        return v;
    }();
    return stride;
}

/// Whether case @p i (counted from 0) runs.
inline bool strideKeeps(long i) { return i % testStride() == 0; }

/// A count of cases, or a minimum of them, over the cases that run: n / stride rounded up.
inline long strided(long n) { return (n + testStride() - 1) / testStride(); }

}  // namespace blobtree::testing
