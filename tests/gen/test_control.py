"""LQ controllers of section V (gen/control.py): design identities, observer/regulator structure,
closed loop with the 12-flexible-mode plant, quantisation, budgets and bad configs.

Every gate prints the paper's figure (most are qualitative in the paper: Figs. 5-7), ours and the
margin.
"""
from __future__ import annotations

import doctest
import json
import math
import os
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gen.config import CONFIG_DIR, ConfigError

from gen import control as ctl
from gen import control_cli

ROOT = Path(__file__).resolve().parents[2]
FLEXIBLE = ("flexible_balanced", "flexible_attenuating", "flexible_compensated")


# ----------------------------------------------------------------------------------------------
# Fixtures: the parts, the configured variants, their designs and analyses (once a module)
# ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def parts():
    return ctl.load_parts(CONFIG_DIR)


@pytest.fixture(scope="module")
def config():
    return ctl.load_controller_config(CONFIG_DIR / "controller.toml")


@pytest.fixture(scope="module")
def designs(parts, config):
    return {name: ctl.design_controller(name, spec, parts) for name, spec in config.variants.items()}


@pytest.fixture(scope="module")
def analyses(parts, designs):
    return {name: ctl.analyse_controller(c, parts) for name, c in designs.items()}


def _write_config(tmp_path: Path, text: str) -> Path:
    """A config folder with the real plant/rotor/actuator configs and the given controller.toml."""
    for name in ("plant.toml", "rotor.toml", "actuator.toml"):
        shutil.copy(CONFIG_DIR / name, tmp_path / name)
    (tmp_path / "controller.toml").write_text(text)
    return tmp_path


def _edit(old: str, new: str) -> str:
    text = (CONFIG_DIR / "controller.toml").read_text()
    assert old in text, f"test fixture out of date: {old!r} not in controller.toml"
    return text.replace(old, new, 1)


