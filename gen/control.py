"""LQ position control of the AMB rotor (paper, section V): design, observer, regulators, analysis.

Everything is per-unit (20) and discrete at Ts (ZOH), on a *design model* that is a reduced version
of the plant (:func:`gen.statespace.overall_model` with fewer flexible modes). For each variant:

1. LQ state feedback ``K_s`` with integral action ``K_I`` minimising (12) in its discrete form:
   a discrete LQR on the design model augmented with integrators of the position error at the
   sensors; ``Q1``, ``Q2`` by Bryson's rules (1 / maximum value squared, config/controller.toml).
2. Steady-state Kalman gains of the design model augmented with a disturbance model ``A_w``
   (constant force at the four bearing axes, a random walk): predictor estimator ``L_p``,
   disturbance estimator ``L_w``; current estimator ``L_c = A^-1 L_p`` (16), where ``A`` is the
   augmented transition matrix, so that ``L_c`` is exactly the Kalman measurement-update gain (it
   is computed as that gain, and ``L_p = A L_c``: ``A`` is singular when the model has an input delay).
3. The observer (13)-(15) in discrete form::

       x_i[k+1] = x_i[k] + Ts K_I (x_ref[k] - x_m[k])                   integral states
       xb[k+1]  = (A - L_p C_s) xb[k] + B i_c[k] + B_w wb[k] + L_p x_m[k]   predictor
       wb[k+1]  = wb[k] - L_w C_s xb[k] + L_w x_m[k]                     disturbance estimate
       xh[k]    = (I - L_c C_s) xb[k] + L_c x_m[k]                       current estimate

   (``B_w``: the disturbance force at the bearings acts on the rotor directly, not through the
   current loops; as in the paper it corrects the estimate, it is not fed forward.)
4. Regulator (18) ``i_c = x_i - K_s xh`` or (19), where the rigid-body positions of ``xh`` are
   replaced by those computed from the measurements, ``C_rig^-1 (x_m - C_oth xh_oth)``.
5. The whole controller as ONE discrete state-space system, inputs ``[x_m (4), x_ref (4)]``,
   outputs ``i_c`` (4) -- or, with inverse nonlinearity compensation (section V-B), the force
   references ``F_r`` (4) and the estimated bearing positions (4) the interpolator needs. Its
   states are scaled by powers of two where a test scenario would take them beyond 1 pu, and it is
   checked against the Table IV formats (gen/fixedpoint) and the MAC budget.

The closed loop with the 12-flexible-mode plant (linear, ZOH, per-unit) gives the analysis figures:
stability, the damping ratio of every plant flexible mode (identified by the eigenvector's
participation), and margins (a simultaneous gain-scaling sweep at the plant input and the minimum
return difference there).

>>> np.round(bryson_weight([0.5, 2.0]), 4).tolist()
[4.0, 0.25]
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

from gen import controller_programs as cp
from gen.config import ConfigError, Table, load_toml
from gen.contract import CONTRACT
from gen.fixedpoint import Q_COEFFICIENT, FormatError, quantise
from gen.statespace import (BEARING_AXES, SENSOR_AXES, PlantConfig, StateSpace, load_plant_config,
                            overall_model)

VARIANTS = ("rigid", "flexible_balanced", "flexible_attenuating", "flexible_compensated")
REGULATORS = ("18", "19")
PREFILTERS = ("none", "lowpass", "notch_lowpass")
CONTROL_INPUTS = ("current", "force")

# The paper's tests (section VII), per-unit.
REFERENCE_STEP_PU = 0.6            # step reference at sensor one (node 4), x
DISTURBANCE_STEP_PU = 0.6          # step force at bearing A (node 5), x, flexible controllers
RIGID_DISTURBANCE_FRACTION = 0.4   # "40 % of the force applied when testing the other controller"
# Controller states are kept within this many pu in the test scenarios (variables are Q1.22:
# +-2 pu), by power-of-two state scaling.
STATE_PEAK_TARGET_PU = 1.0


class BudgetError(ConfigError):
    """A controller that does not fit the fixed-point formats, the program RAM or the sample period.

    A ConfigError (one line, exit code 2 on the command line) naming the budget exceeded."""


# ----------------------------------------------------------------------------------------------
# Configuration
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class NoiseSpec:
    """Covariances of the Kalman design, from rms accuracies (per-unit)."""

    measurement_rms_pu: float      # position measurement
    control_input_rms_pu: float    # control input (current or force) actually applied vs commanded
    disturbance_rms_pu: float      # random-walk step of the bearing disturbance force, per sample
    flexible_mode_rms_pu: float = 0.0  # per-sample uncertainty of the flexible modal velocities


@dataclass(frozen=True)
class VariantSpec:
    name: str
    flexible_modes_per_plane: int  # in the observer's design model
    regulator: str                 # "18" or "19"
    control_input: str             # "current" (i_c) or "force" (F_r: inverse nonlinearity compensation)
    prefilter: str                 # "none", "lowpass" or "notch_lowpass" (digital, in front of the observer)
    prefilter_order: int
    prefilter_cutoff_hz: float
    prefilter_notch_hz: tuple[float, ...]
    prefilter_notch_depth_damping: float   # zeta of the notch's zeros (depth)
    prefilter_notch_damping: float         # zeta of the notch's poles (width)
    max_displacement_pu: float     # Bryson: maximum displacement at the sensors
    max_control_pu: float          # Bryson: maximum control current (or force)
    integral_time_s: float         # Bryson: maximum integral of the error = max displacement x this
    max_rigid_velocity_pu: float   # Bryson: maximum rigid-body modal velocity
    max_flexible_mode_pu: float    # Bryson: maximum flexible modal amplitude (0 = not weighted)
    noise: NoiseSpec


@dataclass(frozen=True)
class ControlConfig:
    variants: dict[str, VariantSpec]
    lanes: int
    program_depth: int             # instructions one lane's program RAM holds
    path: str = ""
    dac_to_plant_s: float = 0.0    # [input_delay]: the DAC word's wait for the plant (see input_delay_s)
    # [schedule]: the design speeds (rpm, rising, the first 0: the standstill design of every
    # variant) and, per variant, the speeds it is left out at (its reason in controller.toml).
    schedule_speeds_rpm: tuple[float, ...] = (0.0,)
    schedule_leave_out: dict[str, tuple[float, ...]] = field(default_factory=dict)
    schedule_notch_follows_whirl: tuple[str, ...] = ()   # [schedule] notch_follows_whirl (spec_at_speed)

    def scheduled(self, variant: str, speed_rpm: float) -> bool:
        """Is ``variant`` designed at ``speed_rpm`` (a schedule speed, not left out)?"""
        return speed_rpm in self.schedule_speeds_rpm and speed_rpm not in self.schedule_leave_out.get(variant, ())


NOISE_KEYS = ("measurement_rms_pu", "control_input_rms_pu", "disturbance_rms_pu", "flexible_mode_rms_pu")
VARIANT_KEYS = ("flexible_modes_per_plane", "regulator", "control_input", "prefilter", "prefilter_order",
                "prefilter_cutoff_hz", "prefilter_notch_hz", "prefilter_notch_damping",
                "prefilter_notch_depth_damping", "max_displacement_pu", "max_control_pu", "integral_time_s",
                "max_rigid_velocity_pu", "max_flexible_mode_pu", "noise")


def _only_known(t: Table, known) -> None:
    for key in t.data:
        if key not in known:
            raise ConfigError(t.path, t.field(key), f"unknown key (known: {', '.join(known)})")


def load_controller_config(path: Path | str) -> ControlConfig:
    """Read config/controller.toml; ConfigError (one line, naming the field) on bad input."""
    root = Table(load_toml(path), path)
    known = set(VARIANTS) | {"noise", "budget", "input_delay", "schedule"}
    for key in root.data:
        if key not in known:
            raise ConfigError(path, key, f"unknown variant or table {key!r} "
                              f"(known variants: {', '.join(VARIANTS)}; tables: noise, budget, input_delay, schedule)")
    noise = _noise(root.table("noise"))
    budget = root.table("budget")
    _only_known(budget, ("lanes", "program_depth"))
    lanes = budget.integer("lanes", lo=1, hi=4)
    if lanes not in (1, 2, 4):
        raise ConfigError(path, "budget.lanes", f"must be 1, 2 or 4 (the MAC engine's LANES), got {lanes}")
    # optional: the hardware's depth (config/hardware.toml); another value makes images the bench refuses
    depth = budget.integer("program_depth", CONTRACT.controller_program_depth, lo=16, hi=65536)
    if depth & (depth - 1):
        raise ConfigError(path, "budget.program_depth", f"must be a power of two (a block-RAM depth), got {depth}")
    dac_to_plant = 0.0
    if root.has("input_delay"):
        delay = root.table("input_delay")
        _only_known(delay, ("dac_to_plant_s",))
        dac_to_plant = delay.number("dac_to_plant_s", nonnegative=True, hi=1e-3)
    variants = {}
    for name in VARIANTS:
        if root.has(name):
            variants[name] = _variant(name, root.table(name), noise)
    if not variants:
        raise ConfigError(path, "<root>", f"no controller variant (add a table: {', '.join(VARIANTS)})")
    speeds, leave_out, tracking = (0.0,), {}, ()
    if root.has("schedule"):
        speeds, leave_out, tracking = _schedule(root.table("schedule"), variants)
    return ControlConfig(variants, lanes, depth, str(path), dac_to_plant, speeds, leave_out, tracking)


MAX_DESIGN_SPEED_RPM = 30000.0    # hil_bench's --speed limit (host/bench/run.cpp kMaxSpeedRpm)


def _strings(t: Table, key: str) -> list[str]:
    value = t.data.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(t.path, t.field(key), f"must be a list of variant names, got {value!r}")
    return list(value)


def _schedule(t: Table, variants: dict) -> tuple[tuple[float, ...], dict[str, tuple[float, ...]], tuple[str, ...]]:
    """[schedule]: ``speeds_rpm`` (whole rpm, rising, starting at 0), ``notch_follows_whirl``
    (variants whose notches follow the forward whirl, :func:`spec_at_speed`; default none) and the
    optional table ``leave_out`` (variant = [speeds it is not designed at])."""
    _only_known(t, ("speeds_rpm", "notch_follows_whirl", "leave_out"))
    tracking = _strings(t, "notch_follows_whirl")
    for name in tracking:
        if name not in variants:
            raise ConfigError(t.path, t.field("notch_follows_whirl"),
                              f"{name!r} is not a configured variant (known: {', '.join(variants)})")
    tracking = tuple(tracking)
    speeds = t.numbers("speeds_rpm")
    field_ = t.field("speeds_rpm")
    if not speeds or speeds[0] != 0.0:
        raise ConfigError(t.path, field_, f"must start at 0 (the standstill design every gate uses), got {speeds}")
    for v in speeds:
        if not (0.0 <= v <= MAX_DESIGN_SPEED_RPM) or v != math.floor(v):
            raise ConfigError(t.path, field_, f"speeds are whole rpm in [0, {MAX_DESIGN_SPEED_RPM:g}], got {v:g}")
    if any(b <= a for a, b in zip(speeds, speeds[1:])):
        raise ConfigError(t.path, field_, f"must rise strictly (each design speed once), got {speeds}")
    leave_out: dict[str, tuple[float, ...]] = {}
    if t.has("leave_out"):
        lo = t.table("leave_out")
        for name in lo.data:
            if name not in variants:
                raise ConfigError(t.path, lo.field(name), f"not a configured variant (known: {', '.join(variants)})")
            out = lo.numbers(name)
            for v in out:
                if v == 0.0 or v not in speeds:
                    raise ConfigError(t.path, lo.field(name), f"{v:g} rpm is not a non-zero speed of "
                                      f"speeds_rpm {speeds} (the 0 rpm design cannot be left out)")
            leave_out[name] = tuple(out)
    return tuple(speeds), leave_out, tracking


def _noise(t: Table, base: NoiseSpec | None = None) -> NoiseSpec:
    _only_known(t, NOISE_KEYS)

    def get(key):
        if base is None:
            return t.number(key, positive=True, hi=1.0)
        return t.number(key, getattr(base, key), positive=True, hi=1.0)
    def optional(key):
        default = 0.0 if base is None else getattr(base, key)
        return t.number(key, default, nonnegative=True, hi=1.0)
    return NoiseSpec(get("measurement_rms_pu"), get("control_input_rms_pu"), get("disturbance_rms_pu"),
                     optional("flexible_mode_rms_pu"))


def _variant(name: str, t: Table, noise: NoiseSpec) -> VariantSpec:
    _only_known(t, VARIANT_KEYS)
    prefilter = t.string("prefilter", "none", choices=PREFILTERS)
    order = t.integer("prefilter_order", 0, lo=0, hi=8)
    cutoff = t.number("prefilter_cutoff_hz", 0.0, nonnegative=True, hi=9.9e3)   # below Nyquist (10 kHz)
    notches = t.numbers("prefilter_notch_hz", [], positive=True)
    if prefilter != "none":
        if order < 1:
            raise ConfigError(t.path, t.field("prefilter_order"), "a prefilter needs order >= 1")
        rest = order - 2 * len(notches) if prefilter == "notch_lowpass" else order
        if prefilter == "notch_lowpass" and (not notches or rest < 0):
            raise ConfigError(t.path, t.field("prefilter_notch_hz"),
                              f"notch_lowpass needs 1 to {order // 2} notches (2 orders each) for order {order}")
        if any(f >= 9.9e3 for f in notches):
            raise ConfigError(t.path, t.field("prefilter_notch_hz"), "notches must be below Nyquist (10 kHz)")
        if rest > 0 and cutoff <= 0:
            raise ConfigError(t.path, t.field("prefilter_cutoff_hz"), "the low-pass part needs a positive cut-off")
    return VariantSpec(
        name=name,
        flexible_modes_per_plane=t.integer("flexible_modes_per_plane", lo=0, hi=12),
        regulator=t.string("regulator", choices=REGULATORS),
        control_input=t.string("control_input", "current", choices=CONTROL_INPUTS),
        prefilter=prefilter, prefilter_order=order, prefilter_cutoff_hz=cutoff,
        prefilter_notch_hz=tuple(notches),
        prefilter_notch_depth_damping=t.number("prefilter_notch_depth_damping", 0.0, nonnegative=True, hi=1.0),
        prefilter_notch_damping=t.number("prefilter_notch_damping", 0.5, positive=True, hi=0.99),
        max_displacement_pu=t.number("max_displacement_pu", positive=True, hi=1.0),
        max_control_pu=t.number("max_control_pu", positive=True, hi=1.0),
        integral_time_s=t.number("integral_time_s", positive=True, hi=10.0),
        max_rigid_velocity_pu=t.number("max_rigid_velocity_pu", positive=True, hi=1000.0),
        max_flexible_mode_pu=t.number("max_flexible_mode_pu", 0.0, nonnegative=True, hi=100.0),
        noise=_noise(t.table("noise"), noise) if t.has("noise") else noise)


def bryson_weight(maximum) -> np.ndarray:
    """Bryson's rule: the weight of a variable is 1 / (its maximum acceptable value)^2."""
    m = np.asarray(maximum, dtype=float)
    return 1.0 / m ** 2


