#!/usr/bin/env bash
# Golden-output check: runs every CLI verb and every sample pipeline over the bundled samples and
# records the SHA-256 of every file written, so that a refactor can prove that it changed no output.
#
#   scripts/golden.sh record MANIFEST [FAIRMESH]   write MANIFEST (one "sha256  name" line per output)
#   scripts/golden.sh check  MANIFEST [FAIRMESH]   run again; exit 1 and list what differs
#
# FAIRMESH defaults to build/release/tools/fairmesh. Outputs go to a temporary folder that
# is removed afterwards (FAIRMESH_GOLDEN_KEEP=DIR keeps them in DIR instead). Only mesh/scene
# outputs are hashed: reports carry wall-clock timings and are left out on purpose. Every job runs
# with one thread per stage (--threads 1 where the verb has it, OMP_NUM_THREADS=2 for the solver)
# so that the outputs do not depend on scheduling.
#
# Intended exceptions (outputs that a change is allowed to alter) are listed in the commit that
# changes them and in EXPECTED_CHANGES below, which `check` reports but does not fail on.
# Record a new manifest once such a change is merged, and empty the list again.
#
#   - `fairmesh subdivide` writes triangles for every output format, as the `subdivide` stage
#     (`run --stage subdivide`) does; before, OBJ/PLY/OFF outputs kept the fine quads unless
#     --triangulate (now --quads / --no-triangulate keeps them): sd_cube.off, sd_cube_limit.obj and
#     sd_torus.off change from quads to triangles (sd_joint.ply, a triangle cage, and
#     sd_box.glb, glTF, were triangles already).
#   - issue 21, denoise's do-no-harm guard (displacement along the normals, a distance budget
#     from the robust noise estimate, the fold guard): every output that went through a denoise
#     stage: dn_border.off dn_fandisk.off dn_fandisk_cot.off dn_suzanne.glb run_cleanup_bunny.obj
#     run_cleanup_suzanne.glb run_denoise_bunny.obj run_denoise_suzanne.glb run_full_cube.off
#     run_inline_morph.bin run_inline_morph.gltf.
#   - issue 21, simplify's distance cap (1 % of each mesh's diagonal by default): where it binds,
#     more faces are kept: sm_suzanne.glb, im_suzanne.glb (improve of it), sm_bunny.obj,
#     run_full_cube.off, run_simplify-improve_bunny.obj, run_simplify-improve_suzanne.glb.
#   - `compare --json` writes `flipped_input_folds` beside `flipped_triangles`: compare_fandisk.json.
#   - issue 26, the HTML reports: `compare --json` gains per mesh "histograms" (the distributions
#     the HTML draws) and "warnings": compare_fandisk.json. Every other value is unchanged.
#   - issue 23, glTF compression: `info --json` gives every primitive a "compression" field
#     ("none" for all the samples; an addition, info_version stays 1): info_fandisk.json,
#     info_morph.json, info_suzanne.json. Every mesh/scene output is unchanged.
#   All are merged; the manifest was recorded again after them and the list is empty.
#   - issue 22, simplify's flat-array quadric decimater (the fast path of the default options;
#     same collapse rules as the OpenMesh path, different order among equal costs and float
#     heap keys): the simplified meshes and what is built on them differ, at equal quality
#     (two-sided Hausdorff to the input, share of triangles under 30 degrees, old -> new):
#     sm_fandisk.off 0.017 % -> 0.022 %, 66.0 % -> 65.3 %; sm_suzanne.glb 0.563 % both, 51.9 %
#     both; sm_bunny.obj 0.673 % both, 37.2 % -> 37.3 %; im_fandisk.off 53.6 % -> 53.2 %;
#     im_suzanne.glb 38.8 % -> 39.0 %; run_simplify-improve_bunny.obj 1258 -> 1348 faces (the
#     distance cap binds elsewhere), 0.668 % -> 0.672 %, 6.2 % -> 4.4 %; imnp_fandisk.off,
#     run_simplify-improve_suzanne.glb likewise.
#   - issue 23, meshopt filters: `--compress meshopt` now quantises by default (EXPONENTIAL
#     positions and UVs, OCTAHEDRAL normals; --meshopt-*-bits 0 keeps the values exactly) and
#     puts triangles in vertex-cache order. No job here writes meshopt, so no manifest entry
#     changes for it.
#   - issue 22, denoise orders its direct solves by AMD instead of METIS (faster analysis; the
#     factor differs, so the solution differs by rounding): the text outputs of a denoise stage
#     change in the last one or two of 17 digits, Hausdorff distance to the old output at most
#     2.8e-13 in mesh units (dn_border.off; dn_fandisk.off, dn_fandisk_cot.off,
#     run_cleanup_bunny.obj, run_denoise_bunny.obj, run_denoise_suzanne.glb, run_full_cube.off:
#     3.6e-16 to 1.3e-14);
#     run_cleanup_suzanne.glb, where simplify runs after denoise: one vertex moves by 3.6e-5 of the
#     diagonal (mean displacement 1.5e-7 of it, same faces).
#   These are merged too; the manifest was recorded again after them and the list is empty.
#   - issue 21, subdivide keeps the input's hard edges (split normals, faces at more than
#     hard_edge_angle = 30 degrees) as sharp creases: sd_box.glb (BoxTextured, flat-shaded,
#     interpolate level 1) keeps its 12 edges sharp, diagonal growth 48.4 % -> 0 %; with
#     --hard-edge-angle 180 the output is byte-identical to before.
#   - issue 21, samples/pipelines/denoise.json sets max_move 0.01 (no vertex moves further than
#     1 % of its mesh's bounding-box diagonal): run_denoise_suzanne.glb, Hausdorff to the input
#     1.363 % -> 0.99999 %, mean normal error 7.01 -> 6.88 degrees, 8 of 507 vertices limited;
#     run_denoise_bunny.obj and run_denoise_cube.off are unchanged (the cap does not bind).
#   - issue 23, a .glb's JSON chunk is written compact (WriteOptions::pretty now applies to
#     .gltf only): box.glb dn_suzanne.glb im_suzanne.glb run_cleanup_suzanne.glb
#     run_denoise_suzanne.glb run_simplify-improve_suzanne.glb sd_box.glb skin.glb sm_suzanne.glb
#     suzanne_noisy.glb; checked: each one's parsed JSON equals the old one's and its BIN chunk is
#     byte-identical (Suzanne 25 668 -> 24 824 bytes).
#   - issue 23, `info --json` gives meshes placed by a node transform a "world_bounding_box":
#     info_morph.json (AnimatedMorphCube's node rotates and scales it by 100) gains that key only.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
MODE="${1:-}"
MANIFEST="${2:-}"
FM="${3:-$ROOT/build/release/tools/fairmesh}"
EXPECTED_CHANGES=(box.glb dn_suzanne.glb im_suzanne.glb run_cleanup_suzanne.glb
  run_denoise_suzanne.glb run_simplify-improve_suzanne.glb sd_box.glb skin.glb sm_suzanne.glb
  suzanne_noisy.glb info_morph.json)

