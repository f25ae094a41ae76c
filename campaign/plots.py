"""PNG plots of a campaign (matplotlib, Agg): a figure against an axis, a pass/fail map over two axes.

- ``figure_<y>_vs_<x>[_by_<series>].png``: one line per combination of the other axes (sample,
  replicate included); more than eight lines become the median with a min-max band over the
  others; with ``series = "axis"``, one median line and band per value of that axis. Points
  that do not pass (criteria, or unstable) are marked with a red cross; failed runs are left out
  (their count is in the title).
- ``map_<x>_<y>.png``: a cell per (x, y) value pair, coloured by the share of its points that
  pass (red 0 .. green 1), labelled passed/finished; cells with failed runs say so.
"""
from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from campaign.spec import OPTION_UNITS, Campaign, Plot, key_unit  # noqa: E402
from campaign.table import _verdict  # noqa: E402

MAX_LINES = 8


def _label(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def axis_label(c: Campaign, name: str) -> str:
    """An axis or figure column with its unit: ``speed (rpm)``, ``sensor1_peak_pu (pu)``, a model
    error as the factor or offset it applies to its config key."""
    axis = next((a for a in c.axes if a.name == name), None)
    if axis is not None and axis.kind == "config":
        what = f"{axis.config} {axis.key}"
        return {"scale": f"{name} (× nominal {what})", "offset": f"{name} (nominal + offset, {what})"}.get(
            axis.mode, f"{name} ({what})")
    if axis is not None:
        unit = OPTION_UNITS.get(name)
        return f"{name} ({unit})" if unit else name
    figure = next((f for f in c.collect if f.name == name), None)
    unit = key_unit(figure.key if figure else name)
    if unit == "pu" and "current" not in name and "force" not in name and "disturbance" not in name:
        unit = "pu of the air gap"
    return f"{name} ({unit})" if unit else name


def _sortable(values: list[Any]) -> list[Any]:
    try:
        return sorted(values)
    except TypeError:
        return sorted(values, key=str)


def figure_plot(c: Campaign, rows: list[dict], plot: Plot, path: Path) -> Path:
    others = [a.name for a in c.axes if a.name != plot.x]
    # A random x axis is drawn once per sample, with the other random axes: the points are a
    # scatter, one colour per combination of the grid axes.
    x_random = c.axis(plot.x).random
    if x_random:
        others = [a.name for a in c.axes if not a.random]
    others += (["sample"] if c.samples and not x_random else []) + (["replicate"] if c.replicates > 1 else [])
    ok = [r for r in rows if r["status"] == "ok" and isinstance(r.get(plot.y), (int, float))
          and not isinstance(r.get(plot.y), bool) and math.isfinite(r[plot.y])]
    failed = sum(r["status"] == "failed" for r in rows)
    series: dict[tuple, list[dict]] = {}
    for r in ok:
        series.setdefault(tuple(r[o] for o in others), []).append(r)
    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=110)
    if plot.series:
        for n, value in enumerate(_sortable(list(dict.fromkeys(r[plot.series] for r in ok)))):
            group = [r for r in ok if r[plot.series] == value]
            xs = _sortable(list({r[plot.x] for r in group}))
            ys = [[r[plot.y] for r in group if r[plot.x] == x] for x in xs]
            colour = f"C{n % 10}"
            ax.plot(xs, [float(np.median(v)) for v in ys], marker="o", ms=4, color=colour,
                    label=f"{plot.series}={_label(value)}" + (" (median)" if max(map(len, ys)) > 1 else ""))
            if max(map(len, ys)) > 1:
                ax.fill_between(xs, [min(v) for v in ys], [max(v) for v in ys], color=colour, alpha=0.12)
    elif x_random:
        for n, (key, group) in enumerate(series.items()):
            label = ", ".join(f"{o}={_label(v)}" for o, v in zip(others, key)) or f"{len(group)} draws"
            ax.scatter([r[plot.x] for r in group], [r[plot.y] for r in group], s=14, color=f"C{n % 10}", label=label)
    elif len(series) <= MAX_LINES:
        for key, group in series.items():
            group.sort(key=lambda r: r[plot.x])
            label = ", ".join(f"{o}={_label(v)}" for o, v in zip(others, key)) or None
            ax.plot([r[plot.x] for r in group], [r[plot.y] for r in group], marker="o", ms=4, label=label)
    else:
        xs = _sortable(list({r[plot.x] for r in ok}))
        med, lo, hi = [], [], []
        for x in xs:
            ys = [r[plot.y] for r in ok if r[plot.x] == x]
            med.append(float(np.median(ys)))
            lo.append(min(ys))
            hi.append(max(ys))
        ax.scatter([r[plot.x] for r in ok], [r[plot.y] for r in ok], s=8, color="0.6", label=f"{len(ok)} runs")
        ax.fill_between(xs, lo, hi, color="C0", alpha=0.15, label=f"min-max over {len(series)} combinations")
        ax.plot(xs, med, color="C0", marker="o", ms=4, label="median")
    bad = [r for r in ok if _verdict(r) is False]
    if bad:
        ax.scatter([r[plot.x] for r in bad], [r[plot.y] for r in bad], marker="x", s=50, color="red",
                   zorder=5, label="not passed" if c.criteria else "unstable")
    ax.set_xlabel(axis_label(c, plot.x))
    ax.set_ylabel(axis_label(c, plot.y))
    title = f"{c.name}: {plot.y} against {plot.x} ({c.scenario})"
    if failed:
        title += f" — {failed} failed runs not shown"
    if plot.series:
        title += f"; bands: min-max over the other axes"
    ax.set_title("\n".join(textwrap.wrap(title, 80)), fontsize=9)
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def map_plot(c: Campaign, rows: list[dict], plot: Plot, path: Path) -> Path:
    xs = _sortable(list(dict.fromkeys(r[plot.x] for r in rows)))
    ys = _sortable(list(dict.fromkeys(r[plot.y] for r in rows)))
    share = np.full((len(ys), len(xs)), np.nan)
    text = [["" for _ in xs] for _ in ys]
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            cell = [r for r in rows if r[plot.x] == x and r[plot.y] == y]
            done = [r for r in cell if r["status"] == "ok"]
            nfail = sum(r["status"] == "failed" for r in cell)
            npend = sum(r["status"] == "pending" for r in cell)
            if done:
                npass = sum(_verdict(r) is True for r in done)
                share[j, i] = npass / len(done)
                text[j][i] = f"{npass}/{len(done)}"
            if nfail:
                text[j][i] += ("\n" if text[j][i] else "") + f"{nfail} failed"
            if npend:
                text[j][i] += ("\n" if text[j][i] else "") + f"{npend} pending"
    fig, ax = plt.subplots(figsize=(max(4.5, 1.0 + 0.9 * len(xs)), max(3.5, 1.0 + 0.6 * len(ys))), dpi=110)
    cmap = matplotlib.colormaps["RdYlGn"].with_extremes(bad="0.85")
    im = ax.imshow(np.ma.masked_invalid(share), cmap=cmap, vmin=0.0, vmax=1.0, origin="lower", aspect="auto")
    for j in range(len(ys)):
        for i in range(len(xs)):
            if text[j][i]:
                ax.text(i, j, text[j][i], ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(xs)), [_label(v) for v in xs], fontsize=8)
    ax.set_yticks(range(len(ys)), [_label(v) for v in ys], fontsize=8)
    ax.set_xlabel(axis_label(c, plot.x))
    ax.set_ylabel(axis_label(c, plot.y))
    what = f"pass ({c.criteria.source})" if c.criteria else ("are stable" if c.unstable else "ran ok")
    ax.set_title("\n".join(textwrap.wrap(f"{c.name}: share of points that {what}", 60)), fontsize=8)
    fig.colorbar(im, ax=ax, label="share passed")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def make_plots(c: Campaign, rows: list[dict], out: Path) -> list[Path]:
    folder = out / "plots"
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for p in c.plots:
        if p.kind == "figure":
            name = f"figure_{p.y}_vs_{p.x}" + (f"_by_{p.series}" if p.series else "")
            written.append(figure_plot(c, rows, p, folder / f"{name}.png"))
        else:
            written.append(map_plot(c, rows, p, folder / f"map_{p.x}_{p.y}.png"))
    return written