# ----------------------------------------------------------------------------------------------
# unit: identities and structure
# ----------------------------------------------------------------------------------------------
@pytest.mark.unit
def test_doctests():
    from gen import control_config  # bryson_weight's example
    result = doctest.testmod(control_config, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


@pytest.mark.unit
def test_all_four_variants_configured(config):
    assert tuple(config.variants) == ctl.VARIANTS
    assert config.variants["rigid"].flexible_modes_per_plane == 0
    assert config.variants["rigid"].regulator == "18"
    assert config.variants["rigid"].prefilter != "none" and config.variants["rigid"].prefilter_order == 4
    for name in FLEXIBLE:
        assert config.variants[name].flexible_modes_per_plane == 4      # 8 flexible modes (section VI-B)
        assert config.variants[name].regulator == "19"
    assert config.variants["flexible_compensated"].control_input == "force"


@pytest.mark.unit
def test_lq_gain_is_the_dare_solution(designs):
    for name, c in designs.items():
        lq = c.lq
        A, B, Q, R, P = lq.A_aug, lq.B_aug, lq.Q, lq.R, lq.P
        G = R + B.T @ P @ B
        residual = A.T @ P @ A - P - A.T @ P @ B @ np.linalg.solve(G, B.T @ P @ A) + Q
        rel = np.linalg.norm(residual) / np.linalg.norm(P)
        K = np.linalg.solve(G, B.T @ P @ A)
        print(f"{name}: Riccati residual |res|/|P| = {rel:.1e} (bound 1e-8)")
        assert rel < 1e-8
        assert np.allclose(np.hstack([lq.K_I, lq.K_s]), K, rtol=1e-9, atol=1e-12)
        assert ctl.spectral_radius(A - B @ K) < 1.0


@pytest.mark.unit
def test_kalman_gains_and_current_estimator_identity(designs):
    """(16): L_c = A^-1 L_p, and L_c is the Kalman measurement-update gain P C^T (C P C^T + R)^-1."""
    for name, c in designs.items():
        est = c.estimator
        A, C, P, Q, R = est.A_aug, est.C_aug, est.P, est.Q, est.R
        Lp = np.vstack([est.L_p, est.L_w])
        Lc = np.vstack([est.L_c, est.L_cw])
        ident = np.linalg.norm(A @ Lc - Lp) / np.linalg.norm(Lp)
        M = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
        update = np.linalg.norm(Lc - M) / np.linalg.norm(M)
        # the filter DARE: P = A P A^T - A P C^T (C P C^T + R)^-1 C P A^T + Q
        res = A @ P @ A.T - A @ P @ C.T @ np.linalg.solve(C @ P @ C.T + R, C @ P @ A.T) + Q - P
        print(f"{name}: |A L_c - L_p|/|L_p| = {ident:.1e}, |L_c - P C'(CPC'+R)^-1| = {update:.1e}, "
              f"filter Riccati residual {np.linalg.norm(res) / np.linalg.norm(P):.1e}")
        assert ident < 1e-10 and update < 1e-8
        assert np.linalg.norm(res) / np.linalg.norm(P) < 1e-8
        assert ctl.spectral_radius(A - Lp @ C) < 1.0


@pytest.mark.unit
def test_separation_principle_with_regulator_18(parts, config):
    """Assembly check of (13)-(18): on its own design model, observer + regulator (18) has exactly
    the LQ poles and the estimator poles (the separation principle)."""
    spec = replace(config.variants["flexible_balanced"], regulator="18")
    c = ctl.design_controller("sep", spec, parts, scale=False)
    nominal = ctl.evaluation_plant(parts.modal(spec.flexible_modes_per_plane), parts.actuator,
                                   parts.rotor.stations, parts.cfg, parts.input_delay_s)
    cl = ctl.closed_loop(nominal.system, c.system, ctl.input_map(c))
    lq, est = c.lq, c.estimator
    expected = np.concatenate([
        np.linalg.eigvals(lq.A_aug - lq.B_aug @ np.hstack([lq.K_I, lq.K_s])),
        np.linalg.eigvals(est.A_aug - est.A_aug @ np.vstack([est.L_c, est.L_cw]) @ est.C_aug)])
    got = np.linalg.eigvals(cl.A)
    # pair them up (each expected eigenvalue to the nearest closed-loop one, one to one)
    from scipy.optimize import linear_sum_assignment
    cost = np.abs(expected[:, None] - got[None, :])
    r, k = linear_sum_assignment(cost)
    worst = float(np.max(cost[r, k]))
    print(f"separation: {len(got)} closed-loop poles vs LQ + estimator poles, worst distance {worst:.1e}")
    assert len(expected) == len(got) and worst < 1e-6


@pytest.mark.unit
def test_integrator_gain_written_per_second(designs, parts):
    """K_I is per second (x_i' = K_I (x_ref - x_m)); the controller applies Ts K_I a sample."""
    c = designs["flexible_balanced"]
    s = c.system
    i_i = [k for k, n in enumerate(s.states) if n.startswith("x_i.")]
    scale = c.state_scale[i_i]
    got = s.B[np.ix_(i_i, range(4, 8))] / scale[:, None]
    assert np.allclose(got, parts.cfg.ts_s * c.lq.K_I, rtol=1e-12, atol=1e-15)


@pytest.mark.unit
def test_regulator_19_uses_the_measured_rigid_positions(designs):
    """(19): the rigid-body positions are C_rig^-1 (x_m - C_oth xh_oth), so the sensor rows of the
    substituted estimate reproduce the measurement exactly, whatever the estimate."""
    m = designs["flexible_balanced"].model
    S, Sy = ctl.regulator_substitution(m, "19")
    rng = np.random.default_rng(3)
    for _ in range(3):
        xh = rng.normal(size=m.n)
        y = rng.normal(size=4)
        x2 = S @ xh + Sy @ y
        assert np.allclose(m.sensor_position @ x2, y, atol=1e-12)
        other = np.setdiff1d(np.arange(m.n), m.index["rigid_position"])
        assert np.allclose(x2[other], xh[other])
    S18, Sy18 = ctl.regulator_substitution(m, "18")
    assert np.array_equal(S18, np.eye(m.n)) and not Sy18.any()


@pytest.mark.unit
def test_one_system_per_variant_with_current_estimator(designs):
    """Inputs [x_m (4), x_ref (4)]; outputs i_c (4), or F_r (4) + x_b (4) with compensation; the
    outputs depend on the current sample's x_m through D (the current estimator)."""
    for name, c in designs.items():
        s = c.system
        assert s.inputs[:4] == [f"x_m.{a}" for a in ctl.SENSOR_AXES]
        assert s.inputs[4:] == [f"x_ref.{a}" for a in ctl.SENSOR_AXES]
        if c.spec.control_input == "force":
            assert [o.split(".")[0] for o in s.outputs] == ["F_r"] * 4 + ["x_b"] * 4
        else:
            assert s.outputs == [f"i_c.{a}" for a in ctl.BEARING_AXES]
        d_xm = np.abs(s.D[:4, :4])
        print(f"{name}: {len(s.states)} states, max |D(i_c, x_m)| = {d_xm.max():.3g}")
        assert d_xm.max() > 1e-6
        assert not s.D[:, 4:].any()            # x_ref acts through the integrators only


@pytest.mark.unit
def test_state_scaling_keeps_the_transfer_function(designs, parts):
    c = designs["rigid"]
    assert np.all(np.log2(c.state_scale) == np.round(np.log2(c.state_scale)))   # powers of two
    raw = ctl.design_controller("rigid", c.spec, parts, scale=False)
    f = np.array([10.0, 150.0, 1200.0])
    g1 = ctl.frequency_response(c.system, f)
    g0 = ctl.frequency_response(raw.system, f)
    assert np.allclose(g1, g0, rtol=1e-8, atol=1e-10)


@pytest.mark.unit
def test_prefilter_unity_dc_gain_and_notch(config, parts):
    # The notch by mode index, placed from the rotor model as gen places it (unplaced, the filter
    # would have no notch to test).
    spec = ctl.notches_from_rotor(config.variants["rigid"], parts)
    assert spec.prefilter == "notch_lowpass" and spec.prefilter_notch_hz
    A, B, C, D = ctl.prefilter_discrete(spec, 5e-5)
    assert A.shape == (4, 4)

    def gain(f):
        z = np.exp(2j * np.pi * f * 5e-5)
        return abs((C @ np.linalg.solve(z * np.eye(4) - A, B) + D)[0, 0])

    assert abs(gain(0.0) - 1.0) < 1e-9
    assert ctl.spectral_radius(A) < 1.0
    if spec.prefilter == "notch_lowpass":
        for f in spec.prefilter_notch_hz:
            print(f"prefilter gain at the notch {f} Hz: {gain(f):.2e}")
            assert gain(f) < 1e-3
    lp = replace(spec, prefilter="lowpass", prefilter_cutoff_hz=300.0)
    A, B, C, D = ctl.prefilter_discrete(lp, 5e-5)
    assert abs(gain(300.0) - math.sqrt(0.5)) < 1e-6   # Butterworth: -3 dB at the (pre-warped) cut-off


@pytest.mark.unit
def test_determinism(parts, config):
    a = ctl.design_controller("flexible_balanced", config.variants["flexible_balanced"], parts)
    b = ctl.design_controller("flexible_balanced", config.variants["flexible_balanced"], parts)
    for k in "ABCD":
        assert np.array_equal(getattr(a.system, k), getattr(b.system, k))


# ----------------------------------------------------------------------------------------------
# unit: bad input and budgets
# ----------------------------------------------------------------------------------------------
@pytest.mark.unit
@pytest.mark.parametrize("old,new,field", [
    ("max_displacement_pu = 0.143", "max_displacement_pu = 0.0", "flexible_balanced.max_displacement_pu"),
    ("max_displacement_pu = 0.143", "max_displacement_pu = nan", "flexible_balanced.max_displacement_pu"),
    ("max_displacement_pu = 0.143", "max_displacement_pu = -0.1", "flexible_balanced.max_displacement_pu"),
    ("measurement_rms_pu = ", "measurement_rms_pu = -1 #", "noise.measurement_rms_pu"),
    ("control_input_rms_pu = ", "control_input_rms_pu = 0.0 #", "noise.control_input_rms_pu"),
    ("disturbance_rms_pu = ", "disturbance_rms_pu = inf #", "noise.disturbance_rms_pu"),
    ('regulator = "18"', 'regulator = "20"', "rigid.regulator"),
    ("[flexible_attenuating]", "[flexible_unknown]", "flexible_unknown"),
    ("lanes = 1", "lanes = 3", "budget.lanes"),
    ("lanes = 1 ", "program_depth = 3000\nlanes = 1 ", "budget.program_depth"),
    ("max_control_pu = 1.0", "max_contrl_pu = 1.0", "rigid.max_contrl_pu"),
    ("prefilter_notch_modes = [1]", "prefilter_notch_modes = []", "rigid.prefilter_notch_modes"),
    ("prefilter_notch_modes = [1]", "prefilter_notch_modes = [0]", "rigid.prefilter_notch_modes"),
    ("prefilter_notch_modes = [1]", "prefilter_notch_modes = [13]", "rigid.prefilter_notch_modes"),
    ("prefilter_notch_modes = [1]", "prefilter_notch_modes = [1.5]", "rigid.prefilter_notch_modes"),
    ("prefilter_notch_modes = [1]", 'prefilter_notch_modes = "first"', "rigid.prefilter_notch_modes"),
    ("prefilter_notch_modes = [1]", "prefilter_notch_modes = [1, 2, 3]", "rigid.prefilter_notch_modes"),
    ("prefilter_notch_modes = [1]", "prefilter_notch_modes = [1]\nprefilter_notch_hz = [193.7]",
     "rigid.prefilter_notch_modes"),
    ("prefilter_notch_modes = [1]", "prefilter_notch_scale = 0.1\nprefilter_notch_modes = [1]",
     "rigid.prefilter_notch_scale"),
    ('sensitivity_zone = "B"', 'sensitivity_zone = "C"', "design.sensitivity_zone"),
    ("evaluations = 60", "evaluations = 0", "design.evaluations"),
    ("spectral_radius_max = 0.99995", "spectral_radius_max = 1.5", "design.spectral_radius_max"),
    ("seed = 1 ", "margin = 1 ", "design.margin"),
    ("flexible_modes_per_plane = 4", "flexible_modes_per_plane = 4.5", "flexible_balanced.flexible_modes_per_plane"),
])
def test_bad_config_names_the_field(tmp_path, old, new, field):
    path = _write_config(tmp_path, _edit(old, new)) / "controller.toml"
    with pytest.raises(ConfigError) as err:
        ctl.load_controller_config(path)
    print(f"{field}: {err.value}")
    assert err.value.field == field
    assert "\n" not in str(err.value)


@pytest.mark.unit
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path):
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    r = subprocess.run([sys.executable, "-m", "gen", "control", "--variant", "flexible_nonsense"],
                       cwd=ROOT, capture_output=True, text=True, env=env, timeout=120)
    print(r.stderr.strip())
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "--variant" in r.stderr and "flexible_nonsense" in r.stderr
    cfg = _write_config(tmp_path, _edit("max_control_pu = 1.0", "max_control_pu = nan"))
    r = subprocess.run([sys.executable, "-m", "gen", "control", "--config-dir", str(cfg)],
                       cwd=ROOT, capture_output=True, text=True, env=env, timeout=120)
    print(r.stderr.strip())
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "max_control_pu" in r.stderr


