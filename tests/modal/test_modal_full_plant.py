"""Every bending mode of the full plant identified from a run (ctest modal.full_plant, label ``unit``;
docs/modal_damping.md).

With ``--plant full`` the bench's CSV carries the bending modes beyond the 4th after the LCM
fields (``modal_weighting_{x,y}_{um,pu}[4..]``), and scripts/modal_damping.py identifies each of
them in a band around its open-loop frequency from plant_full.json. The default (reduced) plant's
CSV keeps exactly the LCM fields. Every gate prints ``GATE name: paper/target | ours | margin``
and fails when its input is missing.

The run: the `disturbance` scenario (0.6 pu step through bearing A, x) on the full plant for
DURATION_S: the step excites every bending mode of the x plane. The window after the event (45 ms)
holds 0.25 (mode 5) to 1.3 (mode 14) time constants of the modes beyond the 4th (structural damping
5e-4, which the loop barely changes above its bandwidth): enough for the frequency, not for a
confident damping, so the gate is on the frequency.

FREQUENCY_TOL: the loop shifts mode 4, the highest mode the controller is designed for, by 0.9 %
(1195.8 against 1206.5 Hz); the modes beyond it were measured within 0.2 % of their open-loop
frequency. 2 % is above the loop's shift and far inside the 15 % the identification searches: a
pole of a neighbouring mode (at least 10 % away) or a wrong band fails it.
"""
from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "tests" / "host_lcm"))
import modal_damping as md  # noqa: E402  (first: it limits BLAS to one thread before numpy loads)

import lcm_log_check  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from test_modal_damping import gate, hil_bench, model_dir, report_dir  # noqa: E402  (puts tests/ on the path)
from gate_figures import GateFigures  # noqa: E402

DURATION_S = 0.05
FREQUENCY_TOL = 0.02
UNITS = ("um", "pu")

_runs: dict = {}


def summarise(data: dict) -> None:
    """The range of the figures over the x modes beyond the 4th, which the docs quote."""
    modes = [e for e in data.get("x", {}).values() if isinstance(e, dict)]
    for key in ("frequency_error", "damping_ratio", "open_loop_hz", "structural_damping_ratio", "time_constant_s"):
        values = [e[key] for e in modes if e.get(key) is not None]
        if values:
            data.setdefault("range", {})[key] = {"min": min(values), "max": max(values)}


FIGURES = GateFigures(lambda: report_dir() / "full_plant.gate.json", summarise)


@pytest.fixture(scope="module", autouse=True)
def gate_figures():
    yield from FIGURES.written()


def run(name: str, *args: str) -> tuple[Path, Path]:
    """hil_bench with a report and a CSV in build/reports/modal; (report path, CSV path)."""
    if name in _runs:
        return _runs[name]
    report, csv = report_dir() / f"{name}.json", report_dir() / f"{name}.csv"
    for f in (report, csv):
        f.unlink(missing_ok=True)
    cmd = [str(hil_bench()), "--model", str(model_dir()), *args, "--report", str(report), "--csv", str(csv)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()}")
    rep = json.loads(report.read_text())
    assert rep["status"] == "ok" and rep["error"] is None
    _runs[name] = (report, csv)
    return _runs[name]


def header(csv: Path) -> list[str]:
    with open(csv) as f:
        cells = f.readline().strip().split(",")
    assert cells != [""], f"{csv}: empty CSV"
    return cells


def lcm_columns() -> list[str]:
    """The signals_t fields as CSV columns (lcm-gen's Python type of host/lcm/types/signals_t.lcm)."""
    try:
        return lcm_log_check.columns(lcm_log_check.import_types().signals_t)
    except lcm_log_check.CheckError as e:
        pytest.fail(str(e))


def full_plant_modes() -> dict:
    """{plane: bending modes of plant_full.json}."""
    modes = md.open_loop_modes(model_dir(), "full")
    return {p: sum(1 for q, _ in modes if q == p) for p in md.PLANES}


def extra_columns(count: dict) -> list[str]:
    return [f"modal_weighting_{p}_{u}[{k}]" for p in md.PLANES for u in UNITS for k in range(4, count[p])]


def full_run() -> tuple[Path, Path]:
    return run("full_plant", "--plant", "full", "--scenario", "disturbance", "--duration", str(DURATION_S))


_entries: list = []


