#!/usr/bin/env bash
# Set up and run the test suite (the default run leaves out tests marked slow; add -m "" for all).
# Also installs Debian's chromium for the test that opens a comparison report in a browser.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# the report test opens report.html in headless Chromium (Debian's chromium package)
if ! command -v chromium >/dev/null && command -v apt-get >/dev/null; then
  if [ "$(id -u)" = 0 ]; then
    echo "test: installing chromium (for the report's browser test)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  elif command -v sudo >/dev/null; then
    sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  fi
fi
export RADIOSITY_PROGRESS=0
export RADIOSITY_REQUIRE_BROWSER=1
.venv/bin/python -m pytest -q "$@"
