#!/usr/bin/env bash
# Builds blobtree with clang under AddressSanitizer and UndefinedBehaviorSanitizer
# (float-divide-by-zero included; any report fails the test) in ${BUILD_DIR:-build-sanitizers},
# runs every test there (the evaluation, ray and meshing modules with floating-point traps, as
# in every ctest run), then runs each fuzz target for ${FUZZ_SECONDS:-60} s (scripts/fuzz.sh) in
# the same build. Run after scripts/test.sh, or alone.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh sanitizers
BUILD_DIR=${BUILD_DIR:-build-sanitizers}
start=$(date +%s)
CC=clang CXX=clang++ BUILD_DIR=$BUILD_DIR scripts/build.sh -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" -DBLOBTREE_SANITIZE=ON -DBLOBTREE_FUZZ=ON \
    -DBLOBTREE_BUILD_EXAMPLES=OFF "$@"
built=$(date +%s)
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)"
tested=$(date +%s)
BUILD_DIR=$BUILD_DIR scripts/fuzz.sh "${FUZZ_SECONDS:-60}"
echo "sanitizers: build $((built - start)) s, tests $((tested - built)) s," \
     "fuzzing $(($(date +%s) - tested)) s"
