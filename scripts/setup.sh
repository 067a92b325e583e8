#!/usr/bin/env bash
# Installs what fairmesh needs to build and test, and nothing that is already
# there. Idempotent. Debian 12 packages via apt (as root, or prints the one
# command to run), and the Khronos glTF validator from npm into .tools/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source-path=SCRIPTDIR source=lib/apt.sh
source "$ROOT/scripts/lib/apt.sh"

PACKAGES=(
  build-essential cmake ninja-build pkg-config ccache
  libeigen3-dev libopenmesh-dev libosd-dev libtinygltf-dev libstb-dev
  libsuitesparse-dev libmetis-dev libopenblas-dev
  doctest-dev libcli11-dev nlohmann-json3-dev libfast-float-dev zlib1g-dev
  # the Python module (python/) and its pytest tests (tests/python)
  python3-dev pybind11-dev python3-numpy python3-scipy python3-pytest
  # fairmesh-mpi, the distributed solve (docs/scale-out.md)
  petsc-dev openmpi-bin libopenmpi-dev
  libdraco-dev draco libmeshoptimizer-dev gltfpack
)
# Blender (headless) and numpy run the Blender add-on tests (tests/blender). On
# Debian 12 this is ~124 packages / 79 MB download, ~4.5 minutes of apt on 2
# cores (apt-get update 14 s, install 255 s), at most 631 MiB installed; the
# test itself takes ~30 s (docs/blender.md). FAIRMESH_NO_BLENDER=1 skips the
# install, and the Blender test then reports "skipped".
if [[ "${FAIRMESH_NO_BLENDER:-0}" != 1 ]]; then
  PACKAGES+=(blender python3-numpy)
fi
# Chromium (headless) opens the HTML reports in the test report.html_chromium
# (docs/report.md); FAIRMESH_NO_CHROMIUM=1 skips it, and the test then reports
# "skipped". scripts/make_pictures.sh (the README's pictures, not a test) also
# needs gltfpack (Debian package gltfpack), which is not installed here.
if [[ "${FAIRMESH_NO_CHROMIUM:-0}" != 1 ]]; then
  PACKAGES+=(chromium)
fi
# Node.js and npm run the glTF validator. A machine may already have Node.js from
# another source (e.g. nodesource, whose nodejs package conflicts with Debian's
# npm): only ask for Debian's packages when the commands are missing.
if ! command -v npm >/dev/null 2>&1; then
  PACKAGES+=(nodejs npm)
fi

apt_install_missing setup "${PACKAGES[@]}" || exit

# Khronos glTF validator (used by the tests to validate every glTF we write).
VALIDATOR_DIR="$ROOT/.tools/gltf-validator"
if [[ ! -f "$VALIDATOR_DIR/node_modules/gltf-validator/package.json" ]]; then
  if command -v npm >/dev/null; then
    echo "setup: installing gltf-validator into .tools/"
    mkdir -p "$VALIDATOR_DIR"
    (cd "$VALIDATOR_DIR" && { [[ -f package.json ]] || echo '{"private": true}' > package.json; } &&
      npm install --no-audit --no-fund --loglevel=error gltf-validator@2.0.0-dev.3.10) ||
      echo "setup: warning: could not install gltf-validator; validator tests will be skipped" >&2
  fi
fi