@pytest.mark.unit
def test_budget_refusals(designs):
    c = designs["flexible_balanced"]
    q = ctl.quantised_system(c.system, c.name)
    prog = ctl.compile_program(c, q, 1, 4096)
    print(f"{c.name}: {prog.instructions} instructions, {prog.clocks} clocks a sample ({prog.source})")
    ctl.check_budget(c, prog, 4096, 5000)
    # program RAM too small
    with pytest.raises(ctl.BudgetError) as err:
        ctl.compile_program(c, q, 1, 256)
    print(err.value)
    assert "256" in str(err.value)
    with pytest.raises(ctl.BudgetError) as err:
        ctl.check_budget(c, ctl.Program(prog.instructions, prog.clocks, 1, "test"), 256, 5000)
    assert err.value.field == "budget.program_depth"
    # sample period too short
    with pytest.raises(ctl.BudgetError) as err:
        ctl.check_budget(c, prog, 4096, prog.clocks - 1)
    print(err.value)
    assert "sample period" in str(err.value)
    # a coefficient that does not fit Q5.22 (28-bit)
    big = ctl.StateSpace(c.system.A, c.system.B * 1e3, c.system.C, c.system.D, c.system.states,
                         c.system.inputs, c.system.outputs, c.system.ts)
    with pytest.raises(ctl.BudgetError) as err:
        ctl.quantised_system(big, c.name)
    print(err.value)
    assert "Q5.22" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.unit
