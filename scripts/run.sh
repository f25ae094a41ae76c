#!/usr/bin/env bash
# The main job: set up, build, and run it on the built-in default model.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
scripts/setup.sh
scripts/configure.sh
cmake --build build
# The main job: the disturbance scenario on the built-in default model (README.md), its report and
# CSV in build/reports/, then the Fig. 6-style plots of the run in build/reports/plots/. The
# bench's exit code is the job's (the plots are drawn whenever a CSV was written).
mkdir -p build/reports
status=0
build/hil_bench --scenario disturbance --report build/reports/disturbance.json \
  --csv build/reports/disturbance.csv "$@" || status=$?
if [ -s build/reports/disturbance.csv ]; then
  .venv/bin/python scripts/plot_run.py build/reports/disturbance.csv --report build/reports/disturbance.json \
    --out build/reports/plots || { [ "$status" -ne 0 ] || status=1; }
fi
exit "$status"
