"""Tests of the rotor FE model (gen/rotor.py), its calibration (gen/rotor_fit.py) and CLI.

unit: matrix properties, elements against analytic beams, discs, totals from first principles,
modal reduction, bad configs; accuracy: totals and free-free frequencies against the paper.
"""
from __future__ import annotations

import copy
import doctest
import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import gen.rotor
import gen.rotor_cli
import gen.rotor_fit
from gen.__main__ import main as gen_main
from gen.config import ConfigError
from gen.rotor import (RotorModel, disc_matrices, load_rotor, parse_rotor_config, shear_coefficient,
                       timoshenko_element)

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "config" / "rotor.toml"
PYTHON = sys.executable

# The paper's figures, written here again on purpose: a gate must not read its bound from the code
# it checks. Section III (totals) and Table II (free-free frequencies).
PAPER = {"mass_kg": 54.0, "ip_kgm2": 0.06, "id_kgm2": 7.24}
PAPER_CALCULATED_HZ = [193.6, 402.6, 762.1, 1206.6]
PAPER_MEASURED_HZ = [193.5, 397.0, 767.5, 1238.0]
GATE = 0.01   # within 1 % of the paper's calculated values


@pytest.fixture(scope="module")
def rotor() -> RotorModel:
    return load_rotor(CONFIG)


@pytest.fixture(scope="module")
def config_data() -> dict:
    with open(CONFIG, "rb") as fh:
        return tomllib.load(fh)


def uniform_beam(length_mm: float, diameter_mm: float, elements: int, *, e_gpa=206.0, g_gpa=79.2,
                 nu=0.3, rho=7800.0) -> dict:
    """A config of one uniform solid steel shaft (no discs)."""
    n = elements + 1
    return {
        "geometry": {"length_mm": length_mm},
        "materials": {"m": {"youngs_modulus_gpa": e_gpa, "shear_modulus_gpa": g_gpa,
                            "poisson_ratio": nu, "density_kgm3": rho}},
        "sections": [{"name": "shaft", "z_from_mm": 0.0, "z_to_mm": length_mm, "elements": elements,
                      "layers": [{"od_mm": diameter_mm, "material": "m"}]}],
        "stations": [{"name": s, "node": k} for s, k in
                     (("sensor_a", 1), ("bearing_a", 2), ("bearing_b", n - 1), ("sensor_b", n))],
        "damping": {"measured_bending_ratio_percent": [0.1], "higher_modes_ratio_percent": 0.1},
    }


def plane_block(rot: RotorModel, plane: str):
    d = rot.plane_dofs(plane)
    return d, rot.M[np.ix_(d, d)], rot.K[np.ix_(d, d)]


# ---------------------------------------------------------------------------------------------
# Elements
# ---------------------------------------------------------------------------------------------

@pytest.mark.unit
def test_doctests_of_the_rotor_modules():
    for module in (gen.rotor, gen.rotor_fit):
        failed, tried = doctest.testmod(module)
        assert tried > 0 and failed == 0, f"{module.__name__}: {failed} of {tried} doctests failed"


@pytest.mark.unit
def test_shear_coefficient_solid_and_hollow():
    # Cowper (1966): solid 6(1+nu)/(7+6nu); thin-walled tube 2(1+nu)/(4+3nu).
    for nu in (0.3, 0.35):
        assert shear_coefficient(nu, 0.0) == pytest.approx(6 * (1 + nu) / (7 + 6 * nu), rel=1e-12)
        assert shear_coefficient(nu, 0.9999) == pytest.approx(2 * (1 + nu) / (4 + 3 * nu), rel=1e-6)
    # A hollow section shears more easily than a solid one.
    assert shear_coefficient(0.3, 0.5) < shear_coefficient(0.3, 0.0)


