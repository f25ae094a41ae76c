"""Modal damping measured in the loop, against the linear analysis and the paper's claims
(ctest modal.damping, label ``accuracy``; docs/modal_damping.md).

Every gate prints ``GATE name: paper/prediction | ours | margin`` and fails when its input is
missing. The prediction is gen/control's closed-loop eigen-analysis of the variant designed now
from config/ (scripts/modal_damping.py ``predicted``), never a number copied from a run.

The linear regime: the `disturbance` scenario at LINEAR_FORCE_PU with the noise off and the ADC
made fine (a copy of the model folder whose bench_plant.json has zero noise and a 20-bit ADC;
every other file is the model's own). Why the ADC: with the 12-bit ADC (LSB 0.24 um) and no
noise to dither it, the 2nd bending mode's trace at the sensors (-0.07 of its largest deformation,
a few tenths of a um) is a fraction of an LSB, the quantiser is the loop's dominant nonlinearity
for that mode, and its identified damping depends on the amplitude (0.0011 at 0.1 pu, 0.0050 at
0.3 pu, prediction 0.0030 for flexible_balanced): not the linear regime.

Tolerance of the linear-regime gate, |zeta_id - zeta_pred| <= 10 % of zeta_pred + 1e-4:
- the identification alone, on the exact linear loop (test_identification_recovers_the_linear_loop,
  gated at 1 % + 2e-5): damping.gate.json's identification.worst_relative_error (0.3 % at most on
  2026-12-25, flexible_attenuating mode 1, which shares its band with a 172 Hz observer pole);
- what the bench has that the linear analysis does not: the fixed-point coefficients (Q5.22) and
  variables (Q1.22), the 16-bit DAC (LSB 3e-5 pu of current against ~0.15 pu in this test), the
  force law's curvature at 0.02 pu of bearing displacement ((x/x0)^2 ~ 4e-4 of the position
  stiffness), the RK4 plant step (1e-9); each is well under a percent of a mode's damping. 10 % is
  the usual confidence of an identified damping ratio (the least accurate modal parameter), and
  leaves room for the pencil's separation of close poles (mode 1 shares its band with a 172 Hz
  observer pole); measured today: damping.gate.json's linear_regime.<variant>.worst_relative_error.

What every gate compares is also written to $AMB_REPORT_DIR/modal/damping.gate.json when the module
ends (GateFigures: identified and predicted damping per variant and mode, the relative errors and
margins, the Fig. 6 test's modal rms, the compensation run's figures), from which
docs/modal_damping.md's figures are filled (scripts/update_docs.py).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import modal_damping as md  # noqa: E402
sys.path.insert(0, str(ROOT / "tests"))
import bench_paths  # noqa: E402  (tests/bench_paths.py)
from bench_paths import hil_bench, model_dir  # noqa: E402
from gate_figures import GateFigures  # noqa: E402  (tests/gate_figures.py)

LINEAR_FORCE_PU = 0.1
LINEAR_ADC_BITS = 20
VARIANTS = ("flexible_balanced", "flexible_attenuating")
MODES = (1, 2, 3, 4)
TOL_REL, TOL_ABS = 0.10, 1e-4
IDENTIFICATION_REL, IDENTIFICATION_ABS = 0.01, 2e-5


def gate(name: str, paper: str, ours: str, margin: str) -> None:
    print(f"GATE {name}: paper {paper} | ours {ours} | margin {margin}")


def report_dir() -> Path:
    return bench_paths.report_dir("modal")


def worst(entries: dict, key: str = "relative_error") -> tuple[str, float] | None:
    """(name, figure) of the entry with the largest ``key`` among {name: {key: figure}}."""
    scored = [(n, e[key]) for n, e in entries.items() if isinstance(e, dict) and e.get(key) is not None]
    return max(scored, key=lambda ne: ne[1]) if scored else None


def summarise(data: dict) -> None:
    """The worst figures the docs quote, from the per-mode entries."""
    ident = data.get("identification", {})
    found = [w for w in (worst(ident.get(v, {})) for v in VARIANTS) if w]
    if found:
        ident["worst_relative_error"] = max(f for _, f in found)
    lin = data.get("linear_regime", {})
    for v in VARIANTS:
        w = worst(lin.get(v, {}))
        if w:
            lin[v]["worst_relative_error"], lin[v]["worst_mode"] = w[1], int(w[0][1:])
    bal, att = lin.get("flexible_balanced", {}), lin.get("flexible_attenuating", {})
    for m in MODES:
        b, a = bal.get(f"x{m}", {}).get("rms_um"), att.get(f"x{m}", {}).get("rms_um")
        if b and a is not None:
            lin.setdefault("attenuating_over_balanced_rms", {})[f"x{m}"] = a / b


FIGURES = GateFigures(lambda: report_dir() / "damping.gate.json", summarise)


@pytest.fixture(scope="module", autouse=True)
def gate_figures():
    yield from FIGURES.written()


def linear_model() -> Path:
    """The model folder with the noise off and a fine ADC (links to every other file)."""
    src = model_dir()
    dst = report_dir() / "model_linear"
    dst.mkdir(exist_ok=True)
    for f in src.iterdir():
        link = dst / f.name
        if f.name == "bench_plant.json":
            continue
        # Re-pointed every time: a link an earlier run made may lead into another model folder
        # (AMB_MODEL_DIR of that run), and a gate must not read a stale model.
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(f.resolve())
    bp = json.loads((src / "bench_plant.json").read_text())
    bp["noise"]["process_force_std_pu"] = 0.0
    bp["noise"]["measurement_std_m"] = 0.0
    bp["adc"]["bits"] = LINEAR_ADC_BITS
    (dst / "bench_plant.json").write_text(json.dumps(bp, indent=1))
    return dst


_runs: dict = {}


def run(name: str, *args: str, model: Path | None = None) -> tuple[dict, dict]:
    """hil_bench with a report and a CSV in build/reports/modal; (report, CSV columns)."""
    import subprocess

    if name in _runs:
        return _runs[name]
    report, csv = report_dir() / f"{name}.json", report_dir() / f"{name}.csv"
    for f in report_dir().glob(f"{name}.*"):     # an earlier run's outputs (also NAME.uncompensated.csv)
        f.unlink()
    cmd = [str(hil_bench()), "--model", str(model or model_dir()), *args, "--report", str(report), "--csv", str(csv)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()}")
    rep = json.loads(report.read_text())
    assert rep["status"] == "ok" and rep["error"] is None
    _runs[name] = (rep, md.read_csv(csv))
    return _runs[name]


_pred: dict = {}


def prediction(variant: str) -> dict:
    if variant not in _pred:
        _pred[variant] = md.predicted(variant)
    return _pred[variant]


def identified(rep: dict, csv: dict) -> dict:
    entries = md.identify_run(csv, rep, Path(rep["model"]))
    return {(e["plane"], e["mode"]): e for e in entries}


def linear_run(variant: str) -> dict:
    """The linear regime's identification, {(plane, mode): entry}; each x mode's modal rms after
    the step is filed in FIGURES (linear_regime.<variant>.x<m>.rms_um)."""
    rep, csv = run(f"linear_{variant}", "--scenario", "disturbance", "--controller", variant,
                   "--force", str(LINEAR_FORCE_PU), model=linear_model())
    # The regime's own conditions: nothing saturated, the currents inside the DAC range, settled.
    assert rep["saturations"] == 0, f"linear regime: {rep['saturations']} saturations"
    assert rep["max_current_pu"] < 1.0, f"linear regime: current {rep['max_current_pu']} pu at the DAC limit"
    assert rep["stable"] is True and rep["touchdown"] is False
    for m in MODES:
        FIGURES.put(f"linear_regime.{variant}.x{m}.rms_um", modal_rms(rep, csv, "x", m))
    return identified(rep, csv)


@pytest.mark.accuracy
@pytest.mark.parametrize("variant", VARIANTS)
def test_identification_recovers_the_linear_loop(variant):
    """The identification alone: on gen's own linear closed loop (the disturbance step at bearing
    A, the modal coordinates sampled every Ts), the pencil gives back the loop's eigenvalues."""
    sys.path.insert(0, str(ROOT))
    from gen.control import closed_loop, design_controller, input_map, load_controller_config

    parts = md._PARTS.get(ROOT / "config")
    if parts is None:
        prediction(variant)
        parts = md._PARTS[ROOT / "config"]
    cc = load_controller_config(ROOT / "config" / "controller.toml")
    ctrl = design_controller(variant, cc.variants[variant], parts)
    cl = closed_loop(parts.plant.system, ctrl.system, input_map(ctrl))
    ep = parts.plant
    flex = [j for j, (p, k) in enumerate(zip(ep.mode_plane, ep.mode_kind)) if p == "x" and k == "flexible"][:4]
    idx = [ep.system.states.index(f"p.{j}") for j in flex]
    n, event = 3000, 100
    x, u = np.zeros(cl.A.shape[0]), np.zeros(cl.B.shape[1])
    u[4] = LINEAR_FORCE_PU                           # f.disturbance_a.x, pu
    y = np.zeros((n, 4))
    for k in range(n):
        y[k] = x[idx] * 500.0                        # pu of the 0.5 mm gap -> um
        x = cl.A @ x + (cl.B @ u if k >= event else 0.0)
    csv = {"time_s": np.arange(n) * cl.ts}
    csv.update({md.column("x", m): y[:, m - 1] for m in MODES})
    found = {(e["plane"], e["mode"]): e for e in md.identify_run(csv, {"event_time_s": event * cl.ts}, model_dir())}
    pred = prediction(variant)
    for m in MODES:
        e, p = found[("x", m)], pred[("x", m)]
        assert e["damping_ratio"] is not None, f"x{m}: not identified on the linear loop"
        d = e["damping_ratio"] - p["damping_ratio"]
        tol = IDENTIFICATION_REL * p["damping_ratio"] + IDENTIFICATION_ABS
        FIGURES.put(f"identification.{variant}.x{m}", {
            "identified": e["damping_ratio"], "predicted": p["damping_ratio"], "difference": d,
            "relative_error": abs(d) / p["damping_ratio"], "tolerance": tol, "margin": tol - abs(d),
            "frequency_hz": e["frequency_hz"], "predicted_hz": p["closed_loop_hz"]})
        gate(f"identification on the linear loop, {variant} x{m}",
             f"eigenvalue zeta {p['damping_ratio']:.5f} (tolerance {tol:.2e})",
             f"zeta {e['damping_ratio']:.5f} ({e['frequency_hz']:.1f} Hz)", f"{tol - abs(d):+.2e}")
        assert abs(d) <= tol
        assert abs(e["frequency_hz"] - p["closed_loop_hz"]) <= IDENTIFICATION_REL * p["closed_loop_hz"]


