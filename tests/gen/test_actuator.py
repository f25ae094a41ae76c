"""Tests of gen/actuator (force law, linearisation, current loop, inverse) and its tables and CLI."""
from __future__ import annotations

import doctest
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gen.actuator
import gen.actuator_tables
from gen.actuator import MU0, load_actuator
from gen.actuator_cli import PAPER_TABLE_III, write_artefacts
from gen.actuator_tables import (eval_quadratic_surface, eval_sum_of_areas, fit_pieces, force_errors_n,
                                 piece_samples, quadratic_basis, quadratic_surface_table, sum_of_areas_table,
                                 table_errors)
from gen.config import CONFIG_DIR, ConfigError

ROOT = Path(__file__).resolve().parents[2]
CONFIG = CONFIG_DIR / "actuator.toml"


@pytest.fixture(scope="module")
def act():
    return load_actuator(CONFIG)


@pytest.fixture(scope="module")
def tables(act):
    return {"sum_of_areas": sum_of_areas_table(act), "quadratic_surface": quadratic_surface_table(act)}


def _grid(act, n=41):
    """Currents over +-i_c,max and positions over the touchdown clearance (SI), as a mesh."""
    i = np.linspace(-act.base_current_a, act.base_current_a, n)
    x = np.linspace(-act.touchdown_clearance_m, act.touchdown_clearance_m, n)
    return np.meshgrid(i, x, indexing="ij")


# ---------------------------------------------------------------------------------- force law
@pytest.mark.unit
def test_doctests():
    for module in (gen.actuator, gen.actuator_tables):
        result = doctest.testmod(module)
        assert result.attempted > 0 and result.failed == 0, module.__name__


@pytest.mark.unit
def test_ideal_iron_is_eq_1_exactly(act):
    ideal = act.with_iron_model("ideal")
    i, x = _grid(act)
    f = ideal.force(i, x)
    eq1 = ideal.ideal_force(i, x)
    rel = np.max(np.abs(f - eq1)) / np.max(np.abs(eq1))
    print(f"ideal iron vs eq. (1): max relative difference {rel:.2e}")
    assert rel < 1e-13
    # and its linearisation is the closed form of eq. (1)
    assert ideal.current_stiffness == pytest.approx(act.ideal_current_stiffness, rel=1e-12)
    assert ideal.position_stiffness == pytest.approx(act.ideal_position_stiffness, rel=1e-12)
    k = 0.25 * 0.9 * MU0 * 136 ** 2 * 1.2e-3 * math.cos(math.radians(22.5))  # config/actuator.toml by hand
    assert act.ideal_force(1.0, 1e-4) == pytest.approx(k * ((5 / 4e-4) ** 2 - (3 / 6e-4) ** 2), rel=1e-12)


@pytest.mark.unit
def test_saturation_bends_the_force_at_high_current_and_small_gap(act):
    x_small_gap = act.touchdown_clearance_m  # rotor at the touchdown bearing, gap x0 - clearance
    f_sat = float(act.force(act.base_current_a, x_small_gap))
    f_eq1 = float(act.ideal_force(act.base_current_a, x_small_gap))
    print(f"F(i_c,max, x = {x_small_gap * 1e3:.3f} mm): saturating {f_sat:.1f} N, eq. (1) {f_eq1:.1f} N "
          f"({f_sat / f_eq1:.2f} of it)")
    assert f_sat < 0.8 * f_eq1
    # one magnet at small coil current and a wide gap: the iron is far from saturation, so its
    # flux is within a few per cent of ideal iron
    gap, coil = 1.5 * act.base_position_m, 0.25 * act.bias_current_a
    b = float(act.gap_flux_density(coil, gap))
    b_ideal = MU0 * act.params.turns * coil / (2 * gap)
    print(f"B at {coil:.1f} A, gap {gap * 1e3:.2f} mm: {b:.4f} T, ideal iron {b_ideal:.4f} T")
    assert b == pytest.approx(b_ideal, rel=0.03) and b < b_ideal
    # the incremental current stiffness falls with current where the iron saturates (Fig. 1 bends)
    k_lo, _ = act.stiffness(0.0, x_small_gap)
    k_hi, _ = act.stiffness(act.base_current_a, x_small_gap)
    assert k_hi < 0.5 * k_lo


