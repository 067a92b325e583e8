#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan; build/fuzz) and runs each
# for a bounded time. Opt-in: installs clang and its runtimes when missing,
# which scripts/setup.sh does not.
#   scripts/fuzz.sh [SECONDS] [TARGET...]   default: 60 s each, every target
#   FAIRMESH_FUZZ_FLAGS="-len_control=0" scripts/fuzz.sh ...   extra libFuzzer flags
# Targets: gltf obj ply off stl pipeline. Each runs on its working corpus in
# build/fuzz/corpus/TARGET (seeded from tests/fuzz/seeds, samples/data and
# tests/data, kept between runs); crashes, leaks, timeouts and out-of-memory
# inputs land in build/fuzz/artifacts/TARGET/. Copy one into
# tests/data/regressions/TARGET/ to make the test suite replay it.
# Exits non-zero if any target found a problem.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SECONDS_EACH="${1:-60}"
shift || true
TARGETS=("$@")
((${#TARGETS[@]})) || TARGETS=(gltf obj ply off stl pipeline)
JOBS="${FAIRMESH_JOBS:-2}"

# ------------------------------------------------------------------ tools
# shellcheck source-path=SCRIPTDIR source=lib/apt.sh
source "$ROOT/scripts/lib/apt.sh"
apt_install_missing fuzz clang-14 libclang-rt-14-dev libomp-14-dev || exit
"$ROOT/scripts/setup.sh"

# ------------------------------------------------------------------ build
# ccache when installed (the sanitizer build compiles every library source).
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
(cd "$ROOT" && cmake --preset fuzz "${launcher[@]}" >/dev/null)
targets=()
for t in "${TARGETS[@]}"; do targets+=("fuzz_$t"); done
cmake --build "$ROOT/build/fuzz" -j "$JOBS" --target "${targets[@]}"

# ------------------------------------------------------------------ seeds
seed_files() {  # target -> seed files (one per line)
  local t=$1
  find "$ROOT/tests/fuzz/seeds/$t" -type f
  case $t in
    gltf)
      find "$ROOT/samples/data/gltf" "$ROOT/tests/data/gltf-bad" -type f \( -name '*.glb' -o -name '*.gltf' \)
      ;;
    obj | off | ply | stl)
      # small files only: libFuzzer's input size limit follows the largest seed
      find "$ROOT/samples/data/meshes" "$ROOT/tests/data/meshes" -type f -name "*.$t" -size -40k
      ;;
  esac
  [[ -d "$ROOT/tests/data/regressions/$t" ]] && find "$ROOT/tests/data/regressions/$t" -type f
  return 0
}

dict_of() {
  case $1 in
    gltf) echo "$ROOT/tests/fuzz/gltf.dict" ;;
    pipeline) echo "$ROOT/tests/fuzz/pipeline.dict" ;;
    *) echo "$ROOT/tests/fuzz/meshfile.dict" ;;
  esac
}

# ------------------------------------------------------------------ run
status=0
summary=()
for t in "${TARGETS[@]}"; do
  corpus="$ROOT/build/fuzz/corpus/$t"
  artifacts="$ROOT/build/fuzz/artifacts/$t"
  mkdir -p "$corpus" "$artifacts" "$ROOT/build/fuzz/tmp"
  while IFS= read -r f; do cp -n "$f" "$corpus/seed-$(basename "$f")" 2>/dev/null || true; done < <(seed_files "$t")
  log="$ROOT/build/fuzz/$t.log"
  echo "== fuzz_$t for ${SECONDS_EACH}s (log: $log)"
  set +e
  # -rss_limit_mb / -malloc_limit_mb: an input that makes a reader allocate
  # more than 2 GiB is a finding (ReadOptions::max_elements and size checks
  # must stop it first). -timeout: an input that takes over 10 s is a hang.
  # One in-process worker (no -jobs/-workers): the machine is shared.
  cmd=("$ROOT/build/fuzz/tests/fuzz/fuzz_$t" "$corpus"
    -dict="$(dict_of "$t")" -max_total_time="$SECONDS_EACH" -timeout=10
    -rss_limit_mb=2048 -malloc_limit_mb=2048 -max_len=65536 -print_final_stats=1
    -artifact_prefix="$artifacts/")
  # FAIRMESH_FUZZ_FLAGS: more libFuzzer flags, e.g. "-len_control=0" to try
  # long inputs from the start (word-split on purpose).
  # shellcheck disable=SC2206
  cmd+=(${FAIRMESH_FUZZ_FLAGS:-})
  { echo "# $(date -u +%FT%TZ) TMPDIR=$ROOT/build/fuzz/tmp ${cmd[*]}"; } >"$log"
  TMPDIR="$ROOT/build/fuzz/tmp" "${cmd[@]}" >>"$log" 2>&1 < /dev/null
  rc=$?
  set -e
  # Seconds actually run: libFuzzer's "Done N runs in S second(s)", absent when
  # it stopped at a finding.
  ran=$(grep -o 'Done [0-9]* runs in [0-9]* second' "$log" | grep -o 'in [0-9]*' | grep -o '[0-9]*' || true)
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' || true)
  cov=$(grep -o 'cov: [0-9]* ft: [0-9]*' "$log" | tail -1 || true)
  files=$(find "$corpus" -type f | wc -l)
  line="fuzz_$t: ${ran:-?}s of ${SECONDS_EACH}s, ${execs:-?} execs, ${rate:-?} exec/s, ${cov:-cov: ?}, corpus $files"
  if ((rc != 0)); then
    line+=" -- FOUND A PROBLEM (exit $rc), see $log and $artifacts/"
    status=1
  fi
  summary+=("$line")
  echo "$line"
done
echo "== summary"
printf '%s\n' "${summary[@]}"
exit $status
