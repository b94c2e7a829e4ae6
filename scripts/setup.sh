#!/usr/bin/env bash
# Set up everything the project needs on a fresh Debian machine: a libLLVM that Mitsuba's LLVM
# variants can use (>= 16; LLVM 14 and 15 crash them), a virtual environment in .venv, and the
# package with its test dependencies. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

have_llvm() {
  ls /usr/lib/*/libLLVM*.so* /usr/lib/llvm-*/lib/libLLVM*.so* 2>/dev/null \
    | grep -qE 'libLLVM(-|\.so\.)(1[6-9]|[2-9][0-9])'
}
. scripts/apt.sh
if ! have_llvm; then
  apt_install libllvm19 || echo "setup: warning: no libLLVM >= 16 found; install libllvm19 (or any" \
    "LLVM >= 16) and set DRJIT_LIBLLVM_PATH, or use --variant scalar_rgb" >&2
fi

PY=${PYTHON:-python3}
# Debian ships python3's venv (with ensurepip) as a package of its own
if ! command -v "$PY" >/dev/null || ! "$PY" -c "import ensurepip, venv" 2>/dev/null; then
  apt_install python3 python3-venv || { echo "setup: need $PY with its venv module" >&2; exit 1; }
fi
[ -x .venv/bin/python ] || "$PY" -m venv .venv
# pip's build warnings go to a log, shown only if the install fails
if ! .venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test]' > .venv/pip-install.log 2>&1; then
  cat .venv/pip-install.log >&2
  echo "setup: pip install failed (log above, also in .venv/pip-install.log)" >&2
  exit 1
fi
