#!/usr/bin/env bash
# Builds everything and runs all tests under ctest.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
scripts/setup.sh
scripts/configure.sh
cmake --build build
cd build
exec ctest --output-on-failure "$@"
