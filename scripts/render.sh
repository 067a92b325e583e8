#!/usr/bin/env bash
# Renders a mesh or glTF file to a PNG with Blender 3.4 headless (Workbench engine), for the
# pictures in README.md and docs/: a fixed orthographic camera framed on the bounding box, a
# white background, flat (faceted) or wireframe views.
#
#   scripts/render.sh [OPTIONS] IN OUT.png
#     --view flat|wire|smooth  flat: faceted solid (default); wire: solid with every edge drawn;
#                              smooth: interpolated vertex normals
#     --colors                 colour by the vertex colours (COLOR_0), e.g. a compare --heatmap file
#     --frame FILE             frame the camera on FILE's bounding box instead of IN's, so that a
#                              before/after pair is drawn at the same scale and position
#     --size WxH               image size in pixels (default 400x300)
#     --azimuth DEG            camera direction around the up axis (default -50)
#     --elevation DEG          camera height above the horizon (default 25)
#
# glTF/GLB and OBJ are read by Blender's importers (+Y up); PLY, OFF and STL are first converted
# to OBJ by `fairmesh convert` (polygons kept; FAIRMESH, default build/release/tools/fairmesh).
# Needs `blender` (Debian package blender, with python3-numpy). Exit 1 on bad arguments, 2 when
# the input cannot be read or rendered.
set -euo pipefail
ROOT="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/.." && pwd)"
FM="${FAIRMESH:-$ROOT/build/release/tools/fairmesh}"
usage() { sed -n '2,19p' "$0" >&2; exit 1; }

ARGS=()
POS=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --view|--frame|--azimuth|--elevation) [[ $# -ge 2 ]] || usage; ARGS+=("$1" "$2"); shift 2 ;;
    --size)
      [[ $# -ge 2 && "$2" =~ ^[0-9]+x[0-9]+$ ]] || usage
      ARGS+=(--width "${2%x*}" --height "${2#*x}"); shift 2 ;;
    --colors) ARGS+=(--colors); shift ;;
    -h|--help) usage ;;
    -*) echo "render.sh: unknown option $1" >&2; usage ;;
    *) POS+=("$1"); shift ;;
  esac
done
[[ ${#POS[@]} -eq 2 ]] || usage
IN="${POS[0]}"
OUT="${POS[1]}"
[[ -r "$IN" ]] || { echo "render.sh: $IN: cannot read the file" >&2; exit 2; }
command -v blender >/dev/null || { echo "render.sh: blender is not installed" >&2; exit 2; }
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT

# importable FILE: prints FILE when Blender reads it (glTF/GLB, OBJ), else the path of an OBJ
# converted from it
importable() {
  case "${1,,}" in
    *.gltf|*.glb|*.obj) echo "$1" ;;
    *)
      local out
      out="$TMP/$(basename "$1").obj"
      "$FM" -q convert "$1" "$out" >&2 || { echo "render.sh: $1: cannot convert to OBJ" >&2; exit 2; }
      echo "$out" ;;
  esac
}

IN_FILE="$(importable "$IN")"
for i in "${!ARGS[@]}"; do
  if [[ "${ARGS[$i]}" == --frame ]]; then ARGS[$((i + 1))]="$(importable "${ARGS[$((i + 1))]}")"; fi
done
# Blender writes OUT itself; render into the temporary folder and move, so that a failed render
# leaves no partial picture
# Blender takes its Python from the first python3 on PATH: put Blender's own folder first (on
# Debian /usr/bin, with the python3 that has numpy), not a pyenv or venv python3
BLENDER_DIR="$(dirname "$(command -v blender)")"
if ! PATH="$BLENDER_DIR:$PATH" blender -b --factory-startup --python-exit-code 2 --python "$ROOT/scripts/render_blender.py" \
     -- "$IN_FILE" "$TMP/render.png" "${ARGS[@]}" >"$TMP/blender.log" 2>&1 || [[ ! -s "$TMP/render.png" ]]; then
  tail -20 "$TMP/blender.log" >&2
  echo "render.sh: $IN: Blender could not render it" >&2
  exit 2
fi
mv "$TMP/render.png" "$OUT"
echo "render.sh: wrote $OUT ($(stat -c %s "$OUT") bytes)"