def test_write_artefacts_controller_json(tmp_path):
    paths = control_cli.write_artefacts(tmp_path, CONFIG_DIR)
    speeds = ctl.load_controller_config(CONFIG_DIR / "controller.toml").schedule_speeds_rpm
    assert paths == ([tmp_path / "controller.json"]
                     + [tmp_path / "controller_schedule" / f"{v:.0f}" / "controller.json" for v in speeds[1:]]
                     + [tmp_path / "controller_schedule" / "schedule.json"])
    index = json.loads(paths[-1].read_text())
    assert [d["speed_rpm"] for d in index["designs"]] == list(speeds)
    assert index["designs"][0]["dir"] == "."
    for d in index["designs"][1:]:
        sdoc = json.loads((tmp_path / d["dir"] / "controller.json").read_text())
        assert sdoc["design_speed_rpm"] == d["speed_rpm"] and sdoc["variants"] == d["variants"]
        for name in d["variants"]:   # the same format as controller.json
            assert set(sdoc[name]) == set(json.loads(paths[0].read_text())[name])
    doc = json.loads(paths[0].read_text())
    assert "design_speed_rpm" not in doc   # the standstill document as it always was
    assert doc["variants"] == list(ctl.VARIANTS)
    assert doc["format"] == {"variable_bits": 24, "coefficient_bits": 28, "fraction_bits": 22}
    for name in ctl.VARIANTS:
        e = doc[name]
        n, m, p = len(e["states"]), len(e["inputs"]), len(e["outputs"])
        assert np.array(e["A"]).shape == (n, n) and np.array(e["B"]).shape == (n, m)
        assert np.array(e["C"]).shape == (p, n) and np.array(e["D"]).shape == (p, m)
        assert e["ts_s"] == 5e-5
        for key in ("K_s", "K_I", "L_p", "L_c", "L_w", "summary"):
            assert key in e["design"]
        for key in ("closed_loop_stable", "min_flexible_mode_damping", "flexible_mode_damping", "margins",
                    "quantised", "scenarios"):
            assert key in e["analysis"]
        assert len(e["bases"]["state"]) == n and len(e["bases"]["output"]) == p
        assert (e["compensation"] is not None) == (name == "flexible_compensated")
    assert "spillover" in doc["rigid"]["analysis"]


