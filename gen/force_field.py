"""The forward force field of the bearings for the C++ host plant, and the plant's own settings.

``write_artefacts`` writes into the model folder:

* ``force_field.json``: the nonlinear force law ``F(i_c, x)`` of one bearing axis
  (``gen.actuator``: saturation and leakage included) sampled on a fine uniform grid of control
  current x rotor position (``config/bench_plant.toml [force_field]``), plus the actuator facts
  the plant needs and plant.json does not carry (modulation delay, touchdown clearance). Keys:
  ``current_a`` and ``position_m`` = {``start``, ``step``, ``count``} (uniform grids),
  ``force_n`` = rows per current, columns per position (N), ``bases`` {``position_m``,
  ``current_a``, ``force_n``}, ``bias_current_a``, ``current_stiffness``, ``position_stiffness``,
  ``modulation_delay_s``, ``touchdown_clearance_m``, ``air_gap_m``.
* ``force_field_vectors.json``: test vectors of the exact law at points off the grid (seeded):
  ``current_a``, ``position_m``, ``force_n`` (lists), and ``operating`` (list of bools: the point
  lies in the operating range |i_c| <= i_c,max, |x| <= touchdown clearance).
* ``bench_plant.json``: ``config/bench_plant.toml`` validated (integration step, noise, ADC/DAC,
  current loop, touchdown with the clearance from the actuator, gravity, unbalance), the C++
  plant's default options. The C++ side has no TOML reader; this keeps one reader of the config.

Both x and y axes of both bearings use the same law (differential pairs, no cross-coupling).

>>> grid = uniform_grid(-1.0, 1.0, 5)
>>> grid["step"], grid["count"]
(0.5, 5)
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from gen.config import ConfigError, Table, artefact_path, load_toml

VECTOR_SEED = 20240605         # seed of the off-grid test vectors (fixed: same file every build)
VECTORS_PER_SET = 2000         # points over the whole grid, and as many in the operating range
STATIONS = ("sensor_a", "bearing_a", "bearing_b", "sensor_b")  # plant.json's stations


def uniform_grid(lo: float, hi: float, count: int) -> dict:
    """A uniform grid as the C++ plant reads it: {start, step, count}; point k = start + k step."""
    return {"start": float(lo), "step": float((hi - lo) / (count - 1)), "count": int(count)}


def grid_points(grid: dict) -> np.ndarray:
    """The points of a uniform grid, computed exactly as the C++ plant does (start + k step).

    >>> grid_points(uniform_grid(0.0, 1.0, 3)).tolist()
    [0.0, 0.5, 1.0]
    """
    return grid["start"] + np.arange(grid["count"]) * grid["step"]


# Every key of config/bench_plant.toml, by table: any other key is a typo (ConfigError, Table.only_known).
BENCH_PLANT_KEYS = {
    "integration": ("step_clocks", "method"),
    "noise": ("seed", "process_force_std_pu", "measurement_std_m"),
    "adc": ("bits", "range_pu"),
    "dac": ("bits", "range_pu"),
    "current_loop": ("modulation_delay",),
    "touchdown": ("enabled", "stiffness_n_per_m", "damping_n_s_per_m"),
    "gravity": ("enabled", "acceleration_m_s2"),
    "unbalance": ("station", "mass_eccentricity_kg_m", "balance_grade_mm_s", "reference_speed_rpm", "mass_share",
                  "phase_deg"),
    "force_field": ("points", "current_range_pu", "position_range_pu"),
}


GRADE_KEYS = ("balance_grade_mm_s", "reference_speed_rpm", "mass_share")


def _mass_eccentricity(t: Table, act) -> float:
    """An [[unbalance]] entry's U (kg m): given as ``mass_eccentricity_kg_m``, or from a balance
    grade (ISO 21940: e Omega = G at the reference speed) and the share of the rotor's mass (the
    rotor model's, through the actuator): U = share x m x G / Omega_ref."""
    grade = [k for k in GRADE_KEYS if t.has(k)]
    if t.has("mass_eccentricity_kg_m"):
        if grade:
            raise ConfigError(t.path, t.field(grade[0]), "give mass_eccentricity_kg_m or a balance grade "
                              f"({', '.join(GRADE_KEYS)}), not both")
        return t.number("mass_eccentricity_kg_m", nonnegative=True, hi=1.0)
    g = t.number("balance_grade_mm_s", nonnegative=True, hi=1000.0) * 1e-3
    omega = t.number("reference_speed_rpm", positive=True, hi=1e5) * 2.0 * math.pi / 60.0
    share = t.number("mass_share", nonnegative=True, hi=1.0)
    return share * act.params.rotor_mass_kg * g / omega


