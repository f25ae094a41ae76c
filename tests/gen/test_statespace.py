"""The overall state-space model (9)-(11), its ZOH equivalent and the per-unit transformation (20)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate
import scipy.signal

from gen.config import CONFIG_DIR, ConfigError
from gen.fixedpoint import Q_COEFFICIENT, quantise
from gen.statespace import StateSpace, load_plant_config, overall_model

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def parts():
    from gen.actuator import load_actuator
    from gen.rotor import load_rotor

    cfg = load_plant_config(CONFIG_DIR / "plant.toml")
    rotor = load_rotor(CONFIG_DIR / "rotor.toml")
    act = load_actuator(CONFIG_DIR / "actuator.toml")
    modal = rotor.modal_reduction(n_flexible_per_plane=cfg.flexible_modes_per_plane)
    return cfg, rotor, act, modal


@pytest.fixture(scope="module")
def model(parts):
    cfg, rotor, act, modal = parts
    return overall_model(modal, act, rotor.stations, cfg)


@pytest.mark.unit
def test_zoh_matches_integration_of_the_continuous_model(model, parts):
    """Independent check: integrate x' = A x + B u with u held over Ts (DOP853, tight tolerances)."""
    cfg = parts[0]
    sys_pu = model.per_unit()
    d = sys_pu.zoh(cfg.ts_s)
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(3):
        x0 = rng.uniform(-0.5, 0.5, len(sys_pu.states))
        u = rng.uniform(-0.5, 0.5, len(sys_pu.inputs))
        sol = scipy.integrate.solve_ivp(lambda t, x: sys_pu.A @ x + sys_pu.B @ u, (0, cfg.ts_s), x0,
                                        method="DOP853", rtol=1e-12, atol=1e-14)
        x1 = d.A @ x0 + d.B @ u
        err = np.max(np.abs(sol.y[:, -1] - x1)) / max(1.0, np.max(np.abs(x1)))
        worst = max(worst, err)
    print(f"ZOH vs numerical integration over Ts: max relative error {worst:.2e} (bound 1e-8)")
    assert worst < 1e-8


@pytest.mark.unit
def test_zoh_matches_scipy_cont2discrete(model, parts):
    cfg = parts[0]
    s = model.per_unit()
    Ad, Bd, *_ = scipy.signal.cont2discrete((s.A, s.B, s.C, s.D), cfg.ts_s, method="zoh")
    d = s.zoh(cfg.ts_s)
    assert np.allclose(d.A, Ad, rtol=1e-10, atol=1e-12)
    assert np.allclose(d.B, Bd, rtol=1e-10, atol=1e-12)


@pytest.mark.unit
def test_per_unit_keeps_the_dynamics(model):
    si, pu = model.continuous, model.per_unit()
    ev_si = np.linalg.eigvals(si.A)
    ev_pu = np.linalg.eigvals(pu.A)
    # each eigenvalue of one has a match in the other (similarity transform keeps the spectrum)
    mismatch = max(np.min(np.abs(ev_pu - ev)) / max(1.0, abs(ev)) for ev in ev_si)
    assert mismatch < 1e-8
    # Frequency response: G_pu(s) = T_y G(s) T_u^-1 at a few frequencies.
    for f in (10.0, 200.0, 1500.0):
        s = 2j * np.pi * f
        n = len(si.states)
        g_si = si.C @ np.linalg.solve(s * np.eye(n) - si.A, si.B) + si.D
        g_pu = pu.C @ np.linalg.solve(s * np.eye(n) - pu.A, pu.B) + pu.D
        expect = (g_si / model.output_base[:, None]) * model.input_base[None, :]
        assert np.allclose(g_pu, expect, rtol=1e-6, atol=1e-12)


@pytest.mark.unit
def test_open_loop_structure(parts):
    """With k_x the four rigid-body modes are unstable (one real pole each); without it and at
    standstill the flexible modes keep their free-free frequencies and measured damping."""
    cfg, rotor, act, modal = parts
    m = overall_model(modal, act, rotor.stations, cfg)
    poles = np.linalg.eigvals(m.continuous.A)
    unstable = poles[poles.real > 1e-6]
    print(f"open-loop unstable poles: {len(unstable)} at {np.round(unstable.real, 1)} 1/s")
    assert len(unstable) == sum(k == "rigid" for k in modal.kind)
    free = overall_model(modal, act, rotor.stations, cfg, linear_forces=False)
    poles = np.linalg.eigvals(free.continuous.A)
    flex_hz = sorted({round(f, 3) for f, k in zip(modal.frequency_hz, modal.kind) if k == "flexible"})
    for f in flex_hz:
        wn = 2 * np.pi * f
        nearest = poles[np.argmin(np.abs(np.abs(poles) - wn) + 1e9 * (poles.imag <= 0))]
        assert abs(abs(nearest) - wn) / wn < 1e-5   # eigen-solver precision of the modal matrices
    # the rigid-body modes of a free-free rotor without bearing stiffness: double poles at zero
    # (a defective double eigenvalue: the eigen-solver resolves it to about sqrt(eps) * scale)
    assert np.sum(np.abs(poles) < 1e-2) == 2 * sum(k == "rigid" for k in modal.kind)


