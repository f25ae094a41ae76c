#!/usr/bin/env bash
# The main job: set up, build, and run it on the built-in default model.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
scripts/setup.sh
scripts/configure.sh
cmake --build build
# Until the bench exists (issue 5) the main job is the model report.
exec .venv/bin/python -m gen report --model build/model "$@"