if [[ "$MODE" != record && "$MODE" != check ]] || [[ -z "$MANIFEST" ]]; then
  sed -n '2,14p' "$0"
  exit 1
fi
[[ -x "$FM" ]] || { echo "golden.sh: $FM is not an executable (build first)" >&2; exit 1; }
FM="$(cd "$(dirname "$FM")" && pwd)/$(basename "$FM")"

if [[ -n "${FAIRMESH_GOLDEN_KEEP:-}" ]]; then
  OUT="$FAIRMESH_GOLDEN_KEEP"
  rm -rf "$OUT"
  mkdir -p "$OUT"
else
  OUT="$(mktemp -d)"
  trap 'rm -rf "$OUT"' EXIT
fi
export OMP_NUM_THREADS=2
# Inputs by relative paths (through a link to the samples), so that reports that echo a path
# are the same in every checkout.
ln -s "$ROOT/samples" "$OUT/samples"
S=samples/data
P=samples/pipelines
LOG="$OUT/golden.log"
: >"$LOG"
failed_jobs=0

# job NAME ARGS...: runs fairmesh ARGS in $OUT; @NAME in ARGS is replaced by $OUT/NAME.
job() {
  local name="$1"
  shift
  local args=()
  for a in "$@"; do args+=("${a//@/$OUT/}"); done
  if ! (cd "$OUT" && "$FM" -q "${args[@]}") >>"$LOG" 2>&1; then
    echo "golden.sh: job $name failed: fairmesh ${args[*]}" >&2
    failed_jobs=$((failed_jobs + 1))
  fi
}

