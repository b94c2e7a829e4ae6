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
if ! have_llvm; then
  if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
    echo "setup: installing libllvm19 (Mitsuba's LLVM variants need LLVM >= 16)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libllvm19 >/dev/null
  elif command -v sudo >/dev/null && command -v apt-get >/dev/null; then
    sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libllvm19 >/dev/null
  else
    echo "setup: warning: no libLLVM >= 16 found and cannot install one; install libllvm19 (or any" \
         "LLVM >= 16) and set DRJIT_LIBLLVM_PATH, or use --variant scalar_rgb" >&2
  fi
fi

PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
# pip's build warnings go to a log, shown only if the install fails
if ! .venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test]' > .venv/pip-install.log 2>&1; then
  cat .venv/pip-install.log >&2
  echo "setup: pip install failed (log above, also in .venv/pip-install.log)" >&2
  exit 1
fi
