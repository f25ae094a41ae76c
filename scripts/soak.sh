#!/usr/bin/env bash
# Soak benchmark: 10 simulated seconds (1e9 clocks) of the unbalance scenario at
# 6000 rpm with the HDL controller in the loop (--skip-idle: the same bits, faster). Checks that
# memory stays flat (peak RSS at the start and at the end of the run, from the report), that the
# counters do not drift (one sample per 5000 clocks exactly, no overrun, no saturation, no missing
# DAC write), that the rotor levitates throughout (no touchdown, with the controller designed for
# the speed: hil_bench --design-speed auto, docs/hil_bench.md) and
# that the report is complete. Not a ctest test (about half a minute or more).
#   scripts/soak.sh [SECONDS] [OUT_DIR]      (defaults: 10, build/reports/soak)
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_SIM="${1:-10}"
OUT="${2:-build/reports/soak}"
BENCH="${AMB_HIL_BENCH:-build/hil_bench}"
PY="${AMB_PYTHON:-.venv/bin/python}"
[ -x "$BENCH" ] || { echo "soak: no $BENCH (cmake --build build --target hil_bench)" >&2; exit 2; }
mkdir -p "$OUT"
/usr/bin/time -v "$BENCH" --scenario unbalance --skip-idle --duration "$SECONDS_SIM" \
  --report "$OUT/soak.json" --csv "$OUT/soak.csv" 2> "$OUT/time.txt"
"$PY" - "$OUT/soak.json" "$OUT/soak.csv" "$OUT/time.txt" <<'PYEOF'
import json, sys
report, table, timing = sys.argv[1:4]
r = json.load(open(report))
rows = sum(1 for _ in open(table)) - 1
maxrss = next((l.split(":")[1].strip() for l in open(timing) if "Maximum resident" in l), "?")
need = ["status", "cycles", "samples", "overruns", "saturations", "saturation_detail", "stable", "touchdown",
        "fault", "peak_rss_kb_start", "peak_rss_kb_end", "wall_s", "clocks_per_s", "outputs",
        "controller_design_speed_rpm"]
missing = [k for k in need if k not in r]
grow = r["peak_rss_kb_end"] - r["peak_rss_kb_start"]
print(f"soak: {r['simulated_s']} s simulated, {r['cycles']} clocks in {r['wall_s']:.1f} s wall "
      f"({r['clocks_per_s']/1e6:.1f} M clocks/s, {r['real_time_factor']:.2f} x real time)")
print(f"soak: peak RSS at start {r['peak_rss_kb_start']} kB, at end {r['peak_rss_kb_end']} kB "
      f"(growth {grow} kB; /usr/bin/time max RSS {maxrss} kB)")
print(f"soak: samples {r['samples']} (expected {r['cycles'] // 5000 + 1}), CSV rows {rows}, overruns {r['overruns']}, "
      f"saturations {r['saturation_detail']}, stable {r['stable']}, touchdown {r['touchdown']}, "
      f"steady-state rms {r['steady_state_rms_pu']:.3g} pu")
base = r["position_base_um"]
print(f"soak: {r['speed_rpm']:g} rpm, controller {r['variant']} designed at {r.get('controller_design_speed_rpm')} rpm; "
      f"touchdown {r['touchdown']} (first {r['touchdown_time_s']}); vibration: sensor one peak {r['sensor1_peak_um']:.2f} um "
      f"(at {r['sensor1_peak_time_s']:.4f} s), rms {r['steady_state_rms_pu'] * base:.2f} um over the final window, "
      f"largest bearing displacement {r['max_bearing_displacement_pu'] * base:.2f} um "
      f"({r['max_bearing_displacement_pu']:.4f} pu; retainer clearance 0.5 pu); max current {r['max_current_a']:.3f} A")
problems = []
if r["status"] != "ok": problems.append(f"status {r['status']}: {r['error']}")
if missing: problems.append(f"report keys missing: {missing}")
if r["samples"] != r["cycles"] // 5000 + 1: problems.append("sample counter drifted from the clock (ticks at 0, 5000, ..., cycles)")
if rows != r["outputs"]["csv_rows"] or rows != r["cycles"] // 5000 + 1: problems.append("CSV rows")
if r["overruns"] or r["saturations"] or r["saturation_detail"]["dac_missing"]: problems.append("counters not zero")
if not r["stable"] or r["touchdown"]: problems.append("not levitating at the end")
if grow > 8192: problems.append(f"memory grew by {grow} kB during the run")
print("soak: " + ("OK" if not problems else "FAILED: " + "; ".join(problems)))
sys.exit(1 if problems else 0)
PYEOF