# ----------------------------------------------------------------------------------------------
# Design model
# ----------------------------------------------------------------------------------------------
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


# ----------------------------------------------------------------------------------------------
# LQ with integral action, Kalman estimators
# ----------------------------------------------------------------------------------------------
@dataclass
class LqDesign:
    K_s: np.ndarray       # state feedback (4 x n)
    K_I: np.ndarray       # integral feedback (4 x 4), per second: x_i' = K_I (x_ref - x_m)
    P: np.ndarray         # DARE solution of the augmented problem
    A_aug: np.ndarray
    B_aug: np.ndarray
    Q: np.ndarray
    R: np.ndarray


def lq_weights(model: DesignModel, spec: VariantSpec, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Q1 (integrators first, then the model states) and Q2 by Bryson's rules."""
    n = model.n
    q = np.zeros((n, n))
    q += model.sensor_position.T @ model.sensor_position * bryson_weight(spec.max_displacement_pu)
    for i in model.index["rigid_velocity"]:
        q[i, i] += bryson_weight(spec.max_rigid_velocity_pu)
    if spec.max_flexible_mode_pu > 0:
        for i in np.concatenate([model.index["flexible_position"], model.index["flexible_velocity"]]):
            q[i, i] += bryson_weight(spec.max_flexible_mode_pu)
    q_int = np.eye(4) * bryson_weight(spec.max_displacement_pu * spec.integral_time_s)
    Q1 = scipy.linalg.block_diag(q_int, q)
    Q2 = np.eye(4) * bryson_weight(spec.max_control_pu)
    return Q1, Q2


def lq_design(model: DesignModel, spec: VariantSpec, ts: float) -> LqDesign:
    """Discrete LQR (12) on the model augmented with error integrators z[k+1] = z[k] + Ts (y - r).

    u = -K_z z - K_s x; with the integral state x_i = -K_z z this is i_c = x_i - K_s x and
    x_i[k+1] = x_i[k] + Ts K_z (r - y), i.e. K_I = K_z.
    """
    s = model.system
    n = model.n
    A = np.block([[np.eye(4), ts * s.C], [np.zeros((n, 4)), s.A]])
    B = np.vstack([np.zeros((4, 4)), s.B])
    Q, R = lq_weights(model, spec, ts)
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return LqDesign(K[:, 4:], K[:, :4], P, A, B, Q, R)


@dataclass
class Estimator:
    L_p: np.ndarray       # predictor gain of the states (n x 4)
    L_w: np.ndarray       # predictor gain of the disturbance (4 x 4)
    L_c: np.ndarray       # current-estimator gain of the states, (16) (n x 4)
    L_cw: np.ndarray      # current-estimator gain of the disturbance (4 x 4)
    P: np.ndarray         # a-priori error covariance (DARE solution) of [x; w]
    A_aug: np.ndarray     # [[A, B_w], [0, I]] (A_w = I: constant force)
    C_aug: np.ndarray
    Q: np.ndarray
    R: np.ndarray


def kalman_design(model: DesignModel, noise: NoiseSpec) -> Estimator:
    """Steady-state Kalman predictor of [x; w] with w[k+1] = w[k] (A_w = I: constant bearing forces).

    Process noise: the control inputs' rms inaccuracy (through the undelayed B), a random walk of the bearing
    forces and (optionally) the per-sample uncertainty of the flexible modal velocities (the modal
    model is not exact: Table II); measurement noise: the rms accuracy of the position measurements.
    """
    s = model.system
    n = model.n
    A = np.block([[s.A, model.disturbance_input], [np.zeros((4, n)), np.eye(4)]])
    C = np.hstack([s.C, np.zeros((4, 4))])
    Gu = np.vstack([s.B if model.control_noise_input is None else model.control_noise_input, np.zeros((4, 4))])
    Gw = np.vstack([np.zeros((n, 4)), np.eye(4)])
    Q = noise.control_input_rms_pu ** 2 * Gu @ Gu.T + noise.disturbance_rms_pu ** 2 * Gw @ Gw.T
    flex_v = model.index["flexible_velocity"]
    Q[flex_v, flex_v] += noise.flexible_mode_rms_pu ** 2
    R = noise.measurement_rms_pu ** 2 * np.eye(4)
    P = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R)
    Lc = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)           # measurement-update gain [L_c; L_cw]
    L = A @ Lc                                               # predictor gain [L_p; L_w]
    # (16) L_c = A^-1 L_p, written the other way round: with an input delay A is singular (its
    # stored past inputs are a shift register), yet the measurement-update gain is well defined.
    return Estimator(L[:n], L[n:], Lc[:n], Lc[n:], P, A, C, Q, R)