@pytest.mark.unit
def test_element_matrices_symmetric_and_rigid_body_exact():
    L = 0.12
    m, g, k = timoshenko_element(L, bending_stiffness=2e5, shear_stiffness=3e8, mass_per_length=30.0,
                                 rotary_inertia_per_length=4e-3, polar_inertia_per_length=8e-3)
    assert np.allclose(m, m.T, rtol=0, atol=1e-14 * np.abs(m).max())
    assert np.allclose(k, k.T, rtol=0, atol=1e-14 * np.abs(k).max())
    assert np.array_equal(g, -g.T)
    # Rigid translation and rigid tilt (x-z plane: x = z, rot_y = 1) are stress free ...
    tx = np.array([1, 0, 0, 0, 1, 0, 0, 0], float)
    tilt = np.array([0, 0, 0, 1, L, 0, 0, 1], float)
    tilt_y = np.array([0, 0, -1, 0, 0, L, -1, 0], float)   # y-z plane: y = z, rot_x = -dy/dz = -1
    for v in (tx, tilt, tilt_y):
        assert np.abs(k @ v).max() < 1e-9 * np.abs(k).max()
    # ... and carry the exact mass and inertia: m L, and m L^3 / 3 + rho I L about node 1.
    assert tx @ m @ tx == pytest.approx(30.0 * L, rel=1e-12)
    assert tilt @ m @ tilt == pytest.approx(30.0 * L ** 3 / 3 + 4e-3 * L, rel=1e-12)
    assert tilt_y @ m @ tilt_y == pytest.approx(tilt @ m @ tilt, rel=1e-12)
    # Gyroscopic: rigid tilts about x and y against each other give the polar inertia rho J L.
    rot_x = np.array([0, 0, 1, 0, 0, -L, 1, 0], float)       # about x: y = -z, rot_x = 1
    rot_y = np.array([0, 0, 0, 1, L, 0, 0, 1], float)
    assert rot_x @ g @ rot_y == pytest.approx(8e-3 * L, rel=1e-12)


@pytest.mark.unit
def test_free_free_slender_beam_matches_euler_bernoulli():
    # L/D = 200: shear and rotary inertia change the first four modes by < 0.07 %.
    L, D = 2.0, 0.01
    spec = parse_rotor_config(uniform_beam(L * 1e3, D * 1e3, 40), "<uniform>")
    rot = RotorModel(spec)
    E, rho = 206e9, 7800.0
    I, A = math.pi * D ** 4 / 64, math.pi * D ** 2 / 4
    beta_l = [4.730040745, 7.853204624, 10.995607838, 14.137165491]
    analytic = [b ** 2 * math.sqrt(E * I / (rho * A * L ** 4)) / (2 * math.pi) for b in beta_l]
    ours = rot.free_free_hz(4)
    for k, (a, o) in enumerate(zip(analytic, ours)):
        err = o / a - 1
        print(f"free-free slender beam mode {k + 1}: Euler-Bernoulli {a:.3f} Hz, FE {o:.3f} Hz, {100 * err:+.4f} %")
        assert abs(err) < 1e-3


def _timoshenko_pinned_hz(n: int, L: float, D: float, E: float, G: float, nu: float, rho: float) -> float:
    """Exact lowest root of a pinned-pinned Timoshenko beam's n-th mode (w = W sin, phi = P cos)."""
    A, I = math.pi * D ** 2 / 4, math.pi * D ** 4 / 64
    kga = shear_coefficient(nu, 0.0) * G * A
    kw = n * math.pi / L
    # det [[rho A w2 - kGA k^2, kGA k], [kGA k, rho I w2 - EI k^2 - kGA]] = 0, quadratic in w2.
    a = rho * A * rho * I
    b = -(rho * A * (E * I * kw ** 2 + kga) + rho * I * kga * kw ** 2)
    c = kga * kw ** 2 * (E * I * kw ** 2 + kga) - (kga * kw) ** 2
    w2 = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    return math.sqrt(w2) / (2 * math.pi)


@pytest.mark.unit
def test_thick_pinned_beam_matches_exact_timoshenko():
    # L/D = 5: Euler-Bernoulli is off by several %; the Timoshenko element must not be.
    L, D, E, G, nu, rho = 0.5, 0.1, 206e9, 79.2e9, 0.3, 7800.0
    rot = RotorModel(parse_rotor_config(uniform_beam(L * 1e3, D * 1e3, 40), "<uniform>"))
    d, M, K = plane_block(rot, "x")
    pinned = [rot.dof_index(1, "x"), rot.dof_index(rot.n_nodes, "x")]
    keep = [i for i, dof in enumerate(d) if dof not in pinned]
    w2 = scipy.linalg.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)
    ours = np.sqrt(w2[:3]) / (2 * math.pi)
    I, A = math.pi * D ** 4 / 64, math.pi * D ** 2 / 4
    for n, o in enumerate(ours, start=1):
        exact = _timoshenko_pinned_hz(n, L, D, E, G, nu, rho)
        euler = (n * math.pi / L) ** 2 * math.sqrt(E * I / (rho * A)) / (2 * math.pi)
        print(f"pinned thick beam mode {n}: Timoshenko exact {exact:.2f} Hz, FE {o:.2f} Hz "
              f"({100 * (o / exact - 1):+.4f} %), Euler-Bernoulli {euler:.2f} Hz")
        assert euler / exact - 1 > 0.02          # the case discriminates shear + rotary inertia
        assert abs(o / exact - 1) < 1e-3


