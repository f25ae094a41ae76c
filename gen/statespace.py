"""The overall state-space model of the AMB-rotor system (paper eqs. (9)-(11)), its zero-order-hold
discrete equivalent and the per-unit transformation (20).

The continuous model (10) stacks three parts, in this order of states:

* actuator ``x_a``: the closed current loops (3) of the four bearing axes (bearing_a.x, bearing_a.y,
  bearing_b.x, bearing_b.y), input the control currents ``i_c``, output the coil currents ``i_m``;
* rotor ``x_r = [p, dp/dt]``: the modal model (8) at speed Omega with the linearised bearing forces
  (2) ``F = k_i i_m + k_x x_b`` acting at the bearing nodes, and a disturbance force at bearing A;
* filter ``x_f``: the sensor filter of each sensor axis, driven by the rotor displacement there;

and the measured positions ``x_m = C_f x_f`` (11) are the outputs.

>>> import numpy as np
>>> sys = StateSpace(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]),
...                  np.array([[1.0, 0.0]]), np.zeros((1, 1)), ["p", "v"], ["f"], ["p"])
>>> d = sys.zoh(0.1)
>>> np.round(d.B.ravel(), 6).tolist()
[0.005, 0.1]
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.signal

from gen.config import ConfigError, Table, load_toml
from gen.contract import CONTRACT, CONTRACT_PATH

AXES = ("x", "y")
BEARING_AXES = ("bearing_a.x", "bearing_a.y", "bearing_b.x", "bearing_b.y")
SENSOR_AXES = ("sensor_a.x", "sensor_a.y", "sensor_b.x", "sensor_b.y")
if len(BEARING_AXES) != CONTRACT.axes:
    raise ConfigError(CONTRACT_PATH, "axes.axes", f"{CONTRACT.axes}, but the plant model has the {len(BEARING_AXES)} "
                      f"bearing axes of two radial bearings ({', '.join(BEARING_AXES)})")
DISTURBANCE_AXES = ("disturbance_a.x", "disturbance_a.y")  # force through bearing A (node 5)


@dataclass
class StateSpace:
    """x' = A x + B u, y = C x + D u (continuous when ``ts`` is None, else x[k+1] = ...)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list[str]
    inputs: list[str]
    outputs: list[str]
    ts: float | None = None

    def __post_init__(self):
        n, m, p = len(self.states), len(self.inputs), len(self.outputs)
        for name, mat, shape in (("A", self.A, (n, n)), ("B", self.B, (n, m)),
                                 ("C", self.C, (p, n)), ("D", self.D, (p, m))):
            if mat.shape != shape:
                raise ValueError(f"StateSpace.{name} has shape {mat.shape}, expected {shape}")

    def zoh(self, ts: float) -> "StateSpace":
        """Zero-order-hold discrete equivalent: exp([[A, B], [0, 0]] ts) = [[Ad, Bd], [0, I]]."""
        if self.ts is not None:
            raise ValueError("zoh() of a system that is already discrete")
        n, m = self.B.shape
        block = np.zeros((n + m, n + m))
        block[:n, :n] = self.A
        block[:n, n:] = self.B
        phi = scipy.linalg.expm(block * ts)
        return StateSpace(phi[:n, :n], phi[:n, n:], self.C.copy(), self.D.copy(),
                          list(self.states), list(self.inputs), list(self.outputs), ts)

    def to_per_unit(self, state_base, input_base, output_base) -> "StateSpace":
        """Eq. (20): x_pu = T x, u_pu = T_u u, y_pu = T_y y with T = diag(1 / base)."""
        t = 1.0 / np.asarray(state_base, dtype=float)
        tu = 1.0 / np.asarray(input_base, dtype=float)
        ty = 1.0 / np.asarray(output_base, dtype=float)
        A = (t[:, None] * self.A) / t[None, :]
        B = (t[:, None] * self.B) / tu[None, :]
        C = (ty[:, None] * self.C) / t[None, :]
        D = (ty[:, None] * self.D) / tu[None, :]
        return StateSpace(A, B, C, D, list(self.states), list(self.inputs), list(self.outputs), self.ts)

    def nonzero_coefficients(self, tol: float = 0.0) -> int:
        return int(sum(np.count_nonzero(np.abs(m) > tol) for m in (self.A, self.B, self.C, self.D)))

    def to_json(self, tol: float = 0.0) -> dict:
        """``nonzero_coefficients`` counts entries above ``tol`` (e.g. half a coefficient LSB)."""
        return {"states": self.states, "inputs": self.inputs, "outputs": self.outputs,
                "ts_s": self.ts, "A": self.A.tolist(), "B": self.B.tolist(),
                "C": self.C.tolist(), "D": self.D.tolist(),
                "nonzero_coefficients": self.nonzero_coefficients(tol)}

    @staticmethod
    def from_json(data: dict) -> "StateSpace":
        arr = {k: np.asarray(data[k], dtype=float).reshape(len(data["states" if k in "AB" else "outputs"]), -1)
               for k in "ABCD"}
        return StateSpace(arr["A"], arr["B"], arr["C"], arr["D"], list(data["states"]),
                          list(data["inputs"]), list(data["outputs"]), data.get("ts_s"))