@pytest.mark.unit
def test_gyroscopic_coupling_at_speed_splits_the_modes(parts):
    cfg, rotor, act, modal = parts
    still = overall_model(modal, act, rotor.stations, cfg, speed_rpm=0.0, linear_forces=False)
    fast = overall_model(modal, act, rotor.stations, cfg, speed_rpm=12000.0, linear_forces=False)
    f_still = np.sort(np.abs(np.linalg.eigvals(still.continuous.A).imag)) / (2 * np.pi)
    f_fast = np.sort(np.abs(np.linalg.eigvals(fast.continuous.A).imag)) / (2 * np.pi)
    assert np.max(np.abs(f_fast - f_still)) > 1.0   # forward/backward whirl split


@pytest.mark.unit
def test_emulator_fits_the_coefficient_format(parts, model):
    cfg = parts[0]
    d = model.discrete_per_unit(cfg.ts_s)
    for name in "ABCD":
        quantise(getattr(d, name), Q_COEFFICIENT, f"emulator {name}")
    radius = np.max(np.abs(np.linalg.eigvals(d.A)))
    print(f"emulator: {len(d.states)} states, {d.nonzero_coefficients()} non-zero coefficients, "
          f"largest pole radius {radius:.6f}")


@pytest.mark.unit
def test_state_space_shape_is_checked():
    with pytest.raises(ValueError, match="shape"):
        StateSpace(np.zeros((2, 2)), np.zeros((2, 1)), np.zeros((1, 3)), np.zeros((1, 1)),
                   ["a", "b"], ["u"], ["y"])


def _bad_config(tmp_path: Path, old: str, new: str) -> Path:
    d = tmp_path / "config"
    shutil.copytree(CONFIG_DIR, d)
    text = (d / "plant.toml").read_text()
    assert old in text
    (d / "plant.toml").write_text(text.replace(old, new, 1))
    return d


@pytest.mark.unit
@pytest.mark.parametrize("old,new,field", [
    ("cutoff_hz = 5000.0", "cutoff_hz = 5000.0 + 1", "<syntax>"),
    ("[sensor_filter]", "[sampling]\nts_s = 5.0e-5\n\n[sensor_filter]", "sampling"),   # config/hardware.toml's
    ("cutoff_hz = 5000.0", "cutoff_hz = 20000.0", "sensor_filter.cutoff_hz"),
    ("speed_rpm = 0.0", "speed_rpm = -10.0", "rotor.speed_rpm"),
    ("flexible_modes_per_plane = 6", "flexible_modes_per_plane = 6.5", "rotor.flexible_modes_per_plane"),
    ("order = 1", "order = \"one\"", "sensor_filter.order"),
    ("rigid_velocity_reference_hz = 100.0", "rigid_velocity_reference_hz = nan", "per_unit.rigid_velocity_reference_hz"),
])
def test_bad_plant_config_names_the_field(tmp_path, old, new, field):
    d = _bad_config(tmp_path, old, new)
    with pytest.raises(ConfigError) as err:
        load_plant_config(d / "plant.toml")
    assert err.value.field == field
    proc = subprocess.run([sys.executable, "-m", "gen", "statespace", "--config-dir", str(d)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], proc.stderr


@pytest.mark.unit
def test_plant_json_has_the_documented_keys():
    model_dir = Path(os.environ.get("AMB_MODEL_DIR", ROOT / "build" / "model"))
    path = model_dir / "plant.json"
    if not path.exists():
        pytest.fail(f"{path} missing: build the `model` target first")
    data = json.loads(path.read_text())
    for key in ("ts_s", "clock_hz", "clocks_per_sample", "speed_rpm", "bases", "stations", "modal",
                "actuator", "sensor_filter", "continuous", "emulator"):
        assert key in data, key
    emu = StateSpace.from_json(data["emulator"])
    assert emu.ts == pytest.approx(5e-5)
    assert data["clocks_per_sample"] == 5000
    assert len(emu.outputs) == 4 and len(emu.inputs) == 6
