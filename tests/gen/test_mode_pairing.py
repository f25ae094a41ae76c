"""The closed-loop mode table (gen/closed_loop.flexible_mode_damping) does not depend on the
eigenvector basis LAPACK picks, so it is the same under every BLAS kernel (ctest label
``portability``; docs/architecture.md, "Mode pairing").

At standstill the rotor's x and y planes are alike: every closed-loop eigenvalue comes twice and
within its two-dimensional eigenspace LAPACK may return any basis; which one depends on the kernel
(OpenBLAS's Haswell/Zen kernels gave another than its SkylakeX/Sandybridge ones). The properties,
checked here without touching the environment:

- mixing the eigenvectors of every (nearly) repeated eigenvalue by a random unitary matrix, scaling
  every eigenvector by a random complex factor and reordering the eigenvalues leaves the table as it
  was;
- swapping the x and y planes of plant and controller (a permutation of the states: the same
  eigenvalues) swaps the table's x and y entries;
- at standstill the x and y entries of each bending mode are the same.
"""
from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from gen import control as ctl  # noqa: E402
from gen.closed_loop import alike_groups, eigen_clusters, flexible_mode_damping, mode_participation  # noqa: E402
from gen.statespace import StateSpace  # noqa: E402

VARIANTS = ("rigid", "flexible_balanced", "flexible_attenuating", "flexible_compensated")
SPEEDS_RPM = (0.0, 1000.0)
REL = 1e-9          # figures computed from another (equivalent) eigen-decomposition agree to this


@pytest.fixture(scope="module")
def parts():
    return ctl.load_parts(ROOT / "config")


@pytest.fixture(scope="module")
def config():
    return ctl.load_controller_config(ROOT / "config" / "controller.toml")


_loops: dict = {}


def loop(parts, config, variant: str, rpm: float):
    """(closed loop, its plant, controller, input map) of ``variant`` designed at ``rpm``."""
    key = (variant, rpm)
    if key not in _loops:
        p = parts.at_speed(rpm) if rpm else parts
        spec = ctl.spec_at_speed(config.variants[variant], p, variant in config.schedule_notch_follows_whirl)
        c = ctl.design_controller(variant, spec, p)
        G = ctl.input_map(c)
        _loops[key] = (ctl.closed_loop(p.plant.system, c.system, G), p.plant, c, G)
    return _loops[key]


def table(entries: list[dict]) -> dict:
    return {(d["plane"], d["mode"]): d for d in entries}


def assert_same(got: dict, want: dict, what: str) -> None:
    assert got.keys() == want.keys(), what
    for k in want:
        g, w = got[k], want[k]
        assert g["open_loop_hz"] == w["open_loop_hz"], f"{what}: {k}"
        for f in ("closed_loop_hz", "damping_ratio", "participation"):
            assert g[f] == pytest.approx(w[f], rel=REL, abs=1e-12), (
                f"{what}: {k[0]}{k[1]} {f} {g[f]!r} against {w[f]!r}")


def mixed_basis(w: np.ndarray, v: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, int]:
    """Another valid eigen-decomposition of the same matrix: the eigenvalues reordered, every
    eigenvector scaled by a random complex factor, and within every cluster of (nearly) repeated
    eigenvalues the eigenvectors mixed by a random unitary matrix (the lower half plane by the
    conjugate, so the decomposition stays that of a real matrix). Also the number of clusters mixed."""
    v = v.astype(complex).copy()
    mixed = 0
    upper = np.flatnonzero(w.imag > 1e-12)
    for c in eigen_clusters(w[upper]):
        idx = upper[c]
        if len(idx) < 2:
            continue
        z = rng.normal(size=(len(idx), len(idx))) + 1j * rng.normal(size=(len(idx), len(idx)))
        q, _ = np.linalg.qr(z)
        v[:, idx] = v[:, idx] @ q
        low = [int(np.argmin(np.abs(w - np.conj(w[i])))) for i in idx]
        v[:, low] = v[:, low] @ np.conj(q)
        mixed += 1
    phase = np.exp(2j * math.pi * rng.random(len(w))) * (0.5 + rng.random(len(w)))
    v = v * phase
    order = rng.permutation(len(w))
    return w[order], v[:, order], mixed


@pytest.mark.portability
@pytest.mark.parametrize("rpm", SPEEDS_RPM)
@pytest.mark.parametrize("variant", VARIANTS)
def test_table_does_not_depend_on_the_eigenvector_basis(parts, config, variant, rpm):
    cl, ep, _, _ = loop(parts, config, variant, rpm)
    w, v = np.linalg.eig(cl.A)
    want = table(flexible_mode_damping(cl, ep, (w, v)))
    rng = np.random.default_rng(20261225)
    mixed_any = 0
    for trial in range(3):
        w2, v2, mixed = mixed_basis(w, v, rng)
        mixed_any += mixed
        assert_same(table(flexible_mode_damping(cl, ep, (w2, v2))), want, f"{variant} at {rpm:g} rpm, basis {trial}")
    if rpm == 0.0:
        # the degenerate case the property is about must be present, or the test tests nothing
        assert mixed_any > 0, "no repeated eigenvalue at standstill: the planes are no longer alike?"
    print(f"{variant} at {rpm:g} rpm: {len(want)} modes, the same table under 3 mixed bases "
          f"({mixed_any} repeated-eigenvalue clusters mixed)")


