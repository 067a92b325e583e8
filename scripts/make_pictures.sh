#!/usr/bin/env bash
# Makes the pictures of README.md and docs/ (docs/images/*.png) again from the shared data,
# running exactly the commands printed next to each picture (this script echoes each one).
#
#   scripts/make_pictures.sh [NAME...]    NAME: denoise heatmap simplify subdivide fit report
#                                         (default: all)
#
# FAIRMESH_DATA (required): the data folder holding meshes/cad (fandisk), meshes/scan (bunny,
# ChineseDragon), ... - the meshes are not in the repository;
# FAIRMESH: the binary (default build/release/tools/fairmesh). Needs blender (scripts/render.sh),
# gltfpack for the simplify row and chromium for the report screenshot. Intermediate files go to
# a temporary folder (FAIRMESH_PICTURES_KEEP=DIR keeps them in DIR).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DATA="${FAIRMESH_DATA:-}"
if [[ -z "$DATA" || ! -d "$DATA" ]]; then
  echo "make_pictures.sh: set FAIRMESH_DATA to the data folder (meshes/cad, meshes/scan, ...)" >&2
  exit 1
fi
FM="${FAIRMESH:-$ROOT/build/release/tools/fairmesh}"
IMAGES="$ROOT/docs/images"
mkdir -p "$IMAGES"
if [[ -n "${FAIRMESH_PICTURES_KEEP:-}" ]]; then
  WORK="$FAIRMESH_PICTURES_KEEP"
  mkdir -p "$WORK"
else
  WORK="$(mktemp -d)"
  trap 'rm -rf "$WORK"' EXIT
fi
cd "$WORK"
# the commands read as in the README: `fairmesh ...`, `scripts/render.sh ...`, docs/images/...
mkdir -p scripts docs
ln -sfn "$ROOT/scripts/render.sh" scripts/render.sh
ln -sfn "$IMAGES" docs/images
for f in cad/fandisk.off scan/ChineseDragon-10kv.off scan/bunny00.off quad/double-torus-example.off; do
  ln -sfn "$DATA/meshes/$f" "$(basename "$f")"
done
fairmesh() { "$FM" -q "$@"; }
export FAIRMESH="$FM"
run() { echo "    $*"; "$@"; }

denoise() {
  run fairmesh noise fandisk.off fandisk_noisy.off --sigma 0.3 --seed 1
  run fairmesh denoise fandisk_noisy.off fandisk_denoised.off
  run scripts/render.sh fandisk_noisy.off docs/images/denoise_fandisk_noisy.png --frame fandisk.off
  run scripts/render.sh fandisk_denoised.off docs/images/denoise_fandisk_denoised.png --frame fandisk.off
  run fairmesh noise ChineseDragon-10kv.off dragon_noisy.off --sigma 0.3 --seed 1
  run fairmesh denoise dragon_noisy.off dragon_denoised.off
  run scripts/render.sh dragon_noisy.off docs/images/denoise_dragon_noisy.png --frame ChineseDragon-10kv.off
  run scripts/render.sh dragon_denoised.off docs/images/denoise_dragon_denoised.png --frame ChineseDragon-10kv.off
}

heatmap() {
  [[ -f fandisk_denoised.off ]] || denoise
  run fairmesh compare fandisk.off fandisk_denoised.off --heatmap fandisk_error.glb --heatmap-max 0.004
  run scripts/render.sh --colors fandisk_error.glb docs/images/heatmap_fandisk.png
}

simplify() {
  run fairmesh convert bunny00.off bunny.glb
  run gltfpack -noq -si 0.02 -i bunny.glb -o bunny_gltfpack.glb
  local faces
  faces="$("$FM" -q info bunny_gltfpack.glb --json | /usr/bin/python3 -c \
    'import json,sys; print(sum(p["faces"] for m in json.load(sys.stdin)["meshes"] for p in m["primitives"]))')"
  run fairmesh simplify bunny.glb bunny_lod.glb --faces "$faces" --max-distance 0 --quality
  run fairmesh improve bunny_lod.glb bunny_lod_improved.glb --reference bunny.glb
  local v
  for v in gltfpack lod lod_improved; do
    run scripts/render.sh --view wire bunny_$v.glb docs/images/simplify_bunny_$v.png --frame bunny.glb
  done
}

subdivide() {
  run fairmesh subdivide double-torus-example.off double-torus_fair.obj --levels 3 --mode interpolate
  run scripts/render.sh --view wire double-torus-example.off docs/images/subdivide_cage.png
  run scripts/render.sh --view smooth double-torus_fair.obj docs/images/subdivide_fair.png --frame double-torus-example.off
}

fit() {
  run fairmesh simplify bunny00.off bunny_cage.obj --faces 400 --max-distance 0
  run fairmesh fit bunny_cage.obj bunny00.off bunny_fitted.obj --levels 2 --write surface
  run scripts/render.sh --view wire bunny_cage.obj docs/images/fit_cage.png --frame bunny00.off
  run scripts/render.sh --view smooth bunny_fitted.obj docs/images/fit_surface.png --frame bunny00.off
}

report() {
  [[ -f fandisk_denoised.off ]] || denoise
  run fairmesh compare fandisk_noisy.off fandisk_denoised.off --html fandisk_report.html
  run chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1240,1330 --force-device-scale-factor=0.75 \
    --screenshot="$IMAGES/report_compare.png" "file://$WORK/fandisk_report.html" 2>/dev/null
}

NAMES=("$@")
[[ ${#NAMES[@]} -gt 0 ]] || NAMES=(denoise heatmap simplify subdivide fit report)
for n in "${NAMES[@]}"; do
  case "$n" in
    denoise|heatmap|simplify|subdivide|fit|report) echo "$n:"; "$n" ;;
    *) echo "make_pictures.sh: unknown picture set '$n'" >&2; exit 1 ;;
  esac
done
ls -l "$IMAGES"
# committed pictures stay small
too_big="$(find "$IMAGES" -name '*.png' -size +100k)"
[[ -z "$too_big" ]] || { echo "make_pictures.sh: over 100 kB: $too_big" >&2; exit 1; }
