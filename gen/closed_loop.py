"""The controller closed with the evaluation plant (the 12-flexible-mode model, ZOH, per-unit):
stability, the damping of each plant flexible mode, gain margins, the return difference,
frequency responses and step simulations. Part of the controller design (gen/control.py)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

from gen.statespace import BEARING_AXES, PlantConfig, SENSOR_AXES, StateSpace, overall_model
from gen.design_model import zoh_input_delay
from gen.controller_system import Controller


@dataclass
class EvaluationPlant:
    """The plant the controllers are analysed against: discrete per-unit, 12 flexible modes."""

    system: StateSpace        # inputs [i_c (4), f.disturbance_a (2)], outputs x_m (4)
    mode_plane: list[str]
    mode_kind: list[str]
    mode_frequency_hz: np.ndarray
    n_actuator: int
    n_modes: int


def evaluation_plant(modal, actuator, stations, cfg: PlantConfig, input_delay_s: float = 0.0) -> EvaluationPlant:
    """The overall model (ZOH, per-unit) with its control currents ``input_delay_s`` late."""
    om = overall_model(modal, actuator, stations, cfg)
    system = zoh_input_delay(om.per_unit(), cfg.ts_s, input_delay_s, 4)
    return EvaluationPlant(system, list(modal.plane), list(modal.kind),
                           np.asarray(modal.frequency_hz, dtype=float), om.n_actuator_states, om.n_modes)


def input_map(ctrl: Controller) -> np.ndarray:
    """Matrix from the controller's outputs to the plant's control currents (pu)."""
    if ctrl.compensation is None:
        return np.eye(4)
    c = ctrl.compensation
    return np.hstack([c["force_gain"] * np.eye(4), -c["position_gain"] * np.eye(4)])


def closed_loop(plant: StateSpace, ctrl_sys: StateSpace, out_map: np.ndarray, gain: float = 1.0) -> StateSpace:
    """Closed loop, inputs [x_ref (4), f_dist (2)], outputs [x_m (4), i_c (4)]; states [plant, ctrl].

    ``gain`` scales the plant's control input (the gain-margin sweep). The plant has no
    feedthrough, so the loop has no algebraic part.
    """
    Ap, Bp, Cp = plant.A, plant.B, plant.C
    Bu, Bd = Bp[:, :4] * gain, Bp[:, 4:]
    Ac, Bc, Cc, Dc = ctrl_sys.A, ctrl_sys.B, ctrl_sys.C, ctrl_sys.D
    Bm, Br = Bc[:, :4], Bc[:, 4:]
    G = out_map
    Cu, Dum, Dur = G @ Cc, G @ Dc[:, :4], G @ Dc[:, 4:]
    np_, nc = Ap.shape[0], Ac.shape[0]
    A = np.block([[Ap + Bu @ Dum @ Cp, Bu @ Cu], [Bm @ Cp, Ac]])
    B = np.block([[Bu @ Dur, Bd], [Br, np.zeros((nc, Bd.shape[1]))]])
    C = np.block([[Cp, np.zeros((4, nc))], [Dum @ Cp, Cu]])
    D = np.block([[np.zeros((4, 4)), np.zeros((4, Bd.shape[1]))], [Dur, np.zeros((4, Bd.shape[1]))]])
    states = [f"plant.{x}" for x in plant.states] + [f"ctrl.{x}" for x in ctrl_sys.states]
    inputs = [f"x_ref.{a}" for a in SENSOR_AXES] + list(plant.inputs[4:])
    outputs = list(plant.outputs) + [f"i_c.{a}" for a in BEARING_AXES]
    return StateSpace(A, B, C, D, states, inputs, outputs, plant.ts)


def spectral_radius(A: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


# Closed-loop eigenvalues closer than this in z (relative to |z|, at least 1) form one cluster. At
# standstill the rotor's x and y planes are alike and every loop mode comes twice, split only by
# rounding (1e-15 .. 4e-12 in the paper's loops); the nearest distinct eigenvalues are ~1e-3 apart.
CLUSTER_TOL = 1e-7
# The participation figures are rounded to this many significant digits before the pairing: two
# candidates equal in exact arithmetic (the x and y parts of a circular whirl at speed) then tie
# exactly, and the assignment's canonical order decides, not the last bits of a BLAS kernel.
PAIRING_DIGITS = 9


def eigen_clusters(w: np.ndarray, tol: float = CLUSTER_TOL) -> list[np.ndarray]:
    """Indices into ``w`` grouped into clusters of (nearly) repeated eigenvalues (single linkage: two
    eigenvalues closer than ``tol`` * max(1, |z|) share a cluster), in a canonical order -- ascending
    |ln z|, then ascending Re ln z -- that does not depend on the order LAPACK returns them in."""
    n = len(w)
    parent = list(range(n))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(n):
        for k in range(i + 1, n):
            if abs(w[i] - w[k]) <= tol * max(1.0, abs(w[i])):
                parent[root(k)] = root(i)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(root(i), []).append(i)

    def order(c: list[int]):
        s = np.log(complex(np.mean(w[c])))
        return (float(f"{abs(s):.{PAIRING_DIGITS}g}"), float(f"{s.real:.{PAIRING_DIGITS}g}"), float(abs(s)))

    return [np.array(c) for c in sorted(groups.values(), key=order)]


def cluster_participation(w: np.ndarray, v: np.ndarray, clusters: list[np.ndarray]) -> np.ndarray:
    """Participation factor of every state in every eigenvalue cluster: |diag(P_c)|, where
    P_c = V_c W_c is the spectral projector onto the cluster's invariant subspace (W = V^-1, its rows
    the left eigenvectors). P_c, unlike the eigenvectors, does not depend on which basis LAPACK picks
    for a repeated eigenvalue, and its diagonal does not change with a diagonal scaling of the states
    (per-unit or SI alike). Array (states, clusters)."""
    left = np.linalg.inv(v)
    out = np.empty((v.shape[0], len(clusters)))
    for c, idx in enumerate(clusters):
        out[:, c] = np.abs(np.einsum("ik,ki->i", v[:, idx], left[idx, :]))
    return out


# Two plant modes whose participation in every cluster agrees to this (relative) are alike: the x and
# y modes of a bending mode of a rotor whose planes are alike. Between alike modes the pairing is a
# tie that rounding would decide; a fixed rule decides it instead (:func:`pair_modes`).
ALIKE_REL = 1e-6


def mode_participation(w: np.ndarray, v: np.ndarray, ep: EvaluationPlant) -> tuple[list[np.ndarray], np.ndarray]:
    """The clusters of the upper half plane's eigenvalues (indices into ``w``, canonical order) and
    the participation of every plant mode in each: the participation factors of its [p, dp] states,
    added. Array (modes, clusters)."""
    upper = np.flatnonzero(w.imag > 1e-12)
    clusters = [upper[c] for c in eigen_clusters(w[upper])]
    na, nm = ep.n_actuator, ep.n_modes
    pf = cluster_participation(w, v, clusters)
    return clusters, pf[na:na + nm] + pf[na + nm:na + 2 * nm]


def alike_groups(score: np.ndarray, rel: float = ALIKE_REL) -> list[list[int]]:
    """Rows of ``score`` grouped where every entry agrees within ``rel`` of the row's largest."""
    groups: list[list[int]] = []
    for r in range(score.shape[0]):
        for g in groups:
            ref = score[g[0]]
            if np.max(np.abs(score[r] - ref)) <= rel * max(np.max(np.abs(ref)), 1e-300):
                g.append(r)
                break
        else:
            groups.append([r])
    return groups