# ----------------------------------------------------------------------------------------------
# accuracy: the closed loop with the 12-flexible-mode plant (section VII)
# ----------------------------------------------------------------------------------------------
@pytest.mark.accuracy
def test_every_variant_stable_with_the_12_mode_plant(analyses, parts):
    assert sum(k == "flexible" for k in parts.plant.mode_kind) == 12
    for name, a in analyses.items():
        damp = ", ".join(f"{d['plane']}{d['mode']} {d['closed_loop_hz']:.0f} Hz {d['damping_ratio']:.4f}"
                         for d in a["flexible_mode_damping"])
        print(f"{name}: paper: stable (section VII); ours: spectral radius {a['spectral_radius']:.6f}, "
              f"margin {1 - a['spectral_radius']:.2e}")
        print(f"    flexible-mode damping: {damp}")
        assert a["closed_loop_stable"]
        assert len(a["flexible_mode_damping"]) == 12


@pytest.mark.accuracy
def test_flexible_controllers_damp_the_flexible_modes_more(analyses):
    rigid = analyses["rigid"]
    r_min = rigid["min_flexible_mode_damping"]
    r_low = min(d["damping_ratio"] for d in rigid["flexible_mode_damping"] if d["mode"] <= 4)
    for name in FLEXIBLE:
        a = analyses[name]
        f_min = a["min_flexible_mode_damping"]
        f_low = min(d["damping_ratio"] for d in a["flexible_mode_damping"] if d["mode"] <= 4)
        print(f"{name}: paper: active control of the flexible modes, rigid controller none (Figs. 5, 6); "
              f"ours: min damping of all 12 modes {f_min:.5f} vs rigid {r_min:.5f} (margin {f_min - r_min:+.5f}); "
              f"of modes 1-4 {f_low:.5f} vs rigid {r_low:.5f} (x{f_low / r_low:.1f})")
        assert f_min > r_min
        assert f_low > r_low


@pytest.mark.accuracy
def test_attenuating_variant_damps_more_than_balanced(analyses):
    bal = analyses["flexible_balanced"]["flexible_mode_damping"]
    att = analyses["flexible_attenuating"]["flexible_mode_damping"]
    b1 = min(d["damping_ratio"] for d in bal if d["mode"] <= 4)
    a1 = min(d["damping_ratio"] for d in att if d["mode"] <= 4)
    bp = analyses["flexible_balanced"]["scenarios"]["disturbance_step"]["peak_per_pu_force"]
    ap = analyses["flexible_attenuating"]["scenarios"]["disturbance_step"]["peak_per_pu_force"]
    print(f"paper: flexible modes attenuated at the expense of the rigid-body modes (Fig. 6); ours: "
          f"min damping of modes 1-4 {a1:.4f} vs balanced {b1:.4f} (x{a1 / b1:.2f}); disturbance peak "
          f"{ap:.3f} vs {bp:.3f} pu per pu force")
    assert a1 > b1
    assert ap > bp


@pytest.mark.accuracy
def test_quantised_controllers_stay_stable(analyses):
    for name, a in analyses.items():
        q = a["quantised"]
        print(f"{name}: paper: 28-bit Q22 coefficients (Table IV); ours: spectral radius {q['spectral_radius']:.6f} "
              f"(float {a['spectral_radius']:.6f}), {q['nonzero_coefficients']} non-zero, max |c| "
              f"{q['max_abs_coefficient']:.2f} of 32")
        assert q["closed_loop_stable"]
        assert q["max_abs_coefficient"] < 32


