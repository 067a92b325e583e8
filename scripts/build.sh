#!/usr/bin/env bash
# Configures and builds fairmesh in build/<preset> (default: release).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PRESET="${1:-release}"
JOBS="${FAIRMESH_JOBS:-$(nproc)}"
cmake --preset "$PRESET" -S "$ROOT" >/dev/null
# the build preset names the targets (tsan: only those of the concurrency tests)
cd "$ROOT" && cmake --build --preset "$PRESET" -j "$JOBS"
