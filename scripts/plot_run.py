#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Plot a hil_bench run like the paper's Figs. 5-7: the sensor-one position and the modal
weighting factors of bending modes 1-4 (x plane) over time; with a second CSV both are drawn
over each other (e.g. compensated against uncompensated, Fig. 7).

    scripts/plot_run.py RUN.csv [OTHER.csv] --out DIR [--label A --label B] [--plane x|y]
                        [--report RUN.json [--report OTHER.json]]

Reads the CSV that ``hil_bench --csv`` writes (one row per 50 us sample; columns of
host/lcm/sample_csv.h: ``time_s``, ``sensor_position_um[0]``, ``modal_weighting_x_um[0..3]``, ...)
and writes into DIR (a ``--plant full`` CSV's further modes, ``[4..]``, are not drawn):

- ``response.png``: sensor one (x) on top, the four modal weighting factors below (the figures'
  layout), all in um;
- ``sensor1.png`` and ``modal_weighting.png``: the same two parts on their own.

With ``--report`` (one per CSV) each modal weighting axis is marked with the mode's damping
identified from that CSV (scripts/modal_damping.py; the report gives the event time and the
model): frequency, damping ratio, and whether the fit is confident. The `compensation` scenario's
one report serves both of its CSVs.

Bad input (a missing file, a CSV without the columns) is one line on stderr and exit code 2.

>>> label_of(Path("build/reports/compensation.uncompensated.csv"))
'compensation.uncompensated'
>>> column_names("x")[:2]
['time_s', 'sensor_position_um[0]']
"""
from __future__ import annotations

import csv
import io
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(1, str(Path(__file__).resolve().parent.parent))
from gen.cli_args import OneLineParser, PathArg, Text, os_error_line, output_folder, write_output  # noqa: E402
import modal_damping  # noqa: E402  (before numpy: it sets the BLAS thread count the fits need)
import numpy as np  # noqa: E402


class PlotError(Exception):
    """Bad input: one line naming the problem and the fix."""


def column_names(plane: str) -> list[str]:
    """Columns a plot needs: time, sensor one (x) and the plane's modal weighting factors 1-4."""
    return ["time_s", "sensor_position_um[0]"] + [f"modal_weighting_{plane}_um[{n}]" for n in range(4)]


def label_of(path: Path) -> str:
    """Default legend label of a run: its file name without the extension."""
    return Path(path).stem


def read_run(path: Path, plane: str) -> dict[str, np.ndarray]:
    """The columns of ``column_names(plane)`` of a hil_bench CSV as float arrays."""
    path = Path(path)
    if not path.is_file():
        raise PlotError(f"{path}: no such CSV (write one with hil_bench --csv FILE)")
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise PlotError(f"{path}: empty file (expected a hil_bench CSV with a header row)") from None
        wanted = column_names(plane)
        missing = [c for c in wanted if c not in header]
        if missing:
            raise PlotError(f"{path}: not a hil_bench CSV, missing columns {missing} (write it with hil_bench --csv)")
        index = [header.index(c) for c in wanted]
        rows = []
        for number, row in enumerate(reader, start=2):
            try:
                rows.append([float(row[i]) for i in index])
            except (ValueError, IndexError):
                raise PlotError(f"{path}: line {number} is not a row of numbers") from None
    if not rows:
        raise PlotError(f"{path}: no samples after the header")
    data = np.asarray(rows)
    return {name: data[:, k] for k, name in enumerate(wanted)}


def damping_marks(csv_path: Path, report_path: Path, plane: str) -> list[str]:
    """One mark per mode 1-4 of ``plane``: the identified frequency and damping ratio of the run."""
    import json

    if not Path(report_path).is_file():
        raise PlotError(f"{report_path}: no such report (write one with hil_bench --report FILE)")
    report = json.loads(Path(report_path).read_text())
    try:   # from this CSV (a report's modal_damping may belong to another of its runs)
        entries = modal_damping.identify_run(modal_damping.read_csv(csv_path), report, Path(report.get("model") or ""),
                                             max_mode=4)
    except modal_damping.InputError as e:
        raise PlotError(str(e)) from None
    marks = []
    for n in range(1, 5):
        e = next((e for e in entries if e["plane"] == plane and e["mode"] == n), None)
        if e is None or e["damping_ratio"] is None:
            marks.append("damping: not identified" + ("" if e is None or e["excited"] else " (not excited)"))
        else:
            marks.append(f"{e['frequency_hz']:.1f} Hz, zeta {e['damping_ratio']:.4f}"
                         + ("" if e["confident"] else " (not confident)"))
    return marks


def plot(runs: list[tuple[str, dict[str, np.ndarray]]], plane: str, out: Path,
         marks: list[list[str]] | None = None) -> list[Path]:
    """Write response.png, sensor1.png and modal_weighting.png into ``out``; returns the paths.
    ``marks``: per run, the text marked on each mode's axis (the identified damping)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    modes = [f"modal_weighting_{plane}_um[{n}]" for n in range(4)]
    styles = ["-", "--", ":", "-."]

    def sensor(ax):
        for (label, d), style in zip(runs, styles):
            ax.plot(d["time_s"] * 1e3, d["sensor_position_um[0]"], style, lw=1.0, label=label)
        ax.set_ylabel("sensor one x (um)")
        ax.grid(True, alpha=0.3)
        if len(runs) > 1:
            ax.legend(loc="best", fontsize=8)

    def modal(ax, n):
        for (label, d), style in zip(runs, styles):
            ax.plot(d["time_s"] * 1e3, d[modes[n]], style, lw=0.8, label=label)
        ax.set_ylabel(f"mode {n + 1} ({plane}, um)")
        ax.grid(True, alpha=0.3)
        if marks:
            text = "\n".join((f"{label}: " if len(runs) > 1 else "") + m[n] for (label, _), m in zip(runs, marks))
            ax.text(0.99, 0.95, text, transform=ax.transAxes, ha="right", va="top", fontsize=7,
                    bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})

    def save(fig, path):   # whole or not at all, never replacing a link, device or FIFO (gen/cli_args.py)
        png = io.BytesIO()
        fig.savefig(png, format="png", dpi=110)
        write_output(path, png.getvalue())

    written = []
    fig, axes = plt.subplots(5, 1, figsize=(7, 9), sharex=True)
    sensor(axes[0])
    for n in range(4):
        modal(axes[n + 1], n)
    axes[-1].set_xlabel("time (ms)")
    fig.suptitle("sensor-one position and modal weighting factors of modes 1-4")
    fig.tight_layout()
    written.append(out / "response.png")
    save(fig, written[-1])
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3))
    sensor(ax)
    ax.set_xlabel("time (ms)")
    fig.tight_layout()
    written.append(out / "sensor1.png")
    save(fig, written[-1])
    plt.close(fig)

    fig, axes = plt.subplots(4, 1, figsize=(7, 7), sharex=True)
    for n in range(4):
        modal(axes[n], n)
    axes[0].legend(loc="best", fontsize=8) if len(runs) > 1 else None
    axes[-1].set_xlabel("time (ms)")
    fig.tight_layout()
    written.append(out / "modal_weighting.png")
    save(fig, written[-1])
    plt.close(fig)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="plot_run.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=PathArg("in"), metavar="RUN.csv", help="one or two hil_bench CSVs")
    parser.add_argument("--out", type=PathArg("out", folder=True), required=True, help="folder for the PNGs")
    parser.add_argument("--label", action="append", default=[], type=Text("a label"),
                        help="legend label of each CSV, in order")
    parser.add_argument("--plane", choices=["x", "y"], default="x", help="plane of the modal weighting factors")
    parser.add_argument("--report", action="append", default=[], type=PathArg("in"),
                        help="report JSON of each CSV, in order: mark each mode's identified damping")
    args = parser.parse_args(argv)
    try:
        if len(args.runs) > 2:
            raise PlotError(f"{len(args.runs)} CSVs given: plot one run, or two against each other")
        if args.label and len(args.label) != len(args.runs):
            raise PlotError(f"{len(args.label)} --label for {len(args.runs)} CSVs: give one per CSV or none")
        labels = args.label or [label_of(p) for p in args.runs]
        if args.report and len(args.report) != len(args.runs):
            raise PlotError(f"{len(args.report)} --report for {len(args.runs)} CSVs: give one per CSV or none")
        runs = [(label, read_run(p, args.plane)) for label, p in zip(labels, args.runs)]
        problem = output_folder(args.out)
        if problem:
            raise PlotError(f"--out {args.out}: {problem}")
        marks = [damping_marks(c, r, args.plane) for c, r in zip(args.runs, args.report)] or None
        for path in plot(runs, args.plane, args.out, marks):
            print(path)
    except PlotError as e:
        print(f"plot_run: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # a PNG that cannot be written (a full disk, a device in the way)
        print(f"plot_run: error: {os_error_line(e)}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
