# Sourced by the set-up scripts: apt_install PKG... installs Debian packages as root or through
# sudo; without apt-get or the rights to use it, it says so and returns 1.
apt_install() {
  if ! command -v apt-get >/dev/null; then
    echo "setup: cannot install $* (no apt-get here)" >&2
    return 1
  fi
  local run=()
  if [ "$(id -u)" != 0 ]; then
    if ! command -v sudo >/dev/null; then
      echo "setup: cannot install $* (not root and no sudo)" >&2
      return 1
    fi
    run=(sudo)
  fi
  echo "setup: installing $*"
  ${run[@]+"${run[@]}"} apt-get update -qq && ${run[@]+"${run[@]}"} env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}
