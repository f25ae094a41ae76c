"""gen/interp_tables.py: quantised table images of the two force-field interpolators.

Checks the axis geometry (index and fraction of every breakpoint, clamping beyond the range), the
RAM layouts, that bad tables stop with a FormatError naming the fix, that the integer model (the
HDL's arithmetic) reproduces the float evaluators of gen/actuator_tables.py to within the
quantisation, and the artefacts ``write_artefacts`` writes.
"""
from __future__ import annotations

import doctest
import json
import re
from pathlib import Path

import numpy as np
import pytest

import gen.interp_tables as it
from gen.actuator import load_actuator
from gen.actuator_tables import (eval_quadratic_surface, eval_sum_of_areas, quadratic_surface_table,
                                 sum_of_areas_table)
from gen.config import CONFIG_DIR, ConfigError
from gen.fixedpoint import FormatError, read_memh

ROOT = Path(__file__).resolve().parents[2]

Q22 = 1 << 22


@pytest.fixture(scope="module")
def act():
    return load_actuator()


@pytest.fixture(scope="module")
def soa(act):
    return sum_of_areas_table(act)


@pytest.fixture(scope="module")
def quad(act):
    return quadratic_surface_table(act)


def words(pu) -> np.ndarray:
    return np.round(np.asarray(pu, float) * Q22).astype(np.int64)


def synthetic_bilinear(fn, shape=(30, 50), x=(-0.5, 0.5), f=(-1.0, 1.0)) -> dict:
    xb, fb = np.linspace(*x, shape[0]), np.linspace(*f, shape[1])
    xg, fg = np.meshgrid(xb, fb, indexing="ij")
    return {"x_breaks": xb, "f_breaks": fb, "current": fn(xg, fg)}


@pytest.mark.unit
def test_doctests():
    result = doctest.testmod(it)
    assert result.failed == 0 and result.attempted > 0


# --------------------------------------------------------------------------- axes
@pytest.mark.unit
@pytest.mark.parametrize("lo, hi, n", [(-0.5, 0.5, 30), (-1.0, 1.0, 50), (-0.5, 0.5, 31), (-1.0, 1.0, 31),
                                       (-0.37, 0.81, 17)])
def test_breakpoints_map_to_their_cell(lo, hi, n):
    points = np.linspace(lo, hi, n)
    g = it.axis_geometry(points, "axis")
    assert g.cells == n - 1 and g.limit <= g.edge < 1 << it.OFFSET_BITS
    coord, clamped = it.map_axis(words(points), g)
    index, frac = coord >> 16, coord & 0xFFFF
    assert not clamped.any()
    # every inner breakpoint starts its cell (fraction within a few LSB of 0, or just below 1 of the
    # previous cell); the last one ends the last cell
    pos = index + frac / 65536.0
    assert np.allclose(pos, np.arange(n), atol=4e-3)
    assert index.max() == n - 2 and frac.max() < 65536


@pytest.mark.unit
def test_axis_clamps_beyond_the_range():
    g = it.axis_geometry(np.linspace(-0.5, 0.5, 30), "position")
    coord, clamped = it.map_axis(words([-0.6, -0.5, -0.5 - 2 ** -16, 0.5, 0.5 + 2 ** -14, 1.9, -2.0]), g)
    assert clamped.tolist() == [True, False, False, False, True, True, True]
    assert coord[0] == 0 and coord[-1] == 0
    assert coord[4] == coord[5] == ((g.limit * g.scale) >> it.SCALE_FRAC)
    assert coord[4] >> 16 == 28


@pytest.mark.unit
def test_bad_axes_are_refused():
    with pytest.raises(FormatError, match="not uniform"):
        it.axis_geometry([0.0, 0.1, 0.3], "x")
    with pytest.raises(FormatError, match="not increasing"):
        it.axis_geometry([0.5, 0.0, -0.5], "x")
    with pytest.raises(FormatError, match="does not fit 17 bits"):
        it.axis_geometry(np.linspace(-0.01, 0.01, 30), "x")   # 1450 cells a pu
    with pytest.raises(FormatError, match="outside"):
        it.axis_geometry(np.linspace(-3.0, 3.0, 30), "x")     # beyond Q1.22


# --------------------------------------------------------------------------- sum of areas
@pytest.mark.unit
def test_bilinear_layout(soa):
    img = it.bilinear_image(soa)
    assert img["depth"] == 1024 and img["col_bits"] == 6
    q = img["entries"]
    for row in (0, 1, 14, 15, 28, 29):
        bank = img["rows_odd" if row & 1 else "rows_even"]
        base = (row >> 1) * 64
        assert bank[base:base + 50].tolist() == q[row].tolist()
        assert not bank[base + 50:base + 64].any()      # padding
    assert not img["rows_even"][15 * 64:].any() and not img["rows_odd"][15 * 64:].any()