def pair_modes(score: np.ndarray, capacity: list[int]) -> dict[int, int]:
    """{row: cluster}: each row (a plant mode) paired with a cluster, a cluster of capacity m taking
    up to m rows, maximising the total score (linear_sum_assignment). Scores are rounded to
    PAIRING_DIGITS first. Among alike rows (:func:`alike_groups`) the clusters they were given go,
    in the clusters' canonical order, to the rows in their order (x before y): the fixed rule that
    decides a tie the same way on every machine."""
    columns = [c for c, m in enumerate(capacity) for _ in range(m)]
    rounded = np.vectorize(lambda x: float(f"{x:.{PAIRING_DIGITS}g}"))(score[:, columns])
    rows, cols = scipy.optimize.linear_sum_assignment(-rounded)
    got = {int(r): columns[c] for r, c in zip(rows, cols)}
    for g in alike_groups(score):
        given = sorted(got[r] for r in g)
        for r, c in zip(sorted(g), given):
            got[r] = c
    return got


def flexible_mode_damping(cl: StateSpace, ep: EvaluationPlant, eig: tuple | None = None) -> list[dict]:
    """Damping ratio of each plant flexible mode in the closed loop.

    The closed-loop eigenvalues of the upper half plane are grouped into clusters of (nearly)
    repeated eigenvalues (:func:`eigen_clusters`); a plant mode's participation in a cluster is the
    sum of its [p, dp] states' participation factors (:func:`cluster_participation`). Plant flexible
    modes and clusters are paired maximising the total participation, a cluster of m eigenvalues
    taking up to m modes (:func:`pair_modes`): at standstill the x and y modes of a bending mode
    fall into one cluster and get the same eigenvalue. Nothing here depends on the eigenvector basis
    LAPACK returns for a repeated eigenvalue, nor on the order of the eigenvalues, so the table is
    the same under every BLAS kernel. ``participation`` is the mode's share of the participation of
    its plane's rotor coordinates in the cluster. ``eig``: (w, v) of ``cl.A`` if already computed
    (the property tests pass a basis of their own).
    """
    ts = cl.ts
    w, v = np.linalg.eig(cl.A) if eig is None else eig
    clusters, modal = mode_participation(w, v, ep)
    flex = [j for j, k in enumerate(ep.mode_kind) if k == "flexible"]
    pairing = pair_modes(modal[flex], [len(c) for c in clusters])
    out = []
    for r, c in sorted(pairing.items()):
        j = flex[r]
        s = np.log(complex(np.mean(w[clusters[c]]))) / ts
        plane_rows = [k for k, p in enumerate(ep.mode_plane) if p == ep.mode_plane[j]]
        out.append({"plane": ep.mode_plane[j], "mode": None, "open_loop_hz": float(ep.mode_frequency_hz[j]),
                    "closed_loop_hz": float(abs(s) / (2 * math.pi)),
                    "damping_ratio": float(-s.real / abs(s)),
                    "participation": float(modal[j, c] / max(np.sum(modal[plane_rows, c]), 1e-300)), "_j": j})
    out.sort(key=lambda d: d["_j"])
    per_plane = {"x": 0, "y": 0}
    for d in out:
        per_plane[d["plane"]] += 1
        d["mode"] = per_plane[d["plane"]]
        del d["_j"]
    return out


