#!/usr/bin/env bash
# Configures and builds fairmesh in build/<preset> (default: release).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PRESET="${1:-release}"
JOBS="${FAIRMESH_JOBS:-$(nproc)}"
cmake --preset "$PRESET" -S "$ROOT" >/dev/null
cmake --build "$ROOT/build/$PRESET" -j "$JOBS"