# ---- info / convert / noise / compare (deterministic text outputs are hashed too)
info_json() {
  if (cd "$OUT" && "$FM" -q info "$1" --json) >"$OUT/$2" 2>>"$LOG"; then :; else
    echo "golden.sh: info $1 failed" >&2
    failed_jobs=$((failed_jobs + 1))
  fi
}
info_json "$S/gltf/suzanne_blender341.glb" info_suzanne.json
info_json "$S/meshes/fandisk.off" info_fandisk.json
info_json "$S/gltf/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf" info_morph.json
job convert_box_glb convert "$S/gltf/BoxTextured-glTF/BoxTextured.gltf" @box.glb
job convert_box_embed convert "$S/gltf/BoxTextured-glTF-Binary/BoxTextured.glb" @box_embed.gltf --embed
job convert_skin convert "$S/gltf/simple_skin/simple_skin.gltf" @skin.glb
job convert_fandisk_ply convert "$S/meshes/fandisk.off" @fandisk.ply
job convert_fandisk_ascii convert "$S/meshes/fandisk.off" @fandisk_ascii.ply --ascii
job convert_fandisk_stl convert "$S/meshes/fandisk.off" @fandisk.stl
job convert_bunny_off convert "$S/meshes/bunny_npm.obj" @bunny.off
job convert_suzanne_obj convert "$S/gltf/suzanne_blender341.glb" @suzanne.obj
job noise_fandisk noise "$S/meshes/fandisk.off" @fandisk_noisy.off --sigma 0.3 --seed 7
job noise_suzanne noise "$S/gltf/suzanne_blender341.glb" @suzanne_noisy.glb --sigma 0.2
job noise_border noise "$S/meshes/mesh_with_border.off" @border_noisy.off --sigma 0.2 --keep-boundary
if (cd "$OUT" && "$FM" -q compare "$S/meshes/fandisk.off" fandisk_noisy.off --json --threads 1 \
  | sed -E '/"seconds"|_seconds"/d') >"$OUT/compare_fandisk.json" 2>>"$LOG"; then :; else
  echo "golden.sh: compare failed" >&2
  failed_jobs=$((failed_jobs + 1))
fi

