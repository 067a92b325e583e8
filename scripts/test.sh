#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test with CTest.
#   scripts/test.sh           release build + all tests
#   scripts/test.sh --asan    the same under AddressSanitizer + UBSan (build/asan)
#   scripts/test.sh --tsan    the concurrency tests of the C API and the Python module under
#                             ThreadSanitizer (build/tsan: the library, test_c_api, the module)
# Exits non-zero on any failure.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PRESET=release
for arg in "$@"; do
  case "$arg" in
    --asan) PRESET=asan ;;
    --tsan) PRESET=tsan ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) echo "test.sh: unknown option $arg" >&2; exit 1 ;;
  esac
done
"$ROOT/scripts/setup.sh"
"$ROOT/scripts/build.sh" "$PRESET"
export FAIRMESH_GLTF_VALIDATOR="$ROOT/.tools/gltf-validator/node_modules/gltf-validator"
ctest --preset "$PRESET" --test-dir "$ROOT/build/$PRESET" -j "$(nproc)"
