"""The agreement gate of the HDL plant emulator (docs/plant_emulator.md, "Agreement"): the paper's
tests, each with the same controller HDL on ``--plant emulator`` (hdl/hil_top.sv: controller and
emulator on one chip) and on ``--plant reduced`` (the nonlinear C++ plant), ``--noise off`` in both.

Per case it compares the sensor-one peak, the settling time, the rms of the difference of the two
sensor-one traces (every sample) and the stability verdict; for the compensation test also the
compensated / uncompensated peak ratio. Each line prints both figures, the tolerance and the margin
(tolerance minus difference; negative = failed). A run that fails, or a figure that is null, fails
the gate. The tolerances are derived in docs/plant_emulator.md from the emulator's formats and
update scheme; the issue's caps (peak 5 %, settling 10 %, trace rms 5 % of the peak, ratio 0.02)
are the ceiling they may not exceed (checked below).

Every figure compared is also written to $AMB_REPORT_DIR/emulator/agreement.json when the module
ends (``figures``: per GATE name, nested at its dots, both figures, the difference, the tolerance and the margin), from
which docs/plant_emulator.md's tables are filled (scripts/update_docs.py).
"""
from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench_paths import hil_bench, model_dir, report_dir  # noqa: E402
from gate_figures import GateFigures  # noqa: E402

# ---- tolerances (derivation: docs/plant_emulator.md, "Agreement") ------------------------------
PEAK_REL = 0.02          # |peak_emu - peak_red| / peak_red
SETTLING_REL = 0.10      # |t_emu - t_red| / t_red (the settling time moves in whole samples)
TRACE_RMS_OF_PEAK = 0.02  # rms(x1_emu - x1_red) / peak_red
RATIO_ABS = 0.02         # |ratio_emu - ratio_red|
# At rotor speed (the unbalance scenario; derivation: docs/plant_emulator.md, "At rotor speed"):
# the standstill sources plus the quantised rotation of the unbalance states over the run, each
# bounded by OSCILLATOR_BUDGET (checked against emulator.json below).
PEAK_REL_SPEED = 0.03
TRACE_RMS_OF_PEAK_SPEED = 0.03
OSCILLATOR_BUDGET = 0.004    # amplitude drift, and phase drift 2 pi f T |frequency error|, each
CAPS = {"PEAK_REL": 0.05, "SETTLING_REL": 0.10, "TRACE_RMS_OF_PEAK": 0.05, "RATIO_ABS": 0.02,
        "PEAK_REL_SPEED": 0.05, "TRACE_RMS_OF_PEAK_SPEED": 0.05}
# case: (scenario, options). The unbalance scenario's 6000 rpm (not 3000 rpm, where the response is
# 5 ADC LSBs: docs/plant_emulator.md, "At rotor speed", the code-flip floor); and the 0.6 pu
# disturbance step at bearing A at 6000 rpm, whose tilting motion the gyroscopic term shapes (the
# in-phase unbalance alone hardly excites it).
SPEEDS = {"unbalance": ("unbalance", ()), "disturbance_6000": ("disturbance", ("--speed", "6000"))}

CASES = {   # scenario: what it is in the paper
    "step": "0.6 pu reference step at sensor one",
    "disturbance": "0.6 pu step disturbance, flexible controller",
    "rigid": "0.24 pu step disturbance, rigid controller",
    "compensation": "0.66 pu step disturbance, compensation on and off",
}
PLANTS = ("emulator", "reduced")
_cache: dict[tuple[str, str], dict] = {}
FIGURES = GateFigures(lambda: out_dir() / "agreement.json")   # what check() compared, under "figures"


@pytest.fixture(scope="module", autouse=True)
def agreement_report():
    yield from FIGURES.written()


def out_dir() -> Path:
    return report_dir("emulator")


