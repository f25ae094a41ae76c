#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz_libfuzzer with clang and runs each for a bounded
# number of executions (the ctest entry fuzz.libfuzzer; docs/guarantees.md has the longer run).
#
#   run_fuzz.sh --build DIR --model DIR --contract DIR [--cxx clang++] [--scale X] [--only TARGET]
#
# --contract: the folder with the generated amb_contract.h (<main build>/contract, written when
# the main build is configured from config/hardware.toml).
#
# Seeds: the target's file from the generated model (--model, copied at run time) and the inputs
# kept in tests/fuzz_libfuzzer/corpus/<target>/ (small seeds and every crash found, as a
# regression input). Prints per target: executions, coverage (edges, features), corpus size,
# seconds; fails on any crash, leak, sanitizer report or timeout (the input is kept under
# DIR/artifacts/: add it to corpus/<target>/ once fixed), and when fewer than 10^5 executions
# ran in total. --scale multiplies every budget (e.g. --scale 100 for a longer run).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build="" model="" contract="" cxx=clang++ scale=1 only=""
while [ $# -gt 0 ]; do
  case $1 in
    --build) build=$2; shift 2 ;;
    --model) model=$2; shift 2 ;;
    --contract) contract=$2; shift 2 ;;
    --cxx) cxx=$2; shift 2 ;;
    --scale) scale=$2; shift 2 ;;
    --only) only=$2; shift 2 ;;
    *) echo "run_fuzz.sh: error: unknown argument $1 (see the header of $0)" >&2; exit 2 ;;
  esac
done
[ -n "$build" ] && [ -n "$model" ] && [ -n "$contract" ] ||
  { echo "run_fuzz.sh: error: --build DIR, --model DIR and --contract DIR are required" >&2; exit 2; }
[ -s "$contract/amb_contract.h" ] ||
  { echo "run_fuzz.sh: error: $contract/amb_contract.h missing (configure the main build: scripts/configure.sh)" >&2; exit 2; }
command -v "$cxx" >/dev/null || { echo "run_fuzz.sh: error: no $cxx (install Debian's clang: scripts/setup.sh)" >&2; exit 2; }

# target  model file (seed)  budget: executions (runs) and a time cap (s). The JSON loaders read
# the whole model (plant.json + the 800 kB force_field.json, or controller.json + actuator.json)
# each execution: seconds, not executions, bound them; the .memh readers carry the count.
targets=(
  "plant_json            plant.json                              1000000  10"
  "force_field_json      force_field.json                        1000000  10"
  "bench_plant_json      bench_plant.json                        1000000  10"
  "controller_json       controller.json                         1000000  10"
  "actuator_json         actuator.json                           1000000  10"
  "program_memh          plant_emulator/lanes1/prog_lane0.memh   50000    600"
  "interp_memh           interp/bilinear/rows_even.memh          50000    600"
)
minimum_total=100000

for t in "${targets[@]}"; do
  read -r _ file _ <<<"$t"
  [ -s "$model/$file" ] || { echo "run_fuzz.sh: error: $model/$file missing or empty (build the model: cmake --build <build> --target model)" >&2; exit 2; }
done

export AMB_MODEL_DIR=$model
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER="$cxx" -DAMB_CONTRACT_DIR="$(cd "$contract" && pwd)" >"$build.configure.log" 2>&1 ||
  { tail -20 "$build.configure.log"; echo "run_fuzz.sh: error: configuring the clang build failed" >&2; exit 1; }
cmake --build "$build" -j2 >"$build.build.log" 2>&1 ||
  { tail -30 "$build.build.log"; echo "run_fuzz.sh: error: building the fuzz targets failed" >&2; exit 1; }

mkdir -p "$build/artifacts"
printf '%-18s %12s %8s %8s %7s %7s  %s\n' target executions cov ft corpus seconds result
total=0 status=0
for t in "${targets[@]}"; do
  read -r name file runs cap <<<"$t"
  [ -z "$only" ] || [ "$only" = "$name" ] || continue
  runs=$(awk -v r="$runs" -v s="$scale" 'BEGIN { printf "%d", r * s }')
  cap=$(awk -v r="$cap" -v s="$scale" 'BEGIN { printf "%d", r * s }')
  seed="$build/seed/$name" work="$build/corpus/$name"
  rm -rf "$seed" && mkdir -p "$seed" "$work"
  if [ "$name" = interp_memh ]; then   # first byte: 0 = bilinear rows_even, 1 = quadratic geometry
    { printf '\0'; cat "$model/interp/bilinear/rows_even.memh"; } >"$seed/bilinear_rows_even"
    { printf '\1'; cat "$model/interp/quadratic/geometry.memh"; } >"$seed/quadratic_geometry"
  else
    cp "$model/$file" "$seed/model_$(basename "$file")"
  fi
  dirs=("$work" "$seed")
  [ -d "$here/corpus/$name" ] && dirs+=("$here/corpus/$name")
  log="$build/$name.log"
  start=$(date +%s.%N)
  rc=0
  "$build/fuzz_$name" -runs="$runs" -max_total_time="$cap" -timeout=20 -rss_limit_mb=3072 -malloc_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$build/artifacts/${name}-" "${dirs[@]}" >"$log" 2>&1 || rc=$?
  secs=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  execs=$(awk '/stat::number_of_executed_units/ { n = $NF } END { print n + 0 }' "$log")
  last=$(grep -E '#[0-9]+.*cov: ' "$log" | tail -1 || true)
  cov=$(sed -nE 's/.* cov: ([0-9]+).*/\1/p' <<<"$last"); ft=$(sed -nE 's/.* ft: ([0-9]+).*/\1/p' <<<"$last")
  corp=$(sed -nE 's/.* corp: ([0-9]+).*/\1/p' <<<"$last")
  result=ok
  if [ "$rc" -ne 0 ]; then
    result="FAILED (exit $rc)"; status=1
  fi
  total=$((total + execs))
  printf '%-18s %12d %8s %8s %7s %7s  %s\n' "$name" "$execs" "${cov:-?}" "${ft:-?}" "${corp:-?}" "$secs" "$result"
  if [ "$rc" -ne 0 ]; then
    echo "---- $name: the end of $log"; tail -40 "$log"
    echo "---- $name: the input is under $build/artifacts/; once fixed, add it to $here/corpus/$name/"
  fi
done
echo "run_fuzz.sh: $total executions in total (at least $minimum_total at --scale 1)"
if [ -z "$only" ] && awk -v t="$total" -v m="$minimum_total" -v s="$scale" 'BEGIN { exit !(s >= 1 && t < m) }'; then
  echo "run_fuzz.sh: error: only $total executions (fewer than $minimum_total): raise the budgets" >&2
  status=1
fi
exit $status