@pytest.mark.unit
def test_disc_matrices_and_forward_nutation():
    m, g = disc_matrices(3.0, 0.04, 0.025)
    assert np.array_equal(np.diag(m), [3.0, 3.0, 0.025, 0.025])
    assert np.array_equal(g, -g.T) and g[2, 3] == 0.04 and np.count_nonzero(g) == 2
    # A free rigid disc spinning at Omega nutates forward at Omega Ip / Id, backward at 0.
    omega = 500.0
    mr, gr = m[2:, 2:], g[2:, 2:]
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [np.zeros((2, 2)), -np.linalg.solve(mr, omega * gr)]])
    lam, vec = np.linalg.eig(a)
    k = int(np.argmax(lam.imag))
    assert lam[k].imag == pytest.approx(omega * 0.04 / 0.025, rel=1e-12)
    # Forward: the axis (x = rot_y, y = -rot_x per unit length) turns like the spin, y/x = -i.
    rot_x, rot_y = vec[2, k], vec[3, k]
    assert (-rot_x) / rot_y == pytest.approx(-1j, abs=1e-9)


@pytest.mark.unit
def test_gyroscopic_split_forward_mode_rises(rotor):
    n = rotor.n_dof
    omega = 2 * math.pi * 10000 / 60
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(rotor.M, rotor.K), -np.linalg.solve(rotor.M, omega * rotor.G)]])
    lam, vec = np.linalg.eig(a)
    f1 = rotor.free_free_hz(1)[0]
    sel = np.where((lam.imag > 2 * math.pi * 0.8 * f1) & (lam.imag < 2 * math.pi * 1.2 * f1))[0]
    assert len(sel) == 2
    lo, hi = sorted(sel, key=lambda i: lam[i].imag)
    ratio = {i: vec[rotor.dof_index(1, "y"), i] / vec[rotor.dof_index(1, "x"), i] for i in (lo, hi)}
    print(f"mode 1 at 10000 rpm: backward {lam[lo].imag / 2 / math.pi:.2f} Hz, "
          f"forward {lam[hi].imag / 2 / math.pi:.2f} Hz (free-free {f1:.2f} Hz)")
    assert ratio[hi] == pytest.approx(-1j, abs=1e-6)       # forward whirl ...
    assert ratio[lo] == pytest.approx(1j, abs=1e-6)
    assert lam[hi].imag > 2 * math.pi * f1 > lam[lo].imag  # ... is stiffened


# ---------------------------------------------------------------------------------------------
# Assembled rotor
# ---------------------------------------------------------------------------------------------

@pytest.mark.unit
def test_assembled_matrices_symmetry(rotor):
    assert rotor.M.shape == rotor.K.shape == rotor.G.shape == (4 * 21, 4 * 21)
    assert np.abs(rotor.M - rotor.M.T).max() <= 1e-13 * np.abs(rotor.M).max()
    assert np.abs(rotor.K - rotor.K.T).max() <= 1e-13 * np.abs(rotor.K).max()
    assert np.array_equal(rotor.G, -rotor.G.T)
    assert np.abs(rotor.G).max() > 0
    # M and K never couple the planes; G couples only them.
    dx, dy = rotor.plane_dofs("x"), rotor.plane_dofs("y")
    assert not np.any(rotor.M[np.ix_(dx, dy)]) and not np.any(rotor.K[np.ix_(dx, dy)])
    assert not np.any(rotor.G[np.ix_(dx, dx)]) and not np.any(rotor.G[np.ix_(dy, dy)])
    # Mass matrix positive definite.
    assert np.linalg.eigvalsh(rotor.M).min() > 0


@pytest.mark.unit
def test_stiffness_psd_with_exactly_four_rigid_modes(rotor):
    w2 = scipy.linalg.eigh(rotor.K, rotor.M, eigvals_only=True)
    scale = w2.max()
    zero = np.abs(w2) < 1e-9 * scale
    print(f"free-free eigenvalues: {int(zero.sum())} zero, lowest non-zero "
          f"{math.sqrt(w2[~zero].min()) / 2 / math.pi:.2f} Hz")
    assert w2.min() > -1e-9 * scale
    assert int(zero.sum()) == 4
    assert math.sqrt(w2[4]) / (2 * math.pi) > 100.0
    # Both planes: every bending frequency appears twice (axisymmetric rotor).
    pairs = np.sqrt(w2[4:12]).reshape(4, 2) / (2 * math.pi)
    assert np.allclose(pairs[:, 0], pairs[:, 1], rtol=1e-9)
    assert np.allclose(pairs[:, 0], rotor.free_free_hz(4), rtol=1e-9)
    # The rigid motions are in the null space of K.
    red = rotor.modal_reduction(0)
    for j in range(4):
        assert np.abs(rotor.K @ red.phi[:, j]).max() < 1e-6 * np.abs(rotor.K).max()