def run(scenario: str, plant: str, extra: tuple[str, ...] = (), case: str = "") -> dict:
    """Report of one run (cached; ``case`` names the files when ``extra`` options are given);
    fails the gate when the run is missing."""
    case = case or scenario
    key = (case, plant)
    if key not in _cache:
        name = f"{case}_{plant}"
        report, table = out_dir() / f"{name}.json", out_dir() / f"{name}.csv"
        for p in out_dir().glob(f"{name}*"):
            p.unlink()
        args = [str(hil_bench()), "--scenario", scenario, "--plant", plant, "--noise", "off", *extra,
                "--model", str(model_dir("plant_emulator_nonlinear/emulator.json")),
                "--report", str(report), "--csv", str(table)]
        result = subprocess.run(args, capture_output=True, text=True, timeout=900)
        sys.stdout.write(result.stdout)
        if result.returncode != 0 or not report.is_file():
            pytest.fail(f"missing run: {' '.join(args[1:])} failed ({result.returncode}): {result.stderr.strip()}")
        data = json.loads(report.read_text())
        if data.get("status") != "ok":
            pytest.fail(f"missing run: {scenario} on {plant}: {data.get('error')}")
        if data.get("plant_model") != plant:
            pytest.fail(f"{scenario} on {plant}: the report says plant_model {data.get('plant_model')}")
        _cache[key] = data
    return _cache[key]


def trace(scenario: str, plant: str, label: str = "") -> list[float]:
    path = out_dir() / (f"{scenario}_{plant}.csv" if not label else f"{scenario}_{plant}.{label}.csv")
    if not path.is_file():
        pytest.fail(f"missing run: no CSV {path}")
    with path.open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        pytest.fail(f"missing run: {path} has no samples")
    return [float(r["sensor_position_pu[0]"]) for r in rows]


def figure(r: dict, key: str, what: str) -> float:
    v = r.get(key)
    if v is None:
        pytest.fail(f"{what}: {key} is null (not measured)")
    return float(v)


def check(name: str, emu: float, red: float, diff: float, tol: float, unit: str = "",
          labels: tuple[str, str] = ("emulator", "reduced")) -> bool:
    margin = tol - diff
    FIGURES.put(f"figures.{name}", {"emulator": emu, "reduced": red, "difference": diff, "tolerance": tol, "margin": margin})
    print(f"GATE emulator.{name}: {labels[0]} {emu:.6g}{unit} | {labels[1]} {red:.6g}{unit} | difference {diff:.4g} "
          f"| tolerance {tol:.4g} | margin {margin:.4g}")
    return margin >= 0.0


def compare_runs(scenario: str, e: dict, r: dict, label: str = "", peak_rel: float = PEAK_REL,
                 trace_rms: float = TRACE_RMS_OF_PEAK, settling: bool = True) -> list[str]:
    tag = scenario + (f".{label}" if label else "")
    failed = []
    pe, pr = figure(e, "sensor1_peak_pu", tag), figure(r, "sensor1_peak_pu", tag)
    if not check(f"{tag}.peak_rel", pe, pr, abs(pe - pr) / pr, peak_rel, " pu"):
        failed.append("peak")
    if settling:
        te, tr = figure(e, "settling_time_s", tag), figure(r, "settling_time_s", tag)
        if not check(f"{tag}.settling_rel", te, tr, abs(te - tr) / tr, SETTLING_REL, " s"):
            failed.append("settling")
    xe, xr = trace(scenario, "emulator", label), trace(scenario, "reduced", label)
    if len(xe) != len(xr):
        pytest.fail(f"{tag}: the traces have {len(xe)} and {len(xr)} samples")
    rms = (sum((a - b) ** 2 for a, b in zip(xe, xr)) / len(xr)) ** 0.5
    if not check(f"{tag}.trace_rms_of_peak", rms, pr, rms / pr, trace_rms, " pu",
                 ("rms(emulator - reduced)", "reduced peak")):
        failed.append("trace")
    ve, vr = bool(e.get("stable")), bool(r.get("stable"))
    FIGURES.put(f"figures.{tag}.stable", {"emulator": ve, "reduced": vr, "equal": ve == vr})
    print(f"GATE emulator.{tag}.stable: emulator {ve} | reduced {vr} | equal {ve == vr}")
    if ve != vr:
        failed.append("verdict")
    return failed


def test_tolerances_are_no_looser_than_the_issue():
    for name, cap in CAPS.items():
        print(f"GATE emulator.tolerance.{name}: ours {globals()[name]} | cap {cap} | margin {cap - globals()[name]:.4g}")
        assert globals()[name] <= cap


