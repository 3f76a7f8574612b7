#!/usr/bin/env bash
# Builds blobtree with clang under AddressSanitizer and UndefinedBehaviorSanitizer
# (float-divide-by-zero included; any report fails the test) in ${BUILD_DIR:-build-sanitizers},
# runs every test there (the evaluation, ray and meshing modules with floating-point traps, as
# in every ctest run; the heaviest on every 4th of their cases, BLOBTREE_TEST_STRIDE in
# tests/support/test_stride.h), then runs the fuzz targets for ${FUZZ_SECONDS:-60} s each, all at once
# (scripts/fuzz.sh), in the same build. Only the parsers and file readers carry the fuzzers'
# coverage instrumentation (BLOBTREE_FUZZ_COVERAGE), which would slow the ray and meshing
# tests several times over; scripts/fuzz.sh alone builds the fully instrumented fuzzers for
# long runs. Run after scripts/test.sh, or alone.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh sanitizers
BUILD_DIR=${BUILD_DIR:-build-sanitizers}
# The scene reader, the mesh file readers (ours and the OpenMesh adapter's) and the CSV readers
coverage="blobtree_scene;blobtree_io;blobtree_cli_common;blobtree_openmesh"
coverage+=";polygonize/src/mesh_file_readers.cpp"
start=$(date +%s)
CC=clang CXX=clang++ BUILD_DIR=$BUILD_DIR scripts/build.sh -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" -DBLOBTREE_SANITIZE=ON -DBLOBTREE_FUZZ=ON \
    "-DBLOBTREE_FUZZ_COVERAGE=$coverage" -DBLOBTREE_BUILD_EXAMPLES=OFF "$@"
built=$(date +%s)
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
export BLOBTREE_TEST_STRIDE=${BLOBTREE_TEST_STRIDE:-4}
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)"
tested=$(date +%s)
# A fixed seed: the smoke run tries the same inputs on every run (as many as the time allows),
# so that what it finds is found again on the same commit; scripts/fuzz.sh alone draws one
BUILD_DIR=$BUILD_DIR PARALLEL=4 SEED=${FUZZ_SEED:-1} scripts/fuzz.sh "${FUZZ_SECONDS:-60}"
echo "sanitizers: build $((built - start)) s, tests $((tested - built)) s," \
     "fuzzing $(($(date +%s) - tested)) s"