@pytest.mark.unit
def test_totals_from_first_principles(rotor):
    # Sum of volumes x density, and inertia section by section, without the FE matrices.
    masses, zs, id_local, ip = [], [], [], 0.0
    for s in rotor.spec.sections:
        for layer in s.layers:
            area = math.pi / 4 * (layer.outer_diameter_m ** 2 - layer.inner_diameter_m ** 2)
            m = layer.material.density_kgm3 * area * s.length_m
            r2 = (layer.outer_diameter_m ** 2 + layer.inner_diameter_m ** 2) / 16   # (ro^2 + ri^2) / 4
            masses.append(m)
            zs.append(0.5 * (s.z_from_m + s.z_to_m))
            id_local.append(m * (s.length_m ** 2 / 12 + r2))
            ip += m * 2 * r2
    for d in rotor.spec.discs:
        masses.append(d.mass_kg)
        zs.append(d.z_m)
        id_local.append(d.id_kgm2)
        ip += d.ip_kgm2
    masses, zs = np.array(masses), np.array(zs)
    mass = masses.sum()
    zc = (masses * zs).sum() / mass
    idm = float((masses * (zs - zc) ** 2).sum() + sum(id_local))
    assert rotor.mass_kg == pytest.approx(mass, rel=1e-12)
    assert rotor.z_centre_of_mass_m == pytest.approx(zc, rel=1e-12)
    assert rotor.ip_kgm2 == pytest.approx(ip, rel=1e-12)
    assert rotor.id_kgm2 == pytest.approx(idm, rel=1e-12)
    assert rotor.length_m == pytest.approx(1.185, abs=1e-12)
    assert rotor.largest_diameter_m == pytest.approx(0.085, abs=1e-12)


@pytest.mark.unit
def test_laminations_carry_mass_but_no_bending_stiffness(rotor):
    lam = next(s for s in rotor.spec.sections if s.name == "laminations")
    core = next(l for l in lam.layers if l.material.name == "steel")
    stack = next(l for l in lam.layers if l.material.name == "lamination")
    assert stack.material.youngs_modulus_pa == 0.0 and stack.material.shear_modulus_pa == 1.0e9
    assert lam.bending_stiffness == pytest.approx(206e9 * core.second_moment_m4, rel=1e-12)
    assert lam.mass_per_length == pytest.approx(7800 * (core.area_m2 + stack.area_m2), rel=1e-12)
    # The stack's shear stiffness adds in parallel with the core's.
    assert lam.shear_stiffness == pytest.approx(core.shear_coefficient * 79.2e9 * core.area_m2
                                                + stack.shear_coefficient * 1.0e9 * stack.area_m2, rel=1e-12)


@pytest.mark.unit
def test_mesh_refinement_moves_frequencies_little(rotor):
    fine = RotorModel(rotor.spec, refine=4, validate_stations=False)
    for k, (a, b) in enumerate(zip(rotor.free_free_hz(4), fine.free_free_hz(4))):
        print(f"mode {k + 1}: {rotor.n_nodes} nodes {a:.2f} Hz, {fine.n_nodes} nodes {b:.2f} Hz, "
              f"{100 * (a / b - 1):+.3f} %")
        assert abs(a / b - 1) < 2e-3
        assert a >= b - 1e-9      # a coarser conforming mesh is stiffer


@pytest.mark.unit
def test_dof_index_and_stations(rotor):
    assert rotor.n_nodes == 21 and len(rotor.z_nodes_m) == 21
    assert rotor.stations == {"sensor_a": 4, "bearing_a": 5, "bearing_b": 17, "sensor_b": 18}
    assert rotor.z_nodes_m[3] == pytest.approx(0.115) and rotor.z_nodes_m[4] == pytest.approx(0.170)
    assert rotor.z_nodes_m[16] == pytest.approx(1.015) and rotor.z_nodes_m[17] == pytest.approx(1.070)
    assert [rotor.dof_index(5, d) for d in ("x", "y", "rot_x", "rot_y")] == [16, 17, 18, 19]
    for bad in ((0, "x"), (22, "x"), (3, "z")):
        with pytest.raises(ValueError):
            rotor.dof_index(*bad)