# ----------------------------------------------------------------------------------------------
# The controller: observer (13)-(15) + regulator (18)/(19) as one discrete system
# ----------------------------------------------------------------------------------------------
@dataclass
class Controller:
    name: str
    spec: VariantSpec
    model: DesignModel
    lq: LqDesign
    estimator: Estimator
    system: StateSpace            # inputs [x_m (4), x_ref (4)], outputs i_c (4) or [F_r (4), x_b (4)]
    state_scale: np.ndarray       # stored state = scale x (unscaled) state; powers of two
    state_base: np.ndarray        # SI value of one unit of each *stored* state
    output_base: np.ndarray
    compensation: dict | None = None   # linearised inverse: i_c = force_gain F_r - position_gain x_b
    prefilter_states: int = 0


def regulator_substitution(model: DesignModel, regulator: str) -> tuple[np.ndarray, np.ndarray]:
    """(S, S_y) with xh' = S xh + S_y y: identity for (18); for (19) the rigid-body positions are
    C_rig^-1 (y - C_oth xh_oth), C_r = [C_rig, C_oth] the rotor's sensor rows split (19)."""
    n = model.n
    S = np.eye(n)
    Sy = np.zeros((n, 4))
    if regulator == "18":
        return S, Sy
    rig = model.index["rigid_position"]
    oth = np.setdiff1d(model.rotor, rig)
    C_rig = model.sensor_position[:, rig]
    C_oth = model.sensor_position[:, oth]
    C_rig_inv = np.linalg.inv(C_rig)
    S[rig, :] = 0.0
    S[np.ix_(rig, oth)] = -C_rig_inv @ C_oth
    Sy[rig, :] = C_rig_inv
    return S, Sy


