"""The AMB actuators: force law (1) with saturation and leakage, linearisation (2), current loop (3).

One radial bearing axis is a pair of opposite electromagnets in differential driving mode: the
bias current ``i0`` flows in both coils, the control current ``i_c`` adds to the coil of the "+"
magnet and subtracts from the opposite one. ``x`` is the rotor displacement toward the "+" magnet,
so its air gap is ``x0 - x`` and the opposite one is ``x0 + x``.

Magnetic circuit of one electromagnet (a pole pair: two air gaps in series)::

    N i = 2 s B / mu0 + l_fe H(B_fe),       B_fe = kappa(s) B A / A_fe,   kappa(s) = 1 + lambda s / x0

``B`` is the air-gap flux density at gap ``s``; the slot leakage permeance lies in parallel with the
air gaps, so the iron carries ``kappa`` times the gap flux (``lambda`` = leakage/gap flux at the
centred rotor, growing with the gap). ``H(B)`` is the inverse of a Froehlich-Kennelly curve
``B = mu0 H + J_s H / (a + |H|)`` (saturation polarisation ``J_s`` = B_sat, initial relative
permeability ``1 + J_s/(mu0 a)``); it is odd, increasing and convex for B > 0, so the flux is the
unique root, found by Newton's method from the ideal-iron value (monotone convergence). The force
of one magnet is ``nu cos(zeta) A B^2 / mu0`` (two poles, each at the angle ``zeta``); with ideal
iron (``iron_model = "ideal"``) this is exactly eq. (1).

Coil currents are clamped at zero (unipolar amplifiers), which also makes ``F`` strictly
increasing in ``i_c`` for every position.

>>> act = load_actuator()
>>> round(float(act.force(0.0, 0.0)), 9)
0.0
>>> bool(act.force(act.base_current_a, 0.0) == act.force_1pu_n)
True
>>> f = act.force(1.5, 1e-4)
>>> round(float(act.inverse_current(f, 1e-4)), 9)
1.5
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy import optimize

from gen.config import CONFIG_DIR, ConfigError, Table, load_toml

MU0 = 4e-7 * math.pi  # permeability of vacuum (H/m), the conventional value
DEFAULT_CONFIG = CONFIG_DIR / "actuator.toml"
DISTURBANCE_PU = 0.6  # the paper's step disturbance (section VII): the lift must leave room for it


@dataclass(frozen=True)
class ActuatorParameters:
    """The validated contents of ``config/actuator.toml`` (SI units)."""

    rotor_mass_kg: float
    radial_bearings: int
    gravity_m_s2: float
    air_gap_m: float
    touchdown_clearance_m: float
    pole_area_m2: float
    pole_angle_deg: float
    turns: float
    leakage_factor: float
    slot_leakage_ratio: float
    iron_model: str
    iron_path_length_m: float
    iron_area_m2: float
    saturation_polarisation_t: float
    initial_relative_permeability: float
    bias_current_a: float
    max_control_current_a: float
    inductance_h: float
    resistance_ohm: float
    proportional_gain_v_per_a: float
    modulation_delay_s: float
    position_range_pu: tuple[float, float]
    force_range_pu: tuple[float, float]
    sum_of_areas_breakpoints: tuple[int, int]
    quadratic_pieces: tuple[int, int]
    fit_samples_per_piece: int
    node_current_limit_pu: float

    def as_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def _range_pu(t: Table, key: str, limit: float, why: str) -> tuple[float, float]:
    lo, hi = t.numbers(key, length=2)
    if not lo < hi:
        raise ConfigError(t.path, t.field(key), f"must be [lo, hi] with lo < hi, got [{lo:g}, {hi:g}]")
    if lo < -limit or hi > limit:
        raise ConfigError(t.path, t.field(key), f"[{lo:g}, {hi:g}] exceeds +-{limit:g} pu ({why})")
    return lo, hi


# Largest table axis: the tables are computed point by point (a Newton solve each), so a typo like
# 30000000 would run for hours; the HDL tables are 30 x 50 and 30 x 30 (Table III).
MAX_TABLE_AXIS = 256


def _pair_of_integers(t: Table, key: str, lo: int, hi: int = MAX_TABLE_AXIS) -> tuple[int, int]:
    if not t.has(key):
        raise ConfigError(t.path, t.field(key), "missing pair of integers (add it)")
    v = t.data[key]
    if (not isinstance(v, list) or len(v) != 2
            or any(isinstance(n, bool) or not isinstance(n, int) for n in v)):
        raise ConfigError(t.path, t.field(key), f"must be a pair of integers [position, force], got {v!r}")
    if min(v) < lo or max(v) > hi:
        raise ConfigError(t.path, t.field(key), f"entries must be in [{lo}, {hi}], got {v}")
    return int(v[0]), int(v[1])


# Every key of config/actuator.toml, by table: any other key is a typo (ConfigError, Table.only_known).
ACTUATOR_KEYS = {
    "rotor_load": ("radial_bearings", "gravity_m_s2"),
    "geometry": ("air_gap_m", "touchdown_clearance_m", "pole_area_m2", "pole_angle_deg", "turns"),
    "magnetic": ("leakage_factor", "slot_leakage_ratio", "iron_model", "iron_path_length_m", "iron_area_m2",
                 "saturation_polarisation_t", "initial_relative_permeability"),
    "currents": ("bias_current_a", "max_control_current_a"),
    "current_loop": ("inductance_h", "resistance_ohm", "proportional_gain_v_per_a", "modulation_delay_s"),
    "tables": ("position_range_pu", "force_range_pu", "sum_of_areas_breakpoints", "quadratic_pieces",
               "fit_samples_per_piece", "node_current_limit_pu"),
}


def _parse(path: Path, rotor_mass_kg: float) -> ActuatorParameters:
    root = Table(load_toml(path), path).only_known(tuple(ACTUATOR_KEYS))
    if root.has("rotor_load") and "rotor_mass_kg" in root.table("rotor_load").data:
        raise ConfigError(path, "rotor_load.rotor_mass_kg", "the rotor mass is the rotor model's (rotor.toml); "
                          "remove it here")
    load, geo, mag = (root.table(k).only_known(ACTUATOR_KEYS[k]) for k in ("rotor_load", "geometry", "magnetic"))
    cur, loop, tab = (root.table(k).only_known(ACTUATOR_KEYS[k]) for k in ("currents", "current_loop", "tables"))

    air_gap = geo.number("air_gap_m", positive=True, hi=0.01)
    clearance = geo.number("touchdown_clearance_m", positive=True)
    if clearance >= air_gap:
        raise ConfigError(path, geo.field("touchdown_clearance_m"),
                          f"{clearance:g} m must be smaller than the air gap {air_gap:g} m "
                          "(the touchdown bearings must stop the rotor before it hits the poles)")
    bias = cur.number("bias_current_a", positive=True)
    max_control = cur.number("max_control_current_a", positive=True)
    if max_control > bias:
        raise ConfigError(path, cur.field("max_control_current_a"),
                          f"{max_control:g} A exceeds the bias current {bias:g} A: with unipolar "
                          "amplifiers the weaker coil would need a negative current (lower it to <= i0)")
    clearance_pu = clearance / air_gap
    p = ActuatorParameters(
        rotor_mass_kg=rotor_mass_kg,
        radial_bearings=load.integer("radial_bearings", lo=1),
        gravity_m_s2=load.number("gravity_m_s2", nonnegative=True),
        air_gap_m=air_gap,
        touchdown_clearance_m=clearance,
        pole_area_m2=geo.number("pole_area_m2", positive=True),
        pole_angle_deg=geo.number("pole_angle_deg", lo=0.0, hi=80.0),
        turns=geo.number("turns", positive=True),
        leakage_factor=mag.number("leakage_factor", positive=True, hi=1.0),
        slot_leakage_ratio=mag.number("slot_leakage_ratio", nonnegative=True, hi=2.0),
        iron_model=mag.string("iron_model", choices=("saturating", "ideal")),
        iron_path_length_m=mag.number("iron_path_length_m", positive=True),
        iron_area_m2=mag.number("iron_area_m2", positive=True),
        saturation_polarisation_t=mag.number("saturation_polarisation_t", positive=True, hi=3.0),
        initial_relative_permeability=mag.number("initial_relative_permeability", lo=2.0),
        bias_current_a=bias,
        max_control_current_a=max_control,
        inductance_h=loop.number("inductance_h", positive=True),
        resistance_ohm=loop.number("resistance_ohm", nonnegative=True),
        proportional_gain_v_per_a=loop.number("proportional_gain_v_per_a", positive=True),
        modulation_delay_s=loop.number("modulation_delay_s", positive=True),
        position_range_pu=_range_pu(tab, "position_range_pu", clearance_pu,
                                    "the rotor cannot leave the touchdown clearance"),
        force_range_pu=_range_pu(tab, "force_range_pu", 2.0, "forces beyond 2 pu are far outside any operating range"),
        sum_of_areas_breakpoints=_pair_of_integers(tab, "sum_of_areas_breakpoints", 2),
        quadratic_pieces=_pair_of_integers(tab, "quadratic_pieces", 1),
        fit_samples_per_piece=tab.integer("fit_samples_per_piece", lo=3, hi=64),
        # below 2: the table values must fit the Q1.22 variable format of the HDL
        node_current_limit_pu=tab.number("node_current_limit_pu", lo=1.0, hi=1.9),
    )
    return p


def rotor_config_for(path: Path) -> Path:
    """The rotor model an actuator config belongs to: rotor.toml in the same folder, else (an
    actuator.toml on its own, as the tests write them) the project's config/rotor.toml."""
    here = Path(path).parent / "rotor.toml"
    return here if here.is_file() else DEFAULT_CONFIG.parent / "rotor.toml"


