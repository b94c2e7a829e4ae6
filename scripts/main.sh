#!/usr/bin/env bash
# The main job: set up, solve the Vega room with hierarchical radiosity, and show where the
# solution and its committed path-traced reference are.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/radiosity preview vega-room
.venv/bin/radiosity solve vega-room --out out/vega-room
