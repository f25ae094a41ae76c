"""Finite-element model of the flexible AMB rotor (paper, sections III-IV).

The rotor is a chain of 8-DOF Timoshenko beam elements (shear deformation, rotary inertia,
gyroscopic matrix) with 4-DOF rigid discs (couplings, sensor target rings) at nodes. The assembled
matrices give the equations of motion (4)

    M q'' + (C + Omega G) q' + K q = F(t)

with ``G`` multiplying the spin speed Omega (rad/s, about +z). Free-free modes solve (5),
``(K - w_k^2 M) phi_k = 0``, and :meth:`RotorModel.modal_reduction` builds the modal model (6)-(8).

Degrees of freedom (``q``), four a node, node ``n`` (1-based) at ``4 (n - 1)`` + offset:

* ``x`` (+0), ``y`` (+1): lateral displacements (m) of the centre line;
* ``rot_x`` (+2), ``rot_y`` (+3): right-handed rotations (rad) of the cross-section about +x and
  +y. For small slopes (and no shear) ``rot_y = +dx/dz`` and ``rot_x = -dy/dz``.

The x-z plane is spanned by (x, rot_y), the y-z plane by (y, rot_x); M and K never couple them,
G does.

Config (``config/rotor.toml``): sections along z, each of one or more concentric layers (outer and
inner diameter, material) acting in parallel, discs at nodes, named stations, modal damping.
Any number in a section, layer, disc or material may instead name an entry of ``[parameters]``;
a parameter marked ``fit = true`` is an unknown that :mod:`gen.rotor_fit` calibrates against the
paper's totals and frequencies when the rotor is loaded.

>>> m, g, k = timoshenko_element(0.1, bending_stiffness=1e5, shear_stiffness=1e8,
...                              mass_per_length=10.0, rotary_inertia_per_length=1e-3,
...                              polar_inertia_per_length=2e-3)
>>> bool(np.allclose(m, m.T)), bool(np.allclose(g, -g.T)), bool(np.allclose(k, k.T))
(True, True, True)
>>> t = (np.arange(8) % 4 == 0).astype(float)      # rigid translation in x
>>> round(float(t @ m @ t), 9)                      # the element's mass: 10 kg/m x 0.1 m
1.0
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg

from gen.config import ConfigError, Table, load_toml

DOF_PER_NODE = 4
DIRECTIONS = {"x": 0, "y": 1, "rot_x": 2, "rot_y": 3}
# [fit] targets of rotor.toml: totals (mass, inertias about the centre of mass, length, largest
# shaft diameter) and free-free bending frequencies, computed and measured.
FIT_TOTALS = ("mass_kg", "ip_kgm2", "id_kgm2", "length_mm", "largest_diameter_mm")
FIT_FREQUENCIES = ("frequencies_calculated_hz", "frequencies_measured_hz")
REQUIRED_STATIONS = ("sensor_a", "bearing_a", "bearing_b", "sensor_b")
MM = 1e-3
GPA = 1e9
# A node and a z position closer than this are the same place (m).
Z_TOL_M = 1e-9

# Gauss-Legendre points on [0, 1]: 4 points integrate the degree-6 products of the cubic shape
# functions exactly.
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)
_GAUSS_X = 0.5 * (_GAUSS_X + 1.0)
_GAUSS_W = 0.5 * _GAUSS_W


# --------------------------------------------------------------------------------------------
# Cross-sections and elements
# --------------------------------------------------------------------------------------------

def shear_coefficient(poisson_ratio: float, inner_over_outer: float) -> float:
    """Timoshenko shear coefficient of a solid or hollow circular section (Cowper 1966).

    kappa = 6 (1 + nu) (1 + m^2)^2 / ((7 + 6 nu) (1 + m^2)^2 + (20 + 12 nu) m^2), m = ID / OD.

    >>> round(shear_coefficient(0.3, 0.0), 4)        # solid: 6 (1 + nu) / (7 + 6 nu)
    0.8864
    >>> round(shear_coefficient(0.3, 0.999), 4)      # thin tube: 2 (1 + nu) / (4 + 3 nu)
    0.5306
    """
    nu, m2 = poisson_ratio, inner_over_outer ** 2
    a = (1.0 + m2) ** 2
    return 6.0 * (1.0 + nu) * a / ((7.0 + 6.0 * nu) * a + (20.0 + 12.0 * nu) * m2)


@dataclass(frozen=True)
class Material:
    """Table I: modulus of elasticity E, shear modulus G, Poisson's ratio; density assumed."""

    name: str
    youngs_modulus_pa: float
    shear_modulus_pa: float
    poisson_ratio: float
    density_kgm3: float


@dataclass(frozen=True)
class Layer:
    """One concentric ring (or the solid core when the inner diameter is 0) of a section."""

    outer_diameter_m: float
    inner_diameter_m: float
    material: Material

    @property
    def area_m2(self) -> float:
        return math.pi / 4.0 * (self.outer_diameter_m ** 2 - self.inner_diameter_m ** 2)

    @property
    def second_moment_m4(self) -> float:
        """Area moment of inertia about a diameter, I = pi (OD^4 - ID^4) / 64."""
        return math.pi / 64.0 * (self.outer_diameter_m ** 4 - self.inner_diameter_m ** 4)

    @property
    def shear_coefficient(self) -> float:
        return shear_coefficient(self.material.poisson_ratio, self.inner_diameter_m / self.outer_diameter_m)


