#!/usr/bin/env bash
# Set up, lint (ruff) and run the test suite (the default run leaves out tests marked slow; add -m ""
# for all).
# Also installs Debian's chromium for the test that opens a comparison report in a browser.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# the report test opens report.html in headless Chromium (Debian's chromium package)
. scripts/apt.sh
command -v chromium >/dev/null || apt_install chromium || true
export RADIOSITY_PROGRESS=0
export RADIOSITY_REQUIRE_BROWSER=1
# lint first (seconds): the configuration is in pyproject.toml
.venv/bin/ruff check .
# two processes (pytest-xdist), each test file whole in one of them (its module fixtures built once);
# RADIOSITY_TEST_WORKERS=0 runs in this process alone
.venv/bin/python -m pytest -q -n "${RADIOSITY_TEST_WORKERS:-2}" --dist loadfile "$@"
