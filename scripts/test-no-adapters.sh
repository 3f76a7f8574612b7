#!/usr/bin/env bash
# Builds and tests blobtree without the optional adapters (BLOBTREE_WITH_OPENVDB=OFF,
# BLOBTREE_WITH_OPENMESH=OFF) in ${BUILD_DIR:-build-no-adapters}: every library, the command
# line, and the test modules whose build depends on the adapters (io, polygonize, apps). The
# other test modules (fields, tree, raymarch, scene) and the examples do not depend on them;
# scripts/test.sh builds and runs those. Run after scripts/test.sh: through ccache, the objects
# both configurations share are not compiled again.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build-no-adapters}
start=$(date +%s)
BUILD_DIR=$BUILD_DIR scripts/build.sh -DBLOBTREE_WITH_OPENVDB=OFF -DBLOBTREE_WITH_OPENMESH=OFF \
    -DBLOBTREE_BUILD_EXAMPLES=OFF "-DBLOBTREE_TEST_MODULES=io;polygonize;apps" "$@"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)"
echo "configuration without adapters: $(($(date +%s) - start)) s"