def assemble_controller(name: str, spec: VariantSpec, model: DesignModel, lq: LqDesign, est: Estimator,
                        ts: float, actuator=None) -> Controller:
    """Stack prefilter (if any), integrators, predictor and disturbance estimate into one system."""
    n = model.n
    s = model.system
    A, B, C, Bw = s.A, s.B, s.C, model.disturbance_input
    # Prefilter in front: y = C_pf x_pf + D_pf x_m (else y = x_m).
    if spec.prefilter != "none":
        fa, fb, fc, fd = prefilter_discrete(spec, ts)
        Apf, Bpf, Cpf, Dpf = (np.kron(np.eye(4), m) for m in (fa, fb, fc, fd))
    else:
        Apf, Bpf, Cpf, Dpf = np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((4, 0)), np.eye(4)
    npf = Apf.shape[0]
    # y = Y_pf x_pf + Y_m x_m
    Y_pf, Y_m = Cpf, Dpf
    # current estimate xh = Mx xb + Ly y; (19) substitution; u = x_i + Ux xb + Uy y
    Mx = np.eye(n) - est.L_c @ C
    S, Sy = regulator_substitution(model, spec.regulator)
    Ux = -lq.K_s @ S @ Mx
    Uy = -lq.K_s @ (S @ est.L_c + Sy)
    # Controller states: [x_pf, x_i, xb, wb]
    nc = npf + 4 + n + 4
    i_pf, i_i, i_x, i_w = (np.arange(npf), npf + np.arange(4), npf + 4 + np.arange(n),
                           npf + 4 + n + np.arange(4))
    # u = Cu xc + Du_m x_m  (x_ref does not enter u directly)
    Cu = np.zeros((4, nc))
    Cu[:, i_pf] = Uy @ Y_pf
    Cu[:, i_i] = np.eye(4)
    Cu[:, i_x] = Ux
    Du_m = Uy @ Y_m
    # y as a function of the controller state and x_m
    Cy = np.zeros((4, nc))
    Cy[:, i_pf] = Y_pf
    Ac = np.zeros((nc, nc))
    Bc = np.zeros((nc, 8))   # [x_m, x_ref]
    # prefilter
    Ac[np.ix_(i_pf, i_pf)] = Apf
    Bc[i_pf, :4] = Bpf
    # integrators: x_i += Ts K_I (x_ref - y)
    Ac[np.ix_(i_i, i_i)] = np.eye(4)
    Ac[i_i, :] += -ts * lq.K_I @ Cy
    Bc[i_i, :4] += -ts * lq.K_I @ Y_m
    Bc[i_i, 4:] += ts * lq.K_I
    # predictor: xb+ = (A - L_p C) xb + B u + B_w wb + L_p y
    Ac[np.ix_(i_x, i_x)] += A - est.L_p @ C
    Ac[np.ix_(i_x, i_w)] += Bw
    Ac[i_x, :] += B @ Cu + est.L_p @ Cy
    Bc[i_x, :4] += B @ Du_m + est.L_p @ Y_m
    # disturbance: wb+ = wb - L_w C xb + L_w y
    Ac[np.ix_(i_w, i_w)] += np.eye(4)
    Ac[np.ix_(i_w, i_x)] += -est.L_w @ C
    Ac[i_w, :] += est.L_w @ Cy
    Bc[i_w, :4] += est.L_w @ Y_m

    force_input = spec.control_input == "force"
    states = ([f"x_pf.{k}" for k in range(npf)] + [f"x_i.{a}" for a in BEARING_AXES]
              + [f"xb.{st}" for st in s.states] + [f"wb.{a}" for a in BEARING_AXES])
    inputs = [f"x_m.{a}" for a in SENSOR_AXES] + [f"x_ref.{a}" for a in SENSOR_AXES]
    base_x = actuator.base_position_m
    compensation = None
    if force_input:
        # Estimated bearing positions from the current estimate: x_b = C_b xh.
        Cb = np.zeros((4, nc))
        Cb[:, i_pf] = model.bearing_position @ est.L_c @ Y_pf
        Cb[:, i_x] = model.bearing_position @ Mx
        Db = model.bearing_position @ est.L_c @ Y_m
        Cc = np.vstack([Cu, Cb])
        Dc = np.zeros((8, 8))
        Dc[:4, :4] = Du_m
        Dc[4:, :4] = Db
        outputs = [f"F_r.{a}" for a in BEARING_AXES] + [f"x_b.{a}" for a in BEARING_AXES]
        output_base = np.array([actuator.force_1pu_n] * 4 + [base_x] * 4)
        compensation = linearised_inverse(actuator)
    else:
        Cc = Cu
        Dc = np.zeros((4, 8))
        Dc[:, :4] = Du_m
        outputs = [f"i_c.{a}" for a in BEARING_AXES]
        output_base = np.full(4, actuator.base_current_a)
    state_base = np.concatenate([np.full(npf, base_x), np.full(4, model.input_base[0]),
                                 model.state_base, np.full(4, actuator.force_1pu_n)])
    system = StateSpace(Ac, Bc, Cc, Dc, states, inputs, outputs, ts)
    return Controller(name, spec, model, lq, est, system, np.ones(nc), state_base, output_base,
                      compensation, npf)


