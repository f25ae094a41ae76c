#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Per-mode damping identified from a bench run (docs/modal_damping.md).

Reads a run's CSV (``modal_weighting_{x,y}_um[0..3]``: the plant's modal coordinates of bending
modes 1-4 of each plane; with ``--plant full`` also ``[4..]``, every further bending mode of the
full plant) and its report JSON (event time, model folder, plant), and identifies, for each mode
the CSV carries, its closed-loop frequency and damping ratio from the free response after the
event, by the matrix pencil method (a Prony-family fit of a sum of damped exponentials,
SVD-truncated):

1. the modal signal band-passed around the mode's open-loop frequency (a causal Butterworth from
   the event on: a filtered damped sinusoid keeps its pole, and the filter's own transient has
   died out ``settle_s`` later, where the window starts; a zero-phase filter would add a growing
   transient at the window's end; the upper edge stops at 0.45x the sample rate, which matters
   for the full plant's highest modes), decimated to about 4x the band's upper edge;
2. the matrix pencil of that window at a fixed model order gives the discrete poles z_k; the
   amplitudes by least squares; poles in the band are kept;
3. the mode's pole is the in-band pole with the largest energy over the window (|a|^2 sum |z|^2n);
   ``fit_quality`` is the fraction of the window's energy that the fit reproduces (1 - |residual|^2 /
   |signal|^2); ``damping_ratio_spread`` is the change of the identified damping between the first
   and the last two thirds of the window, each fitted alone (its pole nearest the whole window's): a
   second, independent confidence figure;
4. steps 1-3 repeated over windows that end N_TAU = 3 ... 5 time constants of that pole after the
   start: the result is the window with the median damping, and the median spread (window_family).

Why not the logarithmic decrement: in the flexible variants a bending mode appears in the loop as
two close poles (the plant mode and its observer image, e.g. 392 and 401 Hz for the 2nd mode):
their beating makes the envelope non-exponential (a plateau, then a slow fall), and the decrement
of such an envelope is not the damping of either pole. The pencil separates them.

The prediction beside it: the closed-loop eigen-analysis of gen/closed_loop.py (flexible_mode_damping
of the run's controller against the analysis plant), computed when asked (``predict``). It covers
the analysis plant's bending modes (plant.json); a mode it does not cover (the full plant's higher
modes) has null prediction keys.

Usage::

    scripts/modal_damping.py RUN.csv --report RUN.json [--write] [--predict]

prints one line per mode and a summary; ``--write`` adds ``modal_damping`` and
``modal_damping_summary`` to the report JSON; ``--predict`` adds the predicted damping and the
difference to each mode (needs the repository's ``gen`` package and config/).
"""
from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

# One BLAS thread: the pencil's matrices are small (a few hundred square), and OpenBLAS's threads
# waiting for a busy second core made one mode's fit 50x slower (2.8 s of CPU instead of 0.05 s,
# measured at load 8 on two cores). Only takes effect when numpy is not imported yet.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import scipy.signal  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(1, str(REPO))
from gen.cli_args import OneLineParser, PathArg, os_error_line, write_output  # noqa: E402

PLANES = ("x", "y")
SETTLE_S = 0.005           # skip the forced part right after the step
BAND = (0.75, 1.3)         # band-pass edges, x the mode's open-loop frequency
KEEP = (0.85, 1.15)        # poles kept as the mode's, x the open-loop frequency
ORDER = 12                 # pencil model order (complex poles: 6 conjugate pairs in the band's reach)
MIN_WINDOW_S = 0.03
MIN_SAMPLES = 300          # decimate no further than this many samples in the window
# The window ends these many time constants of the mode after its start (e^-4 = 1.8 %): a family,
# not one end. Where the band holds more than the mode's pole (flexible_attenuating's 1st mode: an
# observer pole at 170 Hz, the mode at 192 Hz and a heavily damped pole at 200 Hz), how the pencil
# splits them between the two sub-windows depends on where the window ends: one end at 4 tau gave
# a spread of 0.0037 or 0.0147 for a 0.075 Hz move of a notch at 1.7 kHz, and 3.75 tau failed
# where 4 tau passed. The median over the family is what such a move does not flip.
N_TAU = (3.0, 3.5, 4.0, 4.5, 5.0)
# An identification is "confident" when the fit reproduces the window (fit_quality) and the two
# overlapping sub-windows agree (damping_ratio_spread): within 20 % of the damping, plus 1e-4 for
# the lightest modes (a tenth of the 2nd bending mode's structural damping, 5.5e-4... of Table II's
# smallest figure).
MIN_FIT_QUALITY = 0.95
SPREAD_REL = 0.2
SPREAD_ABS = 1e-4
# A mode whose rms after the event is below this fraction of the same mode's rms in the other
# plane is not excited (the other plane of a noise-free run: numerical cross-coupling only): not
# identified. Per mode, not against the run's largest modal rms: a bending mode's amplitude falls
# roughly as 1/f^2, and the full plant's modes 9-14 (4.4-9.1 kHz, ~0.006-0.012 um after the
# disturbance step) sat below 1 % of mode 2's 2.7 um while their frequency was identified within 0.2 %.
EXCITED_FRACTION = 0.01


class InputError(ValueError):
    """Bad input: the message names the problem and the fix."""


# The open-loop model of each --plant choice (the report's plant_model) in the model folder.
PLANT_FILES = {"reduced": "plant.json", "full": "plant_full.json"}


def column(plane: str, mode: int) -> str:
    return f"modal_weighting_{plane}_um[{mode - 1}]"


def csv_modes(csv: dict, plane: str) -> int:
    """How many bending modes of ``plane`` the CSV carries (columns [0], [1], ... without a gap)."""
    n = 0
    while column(plane, n + 1) in csv:
        n += 1
    return n


def read_csv(path: Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such CSV (run hil_bench --csv {path})")
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[0] < 10:
        raise InputError(f"{path}: {data.shape[0]} rows, too few to identify anything (run longer)")
    return {name: data[:, i] for i, name in enumerate(header)}


def open_loop_modes(model_dir: Path, plant: str = "reduced") -> dict:
    """{(plane, n): (frequency_hz, damping_ratio)} of the bending modes of the run's plant model
    (plant.json, or plant_full.json for --plant full; Table II damping)."""
    if plant not in PLANT_FILES:
        raise InputError(f"plant_model {plant!r} in the report is not one of {', '.join(PLANT_FILES)} "
                         "(pass the report hil_bench wrote for this CSV)")
    path = Path(model_dir) / PLANT_FILES[plant]
    if not path.is_file():
        raise InputError(f"{path}: no {PLANT_FILES[plant]} (pass --model, the gen build output folder)")
    m = json.loads(path.read_text())["modal"]
    out, count = {}, {"x": 0, "y": 0}
    for plane, kind, f, z in zip(m["plane"], m["kind"], m["frequency_hz"], m["damping_ratio"]):
        if kind != "flexible":
            continue
        count[plane] += 1
        out[(plane, count[plane])] = (float(f), float(z))
    return out


def matrix_pencil(y: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Poles z and complex amplitudes a of y[n] ~ sum a_k z_k^n (matrix pencil, SVD-truncated)."""
    n = len(y)
    L = n // 3
    H = np.lib.stride_tricks.sliding_window_view(y, L + 1)           # (n - L, L + 1)
    _, s, vh = np.linalg.svd(H, full_matrices=False)
    r = min(order, int(np.sum(s > s[0] * 1e-9)))
    v = vh[:r].conj().T                                               # (L + 1, r)
    z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    V = np.vander(z, n, increasing=True).T                            # (n, r)
    a = np.linalg.lstsq(V, y.astype(complex), rcond=None)[0]
    return z, a


def identify(t: np.ndarray, y: np.ndarray, f0: float, t_start: float, t_end: float | None = None) -> dict | None:
    """Frequency, damping ratio and fit figures of the mode near ``f0`` Hz in y(t) over [t_start, t_end]."""
    t_end = float(t[-1]) if t_end is None else t_end
    if not np.all(np.isfinite(y)):
        return None
    dt = float(np.median(np.diff(t)))
    fs = 1.0 / dt
    lo, hi = BAND[0] * f0, min(BAND[1] * f0, 0.45 * fs)
    after = t >= t_start - SETTLE_S                    # the record from the event on
    sos = scipy.signal.butter(4, [lo, hi], btype="bandpass", fs=fs, output="sos")
    yb = scipy.signal.sosfilt(sos, y[after])
    tb = t[after]
    sel = (tb >= t_start) & (tb <= t_end)
    q = max(1, min(int(fs / (4.0 * hi)), int(np.sum(sel)) // MIN_SAMPLES))
    w = yb[sel][::q]
    if len(w) < 30 or t_end - t_start < MIN_WINDOW_S:
        return None
    energy = float(np.sum(w ** 2))
    if energy == 0.0:
        return None

    def fit(seg, near=None):
        z, a = matrix_pencil(seg, ORDER)
        s = np.log(z.astype(complex)) * fs / q
        f = np.abs(s.imag) / (2 * math.pi)
        k = np.arange(len(seg))
        e = np.array([abs(ai) ** 2 * np.sum(np.abs(zi) ** (2 * k)) for zi, ai in zip(z, a)])
        inband = np.flatnonzero((f >= KEEP[0] * f0) & (f <= KEEP[1] * f0) & (s.imag > 0))
        if inband.size == 0:
            return None
        j = inband[np.argmax(e[inband])] if near is None else inband[np.argmin(np.abs(s[inband] - near))]
        recon = np.real(np.vander(z, len(seg), increasing=True).T @ a)
        quality = 1.0 - float(np.sum((seg - recon) ** 2)) / float(np.sum(seg ** 2))
        poles = [{"frequency_hz": float(abs(s[i]) / (2 * math.pi)), "damping_ratio": float(-s[i].real / abs(s[i])),
                  "energy_share": float(2 * e[i] / max(np.sum(e), 1e-300))} for i in inband]
        return {"_s": s[j], "frequency_hz": float(abs(s[j]) / (2 * math.pi)), "damping_ratio": float(-s[j].real / abs(s[j])),
                "fit_quality": quality, "poles": sorted(poles, key=lambda p: p["frequency_hz"])}

    whole = fit(w)
    if whole is None:
        return None
    third = len(w) // 3
    first, last = fit(w[:2 * third], whole["_s"]), fit(w[third:], whole["_s"])
    del whole["_s"]
    spread = (abs(first["damping_ratio"] - last["damping_ratio"])
              if first is not None and last is not None else None)
    whole.update({"window_s": [float(t_start), float(t_end)], "damping_ratio_spread": spread,
                  "rms_um": float(np.sqrt(np.mean(y[(t >= t_start) & (t <= t_end)] ** 2)))})
    return whole


def window_family(t: np.ndarray, y: np.ndarray, f0: float, t_start: float, first: dict) -> dict:
    """The identification refitted over the windows of N_TAU time constants of the mode ``first``
    found (past them the mode is at the quantisation / noise floor and only biases the fit): the
    window whose damping is the family's median (the lower one of an even count), with the
    family's median spread, and every window's figures in ``windows``. ``first`` itself when the
    record is too short for any of them."""
    tau = 1.0 / (first["damping_ratio"] * 2 * math.pi * first["frequency_hz"])
    family = []
    for n_tau in N_TAU:
        end = t_start + max(MIN_WINDOW_S, n_tau * tau)
        r = identify(t, y, f0, t_start, end) if end < t[-1] else None
        if r is not None and r["damping_ratio"] > 0.0:
            family.append((n_tau, r))
    if not family:
        return first
    by_damping = sorted(family, key=lambda item: item[1]["damping_ratio"])
    chosen = dict(by_damping[(len(by_damping) - 1) // 2][1])
    # A window whose sub-window fits found no pole counts as no agreement (an infinite spread).
    spreads = sorted(math.inf if r["damping_ratio_spread"] is None else r["damping_ratio_spread"] for _, r in family)
    median_spread = spreads[(len(spreads) - 1) // 2]
    chosen["damping_ratio_spread"] = None if math.isinf(median_spread) else median_spread
    chosen["windows"] = [{"n_tau": n_tau, "window_s": r["window_s"], "damping_ratio": r["damping_ratio"],
                          "damping_ratio_spread": r["damping_ratio_spread"], "fit_quality": r["fit_quality"]}
                         for n_tau, r in family]
    return chosen


def identify_run(csv: dict, report: dict, model_dir: Path, settle_s: float = SETTLE_S,
                 max_mode: int | None = None) -> list[dict]:
    """``modal_damping`` of a run: one entry per plane and bending mode with a CSV column (1-4, and
    5.. of the full plant), or only modes 1..``max_mode``; the open-loop frequencies (the bands)
    from the run's plant model."""
    if "time_s" not in csv:
        raise InputError("the CSV has no time_s column (a hil_bench --csv file is needed)")
    t = csv["time_s"]
    event = report.get("event_time_s")
    event = 0.0 if event is None else float(event)
    plant = report.get("plant_model") or "reduced"
    modes = open_loop_modes(model_dir, plant)
    present = {p: csv_modes(csv, p) for p in PLANES}
    for p in PLANES:
        if present[p] > 0 and (p, present[p]) not in modes:
            have = sum(1 for q, _ in modes if q == p)
            raise InputError(f"the CSV has {present[p]} bending modes of plane {p}, {PLANT_FILES[plant]} only {have} "
                             "(pass the report and --model of the run that wrote this CSV)")
    after = t >= event + settle_s
    rms = {(p, n): float(np.sqrt(np.mean(csv[column(p, n)][after] ** 2)))
           for p in PLANES for n in range(1, present[p] + 1) if np.any(after)}
    out = []
    for plane in PLANES:
        for n in range(1, min(present[plane], max_mode or present[plane]) + 1):
            name = column(plane, n)
            f0, zeta_ol = modes[(plane, n)]
            excited = rms.get((plane, n), 0.0) > EXCITED_FRACTION * max(rms.get((p, n), 0.0) for p in PLANES)
            r = identify(t, csv[name], f0, event + settle_s) if excited else None
            if r is not None and r["damping_ratio"] > 0.0:
                r = window_family(t, csv[name], f0, event + settle_s, r)
            if r is not None:
                r["confident"] = bool(r["fit_quality"] >= MIN_FIT_QUALITY and r["damping_ratio_spread"] is not None
                                      and r["damping_ratio_spread"] <= SPREAD_REL * abs(r["damping_ratio"]) + SPREAD_ABS)
            entry = {"mode": n, "plane": plane, "open_loop_hz": f0, "structural_damping_ratio": zeta_ol, "excited": excited,
                     "frequency_hz": None, "damping_ratio": None, "fit_quality": None,
                     "damping_ratio_spread": None, "confident": False, "window_s": None, "rms_um": None,
                     "poles": [], "windows": []}
            if r is not None:
                entry.update(r)
            out.append(entry)
    if not out:
        raise InputError("the CSV has no modal_weighting_{x,y}_um columns (run hil_bench --csv with a current build)")
    return out


_PARTS: dict = {}


def predicted(variant: str, config_dir: Path | None = None) -> dict:
    """{(plane, mode): gen/control's flexible_mode_damping entry} for ``variant``: designed now from
    config/ (gen.control.design_controller) and closed with the analysis plant, the same
    eigen-analysis that writes controller.json's ``analysis`` -- asked, not copied, so it follows
    any change of the configuration (the input delay, the weights)."""
    sys.path.insert(0, str(REPO))
    from gen.control import (closed_loop, design_controller, flexible_mode_damping, input_map, load_controller_config,
                             load_parts)

    config_dir = Path(config_dir) if config_dir else REPO / "config"
    cc = load_controller_config(config_dir / "controller.toml")
    if variant not in cc.variants:
        raise InputError(f"variant {variant!r} is not in {config_dir}/controller.toml (known: {', '.join(cc.variants)})")
    if config_dir not in _PARTS:
        _PARTS[config_dir] = load_parts(config_dir)
    parts = _PARTS[config_dir]
    ctrl = design_controller(variant, cc.variants[variant], parts)
    cl = closed_loop(parts.plant.system, ctrl.system, input_map(ctrl))
    return {(d["plane"], d["mode"]): d for d in flexible_mode_damping(cl, parts.plant)}


def add_prediction(entries: list[dict], pred: dict) -> None:
    for e in entries:
        p = pred.get((e["plane"], e["mode"]))
        e["predicted_hz"] = None if p is None else p["closed_loop_hz"]
        e["predicted_damping_ratio"] = None if p is None else p["damping_ratio"]
        e["damping_ratio_difference"] = (None if p is None or e["damping_ratio"] is None
                                         else e["damping_ratio"] - p["damping_ratio"])


def fmt(v, spec=".5f"):
    return "null" if v is None else format(v, spec)


def summary(entries: list[dict]) -> str:
    found = [e for e in entries if e["damping_ratio"] is not None and e["confident"]]
    if not found:
        return f"modal damping: no mode identified with confidence (of {len(entries)})"
    least = min(found, key=lambda e: e["damping_ratio"])
    return (f"modal damping: {len(found)}/{len(entries)} modes identified with confidence; least damped {least['plane']}{least['mode']} "
            f"{least['frequency_hz']:.1f} Hz zeta {least['damping_ratio']:.5f} (fit {least['fit_quality']:.3f})")


def lines(entries: list[dict]) -> list[str]:
    out = []
    for e in entries:
        s = (f"  {e['plane']}{e['mode']}: {fmt(e['frequency_hz'], '.1f')} Hz zeta {fmt(e['damping_ratio'])} "
             f"fit {fmt(e['fit_quality'], '.3f')} spread {fmt(e['damping_ratio_spread'])} "
             f"{'confident' if e['confident'] else ('not excited' if not e['excited'] else 'NOT confident')} "
             f"(structural {e['structural_damping_ratio']:.5f})")
        if "predicted_damping_ratio" in e:
            s += (f"  predicted {fmt(e['predicted_hz'], '.1f')} Hz zeta {fmt(e['predicted_damping_ratio'])}"
                  f"  difference {fmt(e['damping_ratio_difference'], '+.5f')}")
        out.append(s)
    return out


def main(argv=None) -> int:
    ap = OneLineParser(prog="modal_damping.py", description=__doc__.split("\n")[0])
    ap.add_argument("csv", type=PathArg("in"), help="the run's CSV (hil_bench --csv)")
    ap.add_argument("--report", type=PathArg("in"), required=True, help="the run's report JSON (hil_bench --report)")
    ap.add_argument("--model", type=PathArg("in", folder=True), default=None, help="model folder (default: the report's)")
    ap.add_argument("--write", action="store_true", help="add modal_damping and modal_damping_summary to the report")
    ap.add_argument("--predict", action="store_true", help="add gen/control's predicted damping and the difference")
    args = ap.parse_args(argv)
    try:
        if not args.report.is_file():
            raise InputError(f"{args.report}: no such report (run hil_bench --report {args.report})")
        try:
            report = json.loads(args.report.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise InputError(f"{args.report}: not a report: not JSON ({e}); give hil_bench's --report") from None
        if not isinstance(report, dict):
            raise InputError(f"{args.report}: not a report: not a JSON object; give hil_bench's --report")
        model = args.model or Path(report.get("model") or "")
        entries = identify_run(read_csv(args.csv), report, model)
        if args.predict:
            add_prediction(entries, predicted(report["variant"]))
    except InputError as e:
        print(f"modal_damping: {e}", file=sys.stderr)
        return 2
    print("\n".join(lines(entries)))
    print(summary(entries))
    if args.write:
        report["modal_damping"] = entries
        report["modal_damping_summary"] = summary(entries)
        try:   # whole or not at all: a failed write leaves the report as it was
            write_output(args.report, json.dumps(report, indent=2) + "\n")
        except OSError as e:
            print(f"modal_damping: --report: {os_error_line(e)}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
