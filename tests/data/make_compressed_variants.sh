#!/bin/sh
# The meshopt and WebP variants of three samples, made once with glTF-Transform's CLI
# (tests/node: @gltf-transform/cli 4.5.1) and committed; rerun from the repository root.
set -e
cli="node tests/node/node_modules/@gltf-transform/cli/bin/cli.js"
for name in BoxAnimated AnimatedMorphCube; do
  mkdir -p "tests/data/$name/glTF-Meshopt"
  $cli meshopt "tests/data/$name/glTF-Binary/$name.glb" "tests/data/$name/glTF-Meshopt/$name.glb"
done
mkdir -p tests/data/BoxTextured/glTF-WebP
$cli webp tests/data/BoxTextured/glTF-Binary/BoxTextured.glb tests/data/BoxTextured/glTF-WebP/BoxTextured.glb --lossless true