def load_bench_plant(path: Path | str, act, clock_hz: float) -> dict:
    """Validate ``bench_plant.toml``; returns the dict written as ``bench_plant.json``.

    ``act`` is the gen.actuator Actuator (touchdown clearance, air gap, modulation delay),
    ``clock_hz`` the FPGA clock of plant.toml. A bad value raises ConfigError naming the file and
    the field.
    """
    root = Table(load_toml(path), path).only_known(tuple(BENCH_PLANT_KEYS))
    integ, noise, adc, dac, loop, touch, grav, field = (
        root.table(k).only_known(BENCH_PLANT_KEYS[k]) for k in
        ("integration", "noise", "adc", "dac", "current_loop", "touchdown", "gravity", "force_field"))

    step_clocks = integ.integer("step_clocks", lo=1, hi=100000)
    method = integ.string("method", choices=("rk4", "transition"))

    def converter(t: Table, what: str) -> dict:
        bits = t.integer("bits", lo=2, hi=24)
        range_pu = t.number("range_pu", positive=True, hi=1.99)
        lsb_pu = 2.0 * range_pu / 2 ** bits
        if lsb_pu < 2.0 ** -22:
            raise ConfigError(path, t.field("bits"), f"the {what} LSB {lsb_pu:g} pu is finer than the "
                              "Q22 word (2^-22 pu); use fewer bits or a wider range")
        return {"bits": bits, "range_pu": range_pu}

    def boolean(t: Table, key: str) -> bool:
        if not t.has(key):
            raise ConfigError(path, t.field(key), "missing boolean (add it: true or false)")
        v = t.data[key]
        if not isinstance(v, bool):
            raise ConfigError(path, t.field(key), f"must be true or false, got {v!r}")
        return v

    seed = noise.integer("seed", lo=0, hi=2 ** 63 - 1)
    unbalance = []
    for t in root.tables("unbalance"):
        t.only_known(BENCH_PLANT_KEYS["unbalance"])
        station = t.string("station", choices=STATIONS)
        unbalance.append({"station": station, "mass_eccentricity_kg_m": _mass_eccentricity(t, act),
                          "phase_deg": t.number("phase_deg", lo=-360.0, hi=360.0)})
    if len(unbalance) > 4:
        raise ConfigError(path, "unbalance", f"{len(unbalance)} entries; at most 4 (one per station)")

    points = field.data.get("points")
    if (not isinstance(points, list) or len(points) != 2
            or any(isinstance(n, bool) or not isinstance(n, int) for n in points)):
        raise ConfigError(path, field.field("points"), f"must be [current points, position points], got {points!r}")
    if min(points) < 4 or max(points) > 2001:
        raise ConfigError(path, field.field("points"), f"each count must be in [4, 2001], got {points}")
    current_range = field.number("current_range_pu", lo=1.0, hi=1.5)
    position_range = field.number("position_range_pu", positive=True, hi=0.99)
    clearance_pu = act.touchdown_clearance_m / act.base_position_m
    if position_range <= clearance_pu:
        raise ConfigError(path, field.field("position_range_pu"),
                          f"{position_range:g} pu must exceed the touchdown clearance {clearance_pu:g} pu "
                          "(the rotor penetrates the retainer a little; the field must cover it)")

    step_s = step_clocks / clock_hz
    delay_s = act.params.modulation_delay_s
    delay_steps = delay_s / step_s
    with_delay = boolean(loop, "modulation_delay")
    if with_delay and abs(delay_steps - round(delay_steps)) > 1e-6:
        raise ConfigError(path, integ.field("step_clocks"),
                          f"the modulation delay {delay_s * 1e6:g} us is {delay_steps:g} steps of "
                          f"{step_s * 1e6:g} us, not a whole number (choose a step that divides it)")

    return {
        "source": artefact_path(path),
        "integration": {"step_clocks": step_clocks, "method": method},
        "noise": {"seed": seed,
                  "process_force_std_pu": noise.number("process_force_std_pu", nonnegative=True, hi=1.0),
                  "measurement_std_m": noise.number("measurement_std_m", nonnegative=True,
                                                    hi=act.base_position_m)},
        "adc": converter(adc, "ADC"),
        "dac": converter(dac, "DAC"),
        "current_loop": {"modulation_delay": with_delay, "modulation_delay_s": delay_s},
        "touchdown": {"enabled": boolean(touch, "enabled"),
                      "clearance_m": act.touchdown_clearance_m,
                      "stiffness_n_per_m": touch.number("stiffness_n_per_m", positive=True, hi=1e10),
                      "damping_n_s_per_m": touch.number("damping_n_s_per_m", nonnegative=True, hi=1e8)},
        "gravity": {"enabled": boolean(grav, "enabled"),
                    "acceleration_m_s2": grav.number("acceleration_m_s2", nonnegative=True, hi=100.0)},
        "unbalance": unbalance,
        "force_field": {"points": list(points), "current_range_pu": current_range,
                        "position_range_pu": position_range},
    }


