#!/usr/bin/env bash
# Builds everything and runs all tests under ctest.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
scripts/setup.sh
scripts/configure.sh
cmake --build build
cd build
# Tests run side by side, one per core (ctest -j; the longest, by their COST property, start first;
# the entries that build in build/ hold RESOURCE_LOCK build_tree). CTEST_JOBS overrides the count.
exec ctest --no-tests=error --output-on-failure -j "${CTEST_JOBS:-$(nproc)}" "$@"   # a filter that selects nothing fails
