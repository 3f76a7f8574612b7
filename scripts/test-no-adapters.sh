#!/usr/bin/env bash
# Builds and tests blobtree without the optional adapters (BLOBTREE_WITH_OPENVDB=OFF,
# BLOBTREE_WITH_OPENMESH=OFF) in ${BUILD_DIR:-build-no-adapters}: every library, the command
# line, and the test modules whose build depends on the adapters (io, polygonize, apps). The
# other test modules (fields, tree, raymarch, scene) and the examples do not depend on them;
# scripts/test.sh builds and runs those. Run after scripts/install-deps.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build-no-adapters}
start=$(date +%s)
mkdir -p "$BUILD_DIR"
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DBLOBTREE_WITH_OPENVDB=OFF \
    -DBLOBTREE_WITH_OPENMESH=OFF -DBLOBTREE_BUILD_EXAMPLES=OFF \
    "-DBLOBTREE_TEST_MODULES=io;polygonize;apps" "$@" > "$BUILD_DIR/configure.log" 2>&1 \
    || { cat "$BUILD_DIR/configure.log"; exit 1; }
cmake --build "$BUILD_DIR" -j2
ctest --test-dir "$BUILD_DIR" --output-on-failure -j2
echo "configuration without adapters: $(($(date +%s) - start)) s"
