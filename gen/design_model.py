"""The design model of a controller variant (paper, section V): the plant reduced to the variant's
flexible modes, with the prefilter, the control input delay (ZOH) and the disturbance columns;
per-unit and discrete at Ts. Part of the controller design (gen/control.py has the whole flow)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

from gen.statespace import BEARING_AXES, PlantConfig, SENSOR_AXES, StateSpace, overall_model
from gen.control_config import VariantSpec


@dataclass
class DesignModel:
    """A discrete per-unit model x[k+1] = A x + B u + B_w w, y = C x (what the observer sees)."""

    system: StateSpace            # inputs: control (4), outputs: measurement y (4)
    disturbance_input: np.ndarray  # B_w (n x 4): 1 pu force at each bearing axis
    sensor_position: np.ndarray   # (4 x n) rotor displacement at the sensors (no filter)
    bearing_position: np.ndarray  # (4 x n) rotor displacement at the bearings
    index: dict[str, np.ndarray]  # actuator, rigid_position, rigid_velocity, flexible_position,
    #                               flexible_velocity, filter (sensor filter and prefilter)
    mode_plane: list[str]
    mode_kind: list[str]
    mode_frequency_hz: np.ndarray
    state_base: np.ndarray        # SI value of 1 pu of each state
    input_base: np.ndarray
    # How an error of the applied control input (constant over a sample) enters the states: B of
    # the undelayed ZOH (with an input delay, B itself only fills the stored past inputs).
    control_noise_input: np.ndarray | None = None

    @property
    def n(self) -> int:
        return len(self.system.states)

    @property
    def rotor(self) -> np.ndarray:
        return np.concatenate([self.index[k] for k in ("rigid_position", "rigid_velocity",
                                                       "flexible_position", "flexible_velocity")])


def disturbance_columns(modal, actuator, stations: dict, state_base: np.ndarray, n_actuator: int,
                        n: int) -> np.ndarray:
    """Continuous per-unit input matrix of a force (1 pu = ``force_1pu_n``) at the 4 bearing axes."""
    nm = modal.phi.shape[1]
    phi_b = np.array([modal.shape_at(stations[a.split(".")[0]], a.split(".")[1]) for a in BEARING_AXES])
    b = np.zeros((n, len(BEARING_AXES)))
    b[n_actuator + nm:n_actuator + 2 * nm] = np.linalg.solve(modal.mass, phi_b.T) * actuator.force_1pu_n
    return b / state_base[:, None]


def _butterworth_sections(order: int, wc: float) -> list[tuple[np.ndarray, ...]]:
    """Analog Butterworth low-pass sections (a, b, c, d), unity DC gain, complex pairs in modal form."""
    _, poles, _ = scipy.signal.buttap(order)
    out = []
    for p in poles * wc:
        if p.imag > 1e-9 * wc:
            s, w = p.real, p.imag
            out.append((np.array([[s, w], [-w, s]]), np.array([[0.0], [1.0]]),
                        np.array([[(s * s + w * w) / w, 0.0]]), np.zeros((1, 1))))  # -c a^-1 b = 1
        elif abs(p.imag) <= 1e-9 * wc:
            out.append((np.array([[p.real]]), np.array([[-p.real]]), np.array([[1.0]]), np.zeros((1, 1))))
    return out


def _notch_section(wn: float, zeta_zero: float, zeta_pole: float) -> tuple[np.ndarray, ...]:
    """(s^2 + 2 zeta_zero wn s + wn^2) / (s^2 + 2 zeta_pole wn s + wn^2) = 1 + strictly proper part."""
    s, w = -zeta_pole * wn, wn * math.sqrt(1.0 - zeta_pole ** 2)
    a = np.array([[s, w], [-w, s]])
    b = np.array([[0.0], [1.0]])
    # residue of 2 (zeta_zero - zeta_pole) wn s / (s^2 + 2 zeta_pole wn s + wn^2) in this basis:
    # with x1' = s x1 + w x2, x2' = -w x1 + s x2 + u, x1 / u = w / den, x2 / u = (s' - s) / den
    # (s' the Laplace variable), so 2 (zeta_zero - zeta_pole) wn s' = k (s' - s) + k s with k = 2
    # (zeta_zero - zeta_pole) wn: c = [k s / w, k].
    k = 2.0 * (zeta_zero - zeta_pole) * wn
    c = np.array([[k * s / w, k]])
    return a, b, c, np.ones((1, 1))


def _cascade(sections) -> tuple[np.ndarray, ...]:
    """Series connection of SISO sections (a, b, c, d), the first driven by the input."""
    n = sum(s[0].shape[0] for s in sections)
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    C = np.zeros((1, n))     # output of the sections so far, as a row over all states
    D = np.ones((1, 1))
    k = 0
    for a, b, c, d in sections:
        m = a.shape[0]
        A[k:k + m, k:k + m] = a
        A[k:k + m, :] += b @ C
        B[k:k + m] += b @ D
        C = d @ C
        C[:, k:k + m] += c
        D = d @ D
        k += m
    return A, B, C, D


def prefilter_discrete(spec: "VariantSpec", ts: float) -> tuple[np.ndarray, ...]:
    """The digital sensor prefilter of one axis (unity DC gain), discretised by Tustin.

    ``lowpass``: Butterworth of ``prefilter_order``, pre-warped at the cut-off. ``notch_lowpass``:
    a second-order notch at ``prefilter_notch_hz`` (pre-warped) in series with a Butterworth of
    ``prefilter_order - 2``. Sections are realised in modal form and cascaded, which keeps the
    poles insensitive to coefficient rounding (a direct form of a 4th-order filter far below
    Nyquist would not survive 28-bit coefficients).

    >>> spec = VariantSpec("t", 0, "18", "current", "lowpass", 4, 300.0, 0.0, 0.0, 0.0, 1, 1, 1, 1, 0,
    ...                    NoiseSpec(1, 1, 1))
    >>> A, B, C, D = prefilter_discrete(spec, 5e-5)
    >>> round(float((C @ np.linalg.solve(np.eye(4) - A, B) + D)[0, 0]), 9)   # DC gain
    1.0
    """
    def warp(f):
        return 2.0 / ts * math.tan(math.pi * f * ts)

    if spec.prefilter == "lowpass":
        sections = _butterworth_sections(spec.prefilter_order, warp(spec.prefilter_cutoff_hz))
    elif spec.prefilter == "notch_lowpass":
        if spec.prefilter_notch_modes and not spec.prefilter_notch_hz:
            raise ValueError(f"{spec.name}: the notches of prefilter_notch_modes are not placed yet "
                             "(gen.control.notches_from_rotor places them from the rotor model)")
        sections = [_notch_section(warp(f), spec.prefilter_notch_depth_damping, spec.prefilter_notch_damping)
                    for f in spec.prefilter_notch_hz]
        rest = spec.prefilter_order - 2 * len(spec.prefilter_notch_hz)
        if rest > 0:
            sections += _butterworth_sections(rest, warp(spec.prefilter_cutoff_hz))
    else:
        raise ValueError(f"no prefilter {spec.prefilter!r}")
    A, B, C, D = _cascade(sections)
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C, D), ts, method="bilinear")
    return diagonal_balance(Ad, Bd, Cd, Dd)


def diagonal_balance(A, B, C, D) -> tuple[np.ndarray, ...]:
    """Scale each state so that its controllability and observability Gramian entries are equal
    (x' = T x, T diagonal): keeps the structure, evens out the sizes of B and C (fixed point)."""
    wc = scipy.linalg.solve_discrete_lyapunov(A, B @ B.T)
    wo = scipy.linalg.solve_discrete_lyapunov(A.T, C.T @ C)
    t = (np.diag(wo) / np.diag(wc)) ** 0.25
    return t[:, None] * A / t[None, :], t[:, None] * B, C / t[None, :], D


def zoh_input_delay(cont: StateSpace, ts: float, delay_s: float, n_delayed: int) -> StateSpace:
    """ZOH equivalent of ``cont`` whose first ``n_delayed`` inputs reach it ``delay_s`` late.

    With the delay ``tau = d Ts + f`` (0 <= f < Ts) the input over a sample is u[k-d-1] for its
    first ``f`` and u[k-d] for the rest, so (the modified z-transform)
    ``x[k+1] = Phi x[k] + Phi(Ts - f) Gamma(f) u[k-d-1] + Gamma(Ts - f) u[k-d]``, and the past
    inputs become states ``u_prev.<input>.<j>`` = u[k-j] (j = 1 ... d or d + 1), appended after
    the states of ``cont``. The other inputs are not delayed. No delay: the plain ZOH.

    >>> integrator = StateSpace(np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)),
    ...                         ["x"], ["u"], ["x"])
    >>> d = zoh_input_delay(integrator, 1.0, 0.25, 1)   # a quarter of the sample late
    >>> d.states, d.A.tolist(), d.B.ravel().tolist()
    (['x', 'u_prev.u.1'], [[1.0, 0.25], [0.0, 0.0]], [0.75, 1.0])
    """
    if delay_s <= 0.0:
        return cont.zoh(ts)
    n, m = cont.B.shape
    whole = int(math.floor(delay_s / ts + 1e-9))
    frac = delay_s - whole * ts
    if frac < 1e-9 * ts:
        frac = 0.0

    def phi_gamma(t: float) -> tuple[np.ndarray, np.ndarray]:
        block = np.zeros((n + m, n + m))
        block[:n, :n] = cont.A
        block[:n, n:] = cont.B
        e = scipy.linalg.expm(block * t)
        return e[:n, :n], e[:n, n:]

    phi, gamma_ts = phi_gamma(ts)
    late_phi, late_gamma = phi_gamma(ts - frac)        # the last Ts - f of the sample: u[k-d]
    _, early_gamma = phi_gamma(frac)                   # the first f: u[k-d-1]
    nd = n_delayed
    blocks = whole + (1 if frac > 0 else 0)           # stored past inputs u[k-1] ... u[k-blocks]
    N = n + nd * blocks
    A = np.zeros((N, N))
    B = np.zeros((N, m))
    A[:n, :n] = phi
    B[:n, nd:] = gamma_ts[:, nd:]                      # undelayed inputs: the plain ZOH

    def past(j: int) -> slice:                         # the states holding u[k-j], j >= 1
        return slice(n + nd * (j - 1), n + nd * j)

    if frac > 0:
        terms = ((whole + 1, late_phi @ early_gamma[:, :nd]), (whole, late_gamma[:, :nd]))
    else:
        terms = ((whole, gamma_ts[:, :nd]),)
    for j, gain in terms:
        if j == 0:
            B[:n, :nd] += gain
        else:
            A[:n, past(j)] += gain
    if blocks:
        B[past(1), :nd] = np.eye(nd)
        for j in range(2, blocks + 1):
            A[past(j), past(j - 1)] = np.eye(nd)
    C = np.hstack([cont.C, np.zeros((cont.C.shape[0], N - n))])
    states = list(cont.states) + [f"u_prev.{u}.{j}" for j in range(1, blocks + 1) for u in cont.inputs[:nd]]
    return StateSpace(A, B, C, cont.D.copy(), states, list(cont.inputs), list(cont.outputs), ts)


def design_model(modal, actuator, stations: dict, cfg: PlantConfig, spec: VariantSpec,
                 input_delay_s: float = 0.0) -> DesignModel:
    """The reduced, discrete, per-unit model a variant is designed on.

    ``input_delay_s``: the control input reaches the current loops this late (the modulation delay
    and the DAC's wait for the plant, :func:`zoh_input_delay`); the past inputs it needs are extra
    states ``u_prev.*`` (index ``input_delay``), known to the observer because it computed them.

    ``control_input = "force"`` (inverse nonlinearity compensation, section V-B): the linearised
    inverse i_c = (F_r - k_x x_b) / k_i cancels k_i and k_x, so the rotor sees the force reference
    through the current loop only: the model is built without k_x, and the actuator states and the
    input are expressed in pu force (1 pu current = force_1pu / k_i).
    """
    force_input = spec.control_input == "force"
    om = overall_model(modal, actuator, stations, cfg, linear_forces=not force_input, disturbance=False)
    na, nm, nf = om.n_actuator_states, om.n_modes, om.n_filter_states
    state_base = om.state_base.copy()
    input_base = om.input_base.copy()
    if force_input:
        i_force = actuator.force_1pu_n / actuator.current_stiffness   # A giving 1 pu force through k_i
        state_base[:na] = i_force
        input_base[:] = i_force
    cont = om.continuous.to_per_unit(state_base, input_base, om.output_base)
    n = len(cont.states)
    b_w = disturbance_columns(modal, actuator, stations, state_base, na, n)
    both = StateSpace(cont.A, np.hstack([cont.B, b_w]), cont.C, np.zeros((4, 8)), cont.states,
                      cont.inputs + [f"w.{a}" for a in BEARING_AXES], cont.outputs)
    d = zoh_input_delay(both, cfg.ts_s, input_delay_s, 4)
    A, B, Bw, C = d.A, d.B[:, :4], d.B[:, 4:], d.C
    states = list(d.states)
    n_plant, n = n, len(states)
    noise_input = np.zeros((n, 4))
    noise_input[:n_plant] = both.zoh(cfg.ts_s).B[:, :4]
    state_base = np.concatenate([state_base, np.full(n - n_plant, input_base[0])])

    phi_s = np.array([modal.shape_at(stations[a.split(".")[0]], a.split(".")[1]) for a in SENSOR_AXES])
    phi_b = np.array([modal.shape_at(stations[a.split(".")[0]], a.split(".")[1]) for a in BEARING_AXES])
    sensor_pos = np.zeros((4, n))
    bearing_pos = np.zeros((4, n))
    sensor_pos[:, na:na + nm] = phi_s     # per-unit: modal coordinate base = output base = x0
    bearing_pos[:, na:na + nm] = phi_b
    kinds = np.array(modal.kind)
    rigid = np.flatnonzero(kinds == "rigid")
    flex = np.flatnonzero(kinds == "flexible")
    index = {"actuator": np.arange(na), "rigid_position": na + rigid, "rigid_velocity": na + nm + rigid,
             "flexible_position": na + flex, "flexible_velocity": na + nm + flex,
             "filter": np.arange(na + 2 * nm, n_plant), "input_delay": np.arange(n_plant, n)}

    if spec.prefilter != "none":
        # The digital prefilter runs on x_m in the controller; the observer sees its output, so
        # the design model carries it after the plant's sensor filter: y = C_pf x_pf + D_pf C x.
        fa, fb, fc, fd = prefilter_discrete(spec, cfg.ts_s)
        k = fa.shape[0]
        Apf, Bpf, Cpf, Dpf = (np.kron(np.eye(4), m) for m in (fa, fb, fc, fd))
        npf = 4 * k
        A2 = np.zeros((n + npf, n + npf))
        A2[:n, :n] = A
        A2[n:, :n] = Bpf @ C
        A2[n:, n:] = Apf
        B2 = np.vstack([B, np.zeros((npf, 4))])
        Bw2 = np.vstack([Bw, np.zeros((npf, 4))])
        C2 = np.hstack([Dpf @ C, Cpf])
        A, B, Bw, C = A2, B2, Bw2, C2
        states += [f"x_pf.{s}.{j}" for s in SENSOR_AXES for j in range(k)]
        sensor_pos = np.hstack([sensor_pos, np.zeros((4, npf))])
        bearing_pos = np.hstack([bearing_pos, np.zeros((4, npf))])
        index["filter"] = np.concatenate([np.arange(na + 2 * nm, n_plant), np.arange(n, n + npf)])
        state_base = np.concatenate([state_base, np.full(npf, actuator.base_position_m)])
        noise_input = np.vstack([noise_input, np.zeros((npf, 4))])
        n += npf

    inputs = ([f"F_r.{a}" for a in BEARING_AXES] if force_input else [f"i_c.{a}" for a in BEARING_AXES])
    outputs = [f"x_m.{s}" for s in SENSOR_AXES]
    sys_d = StateSpace(A, B, C, np.zeros((4, 4)), states, inputs, outputs, cfg.ts_s)
    return DesignModel(sys_d, Bw, sensor_pos, bearing_pos, index, list(modal.plane), list(modal.kind),
                       np.asarray(modal.frequency_hz, dtype=float), state_base, input_base, noise_input)
