#!/usr/bin/env bash
# Set up and run the test suite (the default run leaves out tests marked slow; add -m "" for all).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export RADIOSITY_PROGRESS=0
.venv/bin/python -m pytest -q "$@"
