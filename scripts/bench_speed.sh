#!/usr/bin/env bash
# The benchmark of the bench (docs/speed.md). Not a test: it times things.
#   scripts/bench_speed.sh [--duration S] [--runs N] [--samples K] [--callgrind] [--build DIR]
# 1. build/hil_bench_speed: the disturbance scenario, HDL in the loop, S simulated seconds, N runs
#    of each configuration (clock by clock, idle skipped, idle skipped + 4 MAC lanes, and that with
#    the plant's transition step instead of RK4), medians of clocks/s, real-time factor, plant cost
#    per step and the wall-time shares; RK4 and transition side by side.
# 2. The Icarus peer: the ADC words of the first K samples of a bench run (clock by clock) are
#    replayed into the same controller HDL under iverilog -g2012 / vvp; the DAC writes of both
#    simulators must be the same (same clocks, same words); the Icarus rate is timed (the run
#    of K samples minus a run of 1 sample: start-up and table loading left out) and divided
#    into the Verilator clock-by-clock rate measured in step 1.
# 3. The plant emulator on the chip (hil_bench --plant emulator, hdl/hil_top.sv) beside the C++
#    plant (--plant reduced, the same controller HDL clock by clock): the disturbance scenario,
#    --noise off, S simulated seconds each, in the same run: real-time factor and clocks/s.
# 4. --callgrind: instructions per simulated clock (valgrind --tool=callgrind; the difference of
#    a 10 ms and a 5 ms run, so start-up cancels), per configuration, and of both plants of 3
#    (a 20 ms and a 10 ms run).
#    Does not drift with load.
# Output: the tables on stdout and DIR/reports/bench_speed.json.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build="$root/build"
duration=0.1
runs=5
samples=20
callgrind=0
while [ $# -gt 0 ]; do
  case "$1" in --duration|--runs|--samples|--build) [ $# -ge 2 ] || { echo "bench_speed.sh: $1 needs a value (see --help)" >&2; exit 2; } ;; esac
  case "$1" in
    --duration) duration="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --samples) samples="$2"; shift 2 ;;
    --callgrind) callgrind=1; shift ;;
    --build) build=$(cd "$2" 2>/dev/null && pwd) || { echo "$(basename "$0"): --build $2: not a folder" >&2; exit 2; }; shift 2 ;;
    -h|--help) sed -n 2,19p "$0"; exit 0 ;;
    *) echo "bench_speed.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