@pytest.mark.accuracy
def test_integral_action_zero_steady_state_error(designs, parts):
    """Simulate the 0.6 pu step reference at sensor_a.x for 0.5 s: the error goes to zero."""
    for name, c in designs.items():
        cl = ctl.closed_loop(parts.plant.system, c.system, ctl.input_map(c))
        u = np.zeros((6, 1))
        u[0, 0] = ctl.REFERENCE_STEP_PU
        ys, _ = ctl.simulate_steps(cl, u, 10000)
        err = ys[-1, 0, 0] - ctl.REFERENCE_STEP_PU
        others = np.max(np.abs(ys[-1, 1:4, 0]))
        print(f"{name}: paper: step 0.6 pu at sensor one reached (Figs. 5, 6); ours: x_m after 0.5 s "
              f"{ys[-1, 0, 0]:.6f} pu, error {err:.1e} (bound 1e-3), other axes {others:.1e}")
        assert abs(err) < 1e-3 and others < 1e-3


@pytest.mark.accuracy
def test_paper_step_tests(analyses):
    r = analyses["rigid"]["scenarios"]
    for name, a in analyses.items():
        s = a["scenarios"]
        rs, ds = s["reference_step"], s["disturbance_step"]
        print(f"{name}: step {rs['size_pu']} pu at {rs['at']}: peak {rs['peak_pu']:.3f} pu, steady-state error "
              f"{rs['steady_state_error_pu']:.1e}; step force {ds['size_pu']} pu at {ds['at']}: peak "
              f"{ds['peak_pu']:.3f} pu ({ds['peak_per_pu_force']:.3f} per pu), steady state {ds['steady_state_pu']:.1e}")
        assert abs(rs["steady_state_error_pu"]) < 1e-9
        assert abs(ds["steady_state_pu"]) < 1e-9
    assert r["disturbance_step"]["size_pu"] == pytest.approx(0.24)
    for name in FLEXIBLE:
        f = analyses[name]["scenarios"]["disturbance_step"]
        print(f"{name}: paper: the flexible controller tolerates bigger disturbances (0.6 vs 0.24 pu); ours: "
              f"peak {f['peak_per_pu_force']:.3f} vs rigid {r['disturbance_step']['peak_per_pu_force']:.3f} "
              f"pu per pu force (margin x{r['disturbance_step']['peak_per_pu_force'] / f['peak_per_pu_force']:.2f})")
        assert f["peak_per_pu_force"] < r["disturbance_step"]["peak_per_pu_force"]


@pytest.mark.accuracy
def test_controller_states_within_range(analyses):
    for name, a in analyses.items():
        peak = a["scenarios"]["controller_state_peak_pu"]
        print(f"{name}: paper: 24-bit Q22 variables (Table IV, +-2 pu); ours: controller state peak {peak:.3f} pu "
              f"in the test scenarios (margin {2 - peak:.3f})")
        assert peak < 2.0


@pytest.mark.accuracy
def test_rigid_spillover_and_prefilter(analyses):
    s = analyses["rigid"]["spillover"]
    w, wo = s["with_prefilter"], s["without_prefilter"]
    lw, lwo = w["least_damped_mode"], wo["least_damped_mode"]
    print(f"paper: the 4th-order prefilter eliminates the spillover of the residual modes (section VII); "
          f"ours: with it stable={w['closed_loop_stable']}, least damped {lw['plane']}{lw['mode']} "
          f"{lw['damping_ratio']:.5f}; without it stable={wo['closed_loop_stable']}, spectral radius "
          f"{wo['spectral_radius']:.5f}, least damped {lwo['plane']}{lwo['mode']} {lwo['damping_ratio']:.5f}")
    assert w["closed_loop_stable"]
    assert not wo["closed_loop_stable"]


@pytest.mark.accuracy
def test_stability_margins(analyses):
    for name, a in analyses.items():
        m = a["margins"]
        print(f"{name}: paper: no margins given; ours: simultaneous gain margin at the plant input "
              f"{m['gain_lower_db']:.2f} / +{m['gain_upper_db']:.2f} dB, disk margin "
              f"{m['disk_phase_margin_deg']:.1f} deg (min |I - KP| {m['min_return_difference']:.3f} at "
              f"{m['at_hz']:.0f} Hz)")
        assert m["gain_lower"] < 1.0 < m["gain_upper"]
        assert m["min_return_difference"] > 0