def sensor_filter(order: int, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Unity-DC-gain low-pass filter of one sensor axis: first order, or Butterworth of ``order``."""
    wc = 2 * np.pi * cutoff_hz
    if order == 1:
        return (np.array([[-wc]]), np.array([[wc]]), np.array([[1.0]]), np.zeros((1, 1)))
    b, a = scipy.signal.butter(order, wc, analog=True)
    A, B, C, D = scipy.signal.tf2ss(b, a)
    return A, B, C, D


@dataclass
class PlantConfig:
    ts_s: float
    clock_hz: float
    flexible_modes_per_plane: int
    speed_rpm: float
    filter_order: int
    filter_cutoff_hz: float
    rigid_velocity_reference_hz: float
    full_model_max_hz: float = 10000.0
    path: str = ""

    @property
    def clocks_per_sample(self) -> int:
        return int(round(self.ts_s * self.clock_hz))


def load_plant_config(path: Path | str) -> PlantConfig:
    """Read config/plant.toml; Ts and the clock are the hardware contract's (config/hardware.toml)."""
    data = load_toml(path)
    if "sampling" in data:
        raise ConfigError(path, "sampling", "Ts and the clock are config/hardware.toml's (time_base): "
                          "remove the table here")
    root = Table(data, path).only_known(("rotor", "sensor_filter", "per_unit"))
    r = root.table("rotor").only_known(("flexible_modes_per_plane", "speed_rpm", "full_model_max_hz"))
    f = root.table("sensor_filter").only_known(("order", "cutoff_hz"))
    pu = root.table("per_unit").only_known(("rigid_velocity_reference_hz",))
    cfg = PlantConfig(
        ts_s=CONTRACT.ts_s,
        clock_hz=float(CONTRACT.clock_hz),
        flexible_modes_per_plane=r.integer("flexible_modes_per_plane", lo=0, hi=20),
        speed_rpm=r.number("speed_rpm", nonnegative=True, hi=1e6),
        filter_order=f.integer("order", lo=1, hi=8),
        filter_cutoff_hz=f.number("cutoff_hz", positive=True),
        rigid_velocity_reference_hz=pu.number("rigid_velocity_reference_hz", positive=True),
        full_model_max_hz=r.number("full_model_max_hz", 10000.0, positive=True, hi=1e5),
        path=str(path))
    if cfg.filter_cutoff_hz >= 0.5 / cfg.ts_s:
        raise ConfigError(path, "sensor_filter.cutoff_hz",
                          f"{cfg.filter_cutoff_hz:g} Hz is above the Nyquist rate {0.5 / cfg.ts_s:g} Hz")
    return cfg


@dataclass
class OverallModel:
    """The continuous model (9)-(11) in SI units, with what the per-unit transformation needs."""

    continuous: StateSpace
    state_base: np.ndarray      # 1 pu of each state in SI
    input_base: np.ndarray
    output_base: np.ndarray
    n_actuator_states: int
    n_modes: int
    n_filter_states: int
    mode_plane: list[str] = field(default_factory=list)
    mode_kind: list[str] = field(default_factory=list)

    def per_unit(self) -> StateSpace:
        return self.continuous.to_per_unit(self.state_base, self.input_base, self.output_base)

    def discrete_per_unit(self, ts: float) -> StateSpace:
        return self.per_unit().zoh(ts)


def overall_model(modal, actuator, stations: dict, cfg: PlantConfig, *, speed_rpm: float | None = None,
                  current_loop_delay: bool = False, linear_forces: bool = True,
                  disturbance: bool = True) -> OverallModel:
    """Assemble (10)-(11) from a ModalModel (gen.rotor), an Actuator (gen.actuator) and the config.

    ``linear_forces`` adds the position stiffness k_x of (2) at the bearings (the linearised plant
    the controller is designed on and the HDL emulator runs); without it the rotor sees only
    k_i i_m (the nonlinear host plant adds its own force field).
    """
    omega = 2 * np.pi * (cfg.speed_rpm if speed_rpm is None else speed_rpm) / 60.0
    nm = modal.phi.shape[1]
    Mm, Cm, Gm, Km = modal.mass, modal.damping, modal.gyroscopic, modal.stiffness
    Minv = np.linalg.inv(Mm)

    # Mode-shape rows at the bearing and sensor axes: displacement there = row @ p.
    def rows(names):
        out = []
        for name in names:
            station, axis = name.split(".")
            node = stations[station.replace("disturbance", "bearing")]
            out.append(np.asarray(modal.shape_at(node, axis), dtype=float))
        return np.array(out)

    phi_b = rows(BEARING_AXES)            # (4, nm)
    phi_s = rows(SENSOR_AXES)             # (4, nm)
    phi_d = rows(DISTURBANCE_AXES)        # (2, nm)

    # Actuator: one current loop per bearing axis (3).
    Aa1, Ba1, Ca1, Da1 = (np.atleast_2d(np.asarray(m, dtype=float)) for m in actuator.current_loop(current_loop_delay))
    na1 = Aa1.shape[0]
    nax = len(BEARING_AXES)
    Aa = np.kron(np.eye(nax), Aa1)
    Ba = np.kron(np.eye(nax), Ba1)
    Ca = np.kron(np.eye(nax), Ca1)
    Da = np.kron(np.eye(nax), Da1)
    na = Aa.shape[0]

    ki = actuator.current_stiffness    # k_i, eq. (2)
    kx = actuator.position_stiffness   # k_x, eq. (2)

    # Rotor (8) in first-order form; forces at the bearings enter through phi_b^T.
    Kr = Km - (kx * phi_b.T @ phi_b if linear_forces else 0.0)
    Ar = np.block([[np.zeros((nm, nm)), np.eye(nm)],
                   [-Minv @ Kr, -Minv @ (Cm + omega * Gm)]])
    Br_force = np.vstack([np.zeros((nm, nax)), Minv @ phi_b.T])       # per N at each bearing axis
    Br_dist = np.vstack([np.zeros((nm, 2)), Minv @ phi_d.T])
    nr = 2 * nm

    # Sensor filter per sensor axis.
    Af1, Bf1, Cf1, Df1 = sensor_filter(cfg.filter_order, cfg.filter_cutoff_hz)
    if np.any(Df1):
        raise ValueError("sensor filter with direct feedthrough is not supported")
    nf1 = Af1.shape[0]
    ns = len(SENSOR_AXES)
    Af = np.kron(np.eye(ns), Af1)
    Bf = np.kron(np.eye(ns), Bf1)
    Cf = np.kron(np.eye(ns), Cf1)
    nf = Af.shape[0]
    Cr_s = np.hstack([phi_s, np.zeros((ns, nm))])                      # sensor displacement from x_r

    n = na + nr + nf
    inputs = [f"i_c.{a}" for a in BEARING_AXES] + ([f"f.{a}" for a in DISTURBANCE_AXES] if disturbance else [])
    m = len(inputs)
    A = np.zeros((n, n))
    B = np.zeros((n, m))
    A[:na, :na] = Aa
    B[:na, :nax] = Ba
    A[na:na + nr, :na] = ki * Br_force @ Ca                            # B_r C_a, eq. (10)
    A[na:na + nr, na:na + nr] = Ar
    B[na:na + nr, :nax] += ki * Br_force @ Da
    if disturbance:
        B[na:na + nr, nax:] = Br_dist
    A[na + nr:, na:na + nr] = Bf @ Cr_s                                # B_f C_r
    A[na + nr:, na + nr:] = Af
    C = np.zeros((ns, n))
    C[:, na + nr:] = Cf                                                # x_m = [0 0 C_f] x, eq. (11)
    D = np.zeros((ns, m))

    states = ([f"i_m.{a}" + (f".{k}" if na1 > 1 else "") for a in BEARING_AXES for k in range(na1)]
              + [f"p.{k}" for k in range(nm)] + [f"dp.{k}" for k in range(nm)]
              + [f"x_f.{s}" + (f".{k}" if nf1 > 1 else "") for s in SENSOR_AXES for k in range(nf1)])
    outputs = [f"x_m.{s}" for s in SENSOR_AXES]
    cont = StateSpace(A, B, C, D, states, inputs, outputs)

    # Per-unit bases (20): maximum attainable physical values.
    x0, i_max, f_1pu = actuator.base_position_m, actuator.base_current_a, actuator.force_1pu_n
    w_ref = 2 * np.pi * cfg.rigid_velocity_reference_hz
    w_mode = np.array([max(2 * np.pi * f, w_ref) for f in modal.frequency_hz])
    # The modal coordinate's displacement scale is its shape's maximum (1 m by construction), so a
    # modal coordinate of x0 moves the rotor by at most one air gap somewhere.
    state_base = np.concatenate([np.full(na, i_max), np.full(nm, x0), x0 * w_mode, np.full(nf, x0)])
    input_base = np.array([i_max] * nax + ([f_1pu] * 2 if disturbance else []))
    output_base = np.full(ns, x0)
    return OverallModel(cont, state_base, input_base, output_base, na, nm, nf,
                        list(modal.plane), list(modal.kind))


def emulator_model(modal, actuator, stations, cfg: PlantConfig) -> StateSpace:
    """The plant the HDL plant emulator runs (Table IV): ZOH at Ts, per-unit, 12 flexible modes."""
    return overall_model(modal, actuator, stations, cfg).discrete_per_unit(cfg.ts_s)


def write_json(path: Path, data: dict) -> Path:
    path.write_text(json.dumps(data, indent=1) + "\n")
    return path