# ---------------------------------------------------------------------------------------------
# Modal reduction
# ---------------------------------------------------------------------------------------------

@pytest.mark.unit
def test_modal_reduction_layout_and_scaling(rotor):
    n = 6
    red = rotor.modal_reduction(n_flexible_per_plane=n)
    assert red.phi.shape == (rotor.n_dof, 2 * (2 + n))
    assert red.plane == ["x"] * (n + 2) + ["y"] * (n + 2)
    assert red.kind == (["rigid"] * 2 + ["flexible"] * n) * 2
    assert np.array_equal(red.frequency_hz[:n + 2], red.frequency_hz[n + 2:])
    assert np.allclose(red.frequency_hz[2:n + 2], rotor.free_free_hz(n), rtol=1e-12)
    assert np.all(np.diff(red.frequency_hz[2:n + 2]) > 0) and np.all(red.frequency_hz[[0, 1]] == 0)
    for j, plane in enumerate(red.plane):
        other = "y" if plane == "x" else "x"
        tr = red.phi[{"x": 0, "y": 1}[plane]::4, j]
        assert np.abs(tr).max() == pytest.approx(1.0, abs=1e-15)      # max deformation 1 m
        assert not np.any(red.phi[rotor.plane_dofs(other), j])        # one plane per mode
        if red.kind[j] == "flexible":
            assert tr[0] > 0
    # The y-z plane repeats the x-z shapes with rot_x = -rot_y (rot_x = -dy/dz).
    px, py = red.phi[:, :n + 2], red.phi[:, n + 2:]
    assert np.allclose(py[1::4], px[0::4], atol=1e-9)
    assert np.allclose(py[2::4], -px[3::4], atol=1e-9)
    # shape_at is the translational row of phi.
    assert np.array_equal(red.shape_at(4, "x"), red.phi[rotor.dof_index(4, "x")])
    assert np.array_equal(red.shape_at(18, "y"), red.phi[rotor.dof_index(18, "y")])
    with pytest.raises(ValueError):
        red.shape_at(4, "rot_x")


@pytest.mark.unit
def test_modes_mass_orthogonal(rotor):
    red = rotor.modal_reduction(n_flexible_per_plane=8)
    for plane in ("x", "y"):
        cols = [j for j, p in enumerate(red.plane) if p == plane]
        phi = red.phi[:, cols]
        mm = phi.T @ rotor.M @ phi
        d = 1 / np.sqrt(np.diag(mm))
        normalised = d[:, None] * mm * d[None, :]
        err = np.abs(normalised - np.eye(len(cols))).max()
        print(f"plane {plane}: mass-normalised modes, max |Phi^T M Phi - I| = {err:.2e}")
        assert err < 1e-9
        kk = phi.T @ rotor.K @ phi
        off = kk - np.diag(np.diag(kk))
        assert np.abs(off).max() < 1e-9 * np.abs(kk).max()
    # Modal matrices (8).
    w = 2 * math.pi * red.frequency_hz
    m = np.diag(red.mass)
    assert np.allclose(np.diag(red.stiffness), w ** 2 * m, rtol=1e-9, atol=1e-6 * np.abs(red.stiffness).max())
    assert np.allclose(red.damping, np.diag(2 * red.damping_ratio * w * m), rtol=1e-14, atol=0)
    assert np.allclose(red.gyroscopic, -red.gyroscopic.T, atol=1e-15 * np.abs(red.gyroscopic).max())
    # G couples the planes; rigid tilt against rigid tilt gives Ip / s^2 (s: tilt shape scaling).
    s = max(rotor.z_centre_of_mass_m, rotor.length_m - rotor.z_centre_of_mass_m)
    n = red.n_flexible_per_plane + 2
    assert red.gyroscopic[1, n + 1] == pytest.approx(rotor.ip_kgm2 / s ** 2, rel=1e-9)
    assert not np.any(red.gyroscopic[:n, :n]) and not np.any(red.gyroscopic[n:, n:])


@pytest.mark.unit
def test_modal_damping_from_table_two(rotor):
    red = rotor.modal_reduction(n_flexible_per_plane=6)
    expected = [0.0, 0.0, 0.001635, 0.000549, 0.000641, 0.001157, 0.0005, 0.0005]
    assert np.allclose(red.damping_ratio, expected * 2, rtol=1e-12, atol=0)