@pytest.mark.unit
def test_bilinear_refuses_bad_tables(soa):
    wrong = synthetic_bilinear(lambda x, f: 0 * x, shape=(40, 50))
    with pytest.raises(FormatError, match="X_BREAKS/F_BREAKS"):
        it.bilinear_image(wrong)
    bad = dict(soa, current=soa["current"][:, :49])
    with pytest.raises(FormatError, match="breakpoints give"):
        it.bilinear_image(bad)
    big = dict(soa, current=np.where(np.arange(50) == 7, 2.5, soa["current"]))
    with pytest.raises(FormatError, match=r"entry \(0, 7\).*outside table entry Q2.16"):
        it.bilinear_image(big)
    nan = dict(soa, current=np.where(np.arange(50) == 3, np.nan, soa["current"]))
    with pytest.raises(FormatError, match="not finite"):
        it.bilinear_image(nan)


@pytest.mark.unit
def test_bilinear_constant_is_exact_and_linear_is_reproduced():
    # the areas sum to exactly 2^16: a constant table gives its own value bit for bit
    img = it.bilinear_image(synthetic_bilinear(lambda x, f: 0.3 + 0 * x))
    rng = np.random.default_rng(3)
    xw, fw = words(rng.uniform(-0.6, 0.6, 5000)), words(rng.uniform(-1.1, 1.1, 5000))
    cur, _, _ = it.evaluate_bilinear(img, xw, fw)
    assert np.all(cur == round(0.3 * 65536) * 64)
    # a bilinear function is interpolated exactly up to the quantisation
    fn = lambda x, f: 0.2 - 0.4 * x + 0.7 * f + 0.5 * x * f  # noqa: E731
    img = it.bilinear_image(synthetic_bilinear(fn))
    x, f = rng.uniform(-0.5, 0.5, 5000), rng.uniform(-1.0, 1.0, 5000)
    cur, clamped, sat = it.evaluate_bilinear(img, words(x), words(f))
    assert not clamped.any() and not sat.any()
    assert np.max(np.abs(cur / Q22 - fn(x, f))) < 1e-4


@pytest.mark.unit
def test_bilinear_matches_the_float_evaluator(soa):
    img = it.bilinear_image(soa)
    rng = np.random.default_rng(4)
    x, f = rng.uniform(-0.55, 0.55, 20000), rng.uniform(-1.1, 1.1, 20000)
    cur, clamped, sat = it.evaluate_bilinear(img, words(x), words(f))
    ref = eval_sum_of_areas(soa, f, x)   # saturated at +-1 pu like the HDL
    assert np.max(np.abs(cur / Q22 - ref)) < 2e-4
    assert clamped.tolist() == ((np.abs(x) > 0.5 + 2 ** -16) | (np.abs(f) > 1.0 + 2 ** -16)).tolist()
    assert sat.any() and np.all(np.abs(cur[sat]) == Q22)


# --------------------------------------------------------------------------- surfaces
@pytest.mark.unit
def test_quadratic_layout_and_refusals(quad):
    img = it.quadratic_image(quad)
    assert img["depth"] == 1024 and img["f_bits"] == 5
    for k in range(5):
        assert img[f"c{k}"][3 * 32 + 7] == img["coeffs"][3, 7, k]
        assert not img[f"c{k}"][3 * 32 + 30:3 * 32 + 32].any()
    with pytest.raises(FormatError, match="X_PIECES/F_PIECES"):
        it.quadratic_image(dict(quad, x_edges=np.linspace(-0.5, 0.5, 21), coeffs=quad["coeffs"][:20]))
    c = quad["coeffs"].copy()
    c[4, 5, 1], c[4, 5, 3] = 1.9, 0.5           # c1 + c3 v reaches 2.4 pu at v = 1
    with pytest.raises(FormatError, match=r"piece \(4, 5\): c1 \+ c3 v"):
        it.quadratic_image(dict(quad, coeffs=c))
    with pytest.raises(FormatError, match="coefficients are"):
        it.quadratic_image(dict(quad, coeffs=quad["coeffs"][..., :4]))


