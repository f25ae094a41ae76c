#!/usr/bin/env bash
# Configures the CMake build in build/ (Release by default: Verilated models at -O0 run 15x slower).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
lcm_prefix=$(.venv/bin/python -c 'import lcm,os;print(os.path.dirname(os.path.dirname(lcm.__file__)))')
if [ ! -f build/CMakeCache.txt ]; then
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}" \
        -DCMAKE_PREFIX_PATH="$lcm_prefix" -DAMB_PYTHON="$root/.venv/bin/python" >/dev/null
fi
