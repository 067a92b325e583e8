#!/usr/bin/env bash
# Runs every sample pipeline (samples/pipelines/*.json) over every glTF/GLB file
# below DIR (default: samples/data/gltf) and validates each output with the
# Khronos glTF validator. Prints one line per run; exits non-zero if any run
# fails or any output has validator errors.
#   scripts/validate-pipelines.sh [DIR] [OUTDIR]
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DIR="${1:-$ROOT/samples/data/gltf}"
OUTDIR="${2:-$ROOT/out/validate-pipelines}"
FM="${FAIRMESH:-$ROOT/build/release/tools/fairmesh}"
rm -rf "$OUTDIR"
mkdir -p "$OUTDIR"
fail=0
mapfile -t inputs < <(find "$DIR" -name '*.gltf' -o -name '*.glb' | sort)
for p in "$ROOT"/samples/pipelines/*.json; do
  pn=$(basename "$p" .json)
  for in in "${inputs[@]}"; do
    ext="${in##*.}"
    out="$OUTDIR/$pn/$(basename "$(dirname "$in")")-$(basename "$in" ."$ext").$ext"
    mkdir -p "$(dirname "$out")"
    start=$(date +%s.%N)
    if msg=$("$FM" --quiet run "$p" "$in" "$out" 2>&1); then
      t=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.2f", b - a }')
      v=$(node "$ROOT/scripts/validate-gltf.mjs" "$out" 2>&1) || fail=1
      echo "$pn  $(basename "$in")  ok  ${t}s  validator: $(echo "$v" | tail -1)"
    else
      echo "$pn  $(basename "$in")  FAILED: $msg"
      fail=1
    fi
  done
done
exit $fail
