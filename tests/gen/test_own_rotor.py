"""A rotor that is not the paper's (docs/your_rotor.md), the generator's side (ctest gen.own_rotor,
label unit): the model-chosen fixed-point scaling, notches by bending mode, the rotor's own [fit]
targets, the rotor mass from the rotor model, and ``python -m gen design``'s input, search
bookkeeping and --write. The whole flow with the bench is tests/rotors (label rotors)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from gen import control as ctl  # noqa: E402
from gen.config import ConfigError  # noqa: E402
from gen.control_budget import (COEFFICIENT_LIMIT, STATE_PEAK_TARGET_PU, BudgetError,  # noqa: E402
                                coefficient_fitting_shifts)
from gen.statespace import StateSpace  # noqa: E402

CONFIG = ROOT / "config"
EXAMPLES = ROOT / "examples" / "rotors"


def own_config(tmp_path: Path, rotor: str) -> Path:
    """config/ with an example rotor's file as rotor.toml (what a user does first)."""
    d = tmp_path / rotor
    d.mkdir()
    for f in CONFIG.glob("*.toml"):
        shutil.copy(f, d / f.name)
    shutil.copy(EXAMPLES / rotor / "rotor.toml", d / "rotor.toml")
    return d


def gen(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([sys.executable, "-m", "gen", *args], cwd=ROOT, capture_output=True, text=True,
                          env=env, timeout=600)


# ---- fixed point ------------------------------------------------------------------------------

@pytest.mark.unit
@pytest.mark.parametrize("seed", range(20))
def test_coefficient_fitting_shifts_meet_every_bound(seed):
    """A system that fits (coefficients within 20, peaks within 0.5 pu) seen through a random
    power-of-two state scaling (shifts -8..8: coefficients up to ~1e6, peaks up to ~100 pu, as a
    badly scaled rotor model gives): the shifts found put every coefficient within the limit and
    every state's peak within 1 pu."""
    rng = np.random.default_rng(seed)
    n = 12
    A = rng.uniform(-20, 20, (n, n)) * (rng.random((n, n)) < 0.4)
    np.fill_diagonal(A, rng.uniform(-1, 1, n))
    B = rng.uniform(-20, 20, (n, 8)) * (rng.random((n, 8)) < 0.5)
    C = rng.uniform(-20, 20, (4, n))
    peak = rng.uniform(1e-3, 0.5, n)
    s0 = rng.integers(-8, 9, n).astype(float)      # stored = 2^-s0 x the fitting state
    t0 = 2.0 ** -s0
    sys_ = StateSpace(t0[:, None] * A / t0[None, :], t0[:, None] * B, C / t0[None, :], np.zeros((4, 8)),
                      [f"s{i}" for i in range(n)], [f"u{i}" for i in range(8)], [f"y{i}" for i in range(4)], 5e-5)
    scaled_peak = peak * t0
    assert max(np.max(np.abs(sys_.A)), np.max(np.abs(sys_.B)), np.max(np.abs(sys_.C))) > 32 or np.max(scaled_peak) > 1
    s = coefficient_fitting_shifts(sys_, scaled_peak, "demo")
    t = 2.0 ** s
    assert np.all(s == np.round(s))
    assert np.max(np.abs(t[:, None] * sys_.A / t[None, :])) <= COEFFICIENT_LIMIT
    assert np.max(np.abs(t[:, None] * sys_.B)) <= COEFFICIENT_LIMIT
    assert np.max(np.abs(sys_.C / t[None, :])) <= COEFFICIENT_LIMIT
    assert np.max(scaled_peak * t) <= STATE_PEAK_TARGET_PU


@pytest.mark.unit
def test_coefficient_fitting_shifts_refuses_what_no_scaling_fits():
    A = np.array([[40.0]])      # a diagonal entry: no similarity by a diagonal changes it
    sys_ = StateSpace(A, np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)), ["a"], ["u"], ["y"], 1.0)
    with pytest.raises(BudgetError) as err:
        coefficient_fitting_shifts(sys_, np.array([0.1]), "demo")
    assert "A (diagonal)" in str(err.value) and "\n" not in str(err.value)
    # an output gain of 100 on a state that peaks at 1 pu: scaling it down overflows the peak
    sys_ = StateSpace(np.zeros((1, 1)), np.ones((1, 1)), np.array([[100.0]]), np.zeros((1, 1)), ["a"], ["u"],
                      ["y"], 1.0)
    with pytest.raises(BudgetError) as err:
        coefficient_fitting_shifts(sys_, np.array([1.0]), "demo")
    assert "state 'a'" in str(err.value)
    # a modest output gain (6.6) on a state that peaks at 126 pu (an unstable design's): scaled
    # down to 1 pu its gain would be 843 (the case a first version of the bounds let through)
    sys_ = StateSpace(np.zeros((1, 1)), np.ones((1, 1)), np.array([[6.59]]), np.zeros((1, 1)), ["a"], ["u"],
                      ["y"], 1.0)
    with pytest.raises(BudgetError):
        coefficient_fitting_shifts(sys_, np.array([126.4]), "demo")