def gain_margins(plant: StateSpace, ctrl_sys: StateSpace, out_map: np.ndarray, tol: float = 5e-3) -> dict:
    """Simultaneous gain margin at the plant input: the range of a common gain on all four control
    currents for which the loop stays stable (bisection on the spectral radius, to ``tol``)."""
    def stable(g):
        return spectral_radius(closed_loop(plant, ctrl_sys, out_map, g).A) < 1.0

    def bisect(good, bad):          # geometric bisection between a stable and an unstable gain
        while max(good, bad) / min(good, bad) > 1 + tol:
            mid = math.sqrt(good * bad)
            good, bad = (mid, bad) if stable(mid) else (good, mid)
        return good

    none = {"lower": None, "upper": None, "lower_db": None, "upper_db": None}
    if not stable(1.0):
        return none
    # lower: the open loop is unstable, so some gain below 1 fails
    lo = 0.5
    while stable(lo) and lo > 1e-3:
        lo *= 0.5
    lower = 0.0 if stable(lo) else bisect(min(2 * lo, 1.0), lo)
    hi = 2.0
    while stable(hi) and hi < 1e3:
        hi *= 2.0
    upper = math.inf if stable(hi) else bisect(hi / 2, hi)
    return {"lower": lower, "upper": upper,
            "lower_db": 20 * math.log10(lower) if lower > 0 else None,
            "upper_db": 20 * math.log10(upper) if math.isfinite(upper) else None}


def measurement_noise_gain(plant: StateSpace, ctrl_sys: StateSpace, out_map: np.ndarray) -> float:
    """Rms control current (pu) per pu rms of white noise on each of the four measurements, in the
    closed loop (H2 norm / 2): what the sensor noise costs in the amplifiers."""
    cl = closed_loop(plant, ctrl_sys, out_map)
    Dm = out_map @ ctrl_sys.D[:, :4]
    Bn = np.vstack([plant.B[:, :4] @ Dm, ctrl_sys.B[:, :4]])
    Cn = cl.C[4:8]
    W = scipy.linalg.solve_discrete_lyapunov(cl.A, Bn @ Bn.T)
    return float(math.sqrt(np.trace(Cn @ W @ Cn.T + Dm @ Dm.T) / 4))


