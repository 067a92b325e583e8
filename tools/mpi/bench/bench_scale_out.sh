#!/usr/bin/env bash
# The scale-out simulation of docs/scale-out.md: fairmesh-mpi fair on generated
# grids (1M / 4M / 16M vertices) on N = 1, 2, 4 ranks (oversubscribed on this
# machine's 2 cores), a fixed number of CG iterations each, then the table and
# the extrapolation to 100M vertices on 32 ranks (scale_out_table.py) into
# docs/benchmarks/scale-out.md. Usage:
#   tools/mpi/bench/bench_scale_out.sh [BUILD_DIR]
# FAIRMESH_SCALE_SIDES (default "1000 2000 4000"), FAIRMESH_SCALE_CONVERGED_SIDES (the
# sides solved to the tolerance once, default the same), FAIRMESH_SCALE_RANKS
# ("1 2 4"), FAIRMESH_SCALE_REPEAT (3: runs per configuration, the median is
# quoted), FAIRMESH_SCALE_ITERATIONS (20), FAIRMESH_SCALE_OPERATORS ("assembled
# shell": A^T A assembled, or the matrix-free --matrix-free), FAIRMESH_SCALE_SKIP
# (configurations left out as OPERATOR:SIDE:RANKS, e.g. "assembled:4000:2" where the
# machine's memory does not hold them; the table says which were not run).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
BUILD="${1:-$ROOT/build/release}"
BIN="$BUILD/tools/mpi/fairmesh-mpi"
SIDES="${FAIRMESH_SCALE_SIDES:-1000 2000 4000}"
RANKS="${FAIRMESH_SCALE_RANKS:-1 2 4}"
REPEAT="${FAIRMESH_SCALE_REPEAT:-3}"
ITER="${FAIRMESH_SCALE_ITERATIONS:-20}"
OPERATORS="${FAIRMESH_SCALE_OPERATORS:-assembled shell}"
OUT="$BUILD/scale-out"
mkdir -p "$OUT"
rm -f "$OUT/skipped.txt"
# yield_when_idle: a waiting rank gives its core back (shared or oversubscribed cores)
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1 OMPI_MCA_mpi_yield_when_idle=1
for op in $OPERATORS; do
  flag=""
  [[ "$op" == shell ]] && flag="--matrix-free"
  for side in $SIDES; do
    for np in $RANKS; do
      if [[ " ${FAIRMESH_SCALE_SKIP:-} " == *" $op:$side:$np "* ]]; then
        echo "bench_scale_out: grid ${side}x${side}, $np ranks, $op: skipped (FAIRMESH_SCALE_SKIP)" >&2
        echo "$op $side $np" >> "$OUT/skipped.txt"
        continue
      fi
      for rep in $(seq 1 "$REPEAT"); do
        echo "bench_scale_out: grid ${side}x${side}, $np ranks, $op, run $rep" >&2
        mpirun --oversubscribe --bind-to none -np "$np" "$BIN" fair "grid:${side}x${side}" - \
          --lambda 0.3 --fixed-iterations "$ITER" $flag -q \
          --report "$OUT/grid${side}_np${np}_${op}_r${rep}.json"
      done
    done
  done
done
# one solve to the default tolerance per size: the iteration count does not grow with n
for side in ${FAIRMESH_SCALE_CONVERGED_SIDES:-$SIDES}; do
  mpirun --oversubscribe --bind-to none -np 2 "$BIN" fair "grid:${side}x${side}" - --lambda 0.3 -q \
    --report "$OUT/grid${side}_converged.json"
done
# the Stanford dragon (FAIRMESH_SCALE_DRAGON=path to dragon_vrip.ply.gz, from the Stanford 3D
# Scanning Repository): fairmesh-mpi -np 2 against the library's denoise with a direct
# solve and against `fairmesh denoise` (CG at 1e-6 above 200k vertices), peak memory per rank
if [[ -n "${FAIRMESH_SCALE_DRAGON:-}" ]]; then
  plain=(--normal-guided off --no-preserve-volume --noise-budget 0 --no-normal-displacement
         --no-fold-guard)
  echo "bench_scale_out: dragon" >&2
  /usr/bin/time -f "%e %M" -o "$OUT/dragon_cli.time" "$BUILD/tools/fairmesh" -q denoise \
    "$FAIRMESH_SCALE_DRAGON" "$OUT/dragon_cli.ply" "${plain[@]}"
  /usr/bin/time -f "%e %M" -o "$OUT/dragon_direct.time" "$BUILD/tests/mpi/mpi_testtool" denoise \
    "$FAIRMESH_SCALE_DRAGON" "$OUT/dragon_direct.ply"
  mpirun --oversubscribe --bind-to none -np 2 "$BIN" denoise "$FAIRMESH_SCALE_DRAGON" \
    "$OUT/dragon_mpi.ply" -q --report "$OUT/dragon_np2.json"
  { "$BUILD/tests/mpi/mpi_testtool" compare "$OUT/dragon_direct.ply" "$OUT/dragon_mpi.ply" 1e-7 || true
    "$BUILD/tests/mpi/mpi_testtool" compare "$OUT/dragon_cli.ply" "$OUT/dragon_mpi.ply" 1e-7 || true
    "$BUILD/tests/mpi/mpi_testtool" compare "$OUT/dragon_direct.ply" "$OUT/dragon_cli.ply" 1e-7 || true
  } > "$OUT/dragon_compare.txt"
fi
/usr/bin/python3 "$ROOT/tools/mpi/bench/scale_out_table.py" "$OUT" > "$ROOT/docs/benchmarks/scale-out.md"
echo "bench_scale_out: wrote docs/benchmarks/scale-out.md" >&2