@pytest.mark.accuracy
@pytest.mark.parametrize("variant", VARIANTS)
def test_linear_regime_damping_matches_the_prediction(variant):
    """Identified from the bench (HDL controller, C++ plant) against gen/control's eigenvalues."""
    found = linear_run(variant)
    pred = prediction(variant)
    for m in MODES:
        e, p = found[("x", m)], pred[("x", m)]
        assert e["damping_ratio"] is not None, f"x{m}: not identified from the run"
        tol = TOL_REL * p["damping_ratio"] + TOL_ABS
        d = e["damping_ratio"] - p["damping_ratio"]
        entry = {"identified": e["damping_ratio"], "predicted": p["damping_ratio"], "difference": d,
                 "relative_error": abs(d) / p["damping_ratio"], "tolerance": tol, "margin": tol - abs(d),
                 "frequency_hz": e["frequency_hz"], "predicted_hz": p["closed_loop_hz"],
                 "fit_quality": e["fit_quality"], "damping_ratio_spread": e["damping_ratio_spread"],
                 "confident": e["confident"],
                 "nearest_other_pole": nearest_other_pole(model_dir(), variant, p["closed_loop_hz"])}
        for k, v in entry.items():
            FIGURES.put(f"linear_regime.{variant}.x{m}.{k}", v)
        gate(f"linear regime {LINEAR_FORCE_PU} pu, {variant} x{m}",
             f"predicted zeta {p['damping_ratio']:.5f} at {p['closed_loop_hz']:.1f} Hz (tolerance {tol:.5f})",
             f"zeta {e['damping_ratio']:.5f} at {e['frequency_hz']:.1f} Hz, difference {d:+.5f}, "
             f"fit {e['fit_quality']:.3f}, spread {e['damping_ratio_spread']:.5f}", f"{tol - abs(d):+.5f}")
        assert e["confident"], f"x{m}: identification not confident (fit {e['fit_quality']}, spread {e['damping_ratio_spread']})"
        assert abs(d) <= tol


