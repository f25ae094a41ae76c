"""Float tables of the inverse nonlinearity i_c(F, x) for the two FPGA interpolators (Table III).

Everything is per-unit: position ``x/x0``, force ``F/force_1pu``, current ``i_c/i_c,max``. Where a
(F, x) pair is unattainable with ``|i_c| <= i_c,max`` the ``attainable`` mask says so and the table
holds the force law continued past i_c,max (weak coil at 0 A), clamped to
``+-node_current_limit_pu`` (config, 1.2 pu); the interpolator's output saturates at +-1 pu, so an
unattainable force still gets the clamped current +-1 pu. (Nodes clamped at exactly 1 pu would
cut the current short in every cell that straddles the attainable boundary.)

(a) Sum of areas: the current on a uniform grid of position x force breakpoints (30 x 50); the
    interpolator weights the four nearest values with the opposite areas (bilinear).
(b) Piecewise 2nd-order surfaces: a uniform grid of 30 x 30 pieces; in each piece, with the local
    coordinates ``u`` (position) and ``v`` (force) in [0, 1),
    ``i = c0 + c1 u + c2 v + c3 u v + c4 v^2``, fitted by least squares (multiple regression) to
    the exact inverse at ``m x m`` sample points inside the piece. This term set is the contract
    with the HDL (``interp_quadratic``): do not change it.

The reference evaluators ``eval_sum_of_areas`` and ``eval_quadratic_surface`` define how a point
maps to its cell/piece (the HDL must do the same), and ``table_errors`` measures the force error
``F(i_interp(F, x), x) - F`` in newtons over the attainable operating range.

>>> from gen.actuator import load_actuator
>>> act = load_actuator()
>>> soa = sum_of_areas_table(act)
>>> soa["current"].shape, soa["x_breaks"].shape, soa["f_breaks"].shape
((30, 50), (30,), (50,))
>>> bool(np.isclose(eval_sum_of_areas(soa, soa["f_breaks"][7], soa["x_breaks"][3]), soa["current"][3, 7]))
True
"""
from __future__ import annotations

import numpy as np

from gen.actuator import Actuator

QUADRATIC_TERMS = ("1", "u", "v", "u*v", "v*v")  # c0..c4 of each piece, in this order


def quadratic_basis(u, v) -> np.ndarray:
    """Regressors [1, u, v, u v, v^2] of the piecewise surface, stacked on the last axis."""
    u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
    return np.stack([np.ones_like(u), u, v, u * v, v * v], axis=-1)


def sum_of_areas_table(act: Actuator) -> dict:
    """Current (pu) on the uniform (position x force) breakpoint grid, with the attainable mask.

    Returns ``dict(x_breaks (nx,), f_breaks (nf,), current (nx, nf), attainable (nx, nf))``.
    """
    nx, nf = act.params.sum_of_areas_breakpoints
    x_breaks = np.linspace(*act.position_range_pu, nx)
    f_breaks = np.linspace(*act.force_range_pu, nf)
    xg, fg = np.meshgrid(x_breaks, f_breaks, indexing="ij")
    return {
        "x_breaks": x_breaks,
        "f_breaks": f_breaks,
        "current": act.inverse_current_pu(fg, xg, act.params.node_current_limit_pu),
        "attainable": act.attainable_pu(fg, xg),
    }