@dataclass(frozen=True)
class Section:
    """A stretch of the rotor with a constant cross-section; its layers act in parallel."""

    name: str
    z_from_m: float
    z_to_m: float
    layers: tuple[Layer, ...]
    n_elements: int

    @property
    def length_m(self) -> float:
        return self.z_to_m - self.z_from_m

    @property
    def bending_stiffness(self) -> float:
        """EI (N m^2), the sum over the layers."""
        return sum(l.material.youngs_modulus_pa * l.second_moment_m4 for l in self.layers)

    @property
    def shear_stiffness(self) -> float:
        """kappa G A (N), the sum over the layers."""
        return sum(l.shear_coefficient * l.material.shear_modulus_pa * l.area_m2 for l in self.layers)

    @property
    def mass_per_length(self) -> float:
        """rho A (kg/m)."""
        return sum(l.material.density_kgm3 * l.area_m2 for l in self.layers)

    @property
    def rotary_inertia_per_length(self) -> float:
        """rho I (kg m): diametral mass moment of inertia per length."""
        return sum(l.material.density_kgm3 * l.second_moment_m4 for l in self.layers)

    @property
    def polar_inertia_per_length(self) -> float:
        """rho J = 2 rho I (kg m): polar mass moment of inertia per length."""
        return 2.0 * self.rotary_inertia_per_length

    @property
    def outer_diameter_m(self) -> float:
        return max(l.outer_diameter_m for l in self.layers)


@dataclass(frozen=True)
class Disc:
    """A rigid disc at a node: mass, polar (Ip) and diametral (Id) moments of inertia."""

    name: str
    z_m: float
    mass_kg: float
    ip_kgm2: float
    id_kgm2: float
    field_path: str = "discs"   # where the config defines it, for error messages


def _plane_shape_functions(length: float, shear_flexibility: float, s: np.ndarray):
    """Shape functions of one bending plane of a Timoshenko element at points ``s`` in [0, 1].

    Local DOFs (w1, phi1, w2, phi2): displacement w and cross-section rotation phi (phi = dw/dz
    without shear). The interpolation is the static solution of the Timoshenko beam ("interdependent
    interpolation"): w cubic, phi quadratic, constant shear strain gamma = w' - phi. With
    shear_flexibility = EI / (kappa G A) (m^2):
    w = a0 + a1 z + a2 z^2 + a3 z^3, phi = a1 + 2 a2 z + 3 a3 z^2 + 6 a3 EI/(kappa G A).

    Returns (N_w, N_phi, B_bend = dphi/dz, B_shear = gamma), each (len(s), 4); B_shear is constant.
    """
    L, r = length, shear_flexibility
    h = np.array([[1.0, 0.0, 0.0, 0.0],
                  [0.0, 1.0, 0.0, 6.0 * r],
                  [1.0, L, L ** 2, L ** 3],
                  [0.0, 1.0, 2.0 * L, 3.0 * L ** 2 + 6.0 * r]])
    hinv = np.linalg.inv(h)
    z = s * L
    one, zero = np.ones_like(z), np.zeros_like(z)
    pw = np.stack([one, z, z ** 2, z ** 3], axis=1)
    pphi = np.stack([zero, one, 2.0 * z, 3.0 * z ** 2 + 6.0 * r], axis=1)
    pbend = np.stack([zero, zero, 2.0 * one, 6.0 * z], axis=1)
    pshear = np.stack([zero, zero, zero, -6.0 * r * one], axis=1)
    return pw @ hinv, pphi @ hinv, pbend @ hinv, pshear @ hinv


# Local plane DOFs (w1, phi1, w2, phi2) -> element DOFs (x1, y1, rot_x1, rot_y1, x2, ...), with sign.
# x-z plane: w = x, phi = rot_y.  y-z plane: w = y, phi = dy/dz = -rot_x.
_PLANE_X_DOFS, _PLANE_X_SIGN = np.array([0, 3, 4, 7]), np.array([1.0, 1.0, 1.0, 1.0])
_PLANE_Y_DOFS, _PLANE_Y_SIGN = np.array([1, 2, 5, 6]), np.array([1.0, -1.0, 1.0, -1.0])