# ----------------------------------------------------------------------------------------------
# Designs at the rotor speed ([schedule] of config/controller.toml)
# ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def schedule(parts):
    return control_cli.build_schedule(CONFIG_DIR, parts=parts)


def _written_loop_radius(docs: dict, name: str, speed_rpm: float, parts) -> float:
    """Spectral radius of the loop closed from the matrices of the written controller document of
    ``name`` at ``speed_rpm`` (the 0 rpm design: controller.json's, designed here) and the
    12-flexible-mode plant at that speed, assembled here: x_p' = A_p x_p + B_u G u,
    u = C_c x_c + D_c y, x_c' = A_c x_c + B_c y, y = C_p x_p (G: the compensation's input map)."""
    if speed_rpm == 0.0:   # designed again, without its analysis (the figures checked against)
        from unittest import mock
        with mock.patch.object(ctl, "analyse_controller", lambda ctrl, parts: {}), \
                mock.patch.object(control_cli, "_check_accepted", lambda *args: None):   # it reads the analysis
            doc = control_cli.build_controllers(CONFIG_DIR, only=name, parts=parts)
    else:
        doc = next(d for s, d in docs.items() if float(s) == speed_rpm)
    e = doc[name]
    Ac, Bc, Cc, Dc = (np.array(e[k], dtype=float) for k in ("A", "B", "C", "D"))
    comp = e.get("compensation")
    G = np.eye(4) if not comp else np.hstack([comp["force_gain"] * np.eye(4), -comp["position_gain"] * np.eye(4)])
    plant = parts.at_speed(speed_rpm).plant.system
    Ap, Bu, Cp = plant.A, plant.B[:, :4], plant.C
    Bm, Dm = Bc[:, :4], Dc[:, :4]   # the measurement inputs (the rest: references)
    A = np.block([[Ap + Bu @ G @ Dm @ Cp, Bu @ G @ Cc], [Bm @ Cp, Ac]])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


@pytest.mark.accuracy
def test_scheduled_designs_stable_at_their_own_speed(schedule, parts, config):
    """Each scheduled design against the 12-flexible-mode plant at its own speed: stable (float and
    Q5.22), every plant flexible mode damped, margins on both sides of 1, states inside Q1.22."""
    docs, index = schedule
    assert list(index["speeds_rpm"]) == list(config.schedule_speeds_rpm) and len(docs) >= 1
    checked = 0
    for name, rows in index["analysis"].items():
        for r in rows:
            w = r["least_damped_mode"]
            gm = r["gain_margin_db"]
            print(f"{name} designed at {r['speed_rpm']:.0f} rpm, plant at {r['speed_rpm']:.0f} rpm: paper: not "
                  f"given (its tests run at standstill); ours: stable {r['closed_loop_stable']} (spectral radius "
                  f"{r['spectral_radius']:.6f}, margin {1 - r['spectral_radius']:.2e}), quantised "
                  f"{r['quantised_closed_loop_stable']}, min flexible-mode damping {r['min_flexible_mode_damping']:.6f} "
                  f"({w['plane']}{w['mode']} at {w['closed_loop_hz']:.1f} Hz), gain margin {gm[0]:.2f} / "
                  f"+{gm[1]:.2f} dB, disk margin {r['disk_phase_margin_deg']:.1f} deg, state peak "
                  f"{r['controller_state_peak_pu']:.3f} pu (limit 2)")
            # build_schedule refuses a design that is unstable (float or Q5.22) or whose states leave
            # Q1.22 (control_cli._check_accepted): asserting those figures here could not fail.
            # Independent of that analysis: the loop closed anew from the written matrices.
            rho = _written_loop_radius(docs, name, r["speed_rpm"], parts)
            print(f"  written controller.json matrices, loop closed here: spectral radius {rho:.6f} "
                  f"(analysis {r['spectral_radius']:.6f}), margin {1 - rho:.2e}")
            assert rho < 1.0
            assert abs(rho - r["spectral_radius"]) <= 1e-9
            assert r["min_flexible_mode_damping"] > 0.0
            assert gm[0] < 0.0 < gm[1]
            checked += 1
    designed = sum(len(rows) for rows in index["analysis"].values())
    print(f"scheduled designs checked: {checked} of {designed}")
    assert checked == designed >= len(config.schedule_speeds_rpm)
    for lo in index["left_out"]:
        print(f"{lo['variant']} at {lo['speed_rpm']:.0f} rpm: left out ({lo['reason']})")
        assert lo["speed_rpm"] not in [r["speed_rpm"] for r in index["analysis"][lo["variant"]]]
    # The point of the schedule: at the top speed the standstill flexible_balanced loses the plant,
    # the design at that speed holds it.
    top = max(index["speeds_rpm"])
    at_top = parts.at_speed(top)
    std = ctl.design_controller("flexible_balanced", config.variants["flexible_balanced"], parts)
    rho_std = ctl.loop_summary(std.system, ctl.input_map(std), at_top)["spectral_radius"]
    rho_own = index["analysis"]["flexible_balanced"][-1]["spectral_radius"]
    print(f"flexible_balanced at {top:.0f} rpm: designed at 0 rpm spectral radius {rho_std:.6f}, designed at "
          f"{top:.0f} rpm {rho_own:.6f}")
    assert rho_std > 1.0 > rho_own


