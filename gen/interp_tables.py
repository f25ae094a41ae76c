"""Quantised table images of the two force-field interpolators (section VI-A, Table III).

The float tables of ``gen.actuator_tables`` (per-unit: x/x0, F/F_1pu, i_c/i_c,max) become the
block-RAM images that ``hdl/interp_bilinear.sv`` and ``hdl/interp_quadratic.sv`` read with
``$readmemh``, plus the axis geometry both need. ``write_artefacts`` (run by ``python -m gen build``)
writes::

    interp/bilinear/geometry.memh  rows_even.memh  rows_odd.memh
    interp/quadratic/geometry.memh c0.memh ... c4.memh f_bucket.memh
    interp/interp_tables.json      formats, ranges, scale factors, file names (keys below)

Formats (the HDL, the C++ golden model host/golden/interp_model.h and this module agree):

- ports: position, force and current are 24-bit signed Q1.22 pu (docs/architecture.md, "Number formats").
- axis: ``offset = (v - base) >> 7`` with ``base = lo - 2^6``, i.e. (v - lo) in 2^-15 pu rounded
  half up, clamped to ``[0, limit]``,
  flagged as clamped when ``< 0`` or ``> edge``; ``coordinate = (offset * scale) >> 10`` is the cell
  index times 2^16 plus a 16-bit fraction. ``scale`` = round(cells / (hi - lo) * 2^11) in 17 bits with
  10 fractional bits, ``edge`` = the offset of the last breakpoint, ``limit`` = the largest offset
  whose coordinate stays inside the last cell (so the index never leaves the table).
- table entries and surface coefficients: 18-bit signed Q2.16 (one MULT18X18 operand).
- geometry.memh: 8 words of 24 bits: x base, x scale, x limit, x edge, F base, F scale, F limit,
  F edge.
- sum of areas: rows of even position index in ``rows_even``, odd in ``rows_odd``, each row padded to
  2^ceil(log2(force breakpoints)) words (64): address = row // 2 * 64 + column; the two RAMs read
  the four corners of a cell in one clock through their two ports.
- surfaces: one RAM per coefficient, address = ix * 2^ceil(log2(force pieces)) + iy (ix * 32 + iy);
  f_bucket.memh: 64 words of 5 bits, the first force piece of each bucket of 2^11 force offsets
  (``force_buckets``).

Anything that does not fit (a table of another size than the HDL is built for, a value outside
Q2.16, a scale outside 17 bits, a surface whose partial sums leave Q2.16) raises FormatError with
the fix; nothing is truncated.

``evaluate_bilinear`` / ``evaluate_quadratic`` run the HDL's integer arithmetic on an image (numpy,
vectorised): a third, independent statement of the algorithm that the tests compare against the
float evaluators and the Verilated HDL.

JSON keys: ``formats`` {``port``, ``entry``: {``bits``, ``frac``}, ``offset_shift``, ``scale_frac``,
``coordinate_frac``}, ``bases`` {``force_1pu_n``, ``current_a``, ``position_m``}, and per method
(``bilinear``, ``quadratic``): ``dir``, ``files``, ``shape`` ([30, 50] breakpoints / [30, 30]
pieces), ``depth``, ``axes`` {``position``, ``force``: {``lo_pu``, ``hi_pu``, ``cells``,
``cells_per_pu``, ``lo_word``, ``base_word``, ``scale_word``, ``limit_word``, ``edge_word``}},
``value_range_pu``.

>>> g = axis_geometry(np.linspace(-0.5, 0.5, 30), "position")
>>> g.cells, g.edge, g.scale, g.limit
(29, 32768, 59392, 32767)
>>> coord, clamped = map_axis(np.array([-(1 << 21), 0, 1 << 21, 1 << 22]), g)
>>> (coord >> 16).tolist(), (coord & 0xFFFF).tolist(), clamped.tolist()
([0, 14, 28, 28], [0, 32768, 65478, 65478], [False, False, False, True])
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gen.config import ConfigError
from gen.fixedpoint import Q_VARIABLE, FormatError, QFormat, quantise, write_memh

Q_ENTRY = QFormat(18, 16, "table entry Q2.16 (18-bit)")  # entries, coefficients, t1, t2
OFFSET_SHIFT = 7        # Q1.22 -> offset in 2^-15 pu
OFFSET_BITS = 17        # offsets, scales, limits: unsigned, one MULT18X18 operand
SCALE_FRAC = 10         # fractional bits of the scale
COORD_FRAC = 16         # fractional bits of the cell coordinate (x_frac, y_frac, u, v)
CURRENT_LIMIT = 1 << 22  # the output saturates at +-1 pu (Q1.22), the amplifier's i_c,max
GEOMETRY_WORDS = 8

# What the HDL is built for (interp_bilinear X_BREAKS/F_BREAKS, interp_quadratic X_PIECES/F_PIECES):
# change the HDL parameters and these together.
BILINEAR_BREAKS = (30, 50)
QUADRATIC_PIECES = (30, 30)
# interp_quadratic reads c3 before the force index is known: the offset's bits above this one pick a
# force bucket (2^6 of them), f_bucket.memh gives the first piece iy0 a bucket touches, and the HDL
# reads c3 at iy0 and iy0 + 1 and keeps the one the force product names (interp_quadratic FBucketShift).
F_BUCKET_SHIFT = 11


@dataclass(frozen=True)
class AxisGeometry:
    """One table axis in the HDL's integer terms (see the module docstring)."""

    what: str
    lo_pu: float
    hi_pu: float
    cells: int
    lo: int      # Q1.22 word of the first breakpoint
    scale: int   # cells per 2^-15 pu offset, 10 fractional bits
    limit: int   # largest offset used
    edge: int    # offset of the last breakpoint

    @property
    def base(self) -> int:
        """lo - 2^(shift-1): the subtraction that also rounds the offset."""
        return self.lo - (1 << (OFFSET_SHIFT - 1))

    def words(self) -> list[int]:
        return [self.base, self.scale, self.limit, self.edge]

    def as_dict(self) -> dict:
        return {"lo_pu": self.lo_pu, "hi_pu": self.hi_pu, "cells": self.cells,
                "cells_per_pu": self.cells / (self.hi_pu - self.lo_pu),
                "lo_word": self.lo, "base_word": self.base, "scale_word": self.scale, "limit_word": self.limit,
                "edge_word": self.edge}