@pytest.mark.unit
def test_force_is_odd_and_strictly_increasing_in_current(act):
    i = np.linspace(-1.3 * act.base_current_a, 1.3 * act.base_current_a, 2001)
    for x_pu in (-0.9, -0.5, -0.2, 0.0, 0.3, 0.5, 0.9):
        x = x_pu * act.base_position_m
        f = act.force(i, x)
        assert np.all(np.diff(f) > 0), f"not increasing at x = {x_pu} x0"
        np.testing.assert_allclose(act.force(-i, -x), -f, rtol=1e-12, atol=1e-9)


@pytest.mark.unit
def test_iron_curve_is_the_inverse_of_the_froehlich_curve(act):
    b = np.linspace(-2.6, 2.6, 1001)
    h = act.iron_field(b)
    a, js = act._knee_field, act.params.saturation_polarisation_t
    np.testing.assert_allclose(MU0 * h + js * h / (a + np.abs(h)), b, rtol=1e-12, atol=1e-12)
    slope_fd = (act.iron_field(b + 1e-6) - act.iron_field(b - 1e-6)) / 2e-6
    np.testing.assert_allclose(act.iron_field_slope(b), slope_fd, rtol=1e-5)


@pytest.mark.unit
def test_stiffnesses_match_central_finite_differences(act):
    h_i = 1e-5 * act.base_current_a
    h_x = 1e-5 * act.base_position_m
    k_i_fd = float(act.force(h_i, 0.0) - act.force(-h_i, 0.0)) / (2 * h_i)
    k_x_fd = float(act.force(0.0, h_x) - act.force(0.0, -h_x)) / (2 * h_x)
    print(f"k_i: analytic {act.current_stiffness:.6f} N/A, finite difference {k_i_fd:.6f} N/A, "
          f"eq. (1) {act.ideal_current_stiffness:.6f} N/A")
    print(f"k_x: analytic {act.position_stiffness:.2f} N/m, finite difference {k_x_fd:.2f} N/m, "
          f"eq. (1) {act.ideal_position_stiffness:.2f} N/m")
    assert act.current_stiffness == pytest.approx(k_i_fd, rel=1e-7)
    assert act.position_stiffness == pytest.approx(k_x_fd, rel=1e-7)
    # saturation makes both lower than eq. (1), the bias point is already in the iron's knee
    assert act.current_stiffness < act.ideal_current_stiffness
    assert act.position_stiffness < act.ideal_position_stiffness
    # and the local stiffness everywhere in the operating range (inside +-i_c,max: at i_c = +-i0
    # a coil reaches 0 A, where the unipolar clamp puts a kink into F)
    i, x = _grid(act, 9)
    i = 0.95 * i
    k_i, k_x = act.stiffness(i, x)
    k_i_fd = (act.force(i + h_i, x) - act.force(i - h_i, x)) / (2 * h_i)
    k_x_fd = (act.force(i, x + h_x) - act.force(i, x - h_x)) / (2 * h_x)
    np.testing.assert_allclose(k_i, k_i_fd, rtol=1e-6)
    np.testing.assert_allclose(k_x, k_x_fd, rtol=1e-6)


@pytest.mark.unit
def test_per_unit_bases_and_lift(act):
    assert act.base_position_m == act.params.air_gap_m
    assert act.base_current_a == act.params.max_control_current_a
    assert float(act.force_pu(1.0, 0.0)) == pytest.approx(1.0, rel=1e-15)
    assert float(act.force_pu(-1.0, 0.0)) == pytest.approx(-1.0, rel=1e-15)
    share = act.weight_per_bearing_n / act.force_1pu_n
    print(f"1 pu force {act.force_1pu_n:.1f} N; weight per bearing {act.weight_per_bearing_n:.1f} N = {share:.3f} pu; "
          f"left after the paper's 0.6 pu disturbance: {act.lift_margin_pu:+.3f} pu")
    from gen.rotor import load_rotor
    mass = load_rotor(CONFIG.parent / "rotor.toml").mass_kg          # the rotor model's, not actuator.toml's
    assert mass == pytest.approx(54.0, rel=1e-3)                     # the paper's 54 kg (section III)
    assert act.weight_per_bearing_n == pytest.approx(mass * 9.81 / 2, rel=1e-15)
    assert act.lift_margin_pu > 0.1


@pytest.mark.unit
def test_out_of_gap_positions_are_refused(act):
    with pytest.raises(ValueError, match="outside the air gap"):
        act.force(0.0, act.base_position_m)
    with pytest.raises(ValueError, match="outside the air gap"):
        act.inverse_current(0.0, np.array([0.0, -1.2 * act.base_position_m]))


