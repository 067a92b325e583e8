#!/usr/bin/env bash
# Installs what is missing, builds fairmesh, and runs the main job on a bundled
# sample, printing where the output is.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
"$ROOT/scripts/build.sh" release
FM="$ROOT/build/release/tools/fairmesh"
OUT="$ROOT/out/demo"
mkdir -p "$OUT"
IN="$ROOT/samples/data/gltf/suzanne_blender341.glb"
echo "== fairmesh info $IN"
"$FM" info "$IN"
echo "== fairmesh convert (lossless round trip)"
"$FM" convert "$IN" "$OUT/suzanne_roundtrip.glb"
echo "demo: output written to $OUT/suzanne_roundtrip.glb"