def _check_uniform(points: np.ndarray, what: str) -> None:
    points = np.asarray(points, float)
    if points.ndim != 1 or points.size < 2:
        raise FormatError(f"{what}: needs a 1-D grid of at least 2 points, got shape {points.shape}")
    step = np.diff(points)
    if not np.all(step > 0):
        raise FormatError(f"{what}: grid is not increasing; the HDL indexes a uniform increasing grid")
    if not np.allclose(step, step[0], rtol=1e-9, atol=0.0):
        raise FormatError(f"{what}: grid is not uniform (steps {step.min():.6g}..{step.max():.6g}); "
                          "the HDL finds the cell by one multiply, so the breakpoints must be equidistant")


def axis_geometry(points, what: str) -> AxisGeometry:
    """The integer geometry of a uniform grid (breakpoints or piece edges) for the HDL."""
    points = np.asarray(points, float)
    _check_uniform(points, what)
    cells = points.size - 1
    lo_pu, hi_pu = float(points[0]), float(points[-1])
    lo, hi = (int(w) for w in quantise([lo_pu, hi_pu], Q_VARIABLE, f"{what} range"))
    edge = (hi - lo + (1 << (OFFSET_SHIFT - 1))) >> OFFSET_SHIFT
    if edge >= 1 << OFFSET_BITS:
        raise FormatError(f"{what}: range [{lo_pu:g}, {hi_pu:g}] pu spans {edge} offsets, more than "
                          f"{OFFSET_BITS} bits hold; narrow the range to below 4 pu")
    span = (hi - lo) / (1 << OFFSET_SHIFT)
    scale = int(round(cells * (1 << (COORD_FRAC + SCALE_FRAC)) / span))
    if not 0 < scale < 1 << OFFSET_BITS:
        raise FormatError(f"{what}: scale {scale} (={cells} cells over {hi_pu - lo_pu:g} pu) does not fit "
                          f"{OFFSET_BITS} bits; widen the range or use fewer breakpoints "
                          f"(at most {((1 << OFFSET_BITS) - 1) * span / (1 << 26):.0f} cells)")
    limit = min(edge, ((cells << (COORD_FRAC + SCALE_FRAC)) - 1) // scale)
    return AxisGeometry(what, lo_pu, hi_pu, cells, lo, scale, limit, edge)


def map_axis(words, g: AxisGeometry) -> tuple[np.ndarray, np.ndarray]:
    """(coordinate = index * 2^16 + fraction, clamped) of Q1.22 words, as interp_axis_clamp does."""
    words = np.asarray(words, dtype=np.int64)
    offset = (words - g.base) >> OFFSET_SHIFT
    clamped = (offset < 0) | (offset > g.edge)
    offset = np.clip(offset, 0, g.limit)
    return (offset * g.scale) >> SCALE_FRAC, clamped


def _round_shift(value, shift: int):
    return (value + (1 << (shift - 1))) >> shift


def _limit(current):
    current = np.asarray(current, dtype=np.int64)
    return np.clip(current, -CURRENT_LIMIT, CURRENT_LIMIT), np.abs(current) > CURRENT_LIMIT


def _bits_for(n: int) -> int:
    return max(1, int(n - 1).bit_length())


# ------------------------------------------------------------------------- sum of areas
def bilinear_image(table: dict) -> dict:
    """Quantised image of a sum-of-areas table (``gen.actuator_tables.sum_of_areas_table``)."""
    x_breaks = np.asarray(table["x_breaks"], float)
    f_breaks = np.asarray(table["f_breaks"], float)
    current = np.asarray(table["current"], float)
    shape = (x_breaks.size, f_breaks.size)
    if current.shape != shape:
        raise FormatError(f"sum-of-areas table: current is {current.shape}, the breakpoints give {shape}")
    if shape != BILINEAR_BREAKS:
        raise FormatError(f"sum-of-areas table: {shape[0]}x{shape[1]} breakpoints, but interp_bilinear is "
                          f"built for {BILINEAR_BREAKS[0]}x{BILINEAR_BREAKS[1]}: set its X_BREAKS/F_BREAKS "
                          "and gen.interp_tables.BILINEAR_BREAKS together, or keep the config at 30x50")
    x_axis = axis_geometry(x_breaks, "sum-of-areas position breakpoints")
    f_axis = axis_geometry(f_breaks, "sum-of-areas force breakpoints")
    entries = quantise(current, Q_ENTRY, "sum-of-areas current table")
    col_bits = _bits_for(shape[1])
    half_row_bits = _bits_for(shape[0]) - 1
    depth = 1 << (half_row_bits + col_bits)
    banks = {"rows_even": np.zeros(depth, np.int64), "rows_odd": np.zeros(depth, np.int64)}
    for row in range(shape[0]):
        bank = banks["rows_odd" if row & 1 else "rows_even"]
        base = (row >> 1) << col_bits
        bank[base:base + shape[1]] = entries[row]
    return {"method": "bilinear", "shape": shape, "depth": depth, "col_bits": col_bits,
            "axes": {"position": x_axis, "force": f_axis}, "entries": entries, **banks}


def evaluate_bilinear(image: dict, x_words, f_words) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(current Q1.22 words, clamped, saturated): interp_bilinear's integer arithmetic."""
    x_coord, x_clamped = map_axis(x_words, image["axes"]["position"])
    f_coord, f_clamped = map_axis(f_words, image["axes"]["force"])
    one = 1 << COORD_FRAC
    ix, x_frac = x_coord >> COORD_FRAC, x_coord & (one - 1)
    iy, y = f_coord >> COORD_FRAC, f_coord & (one - 1)
    odd = (ix & 1).astype(bool)
    x_odd = np.where(odd, one - x_frac, x_frac)  # weight of the odd row
    even_row = np.where(odd, ix + 1, ix)
    odd_row = np.where(odd, ix, ix + 1)
    t = image["entries"]
    e_lo, e_hi = t[even_row, iy], t[even_row, iy + 1]
    o_lo, o_hi = t[odd_row, iy], t[odd_row, iy + 1]
    a_o_hi = _round_shift(x_odd * y, COORD_FRAC)
    a_o_lo = x_odd - a_o_hi
    a_e_hi = y - a_o_hi
    a_e_lo = one - x_odd - y + a_o_hi
    total = a_e_lo * e_lo + a_e_hi * e_hi + a_o_lo * o_lo + a_o_hi * o_hi
    current, saturated = _limit(_round_shift(total, 2 * COORD_FRAC - 22))
    return current, x_clamped | f_clamped, saturated


# ------------------------------------------------------------------------- 2nd-order surfaces
def quadratic_image(table: dict) -> dict:
    """Quantised image of a piecewise-surface table (``gen.actuator_tables.quadratic_surface_table``)."""
    x_edges = np.asarray(table["x_edges"], float)
    f_edges = np.asarray(table["f_edges"], float)
    coeffs = np.asarray(table["coeffs"], float)
    shape = (x_edges.size - 1, f_edges.size - 1)
    if coeffs.shape != (*shape, 5):
        raise FormatError(f"2nd-order surface table: coefficients are {coeffs.shape}, the edges give "
                          f"{(*shape, 5)} (5 coefficients c0..c4 a piece)")
    if shape != QUADRATIC_PIECES:
        raise FormatError(f"2nd-order surface table: {shape[0]}x{shape[1]} pieces, but interp_quadratic is "
                          f"built for {QUADRATIC_PIECES[0]}x{QUADRATIC_PIECES[1]}: set its X_PIECES/F_PIECES "
                          "and gen.interp_tables.QUADRATIC_PIECES together, or keep the config at 30x30")
    x_axis = axis_geometry(x_edges, "surface position edges")
    f_axis = axis_geometry(f_edges, "surface force edges")
    c = quantise(coeffs, Q_ENTRY, "2nd-order surface coefficients")
    # t1 = c1 + c3 v and t2 = c2 + c4 v (v in [0, 1)) must stay in Q2.16: they lie between
    # their values at v = 0 and v = 1.
    for name, base, slope in (("c1 + c3 v", 1, 3), ("c2 + c4 v", 2, 4)):
        end = c[..., base] + c[..., slope]
        bad = (end > Q_ENTRY.max_int) | (end < Q_ENTRY.min_int)
        if np.any(bad):
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            raise FormatError(f"2nd-order surface piece {idx}: {name} reaches {end[idx] / (1 << 16):.4g} pu at "
                              f"v = 1, outside {Q_ENTRY.name}; refit with more pieces (a steep piece)")
    x_bits, f_bits = _bits_for(shape[0]), _bits_for(shape[1])
    depth = 1 << (x_bits + f_bits)
    images = {"f_bucket": force_buckets(f_axis)}
    for k in range(5):
        words = np.zeros(depth, np.int64)
        for ix in range(shape[0]):
            words[(ix << f_bits):(ix << f_bits) + shape[1]] = c[ix, :, k]
        images[f"c{k}"] = words
    return {"method": "quadratic", "shape": shape, "depth": depth, "f_bits": f_bits,
            "axes": {"position": x_axis, "force": f_axis}, "coeffs": c, **images}


def force_buckets(g: AxisGeometry) -> np.ndarray:
    """iy0 of each force bucket (offsets b 2^F_BUCKET_SHIFT ...): the first piece an offset of the
    bucket can fall in. FormatError when a bucket spans more than two pieces (the HDL reads two).

    >>> force_buckets(axis_geometry(np.linspace(-1, 1, 31), "force"))[:6].tolist()
    [0, 0, 1, 2, 3, 4]
    """
    buckets = 1 << (OFFSET_BITS - F_BUCKET_SHIFT)
    lo = np.minimum(np.arange(buckets) << F_BUCKET_SHIFT, g.limit)    # offsets are clamped to [0, limit]
    hi = np.minimum(((np.arange(buckets) + 1) << F_BUCKET_SHIFT) - 1, g.limit)
    first = (lo * g.scale) >> (SCALE_FRAC + COORD_FRAC)
    last = (hi * g.scale) >> (SCALE_FRAC + COORD_FRAC)
    wide = np.flatnonzero(last - first > 1)
    if wide.size:
        b = int(wide[0])
        raise FormatError(f"{g.what}: force offsets {int(lo[b])}..{int(hi[b])} span pieces {int(first[b])}.."
                          f"{int(last[b])}, but interp_quadratic reads c3 of two pieces a bucket of "
                          f"2^{F_BUCKET_SHIFT} offsets: a force range of at least "
                          f"{g.cells * (1 << F_BUCKET_SHIFT) / (1 << (22 - OFFSET_SHIFT)):g} pu for "
                          f"{g.cells} pieces")
    return first


def _saturate(value, fmt: QFormat):
    return np.clip(value, fmt.min_int, fmt.max_int)


def evaluate_quadratic(image: dict, x_words, f_words) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(current Q1.22 words, clamped, saturated): interp_quadratic's integer arithmetic."""
    x_coord, x_clamped = map_axis(x_words, image["axes"]["position"])
    f_coord, f_clamped = map_axis(f_words, image["axes"]["force"])
    one = 1 << COORD_FRAC
    ix, u = x_coord >> COORD_FRAC, x_coord & (one - 1)
    iy, v = f_coord >> COORD_FRAC, f_coord & (one - 1)
    c = image["coeffs"][ix, iy]  # (..., 5)
    half = 1 << (COORD_FRAC - 1)
    t1 = _saturate(((c[..., 1] << COORD_FRAC) + half + c[..., 3] * v) >> COORD_FRAC, Q_ENTRY)
    t2 = _saturate(((c[..., 2] << COORD_FRAC) + half + c[..., 4] * v) >> COORD_FRAC, Q_ENTRY)
    acc = (c[..., 0] << COORD_FRAC) + (1 << 9) + u * t1
    current, saturated = _limit((acc + v * t2) >> (2 * COORD_FRAC - 22))
    return current, x_clamped | f_clamped, saturated


# ------------------------------------------------------------------------- files
def _geometry_words(image: dict) -> list[int]:
    return image["axes"]["position"].words() + image["axes"]["force"].words()


def write_image(folder: Path, image: dict) -> list[Path]:
    """The .memh files of one image in ``folder`` (created)."""
    folder.mkdir(parents=True, exist_ok=True)
    method = image["method"]
    paths = [write_memh(folder / "geometry.memh", _geometry_words(image), Q_VARIABLE.bits,
                        GEOMETRY_WORDS, f"{method} geometry")]
    names = ["rows_even", "rows_odd"] if method == "bilinear" else [f"c{k}" for k in range(5)]
    for name in names:
        paths.append(write_memh(folder / f"{name}.memh", image[name], Q_ENTRY.bits, image["depth"],
                                f"{method} {name}"))
    if method == "quadratic":
        buckets = image["f_bucket"]
        paths.append(write_memh(folder / "f_bucket.memh", buckets, image["f_bits"], buckets.size,
                                "quadratic force buckets"))
    return paths


def describe(image: dict, folder: str) -> dict:
    """The JSON description of one image."""
    names = ["geometry"] + (["rows_even", "rows_odd"] if image["method"] == "bilinear"
                            else [f"c{k}" for k in range(5)] + ["f_bucket"])
    values = image["entries"] if image["method"] == "bilinear" else image["coeffs"][..., 0]
    return {
        "dir": folder,
        "files": [f"{n}.memh" for n in names],
        "shape": list(image["shape"]),
        "depth": image["depth"],
        "axes": {k: g.as_dict() for k, g in image["axes"].items()},
        "value_range_pu": [float(values.min()) / (1 << 16), float(values.max()) / (1 << 16)],
    }


def formats() -> dict:
    return {"port": {"bits": Q_VARIABLE.bits, "frac": Q_VARIABLE.frac},
            "entry": {"bits": Q_ENTRY.bits, "frac": Q_ENTRY.frac},
            "offset_shift": OFFSET_SHIFT, "scale_frac": SCALE_FRAC, "coordinate_frac": COORD_FRAC,
            "current_limit_pu": CURRENT_LIMIT / (1 << Q_VARIABLE.frac)}


def write_artefacts(out_dir: Path, config_dir: Path) -> list[Path]:
    """Writes interp/{bilinear,quadratic}/*.memh and interp/interp_tables.json into ``out_dir``."""
    from gen.actuator import load_actuator
    from gen.actuator_tables import quadratic_surface_table, sum_of_areas_table

    config = Path(config_dir) / "actuator.toml"
    act = load_actuator(config)
    root = Path(out_dir) / "interp"
    try:
        bilinear = bilinear_image(sum_of_areas_table(act))
        quadratic = quadratic_image(quadratic_surface_table(act))
    except FormatError as exc:
        # the tables follow from the config's [tables]: report it as one line naming the file
        raise ConfigError(config, "tables", f"the interpolator tables do not fit the HDL: {exc}") from None
    paths = write_image(root / "bilinear", bilinear) + write_image(root / "quadratic", quadratic)
    doc = {
        "formats": formats(),
        "bases": {"force_1pu_n": act.force_1pu_n, "current_a": act.base_current_a,
                  "position_m": act.base_position_m},
        "bilinear": describe(bilinear, "bilinear"),
        "quadratic": describe(quadratic, "quadratic"),
    }
    json_path = root / "interp_tables.json"
    json_path.write_text(json.dumps(doc, indent=1) + "\n")
    return paths + [json_path]