@pytest.mark.accuracy
@pytest.mark.parametrize("variant", VARIANTS)
def test_flexible_variants_damp_more_than_the_structure(variant):
    """Both flexible variants add damping to bending modes 1-4: identified (linear regime) above
    the open-loop structural damping of Table II (plant.json's modal damping_ratio)."""
    found = linear_run(variant)
    for m in MODES:
        e = found[("x", m)]
        assert e["damping_ratio"] is not None and e["confident"], f"x{m}: no confident identification"
        FIGURES.put(f"structure.{variant}.x{m}", {
            "identified": e["damping_ratio"], "structural": e["structural_damping_ratio"],
            "margin": e["damping_ratio"] - e["structural_damping_ratio"]})
        gate(f"{variant} x{m} damps more than the structure", f"Table II zeta {e['structural_damping_ratio']:.5f}",
             f"zeta {e['damping_ratio']:.5f}", f"{e['damping_ratio'] - e['structural_damping_ratio']:+.5f}")
        assert e["damping_ratio"] > e["structural_damping_ratio"]


def modal_rms(rep: dict, csv: dict, plane: str, mode: int) -> float:
    t = csv["time_s"]
    after = t > rep["event_time_s"]
    v = csv[md.column(plane, mode)][after]
    assert v.size > 0 and np.all(np.isfinite(v))
    return float(np.sqrt(np.mean(v ** 2)))