def full_run_identified() -> list[dict]:
    """scripts/modal_damping.py --write on the full-plant run (once); the report's modal_damping."""
    if not _entries:
        report, csv = full_run()
        done = subprocess.run([sys.executable, str(ROOT / "scripts" / "modal_damping.py"), str(csv), "--report",
                               str(report), "--write"], capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        entries = json.loads(report.read_text()).get("modal_damping")
        assert entries, "the report has no modal_damping after --write"
        _entries.extend(entries)
    return copy.deepcopy(_entries)


@pytest.mark.unit
def test_default_plant_csv_has_exactly_the_lcm_fields():
    _, csv = run("reduced_plant_header", "--scenario", "disturbance", "--duration", "0.01")
    expected, got = lcm_columns(), header(csv)
    gate("reduced plant CSV header", f"the {len(expected)} signals_t columns", f"{len(got)} columns",
         f"{len(got) - len(expected):+d} columns, {sum(a != b for a, b in zip(expected, got))} differ")
    assert got == expected


@pytest.mark.unit
def test_full_plant_csv_carries_every_bending_mode():
    report, csv = full_run()
    count = full_plant_modes()
    assert min(count.values()) > 4, f"plant_full.json has {count} bending modes: nothing beyond the 4th to test"
    expected = lcm_columns() + extra_columns(count)
    got = header(csv)
    gate("full plant CSV header", f"signals_t + {len(expected) - len(lcm_columns())} columns of modes 5-"
         f"{max(count.values())}", f"{len(got)} columns", f"{len(got) - len(expected):+d}")
    assert got == expected
    data = md.read_csv(csv)
    rep = json.loads(report.read_text())
    assert rep["plant_modes"] - 4 == sum(count.values()), "one column pair per bending mode of the run's plant"
    # The pu base of modes 5.. is the one of modes 1-4 (the air gap): um / pu agrees to rounding.
    um1, pu1 = data["modal_weighting_x_um[0]"], data["modal_weighting_x_pu[0]"]
    assert np.any(pu1 != 0.0), "mode x1 never moves: the run did not excite the rotor"
    base = float(np.median(um1[pu1 != 0.0] / pu1[pu1 != 0.0]))
    for p in md.PLANES:
        for k in range(4, count[p]):
            um, pu = data[f"modal_weighting_{p}_um[{k}]"], data[f"modal_weighting_{p}_pu[{k}]"]
            assert np.all(np.isfinite(um)) and np.all(np.isfinite(pu)), f"{p}{k + 1}: non-finite samples"
            moving = pu != 0.0
            assert np.any(moving), f"{p}{k + 1}: the column never moves"
            ratio = um[moving] / pu[moving]
            assert np.allclose(ratio, base, rtol=1e-12, atol=0.0), f"{p}{k + 1}: um/pu {ratio[:3]} vs {base}"


@pytest.mark.unit
def test_full_plant_modes_are_identified_near_their_open_loop_frequency():
    found = {(e["plane"], e["mode"]): e for e in full_run_identified()}
    count = full_plant_modes()
    expected = {(p, n) for p in md.PLANES for n in range(1, count[p] + 1)}
    assert set(found) == expected, f"entries {sorted(set(found) ^ expected)} missing or extra"
    # The step is in x: every x mode beyond the 4th is excited and identified near its open-loop frequency.
    for n in range(5, count["x"] + 1):
        e = found[("x", n)]
        assert e["excited"], f"x{n}: not excited by the step (rms {e['rms_um']})"
        assert e["frequency_hz"] is not None and math.isfinite(e["frequency_hz"]), f"x{n}: not identified"
        off = abs(e["frequency_hz"] - e["open_loop_hz"]) / e["open_loop_hz"]
        zeta = e["structural_damping_ratio"]
        FIGURES.put(f"x.x{n}", {"frequency_hz": e["frequency_hz"], "open_loop_hz": e["open_loop_hz"],
                                "frequency_error": off, "damping_ratio": e["damping_ratio"],
                                "structural_damping_ratio": zeta,
                                "time_constant_s": 1.0 / (zeta * 2 * math.pi * e["open_loop_hz"]) if zeta else None})
        gate(f"full plant x{n} identified near its open-loop frequency",
             f"{e['open_loop_hz']:.1f} Hz (tolerance {FREQUENCY_TOL:.0%})",
             f"{e['frequency_hz']:.1f} Hz zeta {e['damping_ratio']:.5f} fit {e['fit_quality']:.3f}",
             f"{FREQUENCY_TOL - off:+.3f}")
        assert off <= FREQUENCY_TOL


@pytest.mark.unit
def test_modes_beyond_the_prediction_have_null_prediction_keys():
    """add_prediction on the full plant's entries with a prediction of modes 1-6 (what gen/control's
    analysis plant, plant.json, covers): modes 7.. get null, never 0."""
    entries = full_run_identified()
    covered = {p: sum(1 for q, _ in md.open_loop_modes(model_dir(), "reduced") if q == p) for p in md.PLANES}
    pred = {(p, n): {"closed_loop_hz": 100.0 * n, "damping_ratio": 0.01 * n}
            for p in md.PLANES for n in range(1, covered[p] + 1)}
    md.add_prediction(entries, pred)
    beyond = [e for e in entries if e["mode"] > covered[e["plane"]]]
    gate("prediction keys beyond the analysis plant's modes", "null", f"{len(beyond)} entries beyond modes "
         f"1-{covered['x']}", "-")
    assert beyond, "no mode beyond the prediction in a full-plant run"
    for e in entries:
        keys = (e["predicted_hz"], e["predicted_damping_ratio"], e["damping_ratio_difference"])
        if e["mode"] > covered[e["plane"]]:
            assert keys == (None, None, None), f"{e['plane']}{e['mode']}: {keys}"
        else:
            assert e["predicted_hz"] == 100.0 * e["mode"]