def linearised_inverse(actuator) -> dict:
    """The inverse nonlinearity i_c(F, x) linearised at the centre, in per-unit:
    i_c = force_gain F_r - position_gain x_b (F = k_i i_c + k_x x inverted, eq. (2))."""
    current_stiffness = actuator.current_stiffness     # k_i, eq. (2)
    position_stiffness = actuator.position_stiffness   # k_x, eq. (2)
    per_pu_current = current_stiffness * actuator.base_current_a
    return {"force_gain": actuator.force_1pu_n / per_pu_current,
            "position_gain": position_stiffness * actuator.base_position_m / per_pu_current}


def scale_states(ctrl: Controller, scale: np.ndarray) -> Controller:
    """Stored states x_s = diag(scale) x: A' = T A T^-1, B' = T B, C' = C T^-1."""
    s = ctrl.system
    t = np.asarray(scale, dtype=float)
    sys2 = StateSpace(t[:, None] * s.A / t[None, :], t[:, None] * s.B, s.C / t[None, :], s.D.copy(),
                      s.states, s.inputs, s.outputs, s.ts)
    return replace(ctrl, system=sys2, state_scale=ctrl.state_scale * t,
                   state_base=ctrl.state_base / t)


# ----------------------------------------------------------------------------------------------
# Closed loop with the plant
# ----------------------------------------------------------------------------------------------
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


def flexible_mode_damping(cl: StateSpace, ep: EvaluationPlant) -> list[dict]:
    """Damping ratio of each plant flexible mode in the closed loop.

    Each closed-loop eigenvalue (upper half plane) is given the share of its eigenvector's plant
    part that lies in each plant mode's [p, dp] (per-unit, so displacement and velocity weigh
    alike); plant flexible modes and eigenvalues are paired one to one maximising the total share
    (linear_sum_assignment). ``participation`` reports the mode's share of the eigenvector's rotor
    part (modal coordinates only): where the controller drives the currents hard (mode 5 here) the
    rotor is a small part of the plant part, but still the mode's own.
    """
    ts = cl.ts
    w, v = np.linalg.eig(cl.A)
    upper = np.flatnonzero(w.imag > 1e-12)
    na, nm = ep.n_actuator, ep.n_modes
    flex = [j for j, k in enumerate(ep.mode_kind) if k == "flexible"]
    energy = np.abs(v[:, upper]) ** 2
    modal = energy[na:na + nm] + energy[na + nm:na + 2 * nm]           # (nm, n_upper)
    plant_part = np.sum(energy[:len(ep.system.states)], axis=0)
    rotor_part = np.sum(modal, axis=0)
    share = modal[flex] / np.maximum(plant_part, 1e-300)
    rows, cols = scipy.optimize.linear_sum_assignment(-share)
    out = []
    for r, c in zip(rows, cols):
        j = flex[r]
        s = np.log(w[upper[c]]) / ts
        out.append({"plane": ep.mode_plane[j], "mode": None, "open_loop_hz": float(ep.mode_frequency_hz[j]),
                    "closed_loop_hz": float(abs(s) / (2 * math.pi)),
                    "damping_ratio": float(-s.real / abs(s)),
                    "participation": float(modal[j, c] / max(rotor_part[c], 1e-300)), "_j": j})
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


# ----------------------------------------------------------------------------------------------
# Scenarios, scaling, quantisation, budget
# ----------------------------------------------------------------------------------------------
def disturbance_test_pu(spec: VariantSpec) -> float:
    """Size of the paper's step disturbance for this variant (section VII): 0.6 pu for the
    flexible controllers, 40 % of it for the rigid one, 0.66 pu with compensation (Fig. 7)."""
    if spec.control_input == "force":
        return 0.66
    if spec.flexible_modes_per_plane == 0:
        return RIGID_DISTURBANCE_FRACTION * DISTURBANCE_STEP_PU
    return DISTURBANCE_STEP_PU