def load_actuator(path: Path | str = DEFAULT_CONFIG, rotor_mass_kg: float | None = None) -> "Actuator":
    """Read and validate an actuator config; ConfigError (one line, names the field) if it is bad.

    The rotor mass (the weight each bearing lifts) is the rotor model's, ``rotor_mass_kg`` or that
    of :func:`rotor_config_for`'s rotor.toml: never a number of actuator.toml."""
    path = Path(path)
    if rotor_mass_kg is None:
        from gen.rotor import load_rotor
        rotor_mass_kg = load_rotor(rotor_config_for(path)).mass_kg
    act = Actuator(_parse(path, rotor_mass_kg))
    # Each value is in range, yet extreme ones together can overflow the force law (a NaN would
    # also slip through the lift check below, NaN <= x being false).
    for what, value in (("1 pu force (N)", act.force_1pu_n), ("current stiffness k_i (N/A)", act.current_stiffness),
                        ("position stiffness k_x (N/m)", act.position_stiffness)):
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(path, "geometry, magnetic, currents",
                              f"the {what} of these values is {value:g}, not a finite positive number: "
                              "one of them is far outside an AMB's range")
    if not all(np.all(np.isfinite(m)) for m in act.current_loop(True)):
        raise ConfigError(path, "current_loop", "the current loop (3) is not finite: inductance, gains or "
                          "modulation delay are far outside a current amplifier's range")
    px, pf = act.params.quadratic_pieces
    samples = px * pf * act.params.fit_samples_per_piece ** 2
    if samples > 1_000_000:
        raise ConfigError(path, "tables.quadratic_pieces", f"{px} x {pf} pieces x {act.params.fit_samples_per_piece}^2 "
                          f"samples = {samples} inverse-law solves (at most 1e6, ~15 s); use fewer pieces or samples")
    if act.force_1pu_n <= act.weight_per_bearing_n:
        raise ConfigError(path, "currents.max_control_current_a",
                          f"1 pu force {act.force_1pu_n:.1f} N cannot lift the rotor's share "
                          f"{act.weight_per_bearing_n:.1f} N per bearing (raise currents, turns or pole area)")
    return act