def swap_planes(cl_plant: StateSpace, ctrl_sys: StateSpace) -> tuple[StateSpace, StateSpace]:
    """Plant and controller with x and y exchanged: the plant's states (by name: each x mode with
    the y mode of the same rank, each .x axis with its .y), inputs and outputs permuted; the
    controller's inputs and outputs (axes) permuted, its states kept."""
    def axis_swap(names: list[str]) -> list[int]:
        def other(n: str) -> str:           # "i_m.bearing_a.x" <-> "i_m.bearing_a.y", "u_prev.i_c.bearing_b.y.1" ...
            return re.sub(r"\.([xy])(?=\.|$)", lambda m: ".y" if m.group(1) == "x" else ".x", n)
        return [names.index(other(n)) for n in names]

    ps = list(cl_plant.states)
    perm = axis_swap(ps)
    n_modes = sum(1 for n in ps if n.startswith("p."))
    half = n_modes // 2            # modes 0 .. half-1 are the x plane, half .. the y plane
    for k, n in enumerate(ps):
        for prefix in ("p.", "dp."):
            if n.startswith(prefix):
                j = int(n[len(prefix):])
                perm[k] = ps.index(f"{prefix}{(j + half) % n_modes}")
    ip, op = axis_swap(list(cl_plant.inputs)), axis_swap(list(cl_plant.outputs))
    P = StateSpace(cl_plant.A[np.ix_(perm, perm)], cl_plant.B[np.ix_(perm, ip)], cl_plant.C[np.ix_(op, perm)],
                   cl_plant.D[np.ix_(op, ip)], cl_plant.states, cl_plant.inputs, cl_plant.outputs, cl_plant.ts)
    ci, co = axis_swap(list(ctrl_sys.inputs)), axis_swap(list(ctrl_sys.outputs))
    K = StateSpace(ctrl_sys.A, ctrl_sys.B[:, ci], ctrl_sys.C[co, :], ctrl_sys.D[np.ix_(co, ci)],
                   ctrl_sys.states, ctrl_sys.inputs, ctrl_sys.outputs, ctrl_sys.ts)
    return P, K


def alike(cl, ep, mode: int) -> bool:
    """Whether bending mode ``mode``'s x and y plant modes participate alike in every cluster."""
    _, modal = mode_participation(*np.linalg.eig(cl.A), ep)
    flex = {p: [j for j, (q, k) in enumerate(zip(ep.mode_plane, ep.mode_kind)) if q == p and k == "flexible"]
            for p in ("x", "y")}
    rows = [flex["x"][mode - 1], flex["y"][mode - 1]]
    return any(len(g) == 2 for g in alike_groups(modal[rows]))


@pytest.mark.portability
@pytest.mark.parametrize("rpm", SPEEDS_RPM)
@pytest.mark.parametrize("variant", VARIANTS)
def test_swapping_the_planes_swaps_the_table(parts, config, variant, rpm):
    """Where a bending mode's x and y entries are told apart by their participation, they swap
    with the planes. Where they are not (a circular whirl at speed: its x and y participation alike
    to every digit), the pair is assigned by the fixed rule -- the same pair, in the same order."""
    cl, ep, c, G = loop(parts, config, variant, rpm)
    want = table(flexible_mode_damping(cl, ep))
    P, K = swap_planes(ep.system, c.system)
    got = table(flexible_mode_damping(ctl.closed_loop(P, K, G), ep))
    assert got.keys() == want.keys()
    swapped, tied = 0, 0
    for (p, m) in want:
        if p != "x":
            continue
        x, y = want[("x", m)], want[("y", m)]
        if not alike(cl, ep, m):
            assert_same({("x", m): got[("y", m)], ("y", m): got[("x", m)]}, {("x", m): x, ("y", m): y},
                        f"{variant} at {rpm:g} rpm, planes swapped")
            swapped += 1
        else:
            assert_same({("x", m): got[("x", m)], ("y", m): got[("y", m)]}, {("x", m): x, ("y", m): y},
                        f"{variant} at {rpm:g} rpm, planes swapped (a tie)")
            tied += 1
    print(f"{variant} at {rpm:g} rpm, x and y swapped: {swapped} modes swapped with the planes, {tied} "
          "told apart by the fixed rule only (x and y alike)")


@pytest.mark.portability
@pytest.mark.parametrize("variant", VARIANTS)
def test_standstill_planes_alike(parts, config, variant):
    """At 0 rpm each bending mode's x and y entries are one closed-loop mode."""
    cl, ep, _, _ = loop(parts, config, variant, 0.0)
    t = table(flexible_mode_damping(cl, ep))
    for (p, m), d in t.items():
        if p != "x":
            continue
        e = t[("y", m)]
        print(f"GATE {variant} mode {m} at 0 rpm, x against y: x {d['closed_loop_hz']:.3f} Hz zeta "
              f"{d['damping_ratio']:.6f} | y {e['closed_loop_hz']:.3f} Hz zeta {e['damping_ratio']:.6f} | "
              f"margin {REL * d['damping_ratio'] - abs(d['damping_ratio'] - e['damping_ratio']):+.2e}")
        assert e["closed_loop_hz"] == pytest.approx(d["closed_loop_hz"], rel=REL)
        assert e["damping_ratio"] == pytest.approx(d["damping_ratio"], rel=REL)