@pytest.mark.accuracy
def test_attenuating_attenuates_modes_1_to_4_more_than_balanced():
    """The paper's Fig. 6 test (0.6 pu step force at bearing A, with the bench's noise, one seed
    for both): the modal rms of bending modes 1-4 (x) after the step, attenuating below balanced."""
    runs = {v: run(f"paper_{v}", "--scenario", "disturbance", "--controller", v) for v in VARIANTS}
    for m in MODES:
        bal = modal_rms(*runs["flexible_balanced"], "x", m)
        att = modal_rms(*runs["flexible_attenuating"], "x", m)
        FIGURES.put(f"fig6.x{m}", {"balanced_rms_um": bal, "attenuating_rms_um": att, "margin_um": bal - att,
                                   "margin_percent": 100 * (bal - att) / bal})
        gate(f"Fig. 6 mode x{m}: attenuating attenuates more than balanced",
             "attenuating below balanced", f"rms balanced {bal:.4f} um, attenuating {att:.4f} um",
             f"{bal - att:+.4f} um ({100 * (bal - att) / bal:+.1f} %)")
        assert att < bal


def nearest_other_pole(model: Path, variant: str, hz: float) -> dict:
    """The closed-loop pole nearest in frequency to a mode's own (at ``hz``), other than it, from the
    model's controller.json analysis (closed_loop_poles_hz_damping): for a bending mode of the
    flexible variants, its observer image."""
    poles = json.loads((model / "controller.json").read_text())[variant]["analysis"]["closed_loop_poles_hz_damping"]
    f, z = min(((f, z) for f, z in poles if abs(f - hz) > 1e-6 * hz), key=lambda fz: abs(fz[0] - hz))
    return {"hz": f, "damping_ratio": z}