@pytest.mark.unit
def test_quadratic_matches_the_float_evaluator(quad):
    img = it.quadratic_image(quad)
    rng = np.random.default_rng(5)
    # away from the piece edges, where neighbouring surfaces need not meet
    j, k = rng.integers(0, 30, 20000), rng.integers(0, 30, 20000)
    u, v = rng.uniform(0.01, 0.99, 20000), rng.uniform(0.01, 0.99, 20000)
    x = -0.5 + (j + u) / 30.0
    f = -1.0 + 2.0 * (k + v) / 30.0
    cur, clamped, _ = it.evaluate_quadratic(img, words(x), words(f))
    ref = eval_quadratic_surface(quad, f, x)
    assert not clamped.any()
    assert np.max(np.abs(cur / Q22 - ref)) < 2e-4


# --------------------------------------------------------------------------- artefacts
@pytest.mark.unit
def test_write_artefacts(tmp_path):
    paths = it.write_artefacts(tmp_path, CONFIG_DIR)
    names = sorted(p.relative_to(tmp_path).as_posix() for p in paths)
    assert names == sorted(["interp/bilinear/geometry.memh", "interp/bilinear/rows_even.memh",
                            "interp/bilinear/rows_odd.memh", "interp/quadratic/geometry.memh"]
                           + [f"interp/quadratic/c{k}.memh" for k in range(5)]
                           + ["interp/quadratic/f_bucket.memh", "interp/interp_tables.json"])
    doc = json.loads((tmp_path / "interp/interp_tables.json").read_text())
    assert doc["formats"]["entry"] == {"bits": 18, "frac": 16}
    assert doc["bilinear"]["shape"] == [30, 50] and doc["quadratic"]["shape"] == [30, 30]
    assert doc["bases"]["force_1pu_n"] > 0
    for method in ("bilinear", "quadratic"):
        d = doc[method]
        geometry = read_memh(tmp_path / "interp" / method / "geometry.memh", 24, 8)
        axes = d["axes"]
        assert geometry == [axes[a][k] for a in ("position", "force")
                            for k in ("base_word", "scale_word", "limit_word", "edge_word")]
        for name in d["files"][1:]:
            if name == "f_bucket.memh":   # 5-bit piece indices, one a force bucket
                assert len(read_memh(tmp_path / "interp" / method / name, 5, 64)) == 64
            else:
                assert len(read_memh(tmp_path / "interp" / method / name, 18, d["depth"])) == 1024
        assert axes["position"]["lo_pu"] == -0.5 and axes["force"]["hi_pu"] == 1.0


@pytest.mark.unit
def test_a_config_the_hdl_cannot_take_is_one_config_error(tmp_path):
    text = (CONFIG_DIR / "actuator.toml").read_text()
    assert "sum_of_areas_breakpoints = [30, 50]" in text
    (tmp_path / "actuator.toml").write_text(text.replace("sum_of_areas_breakpoints = [30, 50]",
                                                         "sum_of_areas_breakpoints = [40, 50]"))
    with pytest.raises(ConfigError) as err:
        it.write_artefacts(tmp_path / "out", tmp_path)
    message = str(err.value)
    assert "\n" not in message and "actuator.toml: tables:" in message and "X_BREAKS" in message
    assert not (tmp_path / "out" / "interp").exists()


# --------------------------------------------------------------------------- force buckets
@pytest.mark.unit
def test_force_buckets_hold_the_piece_of_every_offset():
    """interp_quadratic reads c3 at iy0 and iy0 + 1 of the offset's bucket: for every offset of the
    real axis the piece the multiplier finds is one of the two."""
    img = it.quadratic_image(quadratic_surface_table(load_actuator(CONFIG_DIR / "actuator.toml")))
    g = img["axes"]["force"]
    offsets = np.arange(g.limit + 1)
    iy = (offsets * g.scale) >> (it.SCALE_FRAC + it.COORD_FRAC)
    iy0 = img["f_bucket"][offsets >> it.F_BUCKET_SHIFT]
    assert np.all((iy == iy0) | (iy == iy0 + 1))
    assert np.any(iy == iy0 + 1) and np.any(iy == iy0)    # both candidates are used


@pytest.mark.unit
def test_force_buckets_refuse_a_narrow_force_range():
    with pytest.raises(FormatError, match="reads c3 of two pieces"):
        it.force_buckets(it.axis_geometry(np.linspace(-0.4, 0.4, 31), "force"))


@pytest.mark.unit
def test_the_hdl_bucket_shift_is_the_generators():
    text = (ROOT / "hdl/interp_quadratic.sv").read_text()
    m = re.search(r"localparam int FBucketShift = (\d+);", text)
    assert m and int(m.group(1)) == it.F_BUCKET_SHIFT, \
        "hdl/interp_quadratic.sv FBucketShift and gen.interp_tables.F_BUCKET_SHIFT must be equal"
