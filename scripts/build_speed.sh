#!/usr/bin/env bash
# The two speed builds of the benchmark (docs/speed.md), beside the Release tree build/:
#   build/speed-lto   Release + link-time optimisation (-DAMB_LTO=ON)
#   build/speed-pgo   Release + LTO + profile-guided optimisation: built with -DAMB_PGO=generate,
#                     trained by one short hil_bench_speed run of every configuration (the profile
#                     goes to build/speed-work/pgo/pgo), rebuilt with -DAMB_PGO=use
# then: scripts/bench_speed.sh --build build/speed-lto, scripts/bench_speed.sh --build build/speed-pgo.
# Only hil_bench_speed is built (every executable that links the bench would redo the LTO
# code generation of the Verilated models). Several minutes on 2 cores. Needs scripts/setup.sh.
# The CMake trees are build/speed-work/{lto,pgo}; build/speed-lto and build/speed-pgo hold only the
# finished result (hil_bench_speed and its model/), put in place when that build is complete: a run
# cut short leaves the previous result or none, never the profile-instrumented binary.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
py="$root/.venv/bin/python"
[ -x "$py" ] || { echo "build_speed.sh: $py does not exist: run scripts/setup.sh first" >&2; exit 2; }
lcm_prefix=$("$py" -c 'import lcm,os;print(os.path.dirname(os.path.dirname(lcm.__file__)))')
configure() {  # $1 dir, rest: options
  local dir=$1; shift
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DAMB_LTO=ON -DAMB_TEST_SANITIZE=OFF \
        -DCMAKE_PREFIX_PATH="$lcm_prefix" -DAMB_PYTHON="$py" "$@" >/dev/null
}
publish() {  # $1 CMake tree, $2 result folder: hil_bench_speed + model/, swapped in whole
  local tree=$1 dest=$2
  rm -rf "$dest.new" "$dest.old"
  mkdir -p "$dest.new"
  cp -p "$tree/hil_bench_speed" "$dest.new/"
  cp -pr "$tree/model" "$dest.new/model"
  [ ! -e "$dest" ] || mv "$dest" "$dest.old"
  mv "$dest.new" "$dest"
  rm -rf "$dest.old"
}
for dest in build/speed-lto build/speed-pgo; do   # a CMake tree there is of the old layout, in any state
  [ ! -f "$dest/CMakeCache.txt" ] || rm -rf "$dest"
done

configure build/speed-work/lto -DAMB_PGO=
cmake --build build/speed-work/lto --target hil_bench_speed
publish build/speed-work/lto build/speed-lto
echo "build_speed.sh: build/speed-lto/hil_bench_speed built"

configure build/speed-work/pgo -DAMB_PGO=generate
rm -rf build/speed-work/pgo/pgo
cmake --build build/speed-work/pgo --target hil_bench_speed
build/speed-work/pgo/hil_bench_speed --model build/speed-work/pgo/model --duration 0.02 --runs 1 >/dev/null
echo "build_speed.sh: trained ($(find build/speed-work/pgo/pgo -name '*.gcda' | wc -l) profiles)"
configure build/speed-work/pgo -DAMB_PGO=use
cmake --build build/speed-work/pgo --target hil_bench_speed
publish build/speed-work/pgo build/speed-pgo
echo "build_speed.sh: build/speed-pgo/hil_bench_speed built with the profile"