def scenario_inputs(spec: VariantSpec, n_dist: int = 2) -> tuple[np.ndarray, list[str]]:
    """Closed-loop inputs [x_ref (4), f_dist (n_dist)] of the test scenarios, one a column: the
    0.6 pu reference step at each sensor axis and the step disturbance at bearing A, x and y."""
    cols, names = [], []
    for i, a in enumerate(SENSOR_AXES):
        u = np.zeros(4 + n_dist)
        u[i] = REFERENCE_STEP_PU
        cols.append(u)
        names.append(f"reference_step.{a}")
    for j in range(n_dist):
        u = np.zeros(4 + n_dist)
        u[4 + j] = disturbance_test_pu(spec)
        cols.append(u)
        names.append(f"disturbance_step.{'xy'[j]}")
    return np.array(cols).T, names


SCENARIO_STEPS = 3000   # 150 ms at Ts = 50 us: the step responses have settled


def fit_state_scaling(ctrl: Controller, plant: StateSpace) -> Controller:
    """Scale every controller state whose peak in the test scenarios exceeds STATE_PEAK_TARGET_PU
    by a power of two (exact in fixed point), so that all stay within half the +-2 pu range."""
    cl = closed_loop(plant, ctrl.system, input_map(ctrl))
    U, _ = scenario_inputs(ctrl.spec, plant.B.shape[1] - 4)
    _, peak = simulate_steps(cl, U, SCENARIO_STEPS)
    peak_c = peak[plant.A.shape[0]:]
    over = peak_c > STATE_PEAK_TARGET_PU
    shift = np.zeros(len(peak_c))
    shift[over] = np.ceil(np.log2(peak_c[over] / STATE_PEAK_TARGET_PU))
    return scale_states(ctrl, 2.0 ** -shift)


def quantised_system(sys: StateSpace, what: str, path: str = "controller.toml") -> StateSpace:
    """The system with every coefficient rounded to Q_COEFFICIENT (28-bit, 22 fractional bits);
    BudgetError naming the entry if one does not fit."""
    mats = {}
    for key in "ABCD":
        try:
            q = quantise(getattr(sys, key), Q_COEFFICIENT, f"{key}")
        except FormatError as exc:
            raise BudgetError(path, what, f"a coefficient does not fit the coefficient format: {exc}") from None
        mats[key] = q.astype(float) / (1 << Q_COEFFICIENT.frac)
    return StateSpace(mats["A"], mats["B"], mats["C"], mats["D"], sys.states, sys.inputs, sys.outputs, sys.ts)


@dataclass
class Program:
    instructions: int     # MAC instructions (non-zero coefficients; an all-zero row still writes)
    cycles: int           # clocks of one update (longest lane + pipeline)
    lanes: int
    source: str           # the compiler that counted it: "gen.controller_programs"


MAX_STATES = 1 << CONTRACT.index_bits          # 128: mac_engine INDEX_BITS = 7
MAX_IO = 1 << (CONTRACT.index_bits - 1)         # 64


def compile_program(ctrl: Controller, q: StateSpace, lanes: int, program_depth: int,
                    path: str = "controller.toml") -> Program:
    """The MAC program of a quantised controller and the clocks of one sample, from
    gen.controller_programs (the HDL controller's own budget: input load + MAC run + DAC, and the
    interpolation when compensated). A program that does not fit raises BudgetError naming the
    budget."""
    system = {"states": q.states, "inputs": q.inputs, "outputs": q.outputs, "A": q.A.tolist(),
              "B": q.B.tolist(), "C": q.C.tolist(), "D": q.D.tolist(), "ts_s": q.ts}
    try:
        prog, extra = cp.compile_variant(ctrl.name, system, lanes, program_depth, path)
    except ConfigError as exc:
        raise BudgetError(path, exc.field, exc.problem) from None
    return Program(sum(prog.lane_lengths), int(extra["predicted_compute_cycles"]), lanes, "gen.controller_programs")


def check_budget(ctrl: Controller, program: Program, program_depth: int, clocks_per_sample: int,
                 path: str = "controller.toml") -> None:
    """Refuse a controller that does not fit the MAC engine, its program RAM or the sample period."""
    s = ctrl.system
    name = ctrl.name
    if len(s.states) > MAX_STATES:
        raise BudgetError(path, name, f"{len(s.states)} states exceed the MAC engine's {MAX_STATES} "
                          f"state variables (reduce flexible_modes_per_plane or the prefilter order)")
    if max(len(s.inputs), len(s.outputs)) > MAX_IO:
        raise BudgetError(path, name, f"more than {MAX_IO} inputs or outputs")
    per_lane = math.ceil(program.instructions / program.lanes)
    if per_lane > program_depth:
        raise BudgetError(path, "budget.program_depth",
                          f"{name}: program of {program.instructions} instructions ({per_lane} a lane, "
                          f"{program.lanes} lane(s)) exceeds the program RAM of {program_depth} a lane "
                          f"(reduce the observer model, or raise budget.lanes / budget.program_depth)")
    if program.cycles > clocks_per_sample:
        raise BudgetError(path, "budget.lanes",
                          f"{name}: one update takes {program.cycles} clocks, more than the sample period "
                          f"of {clocks_per_sample} clocks (reduce the observer model or add lanes)")