# ---------------------------------------------------------------------------------------------
# Calibration
# ---------------------------------------------------------------------------------------------

@pytest.mark.unit
def test_calibration_is_deterministic_and_bounded(config_data):
    gen.rotor._FIT_CACHE.clear()
    a = load_rotor(CONFIG)
    gen.rotor._FIT_CACHE.clear()
    b = load_rotor(CONFIG)
    # The cost is counted in FE builds, not seconds (wall time on a shared machine is no gate).
    print(f"calibration: {a.calibration.evaluations} FE builds (bound 100), "
          f"{max(a.calibration.seconds, b.calibration.seconds):.3f} s (information)")
    assert a.calibration.evaluations == b.calibration.evaluations
    assert a.calibration.evaluations <= 100
    assert np.array_equal(a.M, b.M) and np.array_equal(a.K, b.K) and np.array_equal(a.G, b.G)
    assert a.spec.parameters == b.spec.parameters
    fitted = {u.name for u in a.calibration.unknowns}
    marked = {k for k, v in config_data["parameters"].items() if isinstance(v, dict) and v.get("fit")}
    assert fitted == marked and fitted
    for u in a.calibration.unknowns:
        assert u.lo <= u.value <= u.hi
        assert a.spec.parameters[u.name] == u.value
    # The fit improves on its start.
    start = max(abs(t.relative_error) for t in a.calibration.start)
    assert a.calibration.max_relative_error < start


@pytest.mark.unit
def test_without_unknowns_the_config_values_are_used(config_data):
    data = copy.deepcopy(config_data)
    for k, v in data["parameters"].items():
        if isinstance(v, dict):
            data["parameters"][k] = v["value"]
    spec = parse_rotor_config(data, "<nofit>")
    fitted, result = gen.rotor_fit.calibrate(spec, data)
    assert fitted == {} and result.unknowns == ()
    assert [t.ours for t in result.targets] == [t.ours for t in result.start]


# ---------------------------------------------------------------------------------------------
# Bad configs
# ---------------------------------------------------------------------------------------------

def _break(data: dict, what: str) -> dict:
    d = copy.deepcopy(data)
    if what == "negative_length":
        d["geometry"]["length_mm"] = -1185.0
    elif what == "section_backwards":
        d["sections"][2]["z_to_mm"] = 80.0
    elif what == "missing_material":
        del d["sections"][0]["layers"][0]["material"]
    elif what == "undefined_material":
        d["sections"][0]["layers"][0]["material"] = "titanium"
    elif what == "station_off_mesh":
        d["stations"][0]["node"] = 99
    elif what == "station_wrong_node":
        d["stations"][1]["node"] = 6
    elif what == "zero_elements":
        d["sections"][3]["elements"] = 0
    elif what == "disc_off_node":
        d["discs"][1]["z_mm"] = 117.0
    elif what == "undefined_parameter":
        d["sections"][2]["layers"][0]["od_mm"] = "shaft_diameter_mm"
    elif what == "gap":
        d["sections"][1]["z_from_mm"] = 65.0
    elif what == "missing_station":
        d["stations"] = [s for s in d["stations"] if s["name"] != "bearing_b"]
    elif what == "inner_above_outer":
        d["sections"][1]["layers"][1]["id_mm"] = 90.0
    else:
        raise AssertionError(what)
    return d


BAD = {  # case -> (field named, word in the message)
    "negative_length": ("geometry.length_mm", "positive"),
    "section_backwards": ("sections[2].z_to_mm", "length"),
    "missing_material": ("sections[0].layers[0].material", "missing"),
    "undefined_material": ("sections[0].layers[0].material", "titanium"),
    "station_off_mesh": ("stations[0].node", "not a node"),
    "station_wrong_node": ("stations[1].z_mm", "node 6"),
    "zero_elements": ("sections[3].elements", "at least 1"),
    "disc_off_node": ("discs[1].z_mm", "not on a node"),
    "undefined_parameter": ("sections[2].layers[0].od_mm", "shaft_diameter_mm"),
    "gap": ("sections[1].z_from_mm", "gap"),
    "missing_station": ("stations", "bearing_b"),
    "inner_above_outer": ("sections[1].layers[1].id_mm", "inner diameter"),
}


def _load_dict(data: dict, path: str = "<bad>") -> RotorModel:
    spec = parse_rotor_config(data, path)
    return RotorModel(spec)


