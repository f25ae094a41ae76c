"""From the designed controller to the MAC engine: the test scenarios, the power-of-two state
scaling they need, quantisation to the Table IV formats, the compiled program and its budget in
the sample. Part of the controller design (gen/control.py)."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from gen import controller_programs as cp
from gen.config import ConfigError
from gen.contract import CONTRACT
from gen.fixedpoint import FormatError, Q_COEFFICIENT, quantise
from gen.statespace import SENSOR_AXES, StateSpace
from gen.control_config import VariantSpec
from gen.controller_system import Controller, scale_states
from gen.closed_loop import closed_loop, input_map, simulate_steps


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


def fit_state_scaling(ctrl: Controller, plant: StateSpace, path: str = "controller.toml") -> Controller:
    """Scale every controller state whose peak in the test scenarios exceeds STATE_PEAK_TARGET_PU
    by a power of two (exact in fixed point), so that all stay within half the +-2 pu range.

    When the coefficients of that system do not all fit Q5.22 (a rotor whose per-unit model has
    larger gains than the paper's: a softer shaft, an off-centre disc), the powers of two are
    chosen from the model instead (:func:`coefficient_fitting_shifts`): the scaling that keeps
    every state within STATE_PEAK_TARGET_PU *and* every coefficient within COEFFICIENT_LIMIT.
    A system that already fits keeps the first scaling (the paper rotor's controllers, bit for bit).
    ``path`` is the controller.toml a BudgetError names."""
    cl = closed_loop(plant, ctrl.system, input_map(ctrl))
    U, _ = scenario_inputs(ctrl.spec, plant.B.shape[1] - 4)
    _, peak = simulate_steps(cl, U, SCENARIO_STEPS)
    peak_c = peak[plant.A.shape[0]:]
    over = peak_c > STATE_PEAK_TARGET_PU
    shift = np.zeros(len(peak_c))
    shift[over] = np.ceil(np.log2(peak_c[over] / STATE_PEAK_TARGET_PU))
    scaled = replace(scale_states(ctrl, 2.0 ** -shift), state_scaling="test peaks")
    if _largest_coefficient(scaled.system) <= COEFFICIENT_LIMIT:
        return scaled
    return replace(scale_states(ctrl, 2.0 ** coefficient_fitting_shifts(ctrl.system, peak_c, ctrl.name, path=path)),
                   state_scaling="coefficient fit")


# Coefficients are kept this far inside Q5.22's +-32 by the model-chosen scaling (a headroom of
# 1: rounding, and a design a little stiffer than the one scaled, stay inside the format).
COEFFICIENT_LIMIT = Q_COEFFICIENT.max_value - 1.0
UNBOUNDED_SHIFT = 30   # a state with no upper bound (never driven in the tests, no input): 2^30


def _largest_coefficient(sys: StateSpace) -> float:
    return float(max(np.max(np.abs(m), initial=0.0) for m in (sys.A, sys.B, sys.C, sys.D)))


def coefficient_fitting_shifts(sys: StateSpace, peak: np.ndarray, what: str,
                               limit: float = COEFFICIENT_LIMIT, path: str = "controller.toml") -> np.ndarray:
    """Integer exponents s (stored state = 2^s x state) under which every coefficient of ``sys``
    is within ``limit`` and every state's test peak within STATE_PEAK_TARGET_PU.

    With x_s = T x, T = diag(2^s): A'_jk = A_jk 2^(s_j - s_k), B'_j = B_j 2^s_j, C'_j = C_j 2^-s_j,
    D unchanged, peak'_j = peak_j 2^s_j. Every bound is a *difference constraint* on the integers
    s (s_j - s_k <= w, s_j <= u, -s_j <= -l), so a solution is a shortest-path potential of the
    constraint graph (Bellman-Ford, exact over the integers); the largest solution is taken (the
    states use as much of Q1.22 as the peaks allow: the finest resolution). No solution (a
    negative cycle, or a diagonal A, or a D entry beyond the limit) is a BudgetError naming the
    coefficient and what to change.

    >>> A = np.array([[0.5, 40.0], [0.0, 0.5]]); B = np.array([[0.0], [1.0]]); C = np.array([[1.0, 0.0]])
    >>> sys = StateSpace(A, B, C, np.zeros((1, 1)), ["a", "b"], ["u"], ["y"], 1.0)
    >>> coefficient_fitting_shifts(sys, np.array([0.1, 0.01]), "demo").tolist()
    [3.0, 4.0]
    """
    A, B, C, D = (np.abs(np.asarray(m, dtype=float)) for m in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    fix = ("the design is unstable or too stiff for the fixed-point formats: soften its weights "
           "(python -m gen design searches them)")
    for label, m in (("A (diagonal)", np.diag(A)), ("D", D.ravel())):   # no scaling changes these
        if m.size and np.max(m) >= Q_COEFFICIENT.max_value:
            raise BudgetError(path, what, f"coefficient {label} = {np.max(m):.4g} is outside "
                              f"{Q_COEFFICIENT.name} whatever the state scaling; {fix}")

    def floor_log2(x):
        with np.errstate(divide="ignore"):
            return np.floor(np.log2(x))

    # W[u, v]: the weight of edge u -> v (constraint s_v - s_u <= W[u, v]); node n is s = 0.
    W = np.full((n + 1, n + 1), np.inf)
    off = A > 0
    np.fill_diagonal(off, False)
    k, j = np.nonzero(off.T)          # A_jk != 0: s_j - s_k <= floor(log2(limit / A_jk))
    W[k, j] = floor_log2(limit / A[j, k])
    upper = np.full(n, float(UNBOUNDED_SHIFT))
    b_max = np.max(B, axis=1, initial=0.0)
    upper = np.where(b_max > 0, np.minimum(upper, floor_log2(limit / np.where(b_max > 0, b_max, 1.0))), upper)
    peak = np.asarray(peak, dtype=float)
    upper = np.where(peak > 0, np.minimum(upper, floor_log2(STATE_PEAK_TARGET_PU / np.where(peak > 0, peak, 1.0))),
                     upper)
    c_max = np.max(C, axis=0, initial=0.0)
    # |C_j| 2^-s_j <= limit for every s_j: a lower bound on each state with an output coefficient
    lower = np.where(c_max > 0, np.ceil(np.log2(np.where(c_max > 0, c_max, 1.0) / limit)), -np.inf)
    W[n, :n] = upper
    W[:n, n] = np.where(np.isfinite(lower), -lower, np.inf)
    dist = np.full(n + 1, np.inf)
    dist[n] = 0.0
    for _ in range(n + 1):
        new = np.minimum(dist, np.min(dist[:, None] + W, axis=0))
        if np.array_equal(new, dist):
            break
        dist = new
    else:
        worst = int(np.argmax(c_max * np.where(peak > 0, peak, 0.0)))
        raise BudgetError(path, what, f"no power-of-two state scaling keeps every coefficient "
                          f"within +-{limit:g} (Q5.22) and every state within {STATE_PEAK_TARGET_PU:g} pu (Q1.22) "
                          f"in the step tests (state {sys.states[worst]!r}: output gain {c_max[worst]:.3g} at a "
                          f"peak of {peak[worst]:.3g} pu); {fix}")
    return dist[:n] - dist[n]


def quantisation_report(sys: StateSpace, q: StateSpace, rho: float, rho_q: float) -> dict:
    """What rounding the coefficients to Q5.22 did: the largest rounding error (absolute and
    relative to its coefficient), the non-zero coefficients that rounded to 0, and the change of
    the closed loop's spectral radius."""
    errors, relative, dropped = [], [], 0
    for key in "ABCD":
        f, r = getattr(sys, key), getattr(q, key)
        errors.append(float(np.max(np.abs(r - f), initial=0.0)))
        nz = f != 0
        if np.any(nz & (r != 0)):
            relative.append(float(np.max(np.abs((r - f)[nz & (r != 0)] / f[nz & (r != 0)]))))
        dropped += int(np.count_nonzero(nz & (r == 0)))
    return {"max_rounding_error": max(errors), "max_relative_rounding_error": max(relative, default=0.0),
            "dropped_small_coefficients": dropped, "spectral_radius_change": float(rho_q - rho)}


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
    clocks: int           # clocks of one update (longest lane + pipeline)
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
    lane_depth = program_depth // program.lanes   # the lanes share the bank's words
    if per_lane > lane_depth:
        raise BudgetError(path, "budget.program_depth",
                          f"{name}: program of {program.instructions} instructions ({per_lane} a lane, "
                          f"{program.lanes} lane(s)) exceeds the program RAM of {lane_depth} a lane "
                          f"(reduce the observer model, or raise budget.program_depth: the lanes share its words)")
    if program.clocks > clocks_per_sample:
        raise BudgetError(path, "budget.lanes",
                          f"{name}: one update takes {program.clocks} clocks, more than the sample period "
                          f"of {clocks_per_sample} clocks (reduce the observer model or add lanes)")