# ----------------------------------------------------------------------------------------------
# Whole flow: parts, design, analysis
# ----------------------------------------------------------------------------------------------
@dataclass
class Parts:
    """What every variant is designed from and analysed against (loaded once)."""

    cfg: PlantConfig
    rotor: object
    actuator: object
    plant: EvaluationPlant
    _modal: dict = field(default_factory=dict)
    input_delay_s: float = 0.0     # control input delay of the plant and the design models

    def modal(self, n_flexible_per_plane: int):
        if n_flexible_per_plane not in self._modal:
            self._modal[n_flexible_per_plane] = self.rotor.modal_reduction(n_flexible_per_plane=n_flexible_per_plane)
        return self._modal[n_flexible_per_plane]

    @property
    def design_speed_rpm(self) -> float:
        """The rotor speed the design models and the evaluation plant are built at (plant.toml's
        ``rotor.speed_rpm``, 0 by default, or the schedule speed of :meth:`at_speed`)."""
        return self.cfg.speed_rpm

    def at_speed(self, speed_rpm: float) -> "Parts":
        """The same parts at another rotor speed: the speed enters the design models and the
        evaluation plant only through the gyroscopic term of (8) (gen.statespace.overall_model
        reads ``cfg.speed_rpm``); the rotor, the actuator and the modal reductions (which do not
        depend on the speed) are shared, not recomputed."""
        if float(speed_rpm) == self.cfg.speed_rpm:
            return self
        cfg = replace(self.cfg, speed_rpm=float(speed_rpm))
        parts = Parts(cfg, self.rotor, self.actuator, None, self._modal, self.input_delay_s)  # type: ignore[arg-type]
        parts.plant = evaluation_plant(parts.modal(cfg.flexible_modes_per_plane), self.actuator,
                                       self.rotor.stations, cfg, self.input_delay_s)
        return parts


def load_parts(config_dir: Path) -> Parts:
    from gen.actuator import load_actuator
    from gen.rotor import load_rotor

    cfg = load_plant_config(Path(config_dir) / "plant.toml")
    rotor = load_rotor(Path(config_dir) / "rotor.toml")
    act = load_actuator(Path(config_dir) / "actuator.toml")
    cc = load_controller_config(Path(config_dir) / "controller.toml")
    parts = Parts(cfg, rotor, act, None, input_delay_s=input_delay_s(act, cc))  # type: ignore[arg-type]
    parts.plant = evaluation_plant(parts.modal(cfg.flexible_modes_per_plane), act, rotor.stations, cfg,
                                   parts.input_delay_s)
    return parts


def input_delay_s(actuator, cc: ControlConfig) -> float:
    """From the ADC sample to the current loops' input: the DAC word's wait for the plant
    (controller.toml ``input_delay.dac_to_plant_s``) and the PWM modulation delay, a pure delay
    ahead of the loop (3) (actuator.toml ``current_loop.modulation_delay_s``)."""
    return cc.dac_to_plant_s + actuator.params.modulation_delay_s


def design_controller(name: str, spec: VariantSpec, parts: Parts, scale: bool = True) -> Controller:
    """Design model, LQ + integral action, Kalman gains, observer + regulator, state scaling."""
    modal = parts.modal(spec.flexible_modes_per_plane)
    model = design_model(modal, parts.actuator, parts.rotor.stations, parts.cfg, spec, parts.input_delay_s)
    lq = lq_design(model, spec, parts.cfg.ts_s)
    est = kalman_design(model, spec.noise)
    ctrl = assemble_controller(name, spec, model, lq, est, parts.cfg.ts_s, parts.actuator)
    return fit_state_scaling(ctrl, parts.plant.system) if scale else ctrl


def poles_hz_damping(A: np.ndarray, ts: float) -> list[list[float]]:
    """Eigenvalues of a discrete system as [frequency (Hz), damping ratio] of s = ln(z) / Ts
    (upper half plane and real axis), sorted by frequency."""
    out = []
    for z in np.linalg.eigvals(A):
        if z.imag < -1e-12 or abs(z) < 1e-12:   # lower half plane; z = 0: a pure delay (stored input)
            continue
        s = np.log(complex(z)) / ts
        mag = abs(s)
        out.append([mag / (2 * math.pi), -s.real / mag if mag > 0 else 1.0])
    return sorted(out)


def loop_summary(ctrl_sys: StateSpace, out_map: np.ndarray, parts: Parts) -> dict:
    cl = closed_loop(parts.plant.system, ctrl_sys, out_map)
    rho = spectral_radius(cl.A)
    damp = flexible_mode_damping(cl, parts.plant)
    return {"closed_loop_stable": bool(rho < 1.0), "spectral_radius": rho,
            "min_flexible_mode_damping": min(d["damping_ratio"] for d in damp) if damp else None,
            "flexible_mode_damping": damp}


def loop_margins(plant, ctrl: Controller, G) -> dict:
    """Margins of a stable loop at the plant input: the simultaneous gain-scaling range and the
    minimum return difference over the frequencies that matter (the plant's modes)."""
    gm = gain_margins(plant.system, ctrl.system, G)
    margins = {"gain_lower": gm["lower"], "gain_upper": gm["upper"],
               "gain_lower_db": gm["lower_db"], "gain_upper_db": gm["upper_db"]}
    margins.update(return_difference(plant.system, ctrl.system, G,
                                     margin_frequencies(plant.system.ts, plant.mode_frequency_hz)))
    return margins


