"""The nonlinear plant emulator (``hdl/plant_emulator_nonlinear.sv``, docs/plant_emulator.md).

The paper's second use of its AMB-rotor model (section VII): a real-time plant emulator on the
FPGA. ``python -m gen build`` writes, into ``plant_emulator_nonlinear/``:

* ``table/{geometry,rows_even,rows_odd}.memh``: the **forward** force table of one bearing axis for
  the sum-of-areas interpolator (``hdl/interp_bilinear.sv``, the block the controller uses for the
  inverse): 30 position x 50 current breakpoints, each entry the nonlinear remainder
  ``r(i, x) = F(i, x) - (k_i i + k_x x)`` in pu of F_1pu (Q2.16). The linear part k_i i + k_x x is
  inside the state space, exact, so the table holds only what the linearisation (2) leaves out,
  and F = table + linear part. The interpolator's port names stay those of the inverse table
  (position, "force" = here the coil current, "current" = here the remainder).
* ``lanes4/prog_lane{0..3}.memh`` and ``lanes4/program.json``: the ZOH state space at the update
  period h = Ts / UPDATES_PER_SAMPLE (5 us) for 4 MAC lanes: inputs ``i_c`` (4 delayed current
  references), ``f.disturbance_a.{x,y}`` (disturbance + process noise), ``r`` (4 remainders, held
  over an update); outputs ``x_m`` (4 filtered sensor displacements), ``i_m`` (4 coil currents),
  ``x_b`` (4 bearing displacements), from which the HDL evaluates r for the next update, and the
  modal coordinates ``p`` (for the bench's read-outs only; the HDL passes them on its output strobe).
* ``speed/<rpm>/lanes4/``: the same program at every other design speed of config/controller.toml
  [schedule] (:func:`speeds_rpm`), with the gyroscopic term of (8) and the unbalance of
  bench_plant.toml as two more states (:func:`unbalance_oscillator`); hil_bench writes the one of
  the run's speed through the emulator's program port (docs/plant_emulator.md, "At rotor speed").
* ``emulator.json``: update scheme, the program set (``speeds``), converter formats (config/bench_plant.toml), noise, the delay
  line, the linear coefficients, and the Table III-style figures of the forward table against
  the analytic field (gen.actuator.force).

Why h = Ts/10 and 4 lanes: the C++ plant takes the controller's DAC words on its 5 us step grid
and the 25 us modulation delay is 5 of those steps, so an emulator updated every 500 clocks sees
the DAC words at the same edges and delays them by whole updates (a delay line, no extra states);
the remainder lags by one update (5 us, omega h <= 0.16 for the fastest mode). One update of the
4-lane program plus the interpolator takes ~200 clocks, inside the 500 clocks it has.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gen.config import ConfigError
from gen.emit import DEFAULT_LAYOUT, compile_state_space
from gen.fixedpoint import FormatError, Q_COEFFICIENT, Q_VARIABLE, quantise
from gen.interp_tables import bilinear_image, describe, evaluate_bilinear, write_image
from gen.statespace import BEARING_AXES, SENSOR_AXES, StateSpace, overall_model

UPDATES_PER_SAMPLE = 10      # h = Ts / 10 = 5 us = the C++ plant's integration step
LANES = 4
FOLDER = "plant_emulator_nonlinear"
TABLE_BREAKS = (30, 50)      # position x current, the interpolator block's size
CURRENT_RANGE_PU = (-1.0, 1.0)   # the DAC (and amplifier) range: the coil current never leaves it
FIGURE_POINTS = 201          # grid of the table figures (per axis)
# Noise generators (hdl/plant_emulator_nonlinear.sv): a xorshift32 generator (a linear shift
# register generator of period 2^32 - 1) per stream; one draw sums the 4 bytes of its state
# (Irwin-Hall: variance 4 x (2^16 - 1) / 12) and scales that to the std.
NOISE_SUM_STD_LSB = float(np.sqrt(4 * (256 ** 2 - 1) / 12.0))
OSCILLATOR_STATES = ("unbalance.cos", "unbalance.sin")   # the rotor angle's cos and sin (at speed)
SPEED_FOLDER = "speed"       # speed/<rpm>/lanes4/: the program at each speed of the schedule but 0


def _linear_pu(act) -> tuple[float, float]:
    """k_i and k_x of eq. (2) in pu: force per pu current and per pu position."""
    return (act.current_stiffness * act.base_current_a / act.force_1pu_n,
            act.position_stiffness * act.base_position_m / act.force_1pu_n)


def remainder_pu(act, i_pu, x_pu):
    ki, kx = _linear_pu(act)
    i_pu, x_pu = np.asarray(i_pu, float), np.asarray(x_pu, float)
    return act.force_pu(i_pu, x_pu) - (ki * i_pu + kx * x_pu)


def forward_table(act) -> dict:
    """The float forward table (sum-of-areas layout of gen.actuator_tables): remainder on the grid."""
    x_breaks = np.linspace(*act.position_range_pu, TABLE_BREAKS[0])
    i_breaks = np.linspace(*CURRENT_RANGE_PU, TABLE_BREAKS[1])
    xg, ig = np.meshgrid(x_breaks, i_breaks, indexing="ij")
    return {"x_breaks": x_breaks, "f_breaks": i_breaks, "current": remainder_pu(act, ig, xg)}


def _words(pu) -> np.ndarray:
    return np.round(np.asarray(pu, float) * (1 << Q_VARIABLE.frac)).astype(np.int64)


def table_figures(act, image: dict) -> dict:
    """Table III-style figures: the force F = table + k_i i + k_x x against the analytic field, in N,
    over the table's range on a FIGURE_POINTS^2 grid (the HDL's integer arithmetic on the image)."""
    ki, kx = _linear_pu(act)
    x = np.linspace(*act.position_range_pu, FIGURE_POINTS)
    i = np.linspace(*CURRENT_RANGE_PU, FIGURE_POINTS)
    xg, ig = np.meshgrid(x, i, indexing="ij")
    xw, iw = _words(xg), _words(ig)
    r_words, _, saturated = evaluate_bilinear(image, xw, iw)
    lsb = 1.0 / (1 << Q_VARIABLE.frac)
    f_hdl = (r_words * lsb + ki * iw * lsb + kx * xw * lsb) * act.force_1pu_n
    f_true = act.force(iw * lsb * act.base_current_a, xw * lsb * act.base_position_m)
    err = f_hdl - f_true
    lin_err = (ki * ig + kx * xg) * act.force_1pu_n - act.force(ig * act.base_current_a, xg * act.base_position_m)
    return {
        "method": "sum of areas on the remainder F - (k_i i + k_x x)",
        "breakpoints": list(TABLE_BREAKS),
        "coefficients": int(TABLE_BREAKS[0] * TABLE_BREAKS[1]),
        "position_range_pu": list(act.position_range_pu),
        "current_range_pu": list(CURRENT_RANGE_PU),
        "points": FIGURE_POINTS ** 2,
        "rms_error_n": float(np.sqrt(np.mean(err ** 2))),
        "max_error_n": float(np.max(np.abs(err))),
        "linearisation_rms_error_n": float(np.sqrt(np.mean(lin_err ** 2))),
        "linearisation_max_error_n": float(np.max(np.abs(lin_err))),
        "remainder_range_pu": [float(image["entries"].min()) / (1 << 16), float(image["entries"].max()) / (1 << 16)],
        "saturated_points": int(np.count_nonzero(saturated)),
        "force_1pu_n": act.force_1pu_n,
    }


def unbalance_oscillator(modal, stations: dict, unbalance: list[dict], speed_rpm: float, n: int, dp_rows: slice):
    """The unbalance of a turning rotor as two more states of the program: the rotor angle's
    (cos, sin), which turn at Omega (dz/dt = Omega [[0, -1], [1, 0]] z, an exact rotation by Omega h
    in the ZOH), and the force U Omega^2 (cos(angle + phase), sin(angle + phase)) of every entry of
    bench_plant.toml's [[unbalance]] at its station, as the C++ plant applies it (host/plant), in
    the modal accelerations. Returns (A block of the 2 states, the 2 columns into the n states)."""
    omega = float(speed_rpm) * 2.0 * np.pi / 60.0
    cols = np.zeros((n, 2))
    minv = np.linalg.inv(modal.mass)
    for e in unbalance:
        f = e["mass_eccentricity_kg_m"] * omega ** 2
        cp, sp = np.cos(np.radians(e["phase_deg"])), np.sin(np.radians(e["phase_deg"]))
        phx = np.asarray(modal.shape_at(stations[e["station"]], "x"), dtype=float)
        phy = np.asarray(modal.shape_at(stations[e["station"]], "y"), dtype=float)
        cols[dp_rows, 0] += minv @ (f * (cp * phx + sp * phy))     # the cos(angle) state
        cols[dp_rows, 1] += minv @ (f * (-sp * phx + cp * phy))    # the sin(angle) state
    return omega * np.array([[0.0, -1.0], [1.0, 0.0]]), cols


def nonlinear_model(modal, act, stations: dict, cfg, h_s: float, speed_rpm: float | None = None,
                    unbalance: list[dict] | None = None) -> StateSpace:
    """The emulator's discrete per-unit system at update period h_s (see the module docstring).
    At a speed other than 0 the gyroscopic term of (8) is in A, and ``unbalance`` (bench_plant.toml's
    entries) adds the two states of :func:`unbalance_oscillator` (``OSCILLATOR_STATES``, started at
    (1, 0): the rotor angle 0, as the C++ plant starts)."""
    m = overall_model(modal, act, stations, cfg, speed_rpm=speed_rpm)
    cont = m.continuous
    n, nm, na = len(cont.states), m.n_modes, m.n_actuator_states
    nax = len(BEARING_AXES)
    phi_b = np.array([np.asarray(modal.shape_at(stations[s], ax), dtype=float)
                      for s, ax in (name.split(".") for name in BEARING_AXES)])   # (4, nm)
    b_rem = np.zeros((n, nax))
    b_rem[na + nm:na + 2 * nm, :] = np.linalg.inv(modal.mass) @ phi_b.T          # per N at each bearing axis
    _, _, ca1, da1 = (np.atleast_2d(np.asarray(v, dtype=float)) for v in act.current_loop(False))
    c_cur = np.zeros((nax, n))
    c_cur[:, :na] = np.kron(np.eye(nax), ca1)
    d_cur = np.zeros((nax, len(cont.inputs)))
    d_cur[:, :nax] = np.kron(np.eye(nax), da1)
    c_pos = np.zeros((nax, n))
    c_pos[:, na:na + nm] = phi_b
    c_modal = np.zeros((nm, n))            # the modal coordinates, for the bench's read-outs
    c_modal[:, na:na + nm] = np.eye(nm)
    B = np.hstack([cont.B, b_rem])
    C = np.vstack([cont.C, c_cur, c_pos, c_modal])
    D = np.vstack([np.hstack([cont.D, np.zeros((cont.C.shape[0], nax))]),
                   np.hstack([d_cur, np.zeros((nax, nax))]),
                   np.zeros((nax + nm, B.shape[1]))])
    inputs = list(cont.inputs) + [f"r.{a}" for a in BEARING_AXES]
    outputs = (list(cont.outputs) + [f"i_m.{a}" for a in BEARING_AXES] + [f"x_b.{a}" for a in BEARING_AXES]
               + [f"p.{k}" for k in range(nm)])
    A, states, state_base = cont.A, list(cont.states), m.state_base
    speed = cfg.speed_rpm if speed_rpm is None else speed_rpm
    if speed != 0.0 and unbalance:
        rot, cols = unbalance_oscillator(modal, stations, unbalance, speed, n, slice(na + nm, na + 2 * nm))
        A = np.block([[A, cols], [np.zeros((2, n)), rot]])
        B = np.vstack([B, np.zeros((2, B.shape[1]))])
        C = np.hstack([C, np.zeros((C.shape[0], 2))])
        states += list(OSCILLATOR_STATES)
        state_base = np.concatenate([state_base, [1.0, 1.0]])
    si = StateSpace(A, B, C, D, states, inputs, outputs)
    input_base = np.concatenate([m.input_base, np.full(nax, act.force_1pu_n)])
    output_base = np.concatenate([m.output_base, np.full(nax, act.base_current_a), np.full(nax, act.base_position_m),
                                  m.state_base[na:na + nm]])
    return si.to_per_unit(state_base, input_base, output_base).zoh(h_s)


def converter_words(settings: dict) -> dict:
    """A converter of bench_plant.json as the HDL takes it: LSB as a shift of the Q1.22 word."""
    bits, range_pu = settings["bits"], settings["range_pu"]
    lsb_pu = 2.0 * range_pu / 2.0 ** bits
    shift = int(round(np.log2(lsb_pu * (1 << Q_VARIABLE.frac))))
    if not np.isclose(2.0 ** shift, lsb_pu * (1 << Q_VARIABLE.frac), rtol=0, atol=1e-9) or shift < 0:
        raise FormatError(f"a {bits}-bit converter over +-{range_pu:g} pu has an LSB of {lsb_pu:g} pu, "
                          "not a power of two of the Q1.22 LSB; the emulator's converters need range_pu = 2^k")
    return {"bits": bits, "range_pu": range_pu, "lsb_pu": lsb_pu, "shift": shift,
            "code_max": (1 << (bits - 1)) - 1, "code_min": -(1 << (bits - 1))}


def noise_scale(std_pu: float) -> int:
    """Q1.22 words per unit of the Irwin-Hall sum, as a 24-bit multiplier with 16 fractional bits."""
    return int(round(std_pu * (1 << Q_VARIABLE.frac) / NOISE_SUM_STD_LSB * (1 << 16)))


def formats(config_dir: Path) -> dict:
    """Update scheme, converters, delay and noise of the emulator (its HDL parameters), from
    config/{plant,actuator,bench_plant}.toml alone (CMake asks for them at configure time)."""
    from gen.actuator import load_actuator
    from gen.force_field import load_bench_plant
    from gen.statespace import load_plant_config

    cfg = load_plant_config(config_dir / "plant.toml")
    act = load_actuator(config_dir / "actuator.toml")
    bench = load_bench_plant(config_dir / "bench_plant.toml", act, cfg.clock_hz)
    update_clocks = cfg.clocks_per_sample // UPDATES_PER_SAMPLE
    h_s = update_clocks / cfg.clock_hz
    delay_s = bench["current_loop"]["modulation_delay_s"] if bench["current_loop"]["modulation_delay"] else 0.0
    delay_updates = int(round(delay_s / h_s))
    if abs(delay_updates * h_s - delay_s) > 1e-12 or delay_updates < 1:
        raise FormatError(f"the modulation delay {delay_s * 1e6:g} us is not a whole number (>= 1) of "
                          f"{h_s * 1e6:g} us emulator updates")
    noise = bench["noise"]
    meas_pu = noise["measurement_std_m"] / act.base_position_m
    return {
        "update_clocks": update_clocks,
        "updates_per_sample": UPDATES_PER_SAMPLE,
        "update_s": h_s,
        "lanes": LANES,
        "modulation_delay_updates": delay_updates,
        "linear_pu": dict(zip(("current_stiffness", "position_stiffness"), _linear_pu(act))),
        "adc": converter_words(bench["adc"]),
        "dac": converter_words(bench["dac"]),
        "noise": {"seed": noise["seed"], "generator": "xorshift32, sum of 4 bytes - 510",
                  "sum_std_lsb": NOISE_SUM_STD_LSB,
                  "process_force_std_pu": noise["process_force_std_pu"],
                  "process_scale": noise_scale(noise["process_force_std_pu"]),
                  "process_hold_updates": UPDATES_PER_SAMPLE,
                  "measurement_std_pu": meas_pu, "measurement_scale": noise_scale(meas_pu)},
    }


def hdl_parameters(fmt: dict) -> dict:
    """The -G parameters of plant_emulator_nonlinear for these formats."""
    return {"DELAY": fmt["modulation_delay_updates"], "DAC_BITS": fmt["dac"]["bits"], "DAC_SHIFT": fmt["dac"]["shift"],
            "ADC_BITS": fmt["adc"]["bits"], "ADC_SHIFT": fmt["adc"]["shift"],
            "MEAS_SCALE": fmt["noise"]["measurement_scale"], "PROC_SCALE": fmt["noise"]["process_scale"],
            "PROCESS_HOLD": fmt["noise"]["process_hold_updates"]}


def oscillator_figures(speed_rpm: float, h_s: float) -> dict:
    """What the quantised rotation of the unbalance states does (Q5.22 coefficients cos, sin of
    Omega h, as compile_state_space rounds them): its amplitude factor per update and its relative
    frequency error (docs/plant_emulator.md, the tolerance at speed)."""
    wh = float(speed_rpm) * 2.0 * np.pi / 60.0 * h_s
    c, s = (float(quantise(np.array([v]), Q_COEFFICIENT, "unbalance rotation")[0]) * Q_COEFFICIENT.lsb
            for v in (np.cos(wh), np.sin(wh)))
    return {"states": list(OSCILLATOR_STATES), "start_pu": [1.0, 0.0],
            "amplitude_per_update": float(np.hypot(c, s)),
            "frequency_error": float(np.arctan2(s, c) / wh - 1.0)}


def _program(sys_):
    return compile_state_space(sys_.A, sys_.B, sys_.C, sys_.D, LANES, "plant_emulator_nonlinear",
                               layout=DEFAULT_LAYOUT, state_names=sys_.states, input_names=sys_.inputs,
                               output_names=sys_.outputs)


def speeds_rpm(config_dir: Path) -> tuple[float, ...]:
    """The speeds the emulator's program is compiled at: the controller's design speeds
    (config/controller.toml [schedule]), so that a run at any of them has both at that speed."""
    from gen.control_config import load_controller_config
    return tuple(load_controller_config(Path(config_dir) / "controller.toml").schedule_speeds_rpm)


def build(config_dir: Path, speed_rpm: float | None = None, with_speeds: bool = False) -> dict:
    """Everything the emulator's files hold (in memory): image, program (at ``speed_rpm``, else
    plant.toml's), description; ``with_speeds``: also the program at every other speed of
    :func:`speeds_rpm` (``"at_speed"``: {rpm: program})."""
    from gen.force_field import load_bench_plant
    from gen.statespace_cli import _load

    cfg, rotor, act, modal = _load(config_dir)
    fmt = formats(config_dir)
    unbalance = load_bench_plant(Path(config_dir) / "bench_plant.toml", act, cfg.clock_hz)["unbalance"]
    image = bilinear_image(forward_table(act))
    sys_ = nonlinear_model(modal, act, rotor.stations, cfg, fmt["update_s"], speed_rpm, unbalance)
    program = _program(sys_)
    at_speed, index = {}, []
    for speed in (sorted({*speeds_rpm(config_dir), cfg.speed_rpm}) if with_speeds else ()):
        entry = {"speed_rpm": speed, "folder": f"lanes{LANES}"}
        if speed != cfg.speed_rpm:
            at_speed[speed] = _program(nonlinear_model(modal, act, rotor.stations, cfg, fmt["update_s"], speed,
                                                       unbalance))
            entry["folder"] = f"{SPEED_FOLDER}/{speed:g}/lanes{LANES}"
        prog = at_speed.get(speed, program)
        if prog.outputs_ready_clock > program.outputs_ready_clock:
            # hdl/hil_top.sv's LEAD (update edges before the tick) is set for the standstill program's
            raise FormatError(f"the emulator's program at {speed:g} rpm has its outputs ready at clock "
                              f"{prog.outputs_ready_clock}, later than at standstill ({program.outputs_ready_clock}), "
                              "which hdl/hil_top.sv's LEAD is set for; raise LEAD")
        entry.update(nonzero_coefficients=prog.nonzero_coefficients, cycles_predicted=prog.clocks_predicted)
        if OSCILLATOR_STATES[0] in prog.state_names:
            entry["unbalance_oscillator"] = {**oscillator_figures(speed, fmt["update_s"]),
                                             "addresses": [prog.state_names.index(n) for n in OSCILLATOR_STATES]}
        index.append(entry)
    desc = {
        "what": "nonlinear plant emulator (hdl/plant_emulator_nonlinear.sv): ZOH state space + forward force table",
        **fmt,
        "hdl_parameters": hdl_parameters(fmt),
        "table": describe(image, "table"),
        "table_figures": table_figures(act, image),
        "program": program.describe(),
    }
    if with_speeds:
        desc["speeds"] = index
    return {"image": image, "program": program, "describe": desc, "system": sys_, "at_speed": at_speed}


class IntegerModel:
    """hdl/plant_emulator_nonlinear.sv's integer steps, one update at a time (values, not clocks): the
    same statement as host/golden/plant_emulator_nonlinear_model.h, for the Icarus test.

    >>> IntegerModel.convert(-(1 << 21) - 64, 16, 7)
    (-2097152, False)
    >>> IntegerModel.reference((1 << 22) - (1 << 7), 1 << 7, 16, 7)   # saturated at the DAC's range
    (4194176, True)
    """

    STREAMS = 8

    def __init__(self, program, image: dict, fmt: dict):
        self.program, self.image = program, image
        self.delay = fmt["modulation_delay_updates"]
        self.dac, self.adc, self.noise = fmt["dac"], fmt["adc"], fmt["noise"]
        self.x = [0] * program.n_states
        self.line = [[0] * 4 for _ in range(self.delay)]
        self.r_held = [0] * 4
        self.meas, self.proc = [0] * 4, [0] * 4
        self.rng = [s + 1 for s in range(self.STREAMS)]
        self.hold = 0
        self.outputs = [0] * program.n_outputs
        self.adc_words = [0] * 4

    @staticmethod
    def convert(word: int, bits: int, shift: int) -> tuple[int, bool]:
        code = (word + (1 << (shift - 1))) >> shift
        hi, lo = (1 << (bits - 1)) - 1, -(1 << (bits - 1))
        clipped = code > hi or code < lo
        return min(max(code, lo), hi) << shift, clipped

    @staticmethod
    def reference(dac_word: int, excitation_word: int, bits: int, shift: int) -> tuple[int, bool]:
        """The amplifiers' reference: the DAC word's code + the excitation word's code (floor at
        ``shift``: its lower bits are not read), saturated to ``bits``, as a word."""
        code = (dac_word >> shift) + (excitation_word >> shift)
        hi, lo = (1 << (bits - 1)) - 1, -(1 << (bits - 1))
        return min(max(code, lo), hi) << shift, code > hi or code < lo

    @staticmethod
    def xorshift(x: int) -> int:
        x ^= (x << 13) & 0xFFFFFFFF
        x ^= x >> 17
        x ^= (x << 5) & 0xFFFFFFFF
        return x

    @staticmethod
    def noise_word(x: int, scale: int) -> int:
        centred = sum((x >> (8 * b)) & 0xFF for b in range(4)) - 510
        return min(max((centred * scale + 32768) >> 16, -(1 << 23)), (1 << 23) - 1)

    def load_seed(self, seed: int) -> None:
        for s in range(self.STREAMS):
            v = (seed ^ (0x9E3779B9 * (s + 1))) & 0xFFFFFFFF
            self.rng[s] = v or 1

    def update(self, dac: list[int], disturbance: list[int], noise: bool,
               excitation: tuple[int, ...] = (0, 0, 0, 0)) -> None:
        sat = lambda v: min(max(v, -(1 << 23)), (1 << 23) - 1)  # noqa: E731
        bits, shift = self.dac["bits"], self.dac["shift"]
        ic = self.line[-1]
        self.line = [[self.reference(self.convert(w, bits, shift)[0], e, bits, shift)[0]
                      for w, e in zip(dac, excitation)]] + self.line[:-1]
        if noise:
            for s in range(4):
                self.rng[s] = self.xorshift(self.rng[s])
                self.meas[s] = self.noise_word(self.rng[s], self.noise["measurement_scale"])
            if self.hold == 0:
                for s in range(4):
                    self.rng[4 + s] = self.xorshift(self.rng[4 + s])
                    self.proc[s] = self.noise_word(self.rng[4 + s], self.noise["process_scale"])
            self.hold = 0 if self.hold == self.noise["process_hold_updates"] - 1 else self.hold + 1
        else:
            self.meas, self.proc = [0] * 4, [0] * 4
        u = list(ic) + list(disturbance) + [sat(r + p) for r, p in zip(self.r_held, self.proc)]
        self.x, self.outputs, _ = self.program.step(self.x, u)
        self.adc_words = [self.convert(sat(self.outputs[j] + self.meas[j]), self.adc["bits"], self.adc["shift"])[0]
                          for j in range(4)]
        r, _, _ = evaluate_bilinear(self.image, np.array(self.outputs[8:12]), np.array(self.outputs[4:8]))
        self.r_held = [int(v) for v in r]


def write_artefacts(out_dir: Path, config_dir: Path) -> list[Path]:
    root = Path(out_dir) / FOLDER
    try:
        parts = build(Path(config_dir), with_speeds=True)
    except FormatError as exc:
        raise ConfigError(Path(config_dir) / "bench_plant.toml", "emulator", str(exc)) from None
    paths = write_image(root / "table", parts["image"])
    paths += parts["program"].write(root / f"lanes{LANES}")
    for speed, program in parts["at_speed"].items():
        paths += program.write(root / SPEED_FOLDER / f"{speed:g}" / f"lanes{LANES}")
    doc = root / "emulator.json"
    doc.write_text(json.dumps(parts["describe"], indent=1) + "\n")
    return paths + [doc]


def print_report(config_dir: Path) -> None:
    d = build(Path(config_dir))["describe"]
    t, p = d["table_figures"], d["program"]
    print("Nonlinear plant emulator (docs/plant_emulator.md)")
    print(f"  update                       {d['update_clocks']} clocks ({d['update_s'] * 1e6:g} us), "
          f"{d['updates_per_sample']} a sample, {d['lanes']} lanes")
    print(f"  state space                  {len(p['states'])} states, {len(p['inputs'])} inputs, "
          f"{len(p['outputs'])} outputs, {p['nonzero_coefficients']} nonzeros, {p['cycles_predicted']} clocks")
    print(f"  forward table                {t['breakpoints'][0]} x {t['breakpoints'][1]} breakpoints, "
          f"rms / max error {t['rms_error_n']:.3f} / {t['max_error_n']:.3f} N "
          f"(linearisation alone {t['linearisation_rms_error_n']:.1f} / {t['linearisation_max_error_n']:.1f} N)")


if __name__ == "__main__":  # pragma: no cover
    import sys

    from gen.config import CONFIG_DIR
    if sys.argv[1:] == ["--hdl-parameters"]:   # CMake: one -G argument a line
        print("\n".join(f"-G{k}={v}" for k, v in hdl_parameters(formats(CONFIG_DIR)).items()))
    else:
        print_report(CONFIG_DIR)
