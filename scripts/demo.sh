#!/usr/bin/env bash
# The main job: installs the dependencies, builds, and runs blobtree on the default example scene:
# its description (info), field values at points (eval), a rendered image (render), a mesh
# (mesh) and the mesh's check against the field (verify).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build} scripts/build.sh > /dev/null
BUILD_DIR=${BUILD_DIR:-build}
bin="$BUILD_DIR/apps/blobtree"
scene=${1:-examples/scenes/default.json}
out=${OUT_DIR:-out}
mkdir -p "$out"
"$bin" info "$scene" > "$out/info.json"
points=${POINTS:-examples/scenes/default_points.csv}
"$bin" eval "$scene" --points "$points" -o "$out/values.csv"
"$bin" render "$scene" -o "$out/render.png" --quiet
"$bin" mesh "$scene" -o "$out/mesh.obj" --quiet
"$bin" verify "$scene" --mesh "$out/mesh.obj" > "$out/verify.json"
echo "scene:      $scene"
echo "info:       $out/info.json"
echo "points:     $points"
echo "values:     $out/values.csv"
echo "image:      $out/render.png"
echo "mesh:       $out/mesh.obj"
echo "check:      $out/verify.json"