def analyse_controller(ctrl: Controller, parts: Parts) -> dict:
    """Closed loop with the 12-flexible-mode plant: stability, flexible-mode damping, margins,
    quantised coefficients, the paper's step tests."""
    plant = parts.plant
    G = input_map(ctrl)
    cl = closed_loop(plant.system, ctrl.system, G)
    out = loop_summary(ctrl.system, G, parts)
    out["closed_loop_poles_hz_damping"] = poles_hz_damping(cl.A, cl.ts)
    out["margins"] = loop_margins(plant, ctrl, G) if out["closed_loop_stable"] else {}
    if out["closed_loop_stable"]:
        out["measurement_noise_gain"] = measurement_noise_gain(plant.system, ctrl.system, G)
    # Quantised coefficients (Table IV) in the same loop.
    q = quantised_system(ctrl.system, ctrl.name)
    clq = closed_loop(plant.system, q, G)
    rho_q = spectral_radius(clq.A)
    out["quantised"] = {"closed_loop_stable": bool(rho_q < 1.0), "spectral_radius": rho_q,
                        "nonzero_coefficients": q.nonzero_coefficients(),
                        "max_abs_coefficient": float(max(np.max(np.abs(m)) for m in (q.A, q.B, q.C, q.D)))}
    # The paper's tests (section VII), linear.
    U, names = scenario_inputs(ctrl.spec, plant.system.B.shape[1] - 4)
    ys, peak = simulate_steps(cl, U, SCENARIO_STEPS)
    peak_c = peak[plant.system.A.shape[0]:]
    dc = cl.C @ np.linalg.solve(np.eye(cl.A.shape[0]) - cl.A, cl.B) + cl.D if out["closed_loop_stable"] else None
    ref = ys[:, 0, 0]
    dist = ys[:, 0, 4]
    d_size = disturbance_test_pu(ctrl.spec)
    out["scenarios"] = {
        "steps": SCENARIO_STEPS,
        "reference_step": {"at": "sensor_a.x", "size_pu": REFERENCE_STEP_PU,
                           "peak_pu": float(np.max(ref)), "final_pu": float(ref[-1]),
                           "steady_state_error_pu": (float(REFERENCE_STEP_PU * (1.0 - dc[0, 0]))
                                                     if dc is not None else None),
                           "peak_current_pu": float(np.max(np.abs(ys[:, 4:, 0])))},
        "disturbance_step": {"at": "bearing_a.x", "size_pu": d_size,
                             "peak_pu": float(np.max(np.abs(dist))), "final_pu": float(dist[-1]),
                             "peak_per_pu_force": float(np.max(np.abs(dist)) / d_size),
                             "steady_state_pu": float(d_size * dc[0, 4]) if dc is not None else None,
                             "peak_current_pu": float(np.max(np.abs(ys[:, 4:, 4])))},
        "controller_state_peak_pu": float(np.max(peak_c)),
    }
    if ctrl.spec.prefilter != "none":
        bare = design_controller(ctrl.name, replace(ctrl.spec, prefilter="none"), parts, scale=False)
        out["spillover"] = {"with_prefilter": _brief(out),
                            "without_prefilter": _brief(loop_summary(bare.system, input_map(bare), parts))}
    return out


NOTCH_WHIRL_BAND = 0.15   # a notch follows the whirl frequency within +-15 % of where it was placed


def whirl_frequencies_hz(parts: Parts) -> np.ndarray:
    """Natural frequencies (Hz, |s| / 2 pi, sorted) of the plant's rotor at ``parts``' speed, with
    the bearings' position stiffness: each bending mode is a pair, split by the gyroscopic coupling
    into a backward (lower) and a forward (higher) whirl as the rotor turns."""
    modal = parts.modal(parts.cfg.flexible_modes_per_plane)
    om = overall_model(modal, parts.actuator, parts.rotor.stations, parts.cfg)
    na, nm = om.n_actuator_states, om.n_modes
    w = np.linalg.eigvals(om.continuous.A[na:na + 2 * nm, na:na + 2 * nm])
    return np.sort(np.abs(w[w.imag > 0]) / (2 * math.pi))


def spec_at_speed(spec: VariantSpec, parts: Parts, follow_whirl: bool) -> VariantSpec:
    """The variant as designed at ``parts``' speed: with ``follow_whirl`` each notch of its
    prefilter moves to the forward whirl (the highest natural frequency within +-NOTCH_WHIRL_BAND)
    of the bending mode it was placed on; otherwise, or without a notch, unchanged.

    At 6000 rpm the 5th bending mode (1704 Hz at standstill, the flexible variants' notch) whirls
    at 1681 / 1727 Hz; with the notch left at 1704 Hz flexible_balanced keeps only +0.35 dB of
    upper gain margin and a damping of 2e-5 there, with it at 1727 Hz +6.5 dB and 6e-4."""
    if not follow_whirl or spec.prefilter != "notch_lowpass" or parts.design_speed_rpm == 0.0:
        return spec
    freqs = whirl_frequencies_hz(parts)
    moved = []
    for f0 in spec.prefilter_notch_hz:
        near = freqs[np.abs(freqs - f0) <= NOTCH_WHIRL_BAND * f0]
        moved.append(float(np.max(near)) if near.size else f0)
    return replace(spec, prefilter_notch_hz=tuple(moved))


def analyse_at_speed(ctrl: Controller, parts: Parts) -> dict:
    """The analysis of a scheduled design against the 12-flexible-mode plant at its own speed
    (``parts.design_speed_rpm``): stability, the damping of every plant flexible mode, the
    gain-scaling and disk margins at the plant input, the quantised loop's stability, and the
    largest controller state in the paper's step tests (the states must stay within the +-2 pu of
    Q1.22). The paper's step figures, the sensor-noise gain and the spillover study are the
    standstill design's (:func:`analyse_controller`)."""
    plant = parts.plant
    G = input_map(ctrl)
    out = loop_summary(ctrl.system, G, parts)
    out["design_speed_rpm"] = parts.design_speed_rpm
    out["margins"] = loop_margins(plant, ctrl, G) if out["closed_loop_stable"] else {}
    q = quantised_system(ctrl.system, ctrl.name)
    rho_q = spectral_radius(closed_loop(plant.system, q, G).A)
    out["quantised"] = {"closed_loop_stable": bool(rho_q < 1.0), "spectral_radius": rho_q,
                        "nonzero_coefficients": q.nonzero_coefficients(),
                        "max_abs_coefficient": float(max(np.max(np.abs(m)) for m in (q.A, q.B, q.C, q.D)))}
    if out["closed_loop_stable"]:
        U, _ = scenario_inputs(ctrl.spec, plant.system.B.shape[1] - 4)
        _, peak = simulate_steps(closed_loop(plant.system, ctrl.system, G), U, SCENARIO_STEPS)
        out["scenarios"] = {"steps": SCENARIO_STEPS,
                            "controller_state_peak_pu": float(np.max(peak[plant.system.A.shape[0]:]))}
    return out


def _brief(s: dict) -> dict:
    worst = min(s["flexible_mode_damping"], key=lambda d: d["damping_ratio"]) if s["flexible_mode_damping"] else None
    return {"closed_loop_stable": s["closed_loop_stable"], "spectral_radius": s["spectral_radius"],
            "min_flexible_mode_damping": s["min_flexible_mode_damping"],
            "least_damped_mode": None if worst is None else
            {k: worst[k] for k in ("plane", "mode", "closed_loop_hz", "damping_ratio")}}
