#!/usr/bin/env bash
# glTF compression sizes and position errors: fairmesh's --compress meshopt (lossless, the
# default integer positions and OCTAHEDRAL normals, float EXPONENTIAL positions) and --compress draco against Debian's gltfpack -cc,
# for the bundled Suzanne and larger assets of the data folder. Writes docs/benchmarks/compression.md.
#
#   FAIRMESH_DATA=/path/to/data tools/bench/bench_compression.sh [FAIRMESH]
#
# FAIRMESH defaults to build/release/tools/fairmesh. The data folder must hold
# gltf/2CylinderEngine-glTF-Binary/2CylinderEngine.glb and meshes/scan/dragon_vrip.ply.gz.
# Error: the Hausdorff distance of source and output relative to the bounding-box diagonal, both
# flattened to world space. Sizes only: nothing here is timed.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
FM="${1:-$ROOT/build/release/tools/fairmesh}"
DATA="${FAIRMESH_DATA:-}"
if [[ -z "$DATA" || ! -d "$DATA/gltf" ]]; then
  echo "bench_compression.sh: set FAIRMESH_DATA to the data folder (gltf/, meshes/scan/)" >&2
  exit 1
fi
command -v gltfpack >/dev/null || { echo "bench_compression.sh: gltfpack not found" >&2; exit 1; }
OUT="$(mktemp -d)"
trap 'rm -rf "$OUT"' EXIT

# The inputs: Suzanne (Blender 3.4: positions, normals, UVs), the 2CylinderEngine (positions,
# normals; 34 primitives, 82 nodes) and the Stanford dragon (437 645 vertices, positions only,
# converted from PLY to a plain .glb).
cp "$ROOT/samples/data/gltf/suzanne_blender341.glb" "$OUT/suzanne.glb"
cp "$DATA/gltf/2CylinderEngine-glTF-Binary/2CylinderEngine.glb" "$OUT/engine.glb"
"$FM" -q convert "$DATA/meshes/scan/dragon_vrip.ply.gz" "$OUT/dragon.glb"

# Relative Hausdorff distance SOURCE vs OUTPUT: both flattened to OBJ (world space, node
# transforms baked in, gltfpack's dequantising transforms included; every coordinate
# written exactly), one mesh each, measured by `fairmesh compare --json`.
error() {
  "$FM" -q convert "$1" "$OUT/a.obj"
  "$FM" -q convert "$2" "$OUT/b.obj"
  "$FM" -q compare --json "$OUT/a.obj" "$OUT/b.obj" | /usr/bin/python3 -c '
import json, sys
print("%.2e" % json.load(sys.stdin)["meshes"][0]["distance"]["hausdorff_relative"])'
}

TABLE="$OUT/table.md"
{
  echo "| file | source | meshopt, lossless (0/0/0 bits) | meshopt, default (14/8/12, integer positions) | meshopt, float positions (--meshopt-float-positions) | draco | gltfpack -cc |"
  echo "|---|---|---|---|---|---|---|"
} >"$TABLE"
for name in suzanne engine dragon; do
  src="$OUT/$name.glb"
  "$FM" -q convert --compress meshopt --meshopt-position-bits 0 --meshopt-normal-bits 0 \
    --meshopt-texcoord-bits 0 "$src" "$OUT/$name-lossless.glb"
  "$FM" -q convert --compress meshopt "$src" "$OUT/$name-meshopt.glb"
  "$FM" -q convert --compress meshopt --meshopt-float-positions "$src" "$OUT/$name-float.glb"
  "$FM" -q convert --compress draco "$src" "$OUT/$name-draco.glb"
  gltfpack -i "$src" -o "$OUT/$name-gltfpack.glb" -cc >/dev/null
  cell() { echo "$(stat -c %s "$1") B, error $(error "$src" "$1")"; }
  echo "| $name | $(stat -c %s "$src") B | $(cell "$OUT/$name-lossless.glb") | $(cell "$OUT/$name-meshopt.glb") | $(cell "$OUT/$name-float.glb") | $(cell "$OUT/$name-draco.glb") | $(cell "$OUT/$name-gltfpack.glb") |" >>"$TABLE"
done

{
  echo "# glTF compression: sizes and position errors"
  echo
  echo "Written by \`tools/bench/bench_compression.sh\` ($("$FM" --version 2>/dev/null | head -1 | cut -d' ' -f1-2), $(gltfpack -v 2>&1 | head -1), Debian 12)."
  echo "Error: Hausdorff distance of source and output (both flattened to world space, as OBJ)"
  echo "relative to the bounding-box diagonal (\`fairmesh compare --json\`); sizes in bytes,"
  echo "GLB JSON chunks compact (fairmesh since 0.1.0 after issue 23, gltfpack)."
  echo "gltfpack also drops unused UV sets, merges meshes and resamples animations; fairmesh"
  echo "keeps the document as it is."
  echo
  cat "$TABLE"
} >"$ROOT/docs/benchmarks/compression.md"
cat "$ROOT/docs/benchmarks/compression.md"
