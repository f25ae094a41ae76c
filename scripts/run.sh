#!/usr/bin/env bash
# The main job: set up, build, and run it on the built-in default model.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
scripts/setup.sh
scripts/configure.sh
cmake --build build
# The main job: the disturbance scenario on the built-in default model (README.md, hil_bench).
exec build/hil_bench --scenario disturbance --report build/reports/disturbance.json "$@"
