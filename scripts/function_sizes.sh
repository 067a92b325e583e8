#!/usr/bin/env bash
# Lists the functions of lib/src (or of the files given) longer than a line limit, as clang-tidy's
# readability-function-size counts them (lines of the body, lambdas included).
#   scripts/function_sizes.sh [--limit N] [--build DIR] [FILE...]     (default: 150, build/release)
# Exits 1 when a function is over the limit. Needs a configured build (compile_commands.json).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
LIMIT=150
BUILD="$ROOT/build/release"
files=()
while [[ $# -gt 0 ]]; do
  case "$1" in
  --limit) LIMIT="$2"; shift 2 ;;
  --build) BUILD="$2"; shift 2 ;;
  -h | --help) sed -n '2,6p' "$0"; exit 0 ;;
  *) files+=("$1"); shift ;;
  esac
done
[[ -f "$BUILD/compile_commands.json" ]] || { echo "function_sizes.sh: configure $BUILD first" >&2; exit 2; }
if [[ ${#files[@]} -eq 0 ]]; then
  mapfile -t files < <(cd "$ROOT" && git ls-files 'lib/src/*.cpp' | sed "s|^|$ROOT/|")
fi
config="{Checks: '-*,readability-function-size', CheckOptions: [{key: readability-function-size.LineThreshold, value: '$LIMIT'}]}"
out="$(printf '%s\n' "${files[@]}" | xargs -P "$(nproc)" -n 4 clang-tidy -p "$BUILD" --quiet \
  --config="$config" 2>/dev/null | grep -A3 "readability-function-size" | grep -E "warning:|note:" || true)"
if [[ -z "$out" ]]; then
  echo "function_sizes.sh: no function over $LIMIT lines in ${#files[@]} file(s)"
  exit 0
fi
echo "$out" | sed -E "s|$ROOT/||" | awk '/warning:/{w=$0} /note:.*lines/{print w " -- " $0}' |
  sed -E 's/: warning: function (.*) exceeds recommended size\/complexity thresholds.*-- .*note: ([0-9]+) lines including.*/: \1 \2 lines/' | sort -t' ' -k3 -rn
exit 1