@pytest.fixture(scope="module")
def paper_parts():
    return ctl.load_parts(CONFIG)


@pytest.mark.unit
def test_paper_controllers_keep_the_test_peak_scaling(paper_parts):
    """The paper rotor's controllers fit Q5.22 with the scaling they always had: the model-chosen
    one is not used, so their coefficients are the same bits as before it existed."""
    cc = ctl.load_controller_config(CONFIG / "controller.toml")
    for name, spec in cc.variants.items():
        c = ctl.design_controller(name, spec, paper_parts)
        assert c.state_scaling == "test peaks", name
        assert np.max(np.abs(c.state_scale)) <= 1.0


# ---- notches by bending mode --------------------------------------------------------------------

@pytest.mark.unit
def test_notches_follow_the_rotor(tmp_path, paper_parts):
    cc = ctl.load_controller_config(CONFIG / "controller.toml")
    assert cc.variants["rigid"].prefilter_notch_modes == (1,)
    assert cc.variants["flexible_balanced"].prefilter_notch_modes == (5,)   # "first_unobserved": 4 modes + 1
    paper = paper_parts.rotor.free_free_hz(5)
    assert ctl.notches_from_rotor(cc.variants["rigid"], paper_parts).prefilter_notch_hz == (paper[0],)
    assert ctl.notches_from_rotor(cc.variants["flexible_balanced"], paper_parts).prefilter_notch_hz == (paper[4],)
    own = ctl.load_parts(own_config(tmp_path, "long_soft"))
    f = own.rotor.free_free_hz(5)
    assert abs(f[0] - 162.5) < 1.0                       # this rotor's first bending mode, not 193.7 Hz
    assert ctl.notches_from_rotor(cc.variants["rigid"], own).prefilter_notch_hz == (f[0],)
    scaled = replace(cc.variants["rigid"], prefilter_notch_scale=0.97)
    assert ctl.notches_from_rotor(scaled, own).prefilter_notch_hz == (0.97 * f[0],)
    hz = replace(cc.variants["rigid"], prefilter_notch_modes=(), prefilter_notch_hz=(150.0,))
    assert ctl.notches_from_rotor(hz, own).prefilter_notch_hz == (150.0,)   # the Hz form as given


# ---- the rotor's own targets and mass -------------------------------------------------------------

@pytest.mark.unit
def test_gen_rotor_compares_with_the_configs_targets(tmp_path):
    r = gen("rotor", "--json", "--config", str(EXAMPLES / "short_stiff" / "rotor.toml"))
    assert r.returncode == 0, r.stderr
    import json
    data = json.loads(r.stdout)
    assert data["targets"] == {} and data["difference_percent"] == {} and data["targets_source"] is None
    r = gen("rotor", "--json")
    data = json.loads(r.stdout)
    assert data["targets_source"] == "paper" and data["targets"]["mass_kg"] == 54.0
    assert data["targets"]["free_free_calculated_hz"] == [193.6, 402.6, 762.1, 1206.6]
    # a parameter to fit and nothing to fit it to: one line
    text = (CONFIG / "rotor.toml").read_text()
    start = text.index("source = \"paper\"")
    end = text.index("\n[parameters]")
    bad = tmp_path / "rotor.toml"
    bad.write_text(text[:start] + text[end:])
    r = gen("rotor", "--config", str(bad))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "fit" in r.stderr and "only 0 target" in r.stderr


@pytest.mark.unit
def test_rotor_mass_is_the_rotor_models(tmp_path):
    from gen.actuator import load_actuator
    from gen.rotor import load_rotor

    d = own_config(tmp_path, "overhung_disc")
    act = load_actuator(d / "actuator.toml")
    mass = load_rotor(d / "rotor.toml").mass_kg
    assert abs(mass - 63.0) < 0.1
    assert act.weight_per_bearing_n == pytest.approx(mass * 9.81 / 2, rel=1e-15)
    text = (d / "actuator.toml").read_text().replace("radial_bearings = 2", "rotor_mass_kg = 54.0\nradial_bearings = 2")
    (d / "actuator.toml").write_text(text)
    with pytest.raises(ConfigError) as err:
        load_actuator(d / "actuator.toml")
    assert err.value.field == "rotor_load.rotor_mass_kg"


# ---- gen design ---------------------------------------------------------------------------------