class Actuator:
    """One axis of a radial bearing: nonlinear force law, its inverse, linearisation, current loop."""

    def __init__(self, params: ActuatorParameters):
        self.params = p = params
        self.saturating = p.iron_model == "saturating"
        self.base_position_m = p.air_gap_m          # x0: 1 pu position
        self.base_current_a = p.max_control_current_a  # i_c,max: 1 pu current
        self.bias_current_a = p.bias_current_a      # i0
        self.touchdown_clearance_m = p.touchdown_clearance_m
        self.position_range_pu = p.position_range_pu
        self.force_range_pu = p.force_range_pu
        # force of one magnet = _force_factor * B^2 (two poles at the angle zeta)
        self._force_factor = p.leakage_factor * math.cos(math.radians(p.pole_angle_deg)) * p.pole_area_m2 / MU0
        # knee field a of the Froehlich-Kennelly curve from the initial relative permeability
        self._knee_field = p.saturation_polarisation_t / (MU0 * (p.initial_relative_permeability - 1.0))
        # 1 pu force: toward one magnet, centred rotor, maximum control current (docs/architecture.md, "Number formats")
        self.force_1pu_n = float(self.force(self.base_current_a, 0.0))
        k_i, k_x = self.stiffness(0.0, 0.0)
        self.current_stiffness = float(k_i)   # k_i, eq. (2) (N/A), nonlinear law at x = 0, i_c = 0
        self.position_stiffness = float(k_x)  # k_x, eq. (2) (N/m)

    # ----------------------------------------------------------------- variants
    def with_iron_model(self, iron_model: str) -> "Actuator":
        """The same actuator with ``"ideal"`` (eq. (1) exactly) or ``"saturating"`` iron."""
        if iron_model not in ("saturating", "ideal"):
            raise ValueError(f"iron_model must be 'saturating' or 'ideal', got {iron_model!r}")
        return Actuator(replace(self.params, iron_model=iron_model))

    # ------------------------------------------------------------- iron B-H curve
    def iron_field(self, b):
        """H (A/m) of the iron at flux density ``b`` (T): inverse Froehlich-Kennelly curve, odd in b.

        >>> act = load_actuator()
        >>> h = act.iron_field(1.5)
        >>> round(float(MU0 * h + 1.8 * h / (act._knee_field + h)), 12)
        1.5
        """
        b = np.asarray(b, dtype=float)
        mag = np.abs(b)
        a, js = self._knee_field, self.params.saturation_polarisation_t
        # mu0 H^2 + p H - a B = 0 with p = mu0 a + J_s - B; both forms of the root, each used where
        # it does not cancel
        p = MU0 * a + js - mag
        root = np.sqrt(p * p + 4.0 * MU0 * a * mag)
        with np.errstate(divide="ignore", invalid="ignore"):
            h_pos = np.where(p >= 0.0, 2.0 * a * mag / np.where(p + root > 0, p + root, 1.0),
                             (root - p) / (2.0 * MU0))
        return np.sign(b) * h_pos

    def iron_field_slope(self, b):
        """dH/dB of the iron (A/(m T)) at flux density ``b``."""
        h = np.abs(self.iron_field(b))
        a, js = self._knee_field, self.params.saturation_polarisation_t
        return 1.0 / (MU0 + js * a / (a + h) ** 2)

    # ----------------------------------------------------------- one electromagnet
    def _leakage(self, gap):
        """kappa(s): iron flux / air-gap flux, times A/A_fe (the iron flux density per gap tesla)."""
        p = self.params
        return (1.0 + p.slot_leakage_ratio * gap / p.air_gap_m) * p.pole_area_m2 / p.iron_area_m2

    def gap_flux_density(self, coil_current, gap):
        """Air-gap flux density B (T) of one electromagnet, coil current >= 0 (A), air gap ``gap`` (m).

        Solves ``2 s B / mu0 + l_fe H(kappa B) = N i`` by Newton's method from the ideal-iron flux
        (g is increasing and convex for B >= 0, so the iterates fall monotonically to the root).
        """
        p = self.params
        i, s = np.broadcast_arrays(np.asarray(coil_current, float), np.asarray(gap, float))
        mmf = p.turns * i
        gap_term = 2.0 * s / MU0
        b = mmf / gap_term
        if not self.saturating:
            return b
        kappa = self._leakage(s)
        for _ in range(100):
            g = gap_term * b + p.iron_path_length_m * self.iron_field(kappa * b) - mmf
            dg = gap_term + p.iron_path_length_m * self.iron_field_slope(kappa * b) * kappa
            step = g / dg
            b = b - step
            if np.all(np.abs(step) <= 1e-15 * np.maximum(1.0, np.abs(b))):
                break
        return b

    def _flux_derivatives(self, b, gap):
        """(dB/di, dB/ds) of one electromagnet at its solved flux density ``b`` (implicit function)."""
        p = self.params
        gap_term = 2.0 * gap / MU0
        if not self.saturating:
            return p.turns / gap_term, -b / gap
        kappa = self._leakage(gap)
        hs = self.iron_field_slope(kappa * b)
        dg_db = gap_term + p.iron_path_length_m * hs * kappa
        dkappa_ds = p.slot_leakage_ratio / p.air_gap_m * p.pole_area_m2 / p.iron_area_m2
        dg_ds = 2.0 * b / MU0 + p.iron_path_length_m * hs * dkappa_ds * b
        return p.turns / dg_db, -dg_ds / dg_db

    def _coil_currents(self, i_c):
        i0 = self.bias_current_a
        return np.maximum(i0 + i_c, 0.0), np.maximum(i0 - i_c, 0.0)

    def _magnets(self, i_c, x):
        """Coil currents, air gaps (m) and gap flux densities (T) of the "+" and the "-" magnet."""
        i_plus, i_minus = self._coil_currents(i_c)
        gap_plus, gap_minus = self.base_position_m - x, self.base_position_m + x
        return (i_plus, i_minus, gap_plus, gap_minus,
                self.gap_flux_density(i_plus, gap_plus), self.gap_flux_density(i_minus, gap_minus))

    def _check_position(self, x):
        if np.any(~np.isfinite(x)) or np.any(np.abs(x) >= self.base_position_m):
            bad = x[~(np.abs(x) < self.base_position_m)].ravel()[0]
            raise ValueError(f"rotor position {bad:g} m is outside the air gap (|x| < {self.base_position_m:g} m)")

    # ------------------------------------------------------------------ force law
    def force(self, i_c, x):
        """Bearing force (N) toward the "+" magnet for control current ``i_c`` (A) at position ``x`` (m)."""
        i_c, x = np.broadcast_arrays(np.asarray(i_c, float), np.asarray(x, float))
        self._check_position(x)
        *_, b_plus, b_minus = self._magnets(i_c, x)
        return self._force_factor * (b_plus ** 2 - b_minus ** 2)

    def _force_and_slope(self, i_c, x):
        """(F, dF/di_c) for the inverse's Newton steps."""
        i_plus, i_minus, gap_plus, gap_minus, b_plus, b_minus = self._magnets(i_c, x)
        dbp_di, _ = self._flux_derivatives(b_plus, gap_plus)
        dbm_di, _ = self._flux_derivatives(b_minus, gap_minus)
        slope = 2.0 * self._force_factor * (b_plus * dbp_di * (i_plus > 0) + b_minus * dbm_di * (i_minus > 0))
        return self._force_factor * (b_plus ** 2 - b_minus ** 2), slope

    def stiffness(self, i_c, x):
        """Local (dF/di_c in N/A, dF/dx in N/m) of the nonlinear law, vectorised."""
        i_c, x = np.broadcast_arrays(np.asarray(i_c, float), np.asarray(x, float))
        self._check_position(x)
        i_plus, i_minus, gap_plus, gap_minus, b_plus, b_minus = self._magnets(i_c, x)
        dbp_di, dbp_ds = self._flux_derivatives(b_plus, gap_plus)
        dbm_di, dbm_ds = self._flux_derivatives(b_minus, gap_minus)
        c = 2.0 * self._force_factor
        k_i = c * (b_plus * dbp_di * (i_plus > 0) + b_minus * dbm_di * (i_minus > 0))
        k_x = -c * (b_plus * dbp_ds + b_minus * dbm_ds)   # ds+/dx = -1, ds-/dx = +1
        return k_i, k_x

    def ideal_force(self, i_c, x):
        """Eq. (1) as printed (no saturation, the paper's leakage factor nu), in N."""
        p = self.params
        i_c, x = np.broadcast_arrays(np.asarray(i_c, float), np.asarray(x, float))
        x0, i0 = self.base_position_m, self.bias_current_a
        k = 0.25 * p.leakage_factor * MU0 * p.turns ** 2 * p.pole_area_m2 * math.cos(math.radians(p.pole_angle_deg))
        return k * (((i0 + i_c) / (x0 - x)) ** 2 - ((i0 - i_c) / (x0 + x)) ** 2)

    @property
    def ideal_current_stiffness(self) -> float:
        """k_i of eq. (1) in closed form: nu mu0 N^2 A cos(zeta) i0 / x0^2 (N/A)."""
        p = self.params
        return (p.leakage_factor * MU0 * p.turns ** 2 * p.pole_area_m2 * math.cos(math.radians(p.pole_angle_deg))
                * self.bias_current_a / self.base_position_m ** 2)

    @property
    def ideal_position_stiffness(self) -> float:
        """k_x of eq. (1) in closed form: nu mu0 N^2 A cos(zeta) i0^2 / x0^3 (N/m)."""
        return self.ideal_current_stiffness * self.bias_current_a / self.base_position_m

    # ------------------------------------------------------------------ inverse
    def force_limits(self, x):
        """(F at -i_c,max, F at +i_c,max) in N at position ``x`` (m): the attainable force interval."""
        x = np.asarray(x, float)
        return self.force(-self.base_current_a, x), self.force(self.base_current_a, x)

    def attainable(self, f, x):
        """True where force ``f`` (N) is attainable at ``x`` (m) with |i_c| <= i_c,max."""
        f, x = np.broadcast_arrays(np.asarray(f, float), np.asarray(x, float))
        f_lo, f_hi = self.force_limits(x)
        return (f >= f_lo) & (f <= f_hi)

    def inverse_current(self, f, x, limit_a: float | None = None):
        """Control current (A) that gives force ``f`` (N) at ``x`` (m); clamped to +-i_c,max.

        Exact to round-off: a Newton iteration on ``F(i_c, x) - f`` kept inside a bisection bracket
        (F is strictly increasing in i_c, so the root is unique). ``limit_a`` (default i_c,max)
        moves the clamp: a larger limit continues the law past the amplifier's range (the weak coil
        stays at 0 A), for extrapolation only.
        """
        f, x = np.broadcast_arrays(np.asarray(f, float), np.asarray(x, float))
        if np.any(~np.isfinite(f)):
            raise ValueError("force must be finite")
        self._check_position(x)
        i_max = self.base_current_a if limit_a is None else float(limit_a)
        f_lo, f_hi = self.force(-i_max, x), self.force(i_max, x)
        above, below = f >= f_hi, f <= f_lo
        inside = ~(above | below)
        i_c = np.where(above, i_max, -i_max)
        if np.any(inside):
            i_c[inside] = self._inverse_inside(f[inside], x[inside], i_max)
        return i_c

    def _inverse_inside(self, f, x, i_max):
        """Root of F(i_c, x) = f in (-i_max, i_max): safeguarded Newton, fixed tolerances."""
        lo = np.full(f.shape, -i_max)
        hi = np.full(f.shape, i_max)
        i_c = np.clip(f / self.current_stiffness, -i_max, i_max)
        tol = 1e-12 * self.force_1pu_n
        for _ in range(100):
            force, slope = self._force_and_slope(i_c, x)
            r = force - f
            done = np.abs(r) <= tol
            if np.all(done):
                break
            hi = np.where(r > 0, i_c, hi)
            lo = np.where(r < 0, i_c, lo)
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = i_c - r / slope
            ok = np.isfinite(newton) & (newton >= lo) & (newton <= hi)
            i_c = np.where(done, i_c, np.where(ok, newton, 0.5 * (lo + hi)))
        return i_c
        return i_c

    # ------------------------------------------------------------------ per-unit
    def force_pu(self, i_pu, x_pu):
        """Force in pu of ``force_1pu_n`` for current ``i_pu`` (of i_c,max) and position ``x_pu`` (of x0)."""
        return self.force(np.asarray(i_pu, float) * self.base_current_a,
                          np.asarray(x_pu, float) * self.base_position_m) / self.force_1pu_n

    def inverse_current_pu(self, f_pu, x_pu, limit_pu: float | None = None):
        """Control current in pu (clamped to +-1, or +-``limit_pu``) for force ``f_pu`` at ``x_pu`` (pu)."""
        limit_a = None if limit_pu is None else float(limit_pu) * self.base_current_a
        return self.inverse_current(np.asarray(f_pu, float) * self.force_1pu_n,
                                    np.asarray(x_pu, float) * self.base_position_m,
                                    limit_a=limit_a) / self.base_current_a

    def attainable_pu(self, f_pu, x_pu):
        return self.attainable(np.asarray(f_pu, float) * self.force_1pu_n,
                               np.asarray(x_pu, float) * self.base_position_m)

    def operating_points(self, n: int = 301):
        """A dense uniform n x n grid over the operating range, flattened: (f_pu, x_pu, attainable).

        The interpolators' accuracy gates evaluate ``F(i_interp(F, x), x) - F`` on the attainable
        points of this grid.
        """
        if n < 2:
            raise ValueError("operating_points needs n >= 2")
        x_pu, f_pu = np.meshgrid(np.linspace(*self.position_range_pu, n),
                                 np.linspace(*self.force_range_pu, n), indexing="ij")
        x_pu, f_pu = x_pu.ravel(), f_pu.ravel()
        return f_pu, x_pu, self.attainable_pu(f_pu, x_pu)

    # ------------------------------------------------------------------ load
    @property
    def weight_per_bearing_n(self) -> float:
        p = self.params
        return p.rotor_mass_kg * p.gravity_m_s2 / p.radial_bearings

    @property
    def lift_margin_pu(self) -> float:
        """1 pu minus the weight share minus the paper's 0.6 pu disturbance (> 0: the bearing copes)."""
        return 1.0 - self.weight_per_bearing_n / self.force_1pu_n - DISTURBANCE_PU

    # ------------------------------------------------------------------ current loop, eq. (3)
    def current_loop(self, delay: bool = False):
        """Continuous state space (A, B, C, D) of one axis' closed current loop, i_ref -> i_m (SI).

        Without delay: T(s) = Gp / (sL + R + Gp), eq. (3), state i_m. With ``delay=True`` the
        modulation delay T_d acts as a first-order lag 1/(1 + s T_d) on the coil voltage inside the
        loop (states [i_m (A), u (V)]): T(s) = Gp / ((sL + R)(1 + s T_d) + Gp); same DC gain.
        """
        p = self.params
        L, R, gp, td = p.inductance_h, p.resistance_ohm, p.proportional_gain_v_per_a, p.modulation_delay_s
        if not delay:
            return (np.array([[-(R + gp) / L]]), np.array([[gp / L]]),
                    np.array([[1.0]]), np.array([[0.0]]))
        a = np.array([[-R / L, 1.0 / L],
                      [-gp / td, -1.0 / td]])
        b = np.array([[0.0], [gp / td]])
        return a, b, np.array([[1.0, 0.0]]), np.array([[0.0]])

    @property
    def current_loop_dc_gain(self) -> float:
        p = self.params
        return p.proportional_gain_v_per_a / (p.resistance_ohm + p.proportional_gain_v_per_a)

    def current_loop_response(self, freq_hz, delay: bool = False):
        """Complex frequency response T(j 2 pi f) of the current loop."""
        a, b, c, d = self.current_loop(delay)
        freq = np.atleast_1d(np.asarray(freq_hz, float))
        out = np.empty(freq.shape, complex)
        eye = np.eye(a.shape[0])
        for n, f in enumerate(freq):
            out[n] = (c @ np.linalg.solve(2j * math.pi * f * eye - a, b) + d)[0, 0]
        return out

    def current_loop_bandwidth_hz(self, delay: bool = False) -> float:
        """-3 dB frequency (Hz) of |T| relative to its DC gain."""
        p = self.params
        if not delay:
            return (p.resistance_ohm + p.proportional_gain_v_per_a) / (2.0 * math.pi * p.inductance_h)
        target = self.current_loop_dc_gain / math.sqrt(2.0)
        fn = lambda f: abs(self.current_loop_response(f, True)[0]) - target  # noqa: E731
        hi = self.current_loop_bandwidth_hz(False)
        while fn(hi) > 0:
            hi *= 2.0
        return float(optimize.brentq(fn, 1e-3, hi, xtol=1e-9, rtol=1e-12))