def timoshenko_element(length: float, *, bending_stiffness: float, shear_stiffness: float,
                       mass_per_length: float, rotary_inertia_per_length: float,
                       polar_inertia_per_length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, gyroscopic and stiffness matrices (8 x 8) of a Timoshenko shaft element.

    Element DOFs: (x, y, rot_x, rot_y) of node 1, then of node 2 (see the module docstring).
    From the energies, with the interdependent shape functions of each plane:

    * K: bending int EI phi'^2 dz + shear int kappa G A (w' - phi)^2 dz;
    * M: translation int rho A w^2 dz + rotary inertia int rho I phi^2 dz;
    * G: the spin term Omega int rho J rot_x' rot_y dz of the kinetic energy gives
      G = A - A^T with A = int rho J N_rot_x^T N_rot_y dz (a disc: Id rot_x'' + Ip Omega rot_y' = M_x).
    """
    if length <= 0:
        raise ValueError(f"element length must be positive, got {length}")
    if shear_stiffness <= 0:
        raise ValueError("element without shear stiffness (kappa G A = 0)")
    nw, nphi, bb, bs = _plane_shape_functions(length, bending_stiffness / shear_stiffness, _GAUSS_X)
    wl = _GAUSS_W * length
    m_plane = (mass_per_length * (nw.T * wl) @ nw + rotary_inertia_per_length * (nphi.T * wl) @ nphi)
    k_plane = bending_stiffness * (bb.T * wl) @ bb + shear_stiffness * (bs.T * wl) @ bs
    M = np.zeros((8, 8))
    K = np.zeros((8, 8))
    for dofs, sign in ((_PLANE_X_DOFS, _PLANE_X_SIGN), (_PLANE_Y_DOFS, _PLANE_Y_SIGN)):
        t = np.outer(sign, sign)
        M[np.ix_(dofs, dofs)] += t * m_plane
        K[np.ix_(dofs, dofs)] += t * k_plane
    # Rotation fields in element DOFs: rot_y = N_phi d_x, rot_x = -N_phi (sign * d_y).
    n_rot_y = np.zeros((len(_GAUSS_X), 8))
    n_rot_y[:, _PLANE_X_DOFS] = nphi * _PLANE_X_SIGN
    n_rot_x = np.zeros((len(_GAUSS_X), 8))
    n_rot_x[:, _PLANE_Y_DOFS] = -nphi * _PLANE_Y_SIGN
    a = polar_inertia_per_length * (n_rot_x.T * wl) @ n_rot_y
    G = a - a.T
    return M, G, K


def disc_matrices(mass_kg: float, ip_kgm2: float, id_kgm2: float) -> tuple[np.ndarray, np.ndarray]:
    """Mass and gyroscopic matrices (4 x 4) of a rigid disc, DOFs (x, y, rot_x, rot_y).

    Id rot_x'' + Ip Omega rot_y' = M_x and Id rot_y'' - Ip Omega rot_x' = M_y.

    >>> m, g = disc_matrices(2.0, 0.03, 0.02)
    >>> np.diag(m).tolist(), float(g[2, 3]), float(g[3, 2])
    ([2.0, 2.0, 0.02, 0.02], 0.03, -0.03)
    """
    M = np.diag([mass_kg, mass_kg, id_kgm2, id_kgm2])
    G = np.zeros((4, 4))
    G[2, 3] = ip_kgm2
    G[3, 2] = -ip_kgm2
    return M, G


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Unknown:
    """A ``[parameters]`` entry marked ``fit = true``: a value the calibration may move in [lo, hi]."""

    name: str
    value: float
    lo: float
    hi: float


@dataclass(frozen=True)
class RotorSpec:
    """Everything the config says, parameters resolved (with the fitted values when calibrated)."""

    path: str
    length_m: float
    sections: tuple[Section, ...]
    discs: tuple[Disc, ...]
    stations_config: tuple[tuple[str, int, float | None, str], ...]   # name, node, z (m) or None, field
    measured_damping: tuple[float, ...]       # bending modes 1.. (ratio, not %)
    higher_mode_damping: float                # ratio for bending modes above the measured ones
    unknowns: tuple[Unknown, ...]
    frequency_target: str                     # "calculated" | "measured": what the fit aims at
    parameters: dict = field(default_factory=dict)   # name -> value actually used
    # [fit] targets: what the rotor should have (totals, free-free frequencies), from a drawing, a
    # paper or a measurement; gen rotor compares with them and the calibration fits them.
    fit_targets: dict = field(default_factory=dict)
    fit_source: str = ""                      # [fit] source: where the targets come from (a heading)


class _Resolver:
    """Reads numbers that may be written as literals or as names of ``[parameters]`` entries."""

    def __init__(self, params: dict[str, float], path: str):
        self.params = params
        self.path = path
        self.used: set[str] = set()

    def number(self, t: Table, key: str, default: Any = ..., **checks) -> float:
        raw = t.data.get(key, None)
        if isinstance(raw, str):
            if raw not in self.params:
                known = ", ".join(sorted(self.params)) or "none"
                raise ConfigError(self.path, t.field(key),
                                  f"names parameter {raw!r}, which [parameters] does not define "
                                  f"(defined: {known}); add it or write a number")
            self.used.add(raw)
            value = self.params[raw]
            # Same checks, with the parameter named in the message.
            try:
                return Table({key: value}, self.path, t.prefix).number(key, **checks)
            except ConfigError as exc:
                raise ConfigError(self.path, t.field(key),
                                  f"parameter {raw!r} = {value:g}: {exc.problem}") from None
        return t.number(key, default, **checks)


def _only_known(t: Table, known: tuple[str, ...]) -> None:
    """Misspelt optional keys of rotor.toml (``fit``, ``id_mm``, ``z_mm``, ...): Table.only_known."""
    t.only_known(known)


def _read_parameters(root: Table, path: str, overrides: dict[str, float] | None):
    params: dict[str, float] = {}
    unknowns: list[Unknown] = []
    if not root.has("parameters"):
        return params, unknowns
    p = root.table("parameters")
    for name, raw in p.data.items():
        if isinstance(raw, dict):
            t = p.table(name)
            _only_known(t, ("value", "fit", "lo", "hi"))
            value = t.number("value")
            fit = t.data.get("fit", False)
            if not isinstance(fit, bool):
                raise ConfigError(path, t.field("fit"), f"must be true or false, got {fit!r}")
            if fit:
                lo = t.number("lo")
                hi = t.number("hi")
                if not lo < hi:
                    raise ConfigError(path, t.field("hi"), f"must be above lo = {lo:g}, got {hi:g}")
                if not lo <= value <= hi:
                    raise ConfigError(path, t.field("value"),
                                      f"start value {value:g} is outside [lo, hi] = [{lo:g}, {hi:g}]")
                unknowns.append(Unknown(name, value, lo, hi))
        else:
            value = p.number(name)
        params[name] = value
    if overrides:
        for name, value in overrides.items():
            if name not in params:
                raise ConfigError(path, f"parameters.{name}", "fitted parameter not in the config")
            params[name] = float(value)
    return params, unknowns


def _read_materials(root: Table, res: _Resolver) -> dict[str, Material]:
    mats = root.table("materials")
    out = {}
    for name in mats.data:
        t = mats.table(name)
        _only_known(t, ("youngs_modulus_gpa", "shear_modulus_gpa", "poisson_ratio", "density_kgm3"))
        out[name] = Material(
            name=name,
            youngs_modulus_pa=res.number(t, "youngs_modulus_gpa", nonnegative=True, hi=1e4) * GPA,
            shear_modulus_pa=res.number(t, "shear_modulus_gpa", nonnegative=True, hi=1e4) * GPA,
            poisson_ratio=res.number(t, "poisson_ratio", lo=-0.99, hi=0.4999),
            density_kgm3=res.number(t, "density_kgm3", positive=True, hi=1e5))
    if not out:
        raise ConfigError(res.path, "materials", "no materials defined (add e.g. [materials.steel])")
    return out


def _read_layer(t: Table, res: _Resolver, materials: dict[str, Material]) -> Layer:
    _only_known(t, ("od_mm", "id_mm", "material"))
    od = res.number(t, "od_mm", positive=True, hi=1e4) * MM
    idm = res.number(t, "id_mm", 0.0, nonnegative=True, hi=1e4) * MM
    if idm >= od:
        raise ConfigError(res.path, t.field("id_mm"),
                          f"inner diameter {idm / MM:g} mm must be below the outer {od / MM:g} mm")
    if not t.has("material"):
        raise ConfigError(res.path, t.field("material"),
                          f"missing material (one of: {', '.join(sorted(materials))})")
    name = t.string("material")
    if name not in materials:
        raise ConfigError(res.path, t.field("material"),
                          f"material {name!r} is not defined in [materials] "
                          f"(defined: {', '.join(sorted(materials))}); define it or fix the name")
    return Layer(od, idm, materials[name])


def _read_sections(root: Table, res: _Resolver, materials: dict[str, Material]) -> list[Section]:
    out = []
    for t in root.tables("sections"):
        _only_known(t, ("name", "z_from_mm", "z_to_mm", "elements", "layers"))
        name = t.string("name", t.prefix)
        z0 = res.number(t, "z_from_mm", nonnegative=True) * MM
        z1 = res.number(t, "z_to_mm", nonnegative=True) * MM
        if z1 <= z0:
            raise ConfigError(res.path, t.field("z_to_mm"),
                              f"section {name!r} has length {(z1 - z0) / MM:g} mm (z_to_mm must be above "
                              f"z_from_mm = {z0 / MM:g}); give a positive length")
        n_el = t.integer("elements")
        if n_el < 1:
            raise ConfigError(res.path, t.field("elements"),
                              f"section {name!r} needs at least 1 element, got {n_el}")
        if n_el > 200:
            raise ConfigError(res.path, t.field("elements"), f"{n_el} elements is too many (at most 200)")
        layers = [_read_layer(lt, res, materials) for lt in t.tables("layers")]
        ordered = sorted(layers, key=lambda l: l.inner_diameter_m)
        for a, b in zip(ordered, ordered[1:]):
            if b.inner_diameter_m < a.outer_diameter_m - 1e-12:
                raise ConfigError(res.path, t.field("layers"),
                                  f"layers overlap: ring {b.inner_diameter_m / MM:g}-{b.outer_diameter_m / MM:g} mm "
                                  f"inside ring {a.inner_diameter_m / MM:g}-{a.outer_diameter_m / MM:g} mm")
        sec = Section(name, z0, z1, tuple(layers), n_el)
        if sec.bending_stiffness <= 0:
            raise ConfigError(res.path, t.field("layers"),
                              f"section {name!r} has no bending stiffness (every layer has E = 0); a "
                              "free-free rotor would be hinged there: add a load-carrying layer")
        if sec.shear_stiffness <= 0:
            raise ConfigError(res.path, t.field("layers"),
                              f"section {name!r} has no shear stiffness (every layer has G = 0)")
        out.append(sec)
    return out


def _mirror(sections: list[Section], discs: list[Disc], length: float):
    """Reflect the half rotor z in [0, L/2] about the middle."""
    full = list(sections)
    for s in reversed(sections):
        full.append(replace(s, name=s.name + "_mirror", z_from_m=length - s.z_to_m, z_to_m=length - s.z_from_m))
    all_discs = list(discs)
    for d in reversed(discs):
        if abs(d.z_m - 0.5 * length) > Z_TOL_M:
            all_discs.append(replace(d, name=d.name + "_mirror", z_m=length - d.z_m))
    return full, all_discs


def parse_rotor_config(data: dict, path: Path | str, overrides: dict[str, float] | None = None) -> RotorSpec:
    """Validate a rotor config (the TOML as a dict) and resolve its parameters.

    ``overrides`` replaces parameter values (the calibration passes its fitted unknowns here).
    Raises :class:`gen.config.ConfigError` naming the field for anything malformed.
    """
    path = str(path)
    root = Table(data, path)
    _only_known(root, ("geometry", "fit", "parameters", "materials", "sections", "discs", "stations", "damping"))
    params, unknowns = _read_parameters(root, path, overrides)
    res = _Resolver(params, path)
    geo = root.table("geometry")
    _only_known(geo, ("length_mm", "mirror"))
    length = res.number(geo, "length_mm", positive=True, hi=1e5) * MM
    mirror = geo.data.get("mirror", False)
    if not isinstance(mirror, bool):
        raise ConfigError(path, geo.field("mirror"), f"must be true or false, got {mirror!r}")
    materials = _read_materials(root, res)
    sections = _read_sections(root, res, materials)
    end = 0.5 * length if mirror else length
    z = 0.0
    for n, s in enumerate(sections):
        if abs(s.z_from_m - z) > 1e-9:
            raise ConfigError(path, f"sections[{n}].z_from_mm",
                              f"section {s.name!r} starts at {s.z_from_m / MM:g} mm but the previous one ends at "
                              f"{z / MM:g} mm; sections must follow each other without gap or overlap")
        z = s.z_to_m
    if abs(z - end) > 1e-9:
        what = "half the length (mirror = true)" if mirror else "the length"
        raise ConfigError(path, f"sections[{len(sections) - 1}].z_to_mm",
                          f"the last section ends at {z / MM:g} mm, not at {what} = {end / MM:g} mm")

    discs = []
    if root.has("discs"):
        for t in root.tables("discs"):
            _only_known(t, ("name", "z_mm", "mass_kg", "ip_kgm2", "id_kgm2"))
            name = t.string("name", t.prefix)
            zd = res.number(t, "z_mm", nonnegative=True) * MM
            if zd > end + Z_TOL_M:
                raise ConfigError(path, t.field("z_mm"),
                                  f"disc {name!r} at {zd / MM:g} mm is beyond the described part (0..{end / MM:g} mm)"
                                  + ("; with mirror = true give the first half only" if mirror else ""))
            discs.append(Disc(name, zd,
                              res.number(t, "mass_kg", positive=True, hi=1e4),
                              res.number(t, "ip_kgm2", nonnegative=True, hi=1e4),
                              res.number(t, "id_kgm2", nonnegative=True, hi=1e4), t.prefix))
    if mirror:
        sections, discs = _mirror(sections, discs, length)

    stations = []
    for t in root.tables("stations"):
        _only_known(t, ("name", "node", "z_mm"))
        name = t.string("name")
        node = t.integer("node")
        zs = res.number(t, "z_mm", None, nonnegative=True)
        stations.append((name, node, None if zs is None else zs * MM, t.prefix))
    names = [s[0] for s in stations]
    for required in REQUIRED_STATIONS:
        if required not in names:
            raise ConfigError(path, "stations", f"station {required!r} is missing (add a [[stations]] entry)")
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ConfigError(path, "stations", f"station {sorted(dup)[0]!r} is given twice")

    damp = root.table("damping")
    _only_known(damp, ("measured_bending_ratio_percent", "higher_modes_ratio_percent"))
    measured = damp.numbers("measured_bending_ratio_percent", positive=True)
    if not measured:
        raise ConfigError(path, damp.field("measured_bending_ratio_percent"), "must list at least one ratio")
    if any(v >= 100 for v in measured):
        raise ConfigError(path, damp.field("measured_bending_ratio_percent"), "ratios are in % and must be below 100")
    higher = damp.number("higher_modes_ratio_percent", positive=True, hi=100)

    target, targets, source = "calculated", {}, ""
    if root.has("fit"):
        ft = root.table("fit")
        _only_known(ft, ("frequency_target", "source") + FIT_TOTALS + FIT_FREQUENCIES)
        target = ft.string("frequency_target", "calculated", choices=("calculated", "measured"))
        source = ft.string("source", "")
        for key in FIT_TOTALS:
            if ft.has(key):
                targets[key] = ft.number(key, positive=True, hi=1e5)
        for key in FIT_FREQUENCIES:
            if ft.has(key):
                targets[key] = tuple(ft.numbers(key, positive=True))
    fitted = sum(k in targets for k in ("mass_kg", "ip_kgm2", "id_kgm2")) + len(targets.get(f"frequencies_{target}_hz", ()))
    if unknowns and fitted < len(unknowns):
        raise ConfigError(path, "fit", f"{len(unknowns)} parameters are marked fit = true but [fit] gives "
                          f"only {fitted} target(s) to fit them to; "
                          f"add mass_kg, ip_kgm2, id_kgm2 or frequencies_{target}_hz, or fix some parameters")
    unused = [u.name for u in unknowns if u.name not in res.used]
    if unused:
        raise ConfigError(path, f"parameters.{unused[0]}", "marked fit = true but used nowhere (use it or drop it)")
    unused = [name for name in params if name not in res.used]   # a misspelt name, or a leftover
    if unused:
        raise ConfigError(path, f"parameters.{unused[0]}", "defined but used nowhere (use it or drop it)")
    return RotorSpec(path, length, tuple(sections), tuple(discs), tuple(stations),
                     tuple(v / 100 for v in measured), higher / 100, tuple(unknowns), target,
                     {k: params[k] for k in sorted(params)}, targets, source)


# --------------------------------------------------------------------------------------------
# Model
# --------------------------------------------------------------------------------------------

def _mesh(sections: tuple[Section, ...], refine: int = 1):
    """Node positions and, per element, (section index, length)."""
    z = [sections[0].z_from_m]
    elements = []
    for k, s in enumerate(sections):
        n = s.n_elements * refine
        for i in range(1, n + 1):
            z.append(s.z_from_m + s.length_m * i / n)
            elements.append((k, s.length_m / n))
    return np.array(z), elements


@dataclass
class ModalModel:
    """Modal model (8): q = phi p; M_m p'' + (C_m + Omega G_m) p' + K_m p = phi^T F.

    Columns of ``phi``: plane x (rigid translation, rigid tilt, flexible 1..n), then plane y
    likewise. Every shape is scaled so that its largest nodal displacement is 1 m (bending modes
    with a positive displacement at node 1), so a modal coordinate is in metres.
    """

    phi: np.ndarray
    mass: np.ndarray
    damping: np.ndarray
    gyroscopic: np.ndarray
    stiffness: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    plane: list[str]
    kind: list[str]
    n_flexible_per_plane: int

    @property
    def n_modes(self) -> int:
        return self.phi.shape[1]

    def shape_at(self, node: int, direction: str) -> np.ndarray:
        """Row of phi for the translational DOF ``direction`` ('x' or 'y') at ``node`` (1-based)."""
        if direction not in ("x", "y"):
            raise ValueError(f"direction must be 'x' or 'y', got {direction!r}")
        return self.phi[_dof_index(node, direction, self.phi.shape[0] // DOF_PER_NODE)]

    def to_json(self) -> dict:
        return {"n_flexible_per_plane": self.n_flexible_per_plane, "plane": list(self.plane),
                "kind": list(self.kind), "frequency_hz": self.frequency_hz.tolist(),
                "damping_ratio": self.damping_ratio.tolist(), "mass": self.mass.tolist(),
                "damping": self.damping.tolist(), "gyroscopic": self.gyroscopic.tolist(),
                "stiffness": self.stiffness.tolist(), "phi": self.phi.tolist()}


def _dof_index(node: int, direction: str, n_nodes: int) -> int:
    if isinstance(node, bool) or not isinstance(node, (int, np.integer)) or not 1 <= node <= n_nodes:
        raise ValueError(f"node must be an integer in 1..{n_nodes}, got {node!r}")
    if direction not in DIRECTIONS:
        raise ValueError(f"direction must be one of {', '.join(DIRECTIONS)}, got {direction!r}")
    return DOF_PER_NODE * (int(node) - 1) + DIRECTIONS[direction]


class RotorModel:
    """The assembled FE rotor: M, G, K of (4), totals, free-free modes (5), modal reduction (6)-(8)."""

    def __init__(self, spec: RotorSpec, *, refine: int = 1, validate_stations: bool = True,
                 calibration: Any = None):
        self.spec = spec
        self.calibration = calibration
        self.z_nodes_m, elements = _mesh(spec.sections, refine)
        self._elements = elements
        self.n_nodes = len(self.z_nodes_m)
        n = self.n_dof
        M = np.zeros((n, n))
        G = np.zeros((n, n))
        K = np.zeros((n, n))
        cache: dict = {}
        for e, (k, length) in enumerate(elements):
            key = (k, length)
            if key not in cache:
                s = spec.sections[k]
                cache[key] = timoshenko_element(
                    length, bending_stiffness=s.bending_stiffness, shear_stiffness=s.shear_stiffness,
                    mass_per_length=s.mass_per_length, rotary_inertia_per_length=s.rotary_inertia_per_length,
                    polar_inertia_per_length=s.polar_inertia_per_length)
            me, ge, ke = cache[key]
            sl = slice(DOF_PER_NODE * e, DOF_PER_NODE * e + 8)
            M[sl, sl] += me
            G[sl, sl] += ge
            K[sl, sl] += ke
        self.disc_nodes: dict[str, int] = {}
        for d in spec.discs:
            node = self._node_at(d.z_m)
            if node is None:
                raise ConfigError(spec.path, f"{d.field_path}.z_mm",
                                  f"{d.z_m / MM:g} mm is not on a node ({self._nearest(d.z_m)}); "
                                  "put the disc on a node (a section boundary or an element end)")
            self.disc_nodes[d.name] = node
            md, gd = disc_matrices(d.mass_kg, d.ip_kgm2, d.id_kgm2)
            sl = slice(DOF_PER_NODE * (node - 1), DOF_PER_NODE * node)
            M[sl, sl] += md
            G[sl, sl] += gd
        self.M, self.G, self.K = M, G, K
        self.stations: dict[str, int] = {}
        if validate_stations:
            for name, node, zs, prefix in spec.stations_config:
                if not 1 <= node <= self.n_nodes:
                    raise ConfigError(spec.path, f"{prefix}.node",
                                      f"station {name!r}: node {node} is not a node of the mesh (nodes 1..{self.n_nodes})")
                if zs is not None and abs(self.z_nodes_m[node - 1] - zs) > 1e-7:
                    raise ConfigError(spec.path, f"{prefix}.z_mm",
                                      f"station {name!r}: node {node} is at z = {self.z_nodes_m[node - 1] / MM:g} mm, "
                                      f"not {zs / MM:g} mm ({self._nearest(zs)}); fix the node or z_mm")
                self.stations[name] = node
        self._plane_modes: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    # -- mesh helpers -------------------------------------------------------------------------
    def _node_at(self, z: float) -> int | None:
        i = int(np.argmin(np.abs(self.z_nodes_m - z)))
        return i + 1 if abs(self.z_nodes_m[i] - z) <= 1e-7 else None

    def _nearest(self, z: float) -> str:
        i = int(np.argmin(np.abs(self.z_nodes_m - z)))
        return f"nearest node {i + 1} at {self.z_nodes_m[i] / MM:g} mm"

    @property
    def n_dof(self) -> int:
        return DOF_PER_NODE * self.n_nodes

    def dof_index(self, node: int, direction: str) -> int:
        """Index into q of ``direction`` ('x', 'y', 'rot_x', 'rot_y') at ``node`` (1-based).

        rot_x and rot_y are right-handed rotations about +x and +y: rot_y = +dx/dz, rot_x = -dy/dz.
        """
        return _dof_index(node, direction, self.n_nodes)

    def plane_dofs(self, plane: str) -> np.ndarray:
        """DOF indices of one bending plane: 'x' -> (x, rot_y) of every node, 'y' -> (y, rot_x)."""
        offs = {"x": (0, 3), "y": (1, 2)}[plane]
        return np.sort(np.concatenate([np.arange(o, self.n_dof, DOF_PER_NODE) for o in offs]))

    # -- rigid-body quantities ----------------------------------------------------------------
    def _translation(self, plane: str) -> np.ndarray:
        v = np.zeros(self.n_dof)
        v[DIRECTIONS[plane]::DOF_PER_NODE] = 1.0
        return v

    def _tilt(self, plane: str, about_z: float) -> np.ndarray:
        """Rigid tilt in ``plane`` about z = about_z: displacement z - about_z, slope 1."""
        v = np.zeros(self.n_dof)
        v[DIRECTIONS[plane]::DOF_PER_NODE] = self.z_nodes_m - about_z
        if plane == "x":
            v[DIRECTIONS["rot_y"]::DOF_PER_NODE] = 1.0
        else:
            v[DIRECTIONS["rot_x"]::DOF_PER_NODE] = -1.0
        return v

    @property
    def mass_kg(self) -> float:
        t = self._translation("x")
        return float(t @ self.M @ t)

    @property
    def z_centre_of_mass_m(self) -> float:
        t = self._translation("x")
        return float(t @ self.M @ self._tilt("x", 0.0)) / self.mass_kg

    @property
    def id_kgm2(self) -> float:
        """Diametral moment of inertia about the centre of mass (from M)."""
        r = self._tilt("x", self.z_centre_of_mass_m)
        return float(r @ self.M @ r)

    @property
    def ip_kgm2(self) -> float:
        """Polar moment of inertia (from G: a rigid tilt about x against one about y)."""
        zc = self.z_centre_of_mass_m
        return float(self._tilt("x", zc) @ self.G @ self._tilt("y", zc))

    @property
    def length_m(self) -> float:
        return float(self.z_nodes_m[-1] - self.z_nodes_m[0])

    @property
    def largest_diameter_m(self) -> float:
        """Largest outer diameter of the shaft sections (discs such as couplings not included)."""
        return max(s.outer_diameter_m for s in self.spec.sections)

    # -- free-free modes (5) ------------------------------------------------------------------
    def _plane_eig(self, plane: str) -> tuple[np.ndarray, np.ndarray]:
        """Eigenvalues w^2 (ascending) and full-size eigenvectors of one plane (free-free)."""
        if plane not in self._plane_modes:
            d = self.plane_dofs(plane)
            w2, v = scipy.linalg.eigh(self.K[np.ix_(d, d)], self.M[np.ix_(d, d)])
            full = np.zeros((self.n_dof, len(w2)))
            full[d] = v
            self._plane_modes[plane] = (w2, full)
        return self._plane_modes[plane]

    def free_free_hz(self, n: int = 4) -> np.ndarray:
        """Lowest ``n`` free-free bending frequencies (Hz), one per pair of the two planes."""
        w2, _ = self._plane_eig("x")
        flex = w2[2:2 + n]
        if len(flex) < n:
            raise ValueError(f"the mesh has only {len(flex)} bending modes per plane, asked for {n}")
        return np.sqrt(np.maximum(flex, 0.0)) / (2 * math.pi)

    def bending_damping_ratio(self, k: int) -> float:
        """Modal damping ratio of bending mode k (1-based): Table II, then the configured assumption."""
        m = self.spec.measured_damping
        return m[k - 1] if k <= len(m) else self.spec.higher_mode_damping

    def _bending_shapes(self, plane: str, n: int) -> tuple[np.ndarray, np.ndarray]:
        w2, v = self._plane_eig(plane)
        if 2 + n > len(w2):
            raise ValueError(f"the mesh has only {len(w2) - 2} bending modes per plane, asked for {n}")
        shapes = v[:, 2:2 + n].copy()
        tr = shapes[DIRECTIONS[plane]::DOF_PER_NODE]           # nodal displacements in this plane
        for j in range(n):
            scale = np.max(np.abs(tr[:, j]))
            sign = 1.0 if tr[0, j] >= 0 else -1.0
            shapes[:, j] *= sign / scale
        return np.sqrt(np.maximum(w2[2:2 + n], 0.0)), shapes

    def modal_reduction(self, n_flexible_per_plane: int = 6) -> ModalModel:
        """Modal model (6)-(8) with 2 rigid and ``n_flexible_per_plane`` bending modes per plane.

        Rigid modes: translation (1 m everywhere) and tilt about the centre of mass (1 m at the
        farther end). Modal damping C_m = diag(2 zeta w m): Table II for bending modes 1-4, the
        configured ratio above, 0 for rigid modes.
        """
        n = int(n_flexible_per_plane)
        if n < 0:
            raise ValueError(f"n_flexible_per_plane must be >= 0, got {n}")
        zc = self.z_centre_of_mass_m
        cols, freq, zeta, plane_of, kind = [], [], [], [], []
        for plane in ("x", "y"):
            tilt = self._tilt(plane, zc)
            tilt /= np.max(np.abs(tilt[DIRECTIONS[plane]::DOF_PER_NODE]))
            cols += [self._translation(plane), tilt]
            freq += [0.0, 0.0]
            zeta += [0.0, 0.0]
            kind += ["rigid", "rigid"]
            w, shapes = self._bending_shapes(plane, n)
            cols += list(shapes.T)
            freq += list(w / (2 * math.pi))
            zeta += [self.bending_damping_ratio(k + 1) for k in range(n)]
            kind += ["flexible"] * n
            plane_of += [plane] * (n + 2)
        phi = np.array(cols).T
        mass = phi.T @ self.M @ phi
        stiffness = phi.T @ self.K @ phi
        gyro = phi.T @ self.G @ phi
        freq_a = np.array(freq)
        zeta_a = np.array(zeta)
        damping = np.diag(2.0 * zeta_a * 2 * math.pi * freq_a * np.diag(mass))
        return ModalModel(phi, mass, damping, gyro, stiffness, freq_a, zeta_a, plane_of, kind, n)

    def bending_shape(self, k: int, plane: str = "x") -> np.ndarray:
        """Nodal displacements of bending mode k (1-based) in ``plane``, max 1 m, + at node 1."""
        _, shapes = self._bending_shapes(plane, k)
        return shapes[DIRECTIONS[plane]::DOF_PER_NODE, k - 1]

    def deflection_curve(self, q: np.ndarray, plane: str = "x", points_per_element: int = 8):
        """Displacement along z of a DOF vector ``q`` in ``plane``, between the nodes by the
        elements' own (Timoshenko) shape functions. Returns (z (m), displacement (m))."""
        q = np.asarray(q, dtype=float)
        dofs, sign = (_PLANE_X_DOFS, _PLANE_X_SIGN) if plane == "x" else (_PLANE_Y_DOFS, _PLANE_Y_SIGN)
        s = np.linspace(0.0, 1.0, points_per_element + 1)
        zs, ws = [], []
        for e, (k, length) in enumerate(self._elements):
            sec = self.spec.sections[k]
            nw, _, _, _ = _plane_shape_functions(length, sec.bending_stiffness / sec.shear_stiffness, s)
            d = q[DOF_PER_NODE * e + dofs] * sign
            pts = slice(0 if e == 0 else 1, None)
            zs.append((self.z_nodes_m[e] + s * length)[pts])
            ws.append((nw @ d)[pts])
        return np.concatenate(zs), np.concatenate(ws)

    def summary(self, n_modes: int = 4) -> dict:
        return {"nodes": self.n_nodes, "dof": self.n_dof, "mass_kg": self.mass_kg,
                "ip_kgm2": self.ip_kgm2, "id_kgm2": self.id_kgm2,
                "z_centre_of_mass_m": self.z_centre_of_mass_m, "length_mm": self.length_m / MM,
                "largest_diameter_mm": self.largest_diameter_m / MM,
                "free_free_hz": self.free_free_hz(n_modes).tolist()}


# --------------------------------------------------------------------------------------------
# Loading (with calibration)
# --------------------------------------------------------------------------------------------

_FIT_CACHE: dict[str, tuple[dict[str, float], Any]] = {}


def load_rotor(path: Path | str) -> RotorModel:
    """Read, validate and calibrate the rotor config at ``path``; return the assembled model.

    The unknowns (parameters with ``fit = true``) are fitted by :func:`gen.rotor_fit.calibrate`;
    the result is cached in this process by the file's content, so loading twice costs one fit.
    """
    from gen.rotor_fit import calibrate

    path = Path(path)
    data = load_toml(path)
    key = hashlib.sha256(path.read_bytes()).hexdigest() + str(path.resolve())
    spec0 = parse_rotor_config(data, path)
    # Every value may be in range and the FE model still degenerate (e.g. E = 1e-29 GPa leaves no
    # bending stiffness, a disc of 1e-29 kg no mass to speak of): one line, not a LinAlgError.
    try:
        if key not in _FIT_CACHE:
            _FIT_CACHE[key] = calibrate(spec0, data)
        fitted, result = _FIT_CACHE[key]
        spec = parse_rotor_config(data, path, fitted)
        model = RotorModel(spec, calibration=result)
        first = float(model.free_free_hz(1)[0])
    except np.linalg.LinAlgError as exc:
        raise ConfigError(path, "sections", f"the FE model is degenerate ({exc}); a diameter, material "
                          "or disc value is far outside a rotor's range") from None
    if not (math.isfinite(first) and first > 0):
        raise ConfigError(path, "sections", f"the first free-free bending frequency is {first:g} Hz: the "
                          "shaft has no bending stiffness to speak of (check E, G and the diameters)")
    return model
