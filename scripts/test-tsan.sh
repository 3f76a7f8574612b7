#!/usr/bin/env bash
# The threaded code under ThreadSanitizer: configures ${BUILD_DIR:-build-tsan} with
# -fsanitize=thread -O1 -g1 (g++, or $CXX) and the std::thread backend of
# the threading layer (BLOBTREE_THREADS=std: TSan sees its synchronisation, not that inside an
# uninstrumented libtbb), builds the two test binaries of the threaded modules of only the test
# sources that hold [threads] cases (BLOBTREE_TEST_SOURCE_FILTER) and runs their test cases
# tagged [threads]: the renderer, the threading layer, sampling (block selection),
# marching cubes and verify, each with 2 or more threads whatever the number of cores. Any
# report fails the run (halt_on_error). Extra arguments go to the configure step.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build-tsan}
mkdir -p "$BUILD_DIR"

# g++ (libtsan): the raymarch tests' __float128 references need GCC's quadmath.h
cxx=${CXX:-g++}
launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
# The test sources with [threads] cases, as a regular expression over their names
threaded_sources=$(grep -l '\[threads\]' tests/raymarch/*.cpp tests/polygonize/*.cpp |
                   xargs -n1 basename | sed 's/\./\\./' | paste -sd'|')
threaded_sources="^(${threaded_sources})\$"
flags="-fsanitize=thread -O1 -g1 -fno-omit-frame-pointer"
cmake -S . -B "$BUILD_DIR" -DCMAKE_CXX_COMPILER="$cxx" "${launcher[@]}" \
    -DCMAKE_BUILD_TYPE=TSan -DCMAKE_CXX_FLAGS_TSAN="$flags" \
    -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread -DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=thread \
    -DBLOBTREE_THREADS=std -DBLOBTREE_TEST_MODULES="raymarch;polygonize" \
    "-DBLOBTREE_TEST_SOURCE_FILTER=$threaded_sources" \
    -DBLOBTREE_BUILD_APPS=OFF -DBLOBTREE_BUILD_EXAMPLES=OFF \
    -DBLOBTREE_WITH_OPENVDB=OFF -DBLOBTREE_WITH_OPENMESH=OFF "$@" \
    > "$BUILD_DIR/configure.log" 2>&1 || { cat "$BUILD_DIR/configure.log"; exit 1; }
cmake --build "$BUILD_DIR" -j "$(nproc)" --target test_raymarch test_polygonize

export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 ${TSAN_OPTIONS:-}"
status=0
for t in raymarch polygonize; do
    echo "test_$t [threads] under ThreadSanitizer"
    "$BUILD_DIR/tests/$t/test_$t" "[threads]" || status=1
done
exit $status
