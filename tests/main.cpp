// The Catch2 main of every test binary. With BLOBTREE_FP_TRAPS=1 in the environment (ctest sets
// it for the evaluation, ray and meshing modules, see tests/CMakeLists.txt), invalid operations,
// divisions by zero and overflows raise SIGFPE instead of producing a NaN or an infinity, so
// that a test fails at the operation that made one. Threads started afterwards inherit the
// trap mask.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include <cfenv>
#include <cstdlib>
#include <cstring>

int main(int argc, char* argv[]) {
    const char* traps = std::getenv("BLOBTREE_FP_TRAPS");
    if (traps != nullptr && std::strcmp(traps, "1") == 0) {
        feenableexcept(FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW);
    }
    return Catch::Session().run(argc, argv);
}
