"""gen/sensitivity.py (ctest sweep.prediction, label unit): the predicted input sensitivity.

- the prediction is the loop the bench measures: a multisine added at the plant's current input of
  gen's own discrete loop (controller as rounded for the HDL, plant with its input delay),
  simulated in time from its periodic steady state and estimated by H1 as the bench does
  (rectangular window, one period a segment), gives the predicted S_jj on every line;
- S and L agree with gen/control.return_difference (|S_jj| <= 1 / min sigma(I - K P));
- the ISO 14839-3 zones at their limits; the command line's one-line errors (exit 2) and its
  print/plot/json on a report;
- the coverage factor of the gate (tests/sweep/sweep_gate.py) holds on the H1 estimator itself.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from gen import sensitivity as sens  # noqa: E402
from gen.control import return_difference, load_parts  # noqa: E402
from gen.config import CONFIG_DIR  # noqa: E402
import sweep_gate  # noqa: E402
sys.path.insert(0, str(ROOT / "tests"))
import bench_paths  # noqa: E402  (tests/bench_paths.py)

PY = sys.executable


@pytest.fixture(scope="module")
def parts():
    return load_parts(CONFIG_DIR)


def model_dir() -> Path:
    return bench_paths.model_dir("controller.json")


def multisine(n: int, bins: np.ndarray, rms: float) -> np.ndarray:
    m = len(bins)
    phase = -np.pi * np.arange(m) * (np.arange(m) + 1) / m      # Schroeder
    a = rms * math.sqrt(2.0 / m)
    t = np.arange(n)
    return a * np.sum(np.cos(2 * np.pi * np.outer(t, bins) / n + phase[None, :]), axis=1)


def simulate_h1(loop: sens.Loop, axis: int, n: int, bins: np.ndarray):
    """The loop with a multisine d at the plant input of ``axis``, simulated in time over one period
    from its periodic steady state (x0 = A^n x0 + the period's forced response, so no transient is
    left), and H1 = U / D at the lines (rectangular window, one period)."""
    P, K = loop.plant, loop.controller
    e = np.zeros(4)
    e[axis] = 1.0
    A = np.block([[P.A + P.B @ K.D @ P.C, P.B @ K.C], [K.B @ P.C, K.A]])
    B = np.concatenate([P.B @ e, np.zeros(K.A.shape[0])])
    Cu = np.concatenate([K.D[axis] @ P.C, K.C[axis]])     # c_j = Cu x; u_j = c_j + d
    d = multisine(n, bins, 0.02)

    def period(x):
        us = np.empty(n)
        for k in range(n):
            us[k] = Cu @ x + d[k]
            x = A @ x + B * d[k]
        return x, us

    forced, _ = period(np.zeros(A.shape[0]))
    x0 = np.linalg.solve(np.eye(A.shape[0]) - np.linalg.matrix_power(A, n), forced)
    x_end, us = period(x0)
    assert np.allclose(x_end, x0, atol=1e-9 * max(1.0, np.max(np.abs(x0))))
    return np.fft.rfft(us)[bins] / np.fft.rfft(d)[bins]


@pytest.mark.unit
@pytest.mark.parametrize("variant", ["rigid", "flexible_compensated"])
def test_prediction_is_the_loop_measured_by_h1(parts, variant):
    loop = sens.load_loop(model_dir(), variant, parts=parts)
    n = 512
    bins = np.unique(np.round(np.geomspace(2, 120, 25)).astype(int))
    for axis in (0, 3):
        H = simulate_h1(loop, axis, n, bins)
        S, L = sens.sensitivity(loop, bins / (n * loop.ts))
        err = np.max(np.abs(H / S[:, axis] - 1))
        print(f"{variant} axis {axis}: simulated H1 against the predicted S_jj on {len(bins)} lines: "
              f"max relative difference {err:.2e} (limit 1e-9)")
        assert err < 1e-9
        assert np.allclose(L[:, axis], 1 / S[:, axis] - 1)


@pytest.mark.unit
def test_sensitivity_within_the_return_difference(parts):
    loop = sens.load_loop(model_dir(), "flexible_balanced", parts=parts)
    f = sens.dense_grid(loop)
    S, _ = sens.sensitivity(loop, f)
    from gen.statespace import StateSpace
    P = loop.plant
    plant6 = StateSpace(P.A, np.hstack([P.B, np.zeros((P.A.shape[0], 2))]), P.C, np.zeros((4, 6)), P.states,
                        list(P.inputs) + ["d1", "d2"], P.outputs, P.ts)
    Kc = loop.controller
    ctrl8 = StateSpace(Kc.A, np.hstack([Kc.B, np.zeros_like(Kc.B)]), Kc.C, np.hstack([Kc.D, np.zeros_like(Kc.D)]),
                       Kc.states, list(Kc.inputs) + ["r"] * 4, Kc.outputs, Kc.ts)
    rd = return_difference(plant6, ctrl8, np.eye(4), f)
    peak = float(np.max(np.abs(S)))
    print(f"peak |S_jj| {peak:.4f} <= 1 / min sigma(I - KP) = {1 / rd['min_return_difference']:.4f}")
    assert peak <= 1 / rd["min_return_difference"] * (1 + 1e-9)
    assert peak > 1.0


@pytest.mark.unit
def test_zones_at_their_limits():
    assert [sens.zone(x) for x in (1.0, 2.999, 3.0, 3.999, 4.0, 4.999, 5.0, math.inf)] == \
        ["A", "A", "B", "B", "C", "C", "D", "D"]
    assert [round(20 * math.log10(v), 2) for v in sens.ZONE_LIMITS.values()] == [9.54, 12.04, 13.98]


def run_cli(*args, cwd=ROOT):
    """``python -m gen sensitivity`` on this process's BLAS (AMB_GEN_BLAS=native: the kernel and the
    thread count of this environment, not gen's pinned ones), so that its prediction is the same
    bits as the synthetic report this process computed (the plumbing is under test, not the kernel)."""
    return subprocess.run([PY, "-m", "gen", "sensitivity", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, env={**os.environ, "OPENBLAS_NUM_THREADS": os.environ["OPENBLAS_NUM_THREADS"],
                                          "AMB_GEN_BLAS": "native", "MPLBACKEND": "Agg"})


def synthetic_report(parts, variant: str, path: Path, n: int = 1024) -> dict:
    """A sweep report whose measurement is the prediction itself (the CLI's plumbing only)."""
    loop = sens.load_loop(model_dir(), variant, parts=parts)
    bins = np.unique(np.round(np.geomspace(1, 120, 40)).astype(int))
    f = bins / (n * loop.ts)
    S, L = sens.sensitivity(loop, f)
    fr = {}
    for j, key in enumerate(sens.AXIS_KEYS):
        k = int(np.argmax(np.abs(S[:, j])))
        fr[key] = {"peak_db": float(sens.db(S[k, j])), "peak_hz": float(f[k]), "zone": sens.zone(abs(S[k, j])),
                   "frequencies": f.tolist(), "magnitude_db": sens.db(S[:, j]).tolist(),
                   "phase_deg": np.degrees(np.angle(S[:, j])).tolist(), "coherence": [0.99] * len(f),
                   "open_loop_magnitude_db": sens.db(L[:, j]).tolist(),
                   "open_loop_phase_deg": np.degrees(np.angle(L[:, j])).tolist(), "averages": 8}
    rep = {"status": "ok", "scenario": "sweep", "variant": variant, "controller": variant, "speed_rpm": 0.0,
           "controller_design_speed_rpm": 0.0, "model": str(model_dir()), "plant_model": "reduced",
           "sweep": {"periods": 8, "rms_pu": 0.02, "zone_limits": {"A_B": 3, "B_C": 4, "C_D": 5}},
           "frequency_response": fr}
    path.write_text(json.dumps(rep))
    return rep


@pytest.mark.unit
def test_cli_prints_plots_and_writes_json(parts, tmp_path):
    synthetic_report(parts, "rigid", tmp_path / "sweep.json")
    r = run_cli("--report", tmp_path / "sweep.json", "--plot", tmp_path / "plots" / "sweep.png",
                "--json", tmp_path / "out.json")
    print(r.stdout)
    assert r.returncode == 0, r.stderr
    assert "bearing_b_y" in r.stdout and "disk margin" in r.stdout
    assert (tmp_path / "plots" / "sweep.png").stat().st_size > 10000
    doc = json.loads((tmp_path / "out.json").read_text())
    ax = doc["axes"]["bearing_a_x"]
    assert ax["measured"]["peak_db"] == pytest.approx(ax["predicted"]["peak_db"], abs=1e-9)
    assert ax["predicted_dense"]["peak_db"] >= ax["predicted"]["peak_db"] - 1e-9


@pytest.mark.unit
def test_cli_bad_input_one_line_exit_2(parts, tmp_path):
    cases = []
    cases.append((["--report", tmp_path / "missing.json"], "no sweep report"))
    (tmp_path / "nofr.json").write_text(json.dumps({"status": "ok", "scenario": "disturbance"}))
    cases.append((["--report", tmp_path / "nofr.json"], "no frequency response"))
    rep = synthetic_report(parts, "rigid", tmp_path / "bad_variant.json")
    rep["variant"] = rep["controller"] = "stiff"
    (tmp_path / "bad_variant.json").write_text(json.dumps(rep))
    cases.append((["--report", tmp_path / "bad_variant.json"], "unknown variant 'stiff'"))
    cases.append((["--variant", "flexible_balanced", "--design-speed", "4500"], "no controller design at 4500 rpm"))
    for args, text in cases:
        r = run_cli(*args)
        print(args[-1], "->", r.stderr.strip())
        assert r.returncode == 2
        assert len(r.stderr.strip().splitlines()) == 1 and text in r.stderr
        assert "Traceback" not in r.stderr


@pytest.mark.unit
def test_coverage_factor_holds():
    """Monte Carlo of the H1 magnitude estimate with n_d periods and the estimated coherence: the
    share of lines whose normalised error exceeds the coverage factor for probability p is p."""
    rng = np.random.default_rng(14839)
    for nd in (4, 16):
        for g2 in (0.9, 0.99):
            s2 = (1 - g2) / g2
            m = 400_000
            U = 1.0 + (rng.standard_normal((m, nd)) + 1j * rng.standard_normal((m, nd))) * math.sqrt(s2 / 2)
            H = U.mean(axis=1)
            g2h = np.abs(H) ** 2 / np.mean(np.abs(U) ** 2, axis=1)
            r = np.abs(np.abs(H) - 1) / np.abs(H) / sweep_gate.random_error(g2h, nd)
            k = sweep_gate.coverage_factor(nd, comparisons=1, alpha=1e-3)
            share = float(np.mean(r > k))
            print(f"n_d {nd}, coherence {g2}: k {k:.2f}, exceeded by {share:.2e} of the lines (target 1e-3)")
            assert 0.8e-3 < share < 1.2e-3


@pytest.mark.unit
def test_gate_logic_on_a_synthetic_report(parts, tmp_path):
    """tests/sweep/sweep_gate.judge: a measurement equal to the prediction passes; the same with
    its magnitude 3 dB off at one line fails that line; too few coherent lines fail the axis."""
    rep = synthetic_report(parts, "flexible_balanced", tmp_path / "sweep.json")
    loop = sens.loop_of_report(rep, tmp_path / "sweep.json", parts=parts)
    verdicts = sweep_gate.judge(rep, loop, comparisons=160)
    assert len(verdicts) == 4 and all(v.passed for v in verdicts)
    assert all(v.worst_deviation_db < 1e-9 for v in verdicts)
    ax = rep["frequency_response"]["bearing_b_y"]
    ax["magnitude_db"][25] += 3.0     # the tolerance there: 1.4 dB (coherence 0.99, 8 averages)
    ax["coherence"][:20] = [0.5] * 20
    v = {x.axis: x for x in sweep_gate.judge(rep, loop, comparisons=160)}
    print(v["bearing_b_y"].line("flexible_balanced"))
    assert v["bearing_b_y"].failed_lines == 1 and not v["bearing_b_y"].passed
    assert not v["bearing_b_y"].enough_lines and v["bearing_a_x"].passed
