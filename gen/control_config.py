"""The controller configuration (config/controller.toml): its schema and reader, the variants'
noise and weighting specs, Bryson's rule. Part of the controller design (gen/control.py has the
whole flow).

>>> import numpy as np
>>> np.round(bryson_weight([0.5, 2.0]), 4).tolist()
[4.0, 0.25]
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gen.config import ConfigError, Table, load_toml
from gen.controller_programs import read_budget


VARIANTS = ("rigid", "flexible_balanced", "flexible_attenuating", "flexible_compensated")
REGULATORS = ("18", "19")
PREFILTERS = ("none", "lowpass", "notch_lowpass")
CONTROL_INPUTS = ("current", "force")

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
    # Notches by bending-mode index (1 = the first bending mode of the rotor), from
    # ``prefilter_notch_modes``; gen.control.notches_from_rotor turns them into prefilter_notch_hz
    # (the rotor model's free-free frequencies) before the design. Empty: the Hz form is used.
    prefilter_notch_modes: tuple[int, ...] = ()
    # ``prefilter_notch_scale``: the mode-indexed notches sit at this factor times the free-free
    # frequency (the bearings' negative stiffness lowers a mode a little in the plant)
    prefilter_notch_scale: float = 1.0


@dataclass(frozen=True)
class ControlConfig:
    variants: dict[str, VariantSpec]
    lanes: int
    program_depth: int             # words of one program bank, shared by the lanes (program_depth / lanes a lane)
    path: str = ""
    dac_to_plant_s: float = 0.0    # [input_delay]: the DAC word's wait for the plant (see input_delay_s)
    # [schedule]: the design speeds (rpm, rising, the first 0: the standstill design of every
    # variant) and, per variant, the speeds it is left out at (its reason in controller.toml).
    schedule_speeds_rpm: tuple[float, ...] = (0.0,)
    schedule_leave_out: dict[str, tuple[float, ...]] = field(default_factory=dict)
    schedule_notch_follows_whirl: tuple[str, ...] = ()   # [schedule] notch_follows_whirl (spec_at_speed)
    design: "DesignSpecs" = field(default_factory=lambda: DesignSpecs())   # [design]: gen/design.py's specs

    def scheduled(self, variant: str, speed_rpm: float) -> bool:
        """Is ``variant`` designed at ``speed_rpm`` (a schedule speed, not left out)?"""
        return speed_rpm in self.schedule_speeds_rpm and speed_rpm not in self.schedule_leave_out.get(variant, ())


@dataclass(frozen=True)
class DesignSpecs:
    """What ``python -m gen design`` requires of every variant ([design] of controller.toml)."""

    spectral_radius_max: float = 0.99995    # closed loop, quantised, reduced and full plant, every speed
    sensitivity_zone: str = "B"             # ISO 14839-3 zone the input sensitivity peak must be in (A or B)
    peak_current_pu: float = 1.0            # predicted coil current peak in the paper's step tests
    attenuating_damping_ratio: float = 1.0  # flexible_attenuating's least flexible damping / balanced's, at least
    evaluations: int = 60                   # candidates tried per variant (the search's budget)
    seed: int = 1                           # of the search's random candidates (same seed, same design)


DESIGN_KEYS = ("spectral_radius_max", "sensitivity_zone", "peak_current_pu", "attenuating_damping_ratio",
               "evaluations", "seed")


def _design(t: Table) -> DesignSpecs:
    _only_known(t, DESIGN_KEYS)
    d = DesignSpecs()
    return DesignSpecs(
        spectral_radius_max=t.number("spectral_radius_max", d.spectral_radius_max, positive=True, hi=1.0),
        sensitivity_zone=t.string("sensitivity_zone", d.sensitivity_zone, choices=("A", "B")),
        peak_current_pu=t.number("peak_current_pu", d.peak_current_pu, positive=True, hi=1.0),
        attenuating_damping_ratio=t.number("attenuating_damping_ratio", d.attenuating_damping_ratio,
                                           nonnegative=True, hi=100.0),
        evaluations=t.integer("evaluations", d.evaluations, lo=1, hi=10000),
        seed=t.integer("seed", d.seed, lo=0, hi=2**31 - 1))


NOISE_KEYS = ("measurement_rms_pu", "control_input_rms_pu", "disturbance_rms_pu", "flexible_mode_rms_pu")
VARIANT_KEYS = ("flexible_modes_per_plane", "regulator", "control_input", "prefilter", "prefilter_order",
                "prefilter_cutoff_hz", "prefilter_notch_hz", "prefilter_notch_modes", "prefilter_notch_scale", "prefilter_notch_damping",
                "prefilter_notch_depth_damping", "max_displacement_pu", "max_control_pu", "integral_time_s",
                "max_rigid_velocity_pu", "max_flexible_mode_pu", "noise")


def _only_known(t: Table, known) -> None:
    for key in t.data:
        if key not in known:
            raise ConfigError(t.path, t.field(key), f"unknown key (known: {', '.join(known)})")


def load_controller_config(path: Path | str) -> ControlConfig:
    """Read config/controller.toml; ConfigError (one line, naming the field) on bad input."""
    root = Table(load_toml(path), path)
    known = set(VARIANTS) | {"noise", "budget", "input_delay", "schedule", "design"}
    for key in root.data:
        if key not in known:
            raise ConfigError(path, key, f"unknown variant or table {key!r} "
                              f"(known variants: {', '.join(VARIANTS)}; tables: noise, budget, input_delay, schedule, design)")
    noise = _noise(root.table("noise"))
    budget = root.table("budget")
    _only_known(budget, ("lanes", "program_depth"))
    lanes, depth = read_budget(budget)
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
    design = _design(root.table("design")) if root.has("design") else DesignSpecs()
    return ControlConfig(variants, lanes, depth, str(path), dac_to_plant, speeds, leave_out, tracking, design)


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
    n_flexible = t.integer("flexible_modes_per_plane", lo=0, hi=12)
    modes = _notch_modes(t, n_flexible)
    if modes and notches:
        raise ConfigError(t.path, t.field("prefilter_notch_modes"), "give the notches either by bending mode "
                          "(prefilter_notch_modes) or in Hz (prefilter_notch_hz), not both")
    if prefilter != "none":
        if order < 1:
            raise ConfigError(t.path, t.field("prefilter_order"), "a prefilter needs order >= 1")
        count = len(notches) + len(modes)
        rest = order - 2 * count if prefilter == "notch_lowpass" else order
        if prefilter == "notch_lowpass" and (not count or rest < 0):
            raise ConfigError(t.path, t.field("prefilter_notch_modes" if modes else "prefilter_notch_hz"),
                              f"notch_lowpass needs 1 to {order // 2} notches (2 orders each) for order {order}")
        if any(f >= 9.9e3 for f in notches):
            raise ConfigError(t.path, t.field("prefilter_notch_hz"), "notches must be below Nyquist (10 kHz)")
        if rest > 0 and cutoff <= 0:
            raise ConfigError(t.path, t.field("prefilter_cutoff_hz"), "the low-pass part needs a positive cut-off")
    return VariantSpec(
        name=name,
        flexible_modes_per_plane=n_flexible,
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
        noise=_noise(t.table("noise"), noise) if t.has("noise") else noise,
        prefilter_notch_modes=modes,
        prefilter_notch_scale=t.number("prefilter_notch_scale", 1.0, lo=0.5, hi=2.0))


FIRST_UNOBSERVED = "first_unobserved"   # prefilter_notch_modes: the first bending mode the observer leaves out
MAX_NOTCH_MODE = 12


def _notch_modes(t: Table, n_flexible: int) -> tuple[int, ...]:
    """``prefilter_notch_modes``: bending-mode indices (1 = first bending mode), or the string
    "first_unobserved" (mode flexible_modes_per_plane + 1: the first one the observer does not model)."""
    if not t.has("prefilter_notch_modes"):
        return ()
    value = t.data["prefilter_notch_modes"]
    if value == FIRST_UNOBSERVED:
        return (n_flexible + 1,)
    if (not isinstance(value, list) or not value
            or any(isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_NOTCH_MODE for v in value)):
        raise ConfigError(t.path, t.field("prefilter_notch_modes"),
                          f"must be a list of bending-mode indices 1..{MAX_NOTCH_MODE} (1 = the first bending mode) "
                          f"or \"{FIRST_UNOBSERVED}\", got {value!r}")
    return tuple(value)


def bryson_weight(maximum) -> np.ndarray:
    """Bryson's rule: the weight of a variable is 1 / (its maximum acceptable value)^2."""
    m = np.asarray(maximum, dtype=float)
    return 1.0 / m ** 2
