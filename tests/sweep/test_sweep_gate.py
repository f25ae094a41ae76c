"""The commissioning measurement against gen's linear loop (ctest sweep.accuracy, label
``accuracy``; docs/commissioning.md).

The fixtures sweep.run.<variant> (tests/sweep/CMakeLists.txt) run ``hil_bench --scenario sweep``
for each variant with the short configuration of CMakeLists (SWEEP_ARGS) and write
$AMB_REPORT_DIR/sweep/<variant>.json; this file reads them. For each variant and bearing axis:

- GATE sweep.<variant>.<axis>: every line with coherence >= COHERENCE_MIN has its measured |S|
  within the derived tolerance of the predicted |S| (tests/sweep/sweep_gate.py); printed: measured
  and predicted peak and zone, the worst line's deviation, its tolerance and the margin. It fails
  when the report is missing, empty or not ok, an axis is missing, or too few lines are coherent;
- the preconditions the tolerance rests on: every DAC write inside the plant's first step of the
  sample (the prediction's 5 us), no sum clipped by the amplifiers' range, the excitation's current
  small enough for the model term's first order;
- the gate fails a spoiled controller: the prediction of the same design with its output gain
  scaled by SPOIL_GAIN (1 dB; the upper gain margins are 2.4 dB for rigid, 6.3-7.5 dB for the
  flexible variants: every loop stays stable) against the same measurement.

The comparison is also written, per variant, to $AMB_REPORT_DIR/sweep/<variant>.gate.json (each
axis: the verdict's figures and the prediction on the dense grid), from which
docs/commissioning.md's table "Measured against predicted" is filled (scripts/update_docs.py).
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from gen import sensitivity as sens  # noqa: E402
from gen.control import load_parts  # noqa: E402
from gen.config import CONFIG_DIR  # noqa: E402
from gen.cli_args import write_output  # noqa: E402
import sweep_gate as gate  # noqa: E402

pytestmark = pytest.mark.accuracy

VARIANTS = ("rigid", "flexible_balanced", "flexible_attenuating", "flexible_compensated")
REPORT_DIR = Path(os.environ.get("AMB_REPORT_DIR", ROOT / "build" / "reports")) / "sweep"
SPOIL_GAIN = 10 ** (1.0 / 20)     # +1 dB on the controller's output


@pytest.fixture(scope="module")
def parts():
    return load_parts(CONFIG_DIR)


def report(variant: str) -> dict:
    path = REPORT_DIR / f"{variant}.json"
    if not path.is_file():
        pytest.fail(f"{path}: no sweep report (the fixture sweep.run.{variant} writes it: ctest -R sweep)")
    if path.stat().st_size == 0:
        pytest.fail(f"{path}: the sweep report is empty (run the fixture sweep.run.{variant} again: ctest -R sweep)")
    try:
        rep = sens.read_report(path)
    except Exception as exc:   # noqa: BLE001 - ConfigError: a one-line problem of the report
        pytest.fail(str(exc))
    if rep.get("scenario") != "sweep" or rep.get("variant") != variant:
        pytest.fail(f"{path}: a report of {rep.get('scenario')}/{rep.get('variant')}, not sweep/{variant}")
    missing = [k for k in sens.AXIS_KEYS if k not in rep["frequency_response"]]
    if missing:
        pytest.fail(f"{path}: no frequency response of {', '.join(missing)} (the sweep excites every axis)")
    return rep


def comparisons() -> int:
    """Lines the gate compares over all variants (the family of the coverage factor)."""
    n = 0
    for v in VARIANTS:
        path = REPORT_DIR / f"{v}.json"
        if path.is_file() and path.stat().st_size:
            try:
                fr = json.loads(path.read_text()).get("frequency_response") or {}
            except ValueError:
                continue
            n += sum(len(ax.get("frequencies") or []) for ax in fr.values())
    return max(n, 1)


def gate_line(name: str, target: str, ours: str, margin: str) -> None:
    print(f"GATE {name}: target {target} | ours {ours} | margin {margin}")


def write_gate_summary(variant: str, verdicts, dense: dict, limits: dict) -> None:
    """<variant>.gate.json beside the sweep report: what the gate compared, axis by axis, whole or
    not at all (gen.cli_args.write_output)."""
    axes = {}
    for v in verdicts:
        d = dense[v.axis]
        axes[v.axis] = {**dataclasses.asdict(v), "dense_peak_db": d["peak_db"], "dense_peak_hz": d["peak_hz"],
                        "dense_zone": sens.zone(10 ** (d["peak_db"] / 20), limits)}
    write_output(REPORT_DIR / f"{variant}.gate.json", json.dumps({"variant": variant, "axes": axes}, indent=1) + "\n")


@pytest.mark.parametrize("variant", VARIANTS)
def test_measured_sensitivity_matches_the_prediction(parts, variant):
    rep = report(variant)
    loop = sens.loop_of_report(rep, REPORT_DIR / f"{variant}.json", parts=parts)
    n_cmp = comparisons()
    verdicts = gate.judge(rep, loop, n_cmp)
    averages = int(next(iter(rep["frequency_response"].values())).get("averages") or rep["sweep"]["periods"])
    print(f"{variant}: {averages} averages, coverage factor {gate.coverage_factor(averages, n_cmp):.2f} over "
          f"{n_cmp} lines (family-wise false alarm {gate.ALPHA}), model term (i/i0)^2 + {gate.MODEL_FLOOR} of the "
          f"loop gain; design's disk margin {loop.margins.get('disk_phase_margin_deg', math.nan):.1f} deg, min |I - KP| "
          f"{loop.margins.get('min_return_difference', math.nan):.3f}")
    write_gate_summary(variant, verdicts, sens.predicted_peaks(loop), rep["sweep"]["zone_limits"])
    bad = []
    for v in verdicts:
        print("  " + v.line(variant))
        gate_line(f"sweep.{variant}.{v.axis}",
                  f"|S| within the tolerance of the prediction (peak {v.predicted_peak_db:.2f} dB, zone "
                  f"{v.predicted_zone})",
                  f"peak {v.measured_peak_db:.2f} dB zone {v.measured_zone}, worst {v.worst_deviation_db:.3f} dB "
                  f"at {v.worst_hz:.1f} Hz", f"{v.worst_tolerance_db - v.worst_deviation_db:+.3f} dB "
                  f"({v.failed_lines} lines outside, {v.compared} compared)")
        if not v.enough_lines:
            bad.append(f"{v.axis}: only {v.compared} of {v.lines} lines with coherence >= {gate.COHERENCE_MIN}")
        elif not v.passed:
            bad.append(f"{v.axis}: {v.failed_lines} lines outside the tolerance (worst {v.worst_deviation_db:.3f} dB "
                       f"at {v.worst_hz:.1f} Hz, tolerance {v.worst_tolerance_db:.3f} dB)")
    assert not bad, f"{variant}: " + "; ".join(bad)


@pytest.mark.parametrize("variant", VARIANTS)
def test_preconditions_of_the_tolerance(variant):
    """The prediction's input delay and the model term hold for this run."""
    rep = report(variant)
    step, a2d = rep.get("plant_step_clocks"), rep.get("adc_to_dac_cycles")
    assert isinstance(step, int) and isinstance(a2d, int), "the report has no plant_step_clocks / adc_to_dac_cycles"
    gate_line(f"sweep.{variant}.dac_in_first_step", f"ADC-to-DAC < the plant step {step} clocks", f"{a2d} clocks",
              f"{step - a2d} clocks")
    assert a2d < step
    clipped = {key: ax.get("clipped_samples") for key, ax in rep["frequency_response"].items()}
    assert all(isinstance(v, int) for v in clipped.values()), f"the report has no clipped_samples per axis: {clipped}"
    gate_line(f"sweep.{variant}.clipping", "no sample clipped by the amplifiers' range (the linear loop has none)",
              f"{sum(clipped.values())} clipped", f"{-sum(clipped.values())} samples")
    assert sum(clipped.values()) == 0
    currents = [(key, gate.excitation_current_pu(10 ** (np.asarray(ax["magnitude_db"]) / 20), rep["sweep"]["rms_pu"]))
                for key, ax in rep["frequency_response"].items()]
    key, worst = max(currents, key=lambda t: t[1])
    gate_line(f"sweep.{variant}.excitation_current", f"rms current under excitation <= "
              f"{gate.EXCITATION_CURRENT_MAX_PU} pu (a small signal: (i/i0)^2 <= 0.0225)", f"{worst:.4f} pu ({key})",
              f"{gate.EXCITATION_CURRENT_MAX_PU - worst:+.4f} pu")
    assert worst <= gate.EXCITATION_CURRENT_MAX_PU


@pytest.mark.parametrize("variant", VARIANTS)
def test_gate_fails_a_spoiled_controller(parts, variant):
    """The prediction of the design with its gain 1 dB up must fail the same comparison."""
    rep = report(variant)
    spoiled = sens.loop_of_report(rep, REPORT_DIR / f"{variant}.json", parts=parts, gain=SPOIL_GAIN)
    verdicts = gate.judge(rep, spoiled, comparisons())
    failed = [v for v in verdicts if not v.passed]
    worst = max(verdicts, key=lambda v: v.worst_ratio)
    print(f"{variant} with the gain x{SPOIL_GAIN:.3f}: {len(failed)} of {len(verdicts)} axes fail; worst "
          f"{worst.axis}: {worst.failed_lines} lines outside, {worst.worst_deviation_db:.3f} dB at {worst.worst_hz:.1f} Hz "
          f"against a tolerance of {worst.worst_tolerance_db:.3f} dB")
    assert len(failed) == len(verdicts)