# ----------------------------------------------------------------------------------- inverse
@pytest.mark.unit
def test_inverse_round_trip_over_the_operating_range(act):
    f_pu, x_pu, ok = act.operating_points(201)
    i_pu = act.inverse_current_pu(f_pu, x_pu)
    err = np.abs(act.force_pu(i_pu, x_pu) - f_pu)[ok] * act.force_1pu_n
    print(f"inverse round trip F(i(F, x), x) - F over {ok.sum()} attainable points: max {err.max():.2e} N")
    assert err.max() < 1e-6
    # unattainable points get the clamped current, on the right side
    assert np.all(np.abs(i_pu[~ok]) == 1.0)
    f_lo, f_hi = act.force_limits(x_pu[~ok] * act.base_position_m)
    assert np.all(np.sign(i_pu[~ok]) == np.where(f_pu[~ok] * act.force_1pu_n > f_hi, 1.0, -1.0))
    # monotone in F at fixed position
    f = np.linspace(-1.0, 1.0, 401)
    for x in (-0.5, 0.0, 0.37):
        assert np.all(np.diff(act.inverse_current_pu(f, x)) >= 0)
    # the continued law past i_c,max (used at unattainable nodes) is still an exact inverse
    i_far = act.inverse_current_pu(0.9, -0.5, limit_pu=1.9)
    assert 1.0 < i_far < 1.9
    assert float(act.force_pu(i_far, -0.5)) == pytest.approx(0.9, abs=1e-12)


# ------------------------------------------------------------------------------------ tables
@pytest.mark.unit
def test_table_shapes_and_contract(act, tables):
    soa, quad = tables["sum_of_areas"], tables["quadratic_surface"]
    assert soa["x_breaks"].shape == (30,) and soa["f_breaks"].shape == (50,)
    assert soa["current"].shape == (30, 50) and soa["attainable"].shape == (30, 50)
    assert quad["x_edges"].shape == (31,) and quad["f_edges"].shape == (31,)
    assert quad["coeffs"].shape == (30, 30, 5)
    assert soa["x_breaks"][0] == act.position_range_pu[0] and soa["x_breaks"][-1] == act.position_range_pu[1]
    assert soa["f_breaks"][0] == act.force_range_pu[0] and soa["f_breaks"][-1] == act.force_range_pu[1]
    np.testing.assert_array_equal(quad["x_edges"], np.linspace(*act.position_range_pu, 31))
    # node values: the exact inverse where attainable, within the node limit elsewhere
    xg, fg = np.meshgrid(soa["x_breaks"], soa["f_breaks"], indexing="ij")
    exact = act.inverse_current_pu(fg, xg)
    ok = soa["attainable"]
    np.testing.assert_allclose(soa["current"][ok], exact[ok], atol=1e-12)
    limit = act.params.node_current_limit_pu
    assert np.all(np.abs(soa["current"][~ok]) > 1.0) and np.all(np.abs(soa["current"]) <= limit)
    # the node limit does not bind in any cell that holds an attainable node: there the nodes are
    # the exact continued law (so clamping does not cut the current short at the boundary)
    any_ok = ok[:-1, :-1] | ok[1:, :-1] | ok[:-1, 1:] | ok[1:, 1:]
    corners = np.stack([soa["current"][:-1, :-1], soa["current"][1:, :-1],
                        soa["current"][:-1, 1:], soa["current"][1:, 1:]])
    assert np.all(np.abs(corners[:, any_ok]) < limit)
    # the quadratic surface: its term set [1, u, v, uv, v^2] and its piece mapping
    np.testing.assert_array_equal(quadratic_basis(0.5, 0.25), [1.0, 0.5, 0.25, 0.125, 0.0625])
    j, k, u, v = 7, 11, 0.3, 0.6
    x = quad["x_edges"][j] + u * (quad["x_edges"][1] - quad["x_edges"][0])
    f = quad["f_edges"][k] + v * (quad["f_edges"][1] - quad["f_edges"][0])
    c = quad["coeffs"][j, k]
    expect = c[0] + c[1] * u + c[2] * v + c[3] * u * v + c[4] * v * v
    assert float(eval_quadratic_surface(quad, f, x, saturate=False)) == pytest.approx(expect, abs=1e-12)
    # the regression reproduces a surface of its own terms exactly, and no fit that matters is
    # distorted by the node limit
    u, v = piece_samples(5)
    truth = np.array([0.1, -0.2, 0.3, 0.05, -0.4])
    np.testing.assert_allclose(fit_pieces(quadratic_basis(u, v) @ truth, 5), truth, atol=1e-12)
    assert quad["limit_binding_pieces"] == 0
    print(f"quadratic pieces: fit rms residual max {quad['fit_rms_pu'].max():.2e} pu, "
          f"median {np.median(quad['fit_rms_pu']):.2e} pu")
    assert np.median(quad["fit_rms_pu"]) < 1e-4
    # interpolator outputs saturate at +-1 pu
    assert float(eval_sum_of_areas(soa, 1.0, -0.5)) == 1.0
    assert float(eval_quadratic_surface(quad, -1.0, 0.5)) == -1.0