def frequency_response(sys: StateSpace, freqs_hz: np.ndarray) -> np.ndarray:
    """G(e^{j w Ts}) for each frequency: array (n_f, outputs, inputs)."""
    z = np.exp(2j * np.pi * np.asarray(freqs_hz) * sys.ts)
    # Hessenberg would be faster; the systems here are small.
    n = sys.A.shape[0]
    out = np.empty((len(z), sys.C.shape[0], sys.B.shape[1]), dtype=complex)
    eye = np.eye(n)
    for k, zk in enumerate(z):
        out[k] = sys.C @ np.linalg.solve(zk * eye - sys.A, sys.B) + sys.D
    return out


def return_difference(plant: StateSpace, ctrl_sys: StateSpace, out_map: np.ndarray,
                      freqs_hz: np.ndarray) -> dict:
    """Minimum singular value of I - K P at the plant input (loop broken at the control currents)
    over a frequency grid, and the disk margins it guarantees: simultaneous independent gain
    changes in [1/(1+s), 1/(1-s)] and phase changes of +-2 asin(s/2) keep the loop stable."""
    P = StateSpace(plant.A, plant.B[:, :4], plant.C, plant.D[:, :4], plant.states,
                   plant.inputs[:4], plant.outputs, plant.ts)
    K = StateSpace(ctrl_sys.A, ctrl_sys.B[:, :4], out_map @ ctrl_sys.C, out_map @ ctrl_sys.D[:, :4],
                   ctrl_sys.states, ctrl_sys.inputs[:4], ["u"] * 4, ctrl_sys.ts)
    Pf = frequency_response(P, freqs_hz)
    Kf = frequency_response(K, freqs_hz)
    smin = np.array([np.linalg.svd(np.eye(4) - Kf[k] @ Pf[k], compute_uv=False)[-1]
                     for k in range(len(freqs_hz))])
    k = int(np.argmin(smin))
    s = float(smin[k])
    return {"min_return_difference": s, "at_hz": float(freqs_hz[k]),
            "disk_gain_margin_db": [20 * math.log10(1 / (1 + s)),
                                    (20 * math.log10(1 / (1 - s)) if s < 1 else None)],
            "disk_phase_margin_deg": float(math.degrees(2 * math.asin(min(s, 2.0) / 2)))}


def margin_frequencies(ts: float, mode_hz) -> np.ndarray:
    """A log grid from 1 Hz to Nyquist, refined around the plant's mode frequencies."""
    nyq = 0.5 / ts
    f = list(np.geomspace(1.0, nyq * 0.999, 400))
    for fm in sorted(set(np.round(np.asarray(mode_hz, dtype=float), 6))):
        if fm > 0:
            f += list(fm * np.linspace(0.9, 1.1, 41))
    f = np.array(sorted(x for x in f if x < nyq))
    return f


def simulate(cl: StateSpace, u: np.ndarray, steps: int, x0: np.ndarray | None = None):
    """Step response: the input vector ``u`` held from k = 0 on; returns (y (steps, p), x (steps, n))."""
    A, B, C, D = cl.A, cl.B, cl.C, cl.D
    x = np.zeros(A.shape[0]) if x0 is None else np.asarray(x0, dtype=float).copy()
    bu = B @ u
    du = D @ u
    ys = np.empty((steps, C.shape[0]))
    xs = np.empty((steps, A.shape[0]))
    for k in range(steps):
        xs[k] = x
        ys[k] = C @ x + du
        x = A @ x + bu
    return ys, xs


def simulate_steps(cl: StateSpace, inputs: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Several step responses at once: ``inputs`` (n_inputs x n_cases) held from k = 0.

    Returns (y (steps, n_outputs, n_cases), peak |x| of each state over all cases and steps).
    """
    A, B, C, D = cl.A, cl.B, cl.C, cl.D
    U = np.asarray(inputs, dtype=float)
    X = np.zeros((A.shape[0], U.shape[1]))
    BU, DU = B @ U, D @ U
    ys = np.empty((steps, C.shape[0], U.shape[1]))
    peak = np.zeros(A.shape[0])
    for k in range(steps):
        ys[k] = C @ X + DU
        np.maximum(peak, np.max(np.abs(X), axis=1), out=peak)
        X = A @ X + BU
    return ys, peak