# ---- stages through their subcommands
job denoise_fandisk denoise fandisk_noisy.off @dn_fandisk.off --threads 1
job denoise_fandisk_cot denoise fandisk_noisy.off @dn_fandisk_cot.off --weights cotangent --threads 1
job denoise_suzanne denoise suzanne_noisy.glb @dn_suzanne.glb --strength 0.4 --threads 1
job denoise_border denoise border_noisy.off @dn_border.off --boundary smooth --threads 1
job simplify_fandisk simplify "$S/meshes/fandisk.off" @sm_fandisk.off --ratio 0.2 --threads 1
job simplify_fandisk_q simplify "$S/meshes/fandisk.off" @smq_fandisk.off --ratio 0.1 --quality --improve --threads 1
job simplify_suzanne simplify "$S/gltf/suzanne_blender341.glb" @sm_suzanne.glb --ratio 0.3 --threads 1
job simplify_box_err simplify "$S/gltf/BoxTextured-glTF/BoxTextured.gltf" @sm_box.gltf --error 0.01 --threads 1
job simplify_bunny_faces simplify "$S/meshes/bunny_npm.obj" @sm_bunny.obj --faces 800 --threads 1
job improve_fandisk improve sm_fandisk.off @im_fandisk.off --reference "$S/meshes/fandisk.off" --threads 1
job improve_suzanne improve sm_suzanne.glb @im_suzanne.glb --reference "$S/gltf/suzanne_blender341.glb" --threads 1
job improve_nopolish improve sm_fandisk.off @imnp_fandisk.off --reference "$S/meshes/fandisk.off" --no-polish --threads 1
job subdivide_cube_interp subdivide "$S/meshes/cube_quad.off" @sd_cube.off --levels 2 --mode interpolate --threads 1
job subdivide_cube_limit subdivide "$S/meshes/cube_quad.off" @sd_cube_limit.obj --levels 2 --mode limit --threads 1
job subdivide_torus_approx subdivide "$S/meshes/double-torus-example.off" @sd_torus.off --levels 2 --mode approximate --threads 1
job subdivide_joint_loop subdivide "$S/meshes/joint.off" @sd_joint.ply --levels 1 --mode refined --threads 1
job subdivide_box subdivide "$S/gltf/BoxTextured-glTF/BoxTextured.gltf" @sd_box.glb --levels 1 --mode interpolate --threads 1
job fit_cube fit "$S/meshes/cube_quad.off" "$S/meshes/cube-meshed.off" @fit_cube.off --levels 2 --threads 1

# ---- every sample pipeline, on a glTF and a mesh file
for pipeline in "$OUT/$P"/*.json; do
  pipeline="$P/$(basename "$pipeline")"
  base="$(basename "$pipeline" .json)"
  case "$base" in
  subdivide-fair | full)
    job "run_${base}_cube" run "$pipeline" "$S/meshes/cube_quad.off" "@run_${base}_cube.off" --threads 1
    ;;
  *)
    job "run_${base}_suzanne" run "$pipeline" "$S/gltf/suzanne_blender341.glb" "@run_${base}_suzanne.glb" --threads 1
    job "run_${base}_bunny" run "$pipeline" "$S/meshes/bunny_npm.obj" "@run_${base}_bunny.obj" --threads 1
    ;;
  esac
done
job run_inline run "$S/gltf/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf" @run_inline_morph.gltf \
  --stage denoise:strength=0.5 --stage improve --threads 1
job run_skin run "$S/gltf/simple_skin/simple_skin.gltf" @run_skin.gltf --stage denoise --threads 1

# ---- hash everything written (not the log)
(cd "$OUT" && find . -type f ! -name golden.log ! -name manifest.txt ! -path './samples/*' | sed 's|^\./||' | LC_ALL=C sort | xargs sha256sum) \
  >"$OUT/manifest.txt"

if [[ "$MODE" == record ]]; then
  cp "$OUT/manifest.txt" "$MANIFEST"
  echo "golden.sh: recorded $(wc -l <"$MANIFEST") outputs in $MANIFEST ($failed_jobs failed jobs)"
  [[ $failed_jobs -eq 0 ]] || exit 1
  exit 0
fi

status=0
changed=0
if ! diff <(cat "$MANIFEST") "$OUT/manifest.txt" >"$OUT/diff.txt"; then
  while read -r _ name; do
    expected=0
    for e in "${EXPECTED_CHANGES[@]+"${EXPECTED_CHANGES[@]}"}"; do [[ "$name" == "$e" ]] && expected=1; done
    if [[ $expected -eq 1 ]]; then
      echo "golden.sh: $name changed (expected)"
      changed=$((changed + 1))
    else
      echo "golden.sh: $name differs"
      status=1
    fi
  done < <(grep -E '^[<>]' "$OUT/diff.txt" | sed -E 's/^[<>] //' | sort -u -k2,2)
fi
[[ $failed_jobs -eq 0 ]] || status=1
if [[ $status -eq 0 ]]; then
  echo "golden.sh: $(($(wc -l <"$OUT/manifest.txt") - changed)) outputs byte-identical to $MANIFEST" \
    "($changed changed as expected)"
fi
exit $status
