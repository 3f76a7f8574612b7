#pragma once
// Floating-point traps in the tests. ctest runs the evaluation, ray and meshing modules with
// BLOBTREE_FP_TRAPS=1 (tests/CMakeLists.txt), and tests/main.cpp then enables
// FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW: an operation that makes a NaN or an infinity from
// finite operands, or from an infinity where no infinity is documented, raises SIGFPE, and
// Catch2 reports the test case. The library promises this for finite inputs of magnitude up to
// 1e100 (docs/RELIABILITY.md). A test that feeds NaN or infinite inputs on purpose, or
// magnitudes beyond that range to check the documented behaviour there, pauses the traps for
// that scope with FpTrapsPaused.

#include <cfenv>

namespace blobtree::testing {

/// Disables the floating-point traps for its lifetime and restores them (and clears the flags
/// raised meanwhile) when it ends. Only for the calling thread.
class FpTrapsPaused {
  public:
    FpTrapsPaused() : m_enabled(fegetexcept()) { fedisableexcept(FE_ALL_EXCEPT); }
    ~FpTrapsPaused() {
        std::feclearexcept(FE_ALL_EXCEPT);
        feenableexcept(m_enabled);
    }
    FpTrapsPaused(const FpTrapsPaused&) = delete;
    FpTrapsPaused& operator=(const FpTrapsPaused&) = delete;

  private:
    int m_enabled;
};

}  // namespace blobtree::testing