@pytest.mark.unit
@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_config_raises_config_error_naming_the_field(config_data, case):
    field, word = BAD[case]
    with pytest.raises(ConfigError) as err:
        _load_dict(_break(config_data, case))
    msg = str(err.value)
    print(f"{case}: {msg}")
    assert err.value.field == field
    assert word in msg and "\n" not in msg


def _write_broken_toml(tmp_path: Path, old: str, new: str) -> Path:
    text = CONFIG.read_text()
    assert text.count(old) == 1, old
    path = tmp_path / "rotor.toml"
    path.write_text(text.replace(old, new))
    return path


CLI_CASES = {  # old text -> new text, field named
    "zero_elements": ("z_to_mm = 225.0\nelements = 2", "z_to_mm = 225.0\nelements = 0", "sections[3].elements"),
    "undefined_material": ('layers = [{ od_mm = 55.0, material = "steel" }]',
                           'layers = [{ od_mm = 55.0, material = "unobtainium" }]', "sections[0].layers[0].material"),
    "station_off_mesh": ("node = 18", "node = 40", "stations[3].node"),
    "negative_length": ("z_from_mm = 90.0\nz_to_mm = 115.0", "z_from_mm = 90.0\nz_to_mm = 85.0", "sections[2].z_to_mm"),
}


@pytest.mark.unit
@pytest.mark.parametrize("case", sorted(CLI_CASES))
def test_bad_config_through_cli_one_line_exit_2(tmp_path, capsys, case):
    old, new, field = CLI_CASES[case]
    path = _write_broken_toml(tmp_path, old, new)
    code = gen_main(["rotor", "--config", str(path)])
    out, err = capsys.readouterr()
    print(f"{case}: exit {code}: {err.strip()}")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and field in err


@pytest.mark.unit
def test_bad_config_real_process(tmp_path):
    path = _write_broken_toml(tmp_path, 'material = "aluminium"', 'material = "aluminum"')
    proc = subprocess.run([PYTHON, "-m", "gen", "rotor", "--config", str(path)], cwd=REPO,
                          capture_output=True, text=True, timeout=60)
    print(proc.stderr.strip())
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1 and "aluminum" in proc.stderr
    assert "sections[5].layers[1].material" in proc.stderr


# ---------------------------------------------------------------------------------------------
# CLI and artefacts
# ---------------------------------------------------------------------------------------------