@pytest.mark.parametrize("scenario", ["step", "disturbance", "rigid"])
def test_the_emulator_agrees_with_the_cpp_plant(scenario):
    print(f"{scenario}: {CASES[scenario]}")
    e, r = run(scenario, "emulator"), run(scenario, "reduced")
    failed = compare_runs(scenario, e, r)
    assert not failed, f"{scenario}: the emulator and the C++ plant disagree in {', '.join(failed)}"


def test_compensation_on_and_off_agree():
    print(f"compensation: {CASES['compensation']}")
    e, r = run("compensation", "emulator"), run("compensation", "reduced")
    failed = []
    for label, csv_label in (("compensated", ""), ("uncompensated", "uncompensated")):
        if label not in e.get("runs", {}) or label not in r.get("runs", {}):
            pytest.fail(f"missing run: compensation {label}")
        failed += [f"{label} {f}" for f in compare_runs("compensation", e["runs"][label], r["runs"][label], csv_label)]
    qe, qr = figure(e, "compensation_peak_ratio", "compensation"), figure(r, "compensation_peak_ratio", "compensation")
    if not check("compensation.peak_ratio", qe, qr, abs(qe - qr), RATIO_ABS):
        failed.append("ratio")
    assert not failed, f"compensation: the emulator and the C++ plant disagree in {', '.join(failed)}"


@pytest.mark.parametrize("case", list(SPEEDS))
def test_at_rotor_speed_the_emulator_agrees_with_the_cpp_plant(case):
    """At rotor speed: the emulator runs the program gen compiled at that speed (gyroscopic terms,
    the unbalance's two states), the C++ plant integrates the same rotor turning; the peak orbit
    at each bearing too for the unbalance scenario, the settling time for the step."""
    scenario, options = SPEEDS[case]
    e = run(scenario, "emulator", options, case)
    r = run(scenario, "reduced", options, case)
    speed = figure(r, "speed_rpm", case)
    print(f"{case}: {scenario} with the unbalance of config/bench_plant.toml at {speed:g} rpm")
    if figure(e, "speed_rpm", case) != speed:
        pytest.fail(f"{case}: the runs are at {e.get('speed_rpm')} and {speed} rpm")
    # the derivation's budget for the unbalance states' quantised rotation, at this speed and length
    doc = json.loads(model_dir("plant_emulator_nonlinear/emulator.json").joinpath(
        "plant_emulator_nonlinear/emulator.json").read_text())
    entry = next((s for s in doc.get("speeds", []) if s["speed_rpm"] == speed), None)
    if entry is None or "unbalance_oscillator" not in entry:
        pytest.fail(f"{case}: emulator.json has no program with the unbalance states at {speed:g} rpm")
    osc, duration = entry["unbalance_oscillator"], figure(r, "duration_s", case)
    updates = duration / doc["update_s"]
    drift = abs(osc["amplitude_per_update"] ** updates - 1.0)
    phase = 2 * math.pi * speed / 60.0 * duration * abs(osc["frequency_error"])
    failed = []
    if not check(f"{case}.oscillator_amplitude_drift", drift, OSCILLATOR_BUDGET, drift, OSCILLATOR_BUDGET, "",
                 ("over the run", "budget")):
        failed.append("oscillator amplitude")
    if not check(f"{case}.oscillator_phase_drift", phase, OSCILLATOR_BUDGET, phase, OSCILLATOR_BUDGET, " rad",
                 ("over the run", "budget")):
        failed.append("oscillator phase")
    step = scenario != "unbalance"
    failed += compare_runs(case, e, r, peak_rel=PEAK_REL_SPEED, trace_rms=TRACE_RMS_OF_PEAK_SPEED, settling=step)
    for bearing in () if step else ("bearing_a", "bearing_b"):
        what = f"{case} vibration_zones.{bearing}"
        ve = figure(e.get("vibration_zones", {}).get("bearings", {}).get(bearing, {}), "peak_displacement_um", what)
        vr = figure(r.get("vibration_zones", {}).get("bearings", {}).get(bearing, {}), "peak_displacement_um", what)
        if not check(f"{case}.{bearing}_orbit_peak_rel", ve, vr, abs(ve - vr) / vr, PEAK_REL_SPEED, " um"):
            failed.append(f"{bearing} orbit")
    assert not failed, f"{case}: the emulator and the C++ plant disagree in {', '.join(failed)}"
