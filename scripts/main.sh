#!/usr/bin/env bash
# The main job: set up, then compare every meshing variant on the Vega room against its committed
# path-traced reference; the report is out/compare-vega-room/report.html (also .md and .json).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/radiosity compare vega-room --out out/compare-vega-room "$@"
