#!/bin/sh
# Runs tests/blender/test_addon.py in a headless Blender with the add-on zip.
#   run_blender_test.sh ZIP
# Exits 77 (CTest: skipped) when Blender is not installed or
# FAIRMESH_NO_BLENDER=1. $BLENDER overrides
# the executable. Blender's user folders are redirected into the build tree
# ($BLENDER_USER_SCRIPTS, $BLENDER_USER_CONFIG, set by CTest) so installing the
# add-on never touches the user's own Blender set-up.
set -u
if [ "${FAIRMESH_NO_BLENDER:-0}" = 1 ]; then
  echo "SKIP: FAIRMESH_NO_BLENDER=1 (the Blender add-on test is opted out)"
  exit 77
fi
BLENDER="${BLENDER:-blender}"
if ! command -v "$BLENDER" >/dev/null 2>&1; then
  echo "SKIP: '$BLENDER' not found (apt-get install blender python3-numpy)"
  exit 77
fi
here="$(cd "$(dirname "$0")" && pwd)"
exec "$BLENDER" -b --factory-startup -noaudio --python-exit-code 1 \
  --python "$here/test_addon.py" -- "$@"