@pytest.mark.unit
def test_tables_are_deterministic(act, tables):
    again = sum_of_areas_table(act)
    assert again["current"].tobytes() == tables["sum_of_areas"]["current"].tobytes()


# Table III of the paper, stated here (the gate's bound must not come from the code it judges):
# rms / maximum implementation error of the force-field interpolation, N.
TABLE_III_N = {"sum_of_areas": (0.71, 4.12), "quadratic_surface": (0.72, 8.88)}


@pytest.mark.unit
def test_generator_reports_table_iii_as_the_paper_gives_it():
    """gen/actuator_cli.py prints and writes Table III beside our figures: its copy is the paper's."""
    ours = {k: (v["rms_n"], v["max_n"]) for k, v in PAPER_TABLE_III.items()}
    print(f"Table III: paper {TABLE_III_N}, gen/actuator_cli.py {ours}")
    assert ours == TABLE_III_N


@pytest.mark.accuracy
def test_float_table_error_against_table_iii(act, tables):
    errors = table_errors(act, 301, tables)
    print(f"float tables, before quantisation, {errors['points']} attainable points of 301 x 301 "
          f"(attainable fraction {errors['attainable_fraction']:.3f}):")
    for name, label in (("sum_of_areas", "sum of areas"), ("quadratic_surface", "2nd-order surfaces")):
        ours, (paper_rms, paper_max) = errors[name], TABLE_III_N[name]
        print(f"  {label:<20} rms: paper {paper_rms:.2f} N, ours {ours['rms_n']:.3f} N, "
              f"margin {paper_rms - ours['rms_n']:+.3f} N | max: paper {paper_max:.2f} N, "
              f"ours {ours['max_n']:.3f} N, margin {paper_max - ours['max_n']:+.3f} N")
        # the paper's figures include the FPGA's quantisation; the float tables must do at least as well
        assert errors["points"] > 0 and ours["rms_n"] > 0.0, "nothing measured"
        assert ours["rms_n"] <= paper_rms
        assert ours["max_n"] <= paper_max


@pytest.mark.unit
def test_errors_measure_what_they_claim(act, tables):
    # a table with every node 0.01 pu too high is off by about k_i * 0.01 i_c,max in force
    soa = dict(tables["sum_of_areas"])
    soa["current"] = soa["current"] + 0.01
    f_pu, x_pu = np.array([0.1]), np.array([0.0])
    err = force_errors_n(act, eval_sum_of_areas(soa, f_pu, x_pu), f_pu, x_pu)
    k_i = float(act.stiffness(act.inverse_current(0.1 * act.force_1pu_n, 0.0), 0.0)[0])
    assert float(err[0]) == pytest.approx(k_i * 0.01 * act.base_current_a, rel=0.01)


# ------------------------------------------------------------------------------ current loop
@pytest.mark.unit
def test_current_loop_dc_gain_and_bandwidth(act):
    p = act.params
    gp, r, L = p.proportional_gain_v_per_a, p.resistance_ohm, p.inductance_h
    for delay in (False, True):
        a, b, c, d = act.current_loop(delay)
        assert a.shape == ((2, 2) if delay else (1, 1)) and c.shape == (1, a.shape[0])
        assert np.all(np.linalg.eigvals(a).real < 0)
        dc = float((d - c @ np.linalg.solve(a, b))[0, 0])
        assert dc == pytest.approx(gp / (r + gp), rel=1e-12)
        bw = act.current_loop_bandwidth_hz(delay)
        mag = abs(act.current_loop_response(bw, delay)[0])
        assert mag == pytest.approx(dc / math.sqrt(2.0), rel=1e-9)
        print(f"current loop {'with' if delay else 'without'} modulation delay: DC gain {dc:.5f} "
              f"(Gp/(R+Gp) {gp / (r + gp):.5f}), bandwidth {bw:.1f} Hz")
    assert act.current_loop_bandwidth_hz(False) == pytest.approx((r + gp) / (2 * math.pi * L), rel=1e-12)
    # eq. (3) itself at one frequency
    s = 2j * math.pi * 500.0
    assert act.current_loop_response(500.0)[0] == pytest.approx(gp / (s * L + r + gp), rel=1e-12)
    # the modulation delay adds phase lag
    f = 1000.0
    assert np.angle(act.current_loop_response(f, True)[0]) < np.angle(act.current_loop_response(f, False)[0])


