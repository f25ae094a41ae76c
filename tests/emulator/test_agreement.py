"""The agreement gate of the HDL plant emulator (docs/plant_emulator.md, "Agreement"): the paper's
tests, each with the same controller HDL on ``--plant emulator`` (hdl/hil_top.sv: controller and
emulator on one chip) and on ``--plant reduced`` (the nonlinear C++ plant), ``--noise off`` in both.

Per case it compares the sensor-one peak, the settling time, the rms of the difference of the two
sensor-one traces (every sample) and the stability verdict; for the compensation test also the
compensated / uncompensated peak ratio. Beyond the paper's tests, the commissioning sweep: per axis
the peak of |S| and its frequency. Each line prints both figures, the tolerance and the margin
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

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sweep"))
from bench_paths import hil_bench, model_dir, report_dir  # noqa: E402
from gate_figures import GateFigures  # noqa: E402
from sweep_gate import coverage_factor, random_error  # noqa: E402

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
# The sweep (docs/plant_emulator.md, "The sweep on the chip"): the peak of |S| per axis, from a loop-gain
# error dL/L of at most the standstill sources at the sweep's small signals: the remainder's lag
# 2 pi f REMAINDER_LAG_S on the remainder's share of the force, at most (i / i0)^2 at the axis's
# largest current i (the curvature the sweep gate bounds the same way), plus the table and the
# fixed-point state space (LOOP_GAIN_FLOOR: 0.6 % + 0.05 %, as at standstill); taken to |S| by
# |dS/S| <= |S - 1| / |S| |dL/L| times MARGIN; plus the H1 random error of the two runs.
REMAINDER_LAG_S = 7.5e-6
LOOP_GAIN_FLOOR = 0.0065
MARGIN = 1.25
SWEEP_ARGS = ("--controller", "flexible_balanced", "--sweep-period-samples", "1024", "--sweep-periods", "6",
              "--sweep-amplitude", "0.1")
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


def sweep_peak_tolerance(peak_hz: float, peak_magnitude: float, current_pu: float, coherences: tuple[float, float],
                         averages: int, comparisons: int) -> tuple[float, float, float]:
    """The relative tolerance of |S| at the peak (the constants above), and its model and noise parts."""
    loop_gain = 2 * math.pi * peak_hz * REMAINDER_LAG_S * current_pu ** 2 + LOOP_GAIN_FLOOR
    model = (1.0 + 1.0 / peak_magnitude) * loop_gain          # |S - 1| / |S| <= 1 + 1 / |S|
    k = coverage_factor(averages, comparisons)
    noise = k * math.hypot(*(float(random_error(g, averages)) for g in coherences))
    return MARGIN * model + noise, MARGIN * model, noise


def test_the_sweep_on_the_emulator_agrees_with_the_cpp_plant():
    """The commissioning sweep (not one of the paper's tests) on both plants: per axis the peak of
    |S| (dB) and the line it is at, as the sweep gate reads them. The frequency may differ only
    where the peak is flat: to a line whose |S| lies within the magnitude tolerance of the peak in
    both runs."""
    e, r = run("sweep", "emulator", SWEEP_ARGS), run("sweep", "reduced", SWEEP_ARGS)
    if "emulator" not in e.get("sweep", {}).get("summing_point", ""):
        pytest.fail(f"sweep on the emulator: the report's summing point is {e.get('sweep', {}).get('summing_point')!r}")
    fe, fr = e.get("frequency_response", {}), r.get("frequency_response", {})
    axes = r.get("sweep", {}).get("axes", [])
    if not axes or sorted(fe) != sorted(axes) or sorted(fr) != sorted(axes):
        pytest.fail(f"missing run: sweep axes {sorted(fe)} on the emulator, {sorted(fr)} on the C++ plant, "
                    f"{axes} excited")
    failed = []
    for axis in axes:
        a, b = fe[axis], fr[axis]
        tag = f"sweep.{axis}"
        if a.get("frequencies") != b.get("frequencies"):
            pytest.fail(f"{tag}: the runs excited different lines")
        mag_e, mag_r = np.asarray(a["magnitude_db"], float), np.asarray(b["magnitude_db"], float)
        f = np.asarray(b["frequencies"], float)
        pe, pr = figure(a, "peak_db", tag), figure(b, "peak_db", tag)
        he, hr = figure(a, "peak_hz", tag), figure(b, "peak_hz", tag)
        m_e, m_r = int(np.argmax(mag_e)), int(np.argmax(mag_r))
        current = max(figure(a, "max_current_pu", tag), figure(b, "max_current_pu", tag))
        tol, model, noise = sweep_peak_tolerance(hr, 10 ** (pr / 20), current,
                                                 (a["coherence"][m_e], b["coherence"][m_r]),
                                                 min(int(a["averages"]), int(b["averages"])), 2 * len(axes))
        tol_db = 20 * math.log10(1 + tol)
        print(f"{tag}: |S| tolerance {100 * tol:.2f} % = the loop-gain bound x {MARGIN} {100 * model:.2f} % (largest "
              f"current {current:.3f} pu) + the H1 random error {100 * noise:.2f} % (coherence "
              f"{a['coherence'][m_e]:.4f} / {b['coherence'][m_r]:.4f})")
        if not check(f"{tag}.tolerance_rel", tol, CAPS["PEAK_REL"], tol, CAPS["PEAK_REL"], "", ("ours", "cap")):
            failed.append(f"{axis} tolerance above the issue's cap for a peak")
        if not check(f"{tag}.peak_db", pe, pr, abs(pe - pr), tol_db, " dB"):
            failed.append(f"{axis} peak")
        # the flat top: lines within the tolerance of the peak in both runs
        flat = (mag_e >= pe - tol_db) & (mag_r >= pr - tol_db)
        tol_hz = float(np.max(np.abs(f[flat] - hr))) if flat[m_e] and flat[m_r] else 0.0
        if not check(f"{tag}.peak_hz", he, hr, abs(he - hr), tol_hz, " Hz"):
            failed.append(f"{axis} peak frequency")
    assert not failed, f"sweep: the emulator and the C++ plant disagree in {', '.join(failed)}"