@pytest.mark.unit
def test_standstill_design_unchanged_by_the_schedule(parts):
    """The 0 rpm entry of the schedule is controller.json's design itself (parts.at_speed(0) is
    the same parts; no speed key is added), and a design speed changes the design."""
    assert parts.at_speed(0.0) is parts and parts.design_speed_rpm == 0.0
    doc = control_cli.build_controllers(CONFIG_DIR, only="flexible_balanced", parts=parts)
    assert "design_speed_rpm" not in doc
    fast = control_cli.build_controllers(CONFIG_DIR, only="flexible_balanced", speed_rpm=6000.0, parts=parts)
    assert fast["design_speed_rpm"] == 6000.0
    a, b = np.array(doc["flexible_balanced"]["A"]), np.array(fast["flexible_balanced"]["A"])
    print(f"flexible_balanced A at 0 / 6000 rpm: max |difference| {np.max(np.abs(a - b)):.3g}; notch "
          f"{doc['flexible_balanced']['design']['prefilter']['notch_hz']} -> "
          f"{fast['flexible_balanced']['design']['prefilter']['notch_hz']} Hz")
    assert a.shape == b.shape and np.max(np.abs(a - b)) > 1e-6
    assert fast["flexible_balanced"]["design"]["prefilter"]["notch_hz"][0] > 1704.0


SCHEDULE_TOML = (CONFIG_DIR / "controller.toml").read_text()


@pytest.mark.unit
@pytest.mark.parametrize("old,new,field", [
    ("speeds_rpm = [0, 1000", "speeds_rpm = [500, 1000", "schedule.speeds_rpm"),
    ("speeds_rpm = [0, 1000, 2000", "speeds_rpm = [0, 2000, 1000", "schedule.speeds_rpm"),
    ("speeds_rpm = [0, 1000", "speeds_rpm = [0, 1000.5", "schedule.speeds_rpm"),
    ("speeds_rpm = [0, 1000", "speeds_rpm = [0, 40000", "schedule.speeds_rpm"),
    ("rigid = [4000, 5000, 6000]", "rigid = [0, 4000]", "schedule.leave_out.rigid"),
    ("rigid = [4000, 5000, 6000]", "rigid = [4500]", "schedule.leave_out.rigid"),
    ("rigid = [4000, 5000, 6000]", "rigid_x = [4000]", "schedule.leave_out.rigid_x"),
    ('notch_follows_whirl = ["flexible_balanced"', 'notch_follows_whirl = ["flexible_x"', "schedule.notch_follows_whirl"),
    ("speeds_rpm = [0", "speed_rpm = [0", "schedule.speed_rpm"),
])
def test_bad_schedule_names_the_field(tmp_path, old, new, field):
    assert old in SCHEDULE_TOML
    folder = _write_config(tmp_path, SCHEDULE_TOML.replace(old, new, 1))
    with pytest.raises(ConfigError) as err:
        ctl.load_controller_config(folder / "controller.toml")
    print(err.value)
    assert field in str(err.value) and "\n" not in str(err.value)


@pytest.mark.unit
def test_unstable_scheduled_design_is_refused(tmp_path, parts):
    """The rigid variant kept at 4000 rpm: its notch does not hold the whirling 1st bending mode;
    the schedule refuses it with one line naming the variant, the speed and the fix."""
    text = SCHEDULE_TOML.replace("rigid = [4000, 5000, 6000]", "rigid = [5000, 6000]", 1)
    text = text.replace("speeds_rpm = [0, 1000, 2000, 3000, 4000", "speeds_rpm = [0, 4000", 1)
    folder = _write_config(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        control_cli.build_schedule(folder, standstill={"variants": []}, parts=parts)
    print(err.value)
    msg = str(err.value)
    assert "rigid designed at 4000 rpm" in msg and "unstable" in msg and "leave_out" in msg and "\n" not in msg
