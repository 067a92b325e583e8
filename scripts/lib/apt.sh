# shellcheck shell=bash
# Sourced by scripts/setup.sh and scripts/fuzz.sh (not run on its own).
#   apt_install_missing PREFIX PACKAGE...
# Installs the Debian packages among PACKAGE... that are not installed yet, and
# nothing else: as root with apt-get, else through passwordless sudo, else it
# prints the one command to run and returns 1. PREFIX starts its messages
# ("setup", "fuzz"). Returns 0 at once when everything is installed. Every step
# checks its own status: callers use `apt_install_missing ... || exit`, where
# `set -e` does not apply inside the function.
apt_install_missing() {
  local prefix=$1
  shift
  local p missing=()
  for p in "$@"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
  ((${#missing[@]})) || return 0
  echo "$prefix: installing ${missing[*]}"
  if [[ $(id -u) -eq 0 ]]; then
    DEBIAN_FRONTEND=noninteractive apt-get update -qq || return
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" || return
  elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then
    sudo apt-get update -qq || return
    sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" || return
  else
    echo "$prefix: missing Debian packages. Run:" >&2
    echo "  sudo apt-get install --no-install-recommends ${missing[*]}" >&2
    return 1
  fi
}