# ------------------------------------------------------------------------------- bad configs
BAD_CONFIGS = [
    ("air_gap_m = 0.5e-3", "air_gap_m = -0.5e-3", "geometry.air_gap_m", "positive"),
    ("turns = 136", "", "geometry.turns", "missing"),
    ("max_control_current_a = 4.0", "max_control_current_a = 5.0", "currents.max_control_current_a", "bias"),
    ("leakage_factor = 0.9", "leakage_factor = nan", "magnetic.leakage_factor", "finite"),
    ("bias_current_a = 4.0", 'bias_current_a = "4 A"', "currents.bias_current_a", "number"),
    ("position_range_pu = [-0.5, 0.5]", "position_range_pu = [-0.7, 0.7]", "tables.position_range_pu",
     "touchdown"),
    ('iron_model = "saturating"', 'iron_model = "steel"', "magnetic.iron_model", "one of"),
    ("turns = 136", "turns = 20", "currents.max_control_current_a", "cannot lift"),
]


def _bad_config(tmp_path, old, new):
    text = CONFIG.read_text()
    assert old in text, old
    path = tmp_path / "actuator.toml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.unit
@pytest.mark.parametrize("old,new,field,problem", BAD_CONFIGS)
def test_bad_config_raises_config_error(tmp_path, old, new, field, problem):
    path = _bad_config(tmp_path, old, new)
    with pytest.raises(ConfigError) as err:
        load_actuator(path)
    assert err.value.field == field
    assert problem in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.unit
def test_cli_bad_config_one_line_exit_2(tmp_path):
    path = _bad_config(tmp_path, "air_gap_m = 0.5e-3", "air_gap_m = -0.5e-3")
    run = subprocess.run([sys.executable, "-m", "gen", "actuator", "--config", str(path)],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    print(f"CLI: exit {run.returncode}, stderr: {run.stderr.strip()}")
    assert run.returncode == 2
    assert run.stdout == ""
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "geometry.air_gap_m" in lines[0] and "positive" in lines[0]


# ------------------------------------------------------------------------------ CLI, artefacts
@pytest.mark.unit
def test_cli_json(capsys):
    from gen.__main__ import main
    assert main(["actuator", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["bases"]["force_n"] > out["lift"]["weight_per_bearing_n"]
    assert set(out["float_error_n"]) >= {"sum_of_areas", "quadratic_surface"}
    assert out["float_error_n"]["sum_of_areas"]["paper_rms_n"] == 0.71
    assert out["current_stiffness_n_per_a"] < out["ideal"]["current_stiffness_n_per_a"]


@pytest.mark.unit
def test_write_artefacts(tmp_path, act, tables):
    paths = write_artefacts(tmp_path, CONFIG_DIR)
    assert sorted(p.name for p in paths) == ["actuator.json", "actuator_force.png", "actuator_inverse.png"]
    for p in paths:
        assert p.stat().st_size > 1000
    data = json.loads((tmp_path / "actuator.json").read_text())
    assert data["bases"] == {"position_m": act.base_position_m, "current_a": act.base_current_a,
                             "force_n": act.force_1pu_n}
    assert data["current_stiffness_n_per_a"] == act.current_stiffness
    loop = data["current_loop"]
    np.testing.assert_array_equal(loop["with_delay"]["a"], act.current_loop(True)[0])
    soa = data["tables"]["sum_of_areas"]
    assert np.shape(soa["current"]) == (30, 50) and np.shape(soa["attainable"]) == (30, 50)
    quad = data["tables"]["quadratic_surface"]
    assert np.shape(quad["coeffs"]) == (30, 30, 5) and quad["terms"] == ["1", "u", "v", "u*v", "v*v"]
    # same input, same bits (JSON keeps every float exactly)
    assert soa["current"] == tables["sum_of_areas"]["current"].tolist()
    assert quad["coeffs"] == tables["quadratic_surface"]["coeffs"].tolist()
