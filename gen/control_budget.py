"""From the designed controller to the MAC engine: the test scenarios, the power-of-two state
scaling they need, quantisation to the Table IV formats, the compiled program and its budget in
the sample. Part of the controller design (gen/control.py)."""
from __future__ import annotations

import math
from dataclasses import dataclass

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