# The numbers as the options take them: one line and exit 2 otherwise (hil_bench_speed checks the ranges).
[[ "$duration" =~ ^([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?$ ]] ||
  { echo "bench_speed.sh: --duration '$duration': not a number of seconds (e.g. 0.1)" >&2; exit 2; }
for opt in runs samples; do
  [[ "${!opt}" =~ ^[1-9][0-9]{0,5}$ ]] ||
    { echo "bench_speed.sh: --$opt '${!opt}': not a whole number in [1, 999999]" >&2; exit 2; }
done
speed="$build/hil_bench_speed"
if [ ! -x "$speed" ]; then
  # A speed-build result folder (build/speed-lto, -pgo) is made by build_speed.sh, not by CMake.
  if [ -f "$build/CMakeCache.txt" ]; then
    echo "bench_speed.sh: $speed is missing (cmake --build $build --target hil_bench_speed)" >&2
  else
    echo "bench_speed.sh: $speed is missing ($build is not a CMake build folder: scripts/build_speed.sh makes build/speed-lto and build/speed-pgo)" >&2
  fi
  exit 2
fi
command -v iverilog >/dev/null || { echo "bench_speed.sh: iverilog is missing (apt-get install iverilog)" >&2; exit 2; }
model="$build/model"
reports="$build/reports"
work="$reports/bench_speed.d"
mkdir -p "$work"

echo "load before: $(uptime | sed 's/.*load average: //') (2 cores; benchmark when it is low)"
"$speed" --model "$model" --duration "$duration" --runs "$runs" --json "$work/verilator.json"

# ---- Icarus peer
"$speed" --model "$model" --record "$work" --samples "$samples"
variant=flexible_balanced
controller_sources_text=$(cd "$root" && .venv/bin/python -m gen.hdl_sources amb_controller)  # hdl/sources.json
mapfile -t controller_sources <<< "$controller_sources_text"
iverilog -g2012 -o "$work/replay.vvp" -s amb_controller_replay_tb \
  -Pamb_controller_replay_tb.PROG_PREFIX="\"$model/controller/$variant/lanes1/prog_lane\"" \
  "${controller_sources[@]}" "$root/tests/bench_speed/amb_controller_replay_tb.sv"
replay() {  # $1 samples, $2 output -> wall seconds on stdout
  local t0 t1
  t0=$(date +%s.%N)
  vvp -n "$work/replay.vvp" +adc="$work/adc.memh" +dac="$2" +samples="$1" \
      +interp_bilinear_dir="$model/interp/bilinear" +interp_quadratic_dir="$model/interp/quadratic" >/dev/null
  t1=$(date +%s.%N)
  echo "$t1 - $t0" | bc -l
}
t_one=$(replay 1 "$work/dac_icarus_1.txt")
t_all=$(replay "$samples" "$work/dac_icarus.txt")
if cmp -s "$work/dac_icarus.txt" "$work/dac_verilator.txt"; then
  same=true
else
  same=false
fi
writes=$(wc -l < "$work/dac_verilator.txt")

# ---- the plant emulator beside the C++ plant (hil_bench, the same controller HDL, every clock)
bench="$build/hil_bench"
[ -x "$bench" ] || { echo "bench_speed.sh: $bench is missing (cmake --build $build --target hil_bench)" >&2; exit 2; }
plant_run() {  # $1 plant, $2 duration, $3 report
  "$bench" --scenario disturbance --noise off --no-skip-idle --plant "$1" --duration "$2" --model "$model" \
    --report "$3" >/dev/null
}
for p in emulator reduced; do plant_run "$p" "$duration" "$work/plant_$p.json"; done
"$root/.venv/bin/python" - "$work/plant_emulator.json" "$work/plant_reduced.json" <<'PY'
import json, sys
e, r = (json.load(open(f)) for f in sys.argv[1:3])
for name, x in (("--plant emulator", e), ("--plant reduced", r)):
    print(f"{name:17s} real-time factor {x['real_time_factor']:.4g}, {x['clocks_per_s']:.4g} clocks/s "
          f"({x['simulated_s']:g} s simulated)")
print(f"emulator / C++ plant wall time: {e['wall_s'] / r['wall_s']:.2f}x")
PY

cg_json="null"
if [ "$callgrind" = 1 ]; then
  command -v valgrind >/dev/null || { echo "bench_speed.sh: valgrind is missing" >&2; exit 2; }
  cg_json="{"
  sep=""
  for cfg in cycle skip skip_lanes4 skip_lanes4_transition; do
    ir=()
    for d in 0.005 0.01; do
      out="$work/callgrind.$cfg.$d.out"
      valgrind --tool=callgrind --callgrind-out-file="$out" "$speed" --model "$model" --configs "$cfg" \
        --runs 1 --duration "$d" >/dev/null 2>"$work/callgrind.$cfg.$d.log"
      ir+=("$(grep -E '^summary:' "$out" | awk '{print $2}')")
    done
    per_clock=$(echo "(${ir[1]} - ${ir[0]}) / 500000" | bc -l)
    printf "callgrind %-22s %.1f instructions per simulated clock\n" "$cfg" "$per_clock"
    cg_json="$cg_json$sep\"$cfg\": $per_clock"
    sep=", "
  done
  for p in emulator reduced; do   # 10 ms and 20 ms: the disturbance scenario's step is at 5 ms
    ir=()
    for d in 0.01 0.02; do
      out="$work/callgrind.plant_$p.$d.out"
      valgrind --tool=callgrind --callgrind-out-file="$out" "$bench" --scenario disturbance --noise off \
        --no-skip-idle --plant "$p" --duration "$d" --model "$model" >/dev/null 2>"$work/callgrind.plant_$p.$d.log"
      ir+=("$(grep -E '^summary:' "$out" | awk '{print $2}')")
    done
    per_clock=$(echo "(${ir[1]} - ${ir[0]}) / 1000000" | bc -l)
    printf "callgrind %-22s %.1f instructions per simulated clock\n" "plant_$p" "$per_clock"
    cg_json="$cg_json$sep\"plant_$p\": $per_clock"
  done
  cg_json="$cg_json}"
fi

"$root/.venv/bin/python" - "$work/verilator.json" "$t_one" "$t_all" "$samples" "$same" "$writes" "$cg_json" \
    "$reports/bench_speed.json" "$(uptime | sed 's/.*load average: //')" <<'PY'
import json, sys
ver = json.load(open(sys.argv[1]))
t_one, t_all, samples = float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
same, writes = sys.argv[5] == "true", int(sys.argv[6])
clocks = (samples - 1) * 5000
icarus = clocks / max(t_all - t_one, 1e-9)
by_clock = ver["configs"]["cycle"]["clocks_per_s"]
print(f"Icarus (vvp): {icarus:.4g} clocks/s over {samples} recorded samples; "
      f"DAC writes {'identical' if same else 'DIFFERENT'} ({writes} writes)")
print(f"Verilator clock by clock / Icarus: {by_clock / icarus:.0f}x")
for name, c in ver["configs"].items():
    print(f"  {name:12s} / Icarus: {c['clocks_per_s'] / icarus:.0f}x")
out = dict(ver)
out["icarus"] = {"clocks_per_s": icarus, "samples": samples, "dac_writes": writes, "dac_identical": same,
                 "verilator_cycle_over_icarus": by_clock / icarus,
                 "verilator_over_icarus": {name: c["clocks_per_s"] / icarus for name, c in ver["configs"].items()}}
out["callgrind_instructions_per_clock"] = json.loads(sys.argv[7])
plants = {}
for p in ("emulator", "reduced"):
    x = json.load(open(sys.argv[8].replace("bench_speed.json", f"bench_speed.d/plant_{p}.json")))
    plants[p] = {k: x[k] for k in ("real_time_factor", "clocks_per_s", "wall_s", "simulated_s")}
out["plants"] = plants
out["load_after"] = sys.argv[9]
json.dump(out, open(sys.argv[8], "w"), indent=2)
print(f"load after: {sys.argv[9]}; written {sys.argv[8]}")
sys.exit(0 if same else 1)
PY