def peaks_per_window(csv: dict, plane: str, mode: int, window_s: float = 0.01) -> list[float]:
    """The largest |modal coordinate| (um) in each window_s of the run, from its start: window i holds
    the samples of (i, i + 1] * window_s (the first also t = 0)."""
    t, v = csv["time_s"], np.abs(csv[md.column(plane, mode)])
    k = np.maximum(np.ceil(t / window_s - 1e-9).astype(int) - 1, 0)
    return [float(v[k == i].max()) for i in range(int(k.max()) + 1) if np.any(k == i)]


def decay_ratio_from_csv(rep: dict, csv: dict, plane: str, mode: int) -> float | None:
    """The final window's rms over the previous window's, from the CSV (independent of the C++)."""
    d = rep["modal_decay"]
    n, k = d["samples_final"], d["samples_previous"]
    if n == 0 or k == 0:
        return None
    v = csv[md.column(plane, mode)]
    final, prev = v[-n:], v[-n - k:-n]
    return float(np.sqrt(np.mean(final ** 2)) / np.sqrt(np.mean(prev ** 2)))


@pytest.mark.accuracy
def test_compensation_run_says_which_modes_do_not_decay():
    """The compensation scenario's report carries modal_decay for every bending mode of the plant,
    its ratios agree with the CSV, and a mode not decaying is named (never a silent stable: true)."""
    rep, csv = run("compensation", "--scenario", "compensation")
    d = rep.get("modal_decay")
    assert d is not None, "the report has no modal_decay"
    assert len(d["modes"]) == rep["plant_modes"] - 4, "one entry per bending mode of the plant (both planes)"
    for e in d["modes"]:
        if e["mode"] > 4:
            continue
        r = decay_ratio_from_csv(rep, csv, e["plane"], e["mode"])
        assert r is not None and e["ratio"] is not None
        assert abs(r - e["ratio"]) <= 1e-6 * r, f"{e['plane']}{e['mode']}: report {e['ratio']} vs CSV {r}"
        assert e["decaying"] is (e["ratio"] < 1.0)
    slow = [f"{e['plane']}{e['mode']}" for e in d["modes"] if e["decaying"] is False]
    FIGURES.put("compensation.saturations", rep["saturations"])
    FIGURES.put("compensation.not_decaying", d["not_decaying"])
    FIGURES.put("compensation.x2_peak_per_10ms_um", peaks_per_window(csv, "x", 2))
    uncompensated = Path(rep["outputs"]["csv"]).with_suffix(".uncompensated.csv")
    if uncompensated.is_file():
        FIGURES.put("compensation.uncompensated.x2_peak_per_10ms_um", peaks_per_window(md.read_csv(uncompensated), "x", 2))
    # The prediction of the controller that ran (its controller.json's analysis), and its time constant.
    analysis = json.loads((Path(rep["model"]) / "controller.json").read_text())[rep["variant"]]["analysis"]
    x2 = next(a for a in analysis["flexible_mode_damping"] if (a["plane"], a["mode"]) == ("x", 2))
    FIGURES.put("compensation.predicted_x2", {
        "damping_ratio": x2["damping_ratio"], "closed_loop_hz": x2["closed_loop_hz"],
        "time_constant_s": 1.0 / (x2["damping_ratio"] * 2 * np.pi * x2["closed_loop_hz"]),
        "nearest_other_pole": nearest_other_pole(Path(rep["model"]), rep["variant"], x2["closed_loop_hz"])})
    gate("compensation: modes not decaying in the final window are named",
         "a growing mode does not report stable silently", f"not decaying: {d['not_decaying'] or 'none'}; "
         f"stable {rep['stable']}", "-")
    assert d["all_decaying"] is (not slow)
    for name in slow:
        assert name in d["not_decaying"]
