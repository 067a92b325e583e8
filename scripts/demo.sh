#!/usr/bin/env bash
# Installs what is missing, builds fairmesh, and runs the main job on a bundled
# sample: a real exporter's glTF (Blender's Suzanne) through the asset clean-up
# pipeline (feature-preserving denoise + triangle improvement), then checks the
# result with the Khronos glTF validator and compares it with the input.
# Prints where the output is.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
"$ROOT/scripts/build.sh" release
FM="$ROOT/build/release/tools/fairmesh"
OUT="$ROOT/out/demo"
mkdir -p "$OUT"
IN="$ROOT/samples/data/gltf/suzanne_blender341.glb"
PIPELINE="$ROOT/samples/pipelines/cleanup.json"
RESULT="$OUT/suzanne_cleanup.glb"

echo "== fairmesh info $IN"
"$FM" info "$IN"
echo
echo "== fairmesh run $PIPELINE"
"$FM" run "$PIPELINE" "$IN" "$RESULT" --report "$OUT/report.json"
echo
echo "== fairmesh compare (input vs output)"
"$FM" compare "$IN" "$RESULT"
VALIDATOR="$ROOT/.tools/gltf-validator/node_modules/gltf-validator"
if command -v node >/dev/null && [ -f "$VALIDATOR/package.json" ]; then
  echo
  echo "== Khronos glTF validator"
  node "$ROOT/scripts/validate-gltf.mjs" "$RESULT"
fi
echo
echo "demo: output written to $RESULT (report: $OUT/report.json)"