@pytest.mark.unit
def test_rewrite_variant_keeps_comments_and_adds_keys():
    from gen.design import rewrite_variant

    text = (CONFIG / "controller.toml").read_text()
    out = rewrite_variant(text, "flexible_balanced", {"max_displacement_pu": 0.2, "prefilter_cutoff_hz": 321.0})
    doc, old = tomllib.loads(out), tomllib.loads(text)
    assert doc["flexible_balanced"]["max_displacement_pu"] == 0.2
    assert doc["flexible_balanced"]["prefilter_cutoff_hz"] == 321.0
    assert doc["rigid"] == old["rigid"] and doc["flexible_attenuating"] == old["flexible_attenuating"]
    line = next(l for l in out.splitlines() if l.startswith("max_displacement_pu = 0.2"))
    assert "# stiff" in line          # the comment stays
    with pytest.raises(ConfigError):
        rewrite_variant(text, "no_such_variant", {"x": 1.0})


@pytest.mark.unit
def test_design_bad_input_is_one_line_and_exit_2(tmp_path):
    r = gen("design", "--config-dir", str(tmp_path / "missing"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    r = gen("design", "--variant", "")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    r = gen("design", "--variant", "flexible_nonsense")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "flexible_nonsense" in r.stderr
    d = own_config(tmp_path, "long_soft")
    before = (d / "controller.toml").read_text()
    (d / "controller.toml").write_text(before.replace("evaluations = 60", "evaluations = -3"))
    r = gen("design", "--config-dir", str(d), "--write")
    assert r.returncode == 2 and "design.evaluations" in r.stderr and r.stderr.count("\n") == 1


@pytest.mark.unit
def test_design_that_cannot_meet_a_spec_names_it_and_writes_nothing(tmp_path):
    """The long soft rotor's rigid variant with the paper's weights and one candidate: the
    closed loop is unstable (mode 1 at 168 Hz), so the spec named is the spectral radius, with the
    best value reached and what to relax; --write leaves controller.toml alone."""
    d = own_config(tmp_path, "long_soft")
    text = (d / "controller.toml").read_text().replace("evaluations = 60", "evaluations = 1")
    (d / "controller.toml").write_text(text)
    r = gen("design", "--config-dir", str(d), "--variant", "rigid", "--write")
    print(r.stdout, r.stderr)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "design.spectral_radius_max" in r.stderr and "best spectral radius 1.000" in r.stderr
    assert "raise design.spectral_radius_max" in r.stderr
    assert (d / "controller.toml").read_text() == text
    assert "rigid: searching" in r.stdout and "fails spectral_radius_max" in r.stdout


@pytest.mark.unit
def test_unbalance_from_the_balance_grade_and_the_rotors_mass(tmp_path):
    """bench_plant.toml gives the unbalance as a balance grade: U follows the rotor model's mass."""
    import math
    from gen.actuator import load_actuator
    from gen.force_field import load_bench_plant

    d = own_config(tmp_path, "overhung_disc")
    act = load_actuator(d / "actuator.toml")
    got = load_bench_plant(d / "bench_plant.toml", act, 1e8)["unbalance"]
    want = 0.5 * act.params.rotor_mass_kg * 2.5e-3 / (3000.0 * 2 * math.pi / 60)
    assert [u["mass_eccentricity_kg_m"] for u in got] == [pytest.approx(want, rel=1e-15)] * 2
    assert abs(act.params.rotor_mass_kg - 63.0) < 0.1
    text = (d / "bench_plant.toml").read_text().replace("mass_share = 0.5\n", "mass_share = 0.5\nmass_eccentricity_kg_m = 1e-4\n", 1)
    (d / "bench_plant.toml").write_text(text)
    with pytest.raises(ConfigError) as err:
        load_bench_plant(d / "bench_plant.toml", act, 1e8)
    assert "not both" in str(err.value) and err.value.field.startswith("unbalance")


@pytest.mark.unit
def test_a_candidate_meeting_every_spec_beats_any_that_does_not():
    """The search's order: violations of an upper-bound spec (the radius) and of a lower-bound one
    (the attenuating variant's damping ratio) both count, and a feasible candidate scores 0."""
    from gen.control_config import DesignSpecs
    from gen.design import Evaluation

    specs = DesignSpecs()
    ok = Evaluation(None, violations={})
    near = Evaluation(None, violations={"attenuating_damping_ratio": (0.956, 1.0)})
    far = Evaluation(None, violations={"attenuating_damping_ratio": (0.5, 1.0)})
    unstable = Evaluation(None, violations={"spectral_radius_max": (1.0001, 0.99995)})
    failed = Evaluation(None, error="at 0 rpm: budget")
    assert ok.feasible and not near.feasible
    assert ok.badness(specs) == 0.0 < near.badness(specs) < far.badness(specs) < unstable.badness(specs)
    assert failed.badness(specs) == float("inf")