def piece_samples(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Local (u, v) of the m x m regression samples of a piece: centres of an m x m sub-grid."""
    local = (np.arange(m) + 0.5) / m
    uu, vv = np.meshgrid(local, local, indexing="ij")
    return uu.ravel(), vv.ravel()


def fit_pieces(samples: np.ndarray, m: int) -> np.ndarray:
    """Least-squares coefficients c0..c4 of every piece from its samples ``(..., m*m)`` at
    ``piece_samples(m)``; the same local points in every piece, so one pseudo-inverse serves all.

    >>> u, v = piece_samples(4)
    >>> (fit_pieces(0.5 - 0.25 * u * v + v * v, 4).round(12) + 0.0).tolist()
    [0.5, 0.0, 0.0, -0.25, 1.0]
    """
    u, v = piece_samples(m)
    return np.einsum("kn,...n->...k", np.linalg.pinv(quadratic_basis(u, v)), samples)


def quadratic_surface_table(act: Actuator) -> dict:
    """Least-squares 2nd-order surface of every piece (pu), coefficients in the order c0..c4.

    Returns ``dict(x_edges (px+1,), f_edges (pf+1,), coeffs (px, pf, 5), fit_rms_pu (px, pf),
    attainable_fraction (px, pf), limit_binding_pieces)``; the last counts the pieces that hold an
    attainable sample and also a sample clamped at the node limit (0: the limit distorts no fit
    that matters).
    """
    px, pf = act.params.quadratic_pieces
    m = act.params.fit_samples_per_piece
    limit = act.params.node_current_limit_pu
    x_edges = np.linspace(*act.position_range_pu, px + 1)
    f_edges = np.linspace(*act.force_range_pu, pf + 1)
    u, v = piece_samples(m)
    dx, df = np.diff(x_edges)[0], np.diff(f_edges)[0]
    xs = x_edges[:-1, None, None] + dx * u[None, None, :]      # (px, 1, m*m)
    fs = f_edges[None, :-1, None] + df * v[None, None, :]      # (1, pf, m*m)
    xs, fs = np.broadcast_arrays(xs, fs)
    current = act.inverse_current_pu(fs, xs, limit)            # (px, pf, m*m)
    attainable = act.attainable_pu(fs, xs)
    coeffs = fit_pieces(current, m)
    residual = current - np.einsum("nk,ijk->ijn", quadratic_basis(u, v), coeffs)
    binding = np.any(attainable, axis=-1) & np.any(np.abs(current) >= limit, axis=-1)
    return {
        "x_edges": x_edges,
        "f_edges": f_edges,
        "coeffs": coeffs,
        "fit_rms_pu": np.sqrt(np.mean(residual ** 2, axis=-1)),
        "attainable_fraction": attainable.mean(axis=-1),
        "limit_binding_pieces": int(binding.sum()),
    }


def _locate(edges_or_breaks: np.ndarray, value: np.ndarray, cells: int):
    """Cell index in [0, cells-1] and the local coordinate of ``value`` on a uniform grid."""
    lo, hi = edges_or_breaks[0], edges_or_breaks[-1]
    scaled = (np.asarray(value, float) - lo) / (hi - lo) * cells
    index = np.clip(np.floor(scaled), 0, cells - 1).astype(int)
    return index, np.clip(scaled - index, 0.0, 1.0)


def eval_sum_of_areas(table: dict, f_pu, x_pu, saturate: bool = True) -> np.ndarray:
    """Sum of areas at (f_pu, x_pu): the four nearest values times the opposite areas (bilinear).

    Cell ``j`` of position holds ``x_breaks[j] <= x < x_breaks[j+1]`` with the fraction
    ``p = (x - x_breaks[j]) / dx``; the same for force (``k``, ``q``). Outside the ranges the edge cell
    is used with its fraction clamped to [0, 1]. The output saturates at +-1 pu unless ``saturate``
    is False.
    """
    xb, fb, cur = table["x_breaks"], table["f_breaks"], table["current"]
    j, p = _locate(xb, x_pu, len(xb) - 1)
    k, q = _locate(fb, f_pu, len(fb) - 1)
    out = ((1 - p) * (1 - q) * cur[j, k] + (1 - p) * q * cur[j, k + 1]
           + p * (1 - q) * cur[j + 1, k] + p * q * cur[j + 1, k + 1])
    return np.clip(out, -1.0, 1.0) if saturate else out


def eval_quadratic_surface(table: dict, f_pu, x_pu, saturate: bool = True) -> np.ndarray:
    """Piecewise 2nd-order surface at (f_pu, x_pu): ``c0 + c1 u + c2 v + c3 u v + c4 v^2`` of its piece.

    Piece ``j`` holds ``x_edges[j] <= x < x_edges[j+1]``, ``u = (x - x_edges[j]) / dx``; the same for
    force (``k``, ``v``). Outside the ranges: the edge piece, u and v clamped to [0, 1]. The output
    saturates at +-1 pu unless ``saturate`` is False.
    """
    xe, fe, c = table["x_edges"], table["f_edges"], table["coeffs"]
    j, u = _locate(xe, x_pu, len(xe) - 1)
    k, v = _locate(fe, f_pu, len(fe) - 1)
    out = np.einsum("...k,...k->...", quadratic_basis(u, v), c[j, k])
    return np.clip(out, -1.0, 1.0) if saturate else out


def force_errors_n(act: Actuator, current_pu, f_pu, x_pu) -> np.ndarray:
    """F(i, x) - F in newtons, with the current clamped to +-1 pu (the amplifier limit)."""
    i = np.clip(np.asarray(current_pu, float), -1.0, 1.0)
    return (act.force_pu(i, x_pu) - np.asarray(f_pu, float)) * act.force_1pu_n


def table_errors(act: Actuator, n: int = 301, tables: dict | None = None) -> dict:
    """rms / max |F(i_interp(F, x), x) - F| (N) of both float tables over the attainable operating range.

    ``n`` x ``n`` uniform points (``act.operating_points(n)``); unattainable points are left out,
    since no current can produce their force.
    """
    if tables is None:
        tables = {"sum_of_areas": sum_of_areas_table(act), "quadratic_surface": quadratic_surface_table(act)}
    f_pu, x_pu, ok = act.operating_points(n)
    f_pu, x_pu = f_pu[ok], x_pu[ok]
    out = {"points": int(ok.sum()), "grid": [n, n], "attainable_fraction": float(ok.mean())}
    for name, evaluate in (("sum_of_areas", eval_sum_of_areas), ("quadratic_surface", eval_quadratic_surface)):
        err = force_errors_n(act, evaluate(tables[name], f_pu, x_pu), f_pu, x_pu)
        out[name] = {"rms_n": float(np.sqrt(np.mean(err ** 2))), "max_n": float(np.max(np.abs(err)))}
    return out