def force_field(act, settings: dict) -> dict:
    """Sample ``act.force`` on the uniform grid of ``settings['force_field']`` (force_field.json)."""
    ff = settings["force_field"]
    n_i, n_x = ff["points"]
    i_max, x0 = act.base_current_a, act.base_position_m
    cur = uniform_grid(-ff["current_range_pu"] * i_max, ff["current_range_pu"] * i_max, n_i)
    pos = uniform_grid(-ff["position_range_pu"] * x0, ff["position_range_pu"] * x0, n_x)
    ig, xg = np.meshgrid(grid_points(cur), grid_points(pos), indexing="ij")
    force = np.asarray(act.force(ig, xg), dtype=float)
    if not np.all(np.isfinite(force)):
        raise ConfigError(settings["source"], "force_field.position_range_pu",
                          "the force law is not finite on the grid (reduce the range)")
    return {
        "what": "bearing force F(i_c, x) of one axis toward the + magnet (gen.actuator, saturation and leakage)",
        "current_a": cur,
        "position_m": pos,
        "force_n": force.tolist(),
        "bases": {"position_m": x0, "current_a": i_max, "force_n": act.force_1pu_n},
        "bias_current_a": act.bias_current_a,
        "current_stiffness": act.current_stiffness,     # k_i, eq. (2)
        "position_stiffness": act.position_stiffness,   # k_x, eq. (2)
        "modulation_delay_s": act.params.modulation_delay_s,
        "touchdown_clearance_m": act.touchdown_clearance_m,
        "air_gap_m": x0,
    }


def interpolation_vectors(act, field: dict) -> dict:
    """Exact forces at seeded random points off the grid: half over the whole grid, half in the
    operating range (|i_c| <= i_c,max, |x| <= touchdown clearance)."""
    rng = np.random.default_rng(VECTOR_SEED)
    cur, pos = field["current_a"], field["position_m"]
    i_lo, i_hi = cur["start"], cur["start"] + (cur["count"] - 1) * cur["step"]
    x_lo, x_hi = pos["start"], pos["start"] + (pos["count"] - 1) * pos["step"]
    i_max, clearance = act.base_current_a, act.touchdown_clearance_m
    i = np.concatenate([rng.uniform(i_lo, i_hi, VECTORS_PER_SET), rng.uniform(-i_max, i_max, VECTORS_PER_SET)])
    x = np.concatenate([rng.uniform(x_lo, x_hi, VECTORS_PER_SET), rng.uniform(-clearance, clearance, VECTORS_PER_SET)])
    operating = (np.abs(i) <= i_max) & (np.abs(x) <= clearance)
    return {"seed": VECTOR_SEED, "current_a": i.tolist(), "position_m": x.tolist(),
            "force_n": np.asarray(act.force(i, x), dtype=float).tolist(), "operating": operating.tolist()}


def _write(path: Path, data: dict) -> Path:
    path.write_text(json.dumps(data, indent=None, separators=(",", ":")) + "\n")
    return path


def write_artefacts(out_dir: Path, config_dir: Path) -> list[Path]:
    from gen.actuator import load_actuator

    from gen.statespace import load_plant_config

    config_dir = Path(config_dir)
    act = load_actuator(config_dir / "actuator.toml")
    clock_hz = load_plant_config(config_dir / "plant.toml").clock_hz
    settings = load_bench_plant(config_dir / "bench_plant.toml", act, clock_hz)
    field = force_field(act, settings)
    out_dir = Path(out_dir)
    return [_write(out_dir / "force_field.json", field),
            _write(out_dir / "force_field_vectors.json", interpolation_vectors(act, field)),
            _write(out_dir / "bench_plant.json", settings)]