@pytest.mark.unit
def test_cli_json_and_table(capsys):
    assert gen_main(["rotor", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("mass_kg", "ip_kgm2", "id_kgm2", "free_free_hz", "nodes", "stations", "targets",
                "difference_percent", "calibration"):
        assert key in data
    assert data["nodes"] == 21 and len(data["free_free_hz"]) == 4
    assert data["free_free_hz"] == sorted(data["free_free_hz"])
    assert gen_main(["rotor", "--config", str(CONFIG)]) == 0
    table = capsys.readouterr().out
    for row in ("mass (kg)", "Ip, polar", "Id, diametral", "bending mode 4 vs calculated",
                "bending mode 4 vs measured", "residual"):
        assert row in table
    gen.rotor_cli.print_report(CONFIG.parent)
    assert capsys.readouterr().out.strip() == table.strip()


@pytest.mark.unit
def test_write_artefacts(tmp_path, rotor):
    paths = gen.rotor_cli.write_artefacts(tmp_path, CONFIG.parent)
    assert sorted(p.name for p in paths) == ["rotor.json", "rotor_modes.png"]
    assert (tmp_path / "rotor_modes.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads((tmp_path / "rotor.json").read_text())
    assert len(data["node_z_m"]) == data["summary"]["nodes"] == 21
    assert data["stations"]["bearing_a"] == 5
    assert np.array_equal(np.array(data["fe"]["K"]), rotor.K)
    phi = np.array(data["modal"]["phi"])
    assert phi.shape == (84, 16) and data["modal"]["kind"].count("flexible") == 12
    assert data["free_free_hz"][:4] == pytest.approx(rotor.free_free_hz(4).tolist(), rel=1e-15)
    assert {d["name"]: d["node"] for d in data["discs"]}["sensor_target_a"] == 4


# ---------------------------------------------------------------------------------------------
# Gates against the paper
# ---------------------------------------------------------------------------------------------

def _gate(name: str, paper: float, ours: float, bound: float = GATE) -> None:
    err = ours / paper - 1
    print(f"GATE rotor {name}: paper {paper:g}, ours {ours:.6g}, difference {100 * err:+.3f} %, "
          f"margin {100 * (bound - abs(err)):.3f} % (bound {100 * bound:g} %)")
    assert abs(err) <= bound


# What the gates below are worth: gen/rotor_fit.py calibrates the five `fit = true` parameters of
# config/rotor.toml against seven targets, the totals mass / Ip / Id and the four free-free
# frequencies of the paper's calculation (frequency_target = "calculated"). test_gate_totals and
# test_gate_free_free_frequencies therefore check that the fit met its targets (two more targets
# than unknowns: it can miss). Independent of the fit: the length and largest diameter (inputs),
# the measured frequencies (not fitted) and the same model on a finer mesh (the fit ran on the
# coarse one) - the gates after them.
FIT_TARGETS = ("mass_kg", "ip_kgm2", "id_kgm2", "free_free_1_hz", "free_free_2_hz", "free_free_3_hz",
               "free_free_4_hz")
# Measured frequencies: the paper's own calculation is up to 2.54 % off its measurement (mode 4,
# 1206.6 vs 1238.0 Hz); a model of the same rotor must be within 3 % of the measurement.
MEASURED_GATE = 0.03
# Mesh convergence: the fitted rotor on a mesh 4x finer stays within the 1 % gate and moves less
# than 0.2 % (a coarser conforming mesh is stiffer: it may only come down).
MESH_REFINE, MESH_GATE = 4, 2e-3


@pytest.mark.accuracy
def test_gate_totals(rotor):
    names = tuple(t.name for t in rotor.calibration.targets)
    print(f"(mass, Ip, Id are fit targets: the fit's targets {names})")
    assert names == FIT_TARGETS
    _gate("mass_kg", PAPER["mass_kg"], rotor.mass_kg)
    _gate("ip_kgm2", PAPER["ip_kgm2"], rotor.ip_kgm2)
    _gate("id_kgm2", PAPER["id_kgm2"], rotor.id_kgm2)
    _gate("length_mm", 1185.0, rotor.length_m * 1e3)
    _gate("largest_diameter_mm", 85.0, rotor.largest_diameter_m * 1e3)


@pytest.mark.accuracy
def test_gate_free_free_frequencies(rotor):
    ours = rotor.free_free_hz(4)
    for k, (p, o) in enumerate(zip(PAPER_CALCULATED_HZ, ours)):
        _gate(f"free_free_{k + 1}_hz (calculated)", p, o)
    for k, (p, o) in enumerate(zip(PAPER_MEASURED_HZ, ours)):
        err = o / p - 1
        print(f"info rotor free_free_{k + 1}_hz vs measured: paper {p:g}, ours {o:.2f}, {100 * err:+.2f} % "
              f"(the paper's own calculation: {100 * (PAPER_CALCULATED_HZ[k] / p - 1):+.2f} %)")
    cal = rotor.calibration
    print(f"calibration residual: rms {100 * cal.rms_relative_error:.3f} %, max {100 * cal.max_relative_error:.3f} %")


@pytest.mark.accuracy
def test_gate_measured_frequencies_not_fitted(rotor):
    """The measured free-free frequencies of Table II, which the fit did not see."""
    assert rotor.calibration.frequency_target == "calculated", "fitted to the measured: this gate checks a target"
    ours = rotor.free_free_hz(4)
    assert len(ours) == len(PAPER_MEASURED_HZ) == 4
    for k, (p, o) in enumerate(zip(PAPER_MEASURED_HZ, ours)):
        _gate(f"free_free_{k + 1}_hz (measured, not fitted)", p, o, MEASURED_GATE)


@pytest.mark.accuracy
def test_gate_mesh_converged(rotor):
    """The fitted parameters on a mesh MESH_REFINE times finer than the one the fit ran on."""
    fine = RotorModel(rotor.spec, refine=MESH_REFINE, validate_stations=False)
    assert fine.n_nodes > rotor.n_nodes
    coarse_hz, fine_hz = rotor.free_free_hz(4), fine.free_free_hz(4)
    for k, (p, c, f) in enumerate(zip(PAPER_CALCULATED_HZ, coarse_hz, fine_hz)):
        _gate(f"free_free_{k + 1}_hz, {fine.n_nodes}-node mesh (calculated)", p, f)
        move = c / f - 1
        print(f"GATE rotor free_free_{k + 1}_hz mesh convergence: {rotor.n_nodes} nodes {c:.2f} Hz, "
              f"{fine.n_nodes} nodes {f:.2f} Hz, {100 * move:+.3f} %, bound {100 * MESH_GATE:g} %, "
              f"margin {100 * (MESH_GATE - abs(move)):.3f} %")
        assert 0.0 <= move < MESH_GATE
