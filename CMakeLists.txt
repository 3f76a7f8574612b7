cmake_minimum_required(VERSION 3.20)
project(blobtree VERSION 0.1.0 DESCRIPTION "Implicit-surface modeling with the BlobTree" LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(BLOBTREE_TOPLEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
    set(BLOBTREE_TOPLEVEL ON)
endif()

option(BLOBTREE_BUILD_TESTS "Build the tests" ${BLOBTREE_TOPLEVEL})
option(BLOBTREE_BUILD_EXAMPLES "Build the examples" ${BLOBTREE_TOPLEVEL})
option(BLOBTREE_BUILD_APPS "Build the blobtree command line" ${BLOBTREE_TOPLEVEL})
option(BLOBTREE_BUILD_BENCHMARKS "Build the benchmarks in bench/" OFF)
option(BLOBTREE_WARNINGS_AS_ERRORS "Treat warnings as errors" OFF)
option(BLOBTREE_NATIVE "Compile with -march=native" OFF)
option(BLOBTREE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# The threads of the renderer and the polygonizer: oneTBB, or std::thread (for ThreadSanitizer,
# which does not see the synchronisation inside an uninstrumented libtbb).
set(BLOBTREE_THREADS tbb CACHE STRING "Threading backend: tbb or std")
set_property(CACHE BLOBTREE_THREADS PROPERTY STRINGS tbb std)
if(NOT BLOBTREE_THREADS MATCHES "^(tbb|std)$")
    message(FATAL_ERROR "BLOBTREE_THREADS must be tbb or std, not '${BLOBTREE_THREADS}'")
endif()
# libFuzzer targets fuzz_<name> in fuzz/ (clang only; docs/FUZZING.md). The libraries are
# instrumented for coverage (-fsanitize=fuzzer-no-link); combine with BLOBTREE_SANITIZE.
option(BLOBTREE_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)
if(BLOBTREE_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "BLOBTREE_FUZZ=ON needs clang's libFuzzer, but the C++ compiler is "
                        "${CMAKE_CXX_COMPILER_ID} (${CMAKE_CXX_COMPILER}). Configure a new build "
                        "directory with CC=clang CXX=clang++, or set BLOBTREE_FUZZ=OFF.")
endif()
# The optional adapters. ON requires the package: configuring fails with a message naming it
# when it is missing. OFF builds the core, the command line (without the commands and options
# that need the adapter) and the tests without it.
option(BLOBTREE_WITH_OPENVDB "Build the OpenVDB adapter blobtree::vdb (needs OpenVDB)" ON)
option(BLOBTREE_WITH_OPENMESH "Build the OpenMesh adapter blobtree::openmesh (needs OpenMesh)" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(BlobtreeHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

add_subdirectory(fields)
add_subdirectory(io)
add_subdirectory(tree)
add_subdirectory(raymarch)
add_subdirectory(polygonize)
add_subdirectory(scene)

if(BLOBTREE_BUILD_APPS)
    add_subdirectory(apps)
endif()
if(BLOBTREE_BUILD_EXAMPLES)
    add_subdirectory(examples)
endif()
if(BLOBTREE_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()
# The fuzz targets' replay tests (ctest "fuzz:<name>") and, with BLOBTREE_FUZZ, the fuzzers
if(BLOBTREE_BUILD_TESTS OR BLOBTREE_FUZZ)
    add_subdirectory(fuzz)
endif()
if(BLOBTREE_BUILD_BENCHMARKS)
    add_subdirectory(bench)
endif()

include(BlobtreeInstall)
