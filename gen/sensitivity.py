"""``python -m gen sensitivity``: the predicted input sensitivity S(f) and open loop L(f) of each
bearing axis, beside the bench's measurement (``hil_bench --scenario sweep``; docs/commissioning.md).

The loop is broken at the plant's current-reference input (the DAC words, pu): with the plant P
(inputs i_c, outputs x_m) and the controller K (inputs x_m, outputs i_c through the input map G of
a compensated variant), a current d added to the DAC word of axis j gives u = (I - K P)^-1 e_j d,
so the measured sensitivity of axis j is

    S_jj(f) = [(I - K P)^-1]_jj        and   L_j(f) = 1 / S_jj(f) - 1 = -c_j / u_j

(c = u - d, the DAC current; the other three loops stay closed). This is the matrix
:func:`gen.control.return_difference` inverts. The prediction takes the controller as the HDL runs
it (controller.json of the model folder, the design speed's folder of the schedule, coefficients
rounded to Q5.22: :func:`gen.control.quantised_system`) and the plant the bench runs (the report's
``plant_model``: ``reduced`` is plant.json, gen's evaluation plant with its 12 flexible modes;
``full`` plant_full.json) at the rotor speed, with the control input delay of the design
(:func:`gen.control.input_delay_s`: the DAC word's wait for the plant step, 5 us, and the PWM
modulation delay, 25 us).

What the prediction leaves out (the gate's model term, tests/sweep): the force field's curvature at
the excitation's amplitude (the plant's force law is nonlinear, the prediction has its slopes k_i,
k_x at the centre), the ADC (12 bit) and DAC (16 bit) quantisation, the process and sensor noise,
and the plant-step grid of the DAC write (a word written at clock c acts from the plant's next
step boundary; the prediction's 5 us is exact while every write lands inside the first step).

Zones: ISO 14839-3:2006 grades an AMB loop by the peak of its input sensitivity: zone A below 3
(9.5 dB), B up to 4 (12 dB), C up to 5 (14 dB), D beyond.
"""
from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from gen.cli_args import Float, PathArg, Text, write_output
from gen.config import CONFIG_DIR, ConfigError
from gen.statespace import BEARING_AXES, StateSpace

# ISO 14839-3:2006, peak |S| at the boundaries of the zones A/B, B/C, C/D.
ZONE_LIMITS = {"A_B": 3.0, "B_C": 4.0, "C_D": 5.0}
PLANT_MODELS = ("reduced", "full")


def axis_key(axis: str) -> str:
    """The report's key of a bearing axis: ``bearing_a.x`` -> ``bearing_a_x``."""
    return axis.replace(".", "_")


AXIS_KEYS = tuple(axis_key(a) for a in BEARING_AXES)


def db(x) -> np.ndarray:
    return 20.0 * np.log10(np.abs(x))


def zone(peak_magnitude: float, limits: dict | None = None) -> str:
    """The ISO 14839-3 zone of a peak sensitivity (a magnitude, not dB).

    >>> zone(2.9), zone(3.0), zone(4.5), zone(5.01)
    ('A', 'B', 'C', 'D')
    """
    lim = ZONE_LIMITS if limits is None else limits
    if not math.isfinite(peak_magnitude):
        return "D"
    if peak_magnitude < lim["A_B"]:
        return "A"
    if peak_magnitude < lim["B_C"]:
        return "B"
    if peak_magnitude < lim["C_D"]:
        return "C"
    return "D"


@dataclass
class Loop:
    """One variant's loop as the bench runs it, broken at the plant's current input."""

    variant: str
    speed_rpm: float
    design_speed_rpm: float
    plant_model: str
    plant: StateSpace        # i_c (4) -> x_m (4), discrete, pu, control input delayed
    controller: StateSpace   # x_m (4) -> i_c (4) (input map applied), discrete, pu
    margins: dict            # the design's analysis margins (controller.json)
    ts: float
    mode_frequency_hz: np.ndarray


def _read_json(path: Path, what: str, fix: str) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ConfigError(path, "<file>", f"no {what} ({fix})") from None
    except (OSError, ValueError) as exc:
        raise ConfigError(path, "<file>", f"cannot read the {what} ({exc}; {fix})") from None


def _controller_entry(model_dir: Path, variant: str, design_speed_rpm: float) -> dict:
    from gen.control import VARIANTS
    from gen.control_cli import speed_folder

    if variant not in VARIANTS:
        raise ConfigError(model_dir / "controller.json", "variant",
                          f"unknown variant {variant!r} (known: {', '.join(VARIANTS)})")
    path = model_dir / speed_folder(float(design_speed_rpm)) / "controller.json"
    doc = _read_json(path, f"controller design at {design_speed_rpm:g} rpm",
                     "give a design speed of the schedule (controller_schedule/schedule.json) or build the model")
    if variant not in doc:
        raise ConfigError(path, variant, f"no design of this variant at {design_speed_rpm:g} rpm "
                                         f"(designed there: {', '.join(doc.get('variants', []))})")
    return doc[variant]


def controller_system(entry: dict, quantised: bool = True, gain: float = 1.0) -> StateSpace:
    """The controller of a controller.json entry from the measurements to the plant's control
    currents (pu): the HDL's rounded coefficients (``quantised``), the compensation's linearised
    inverse as input map, and ``gain`` on its output (1: as designed)."""
    from gen.control import input_map, quantised_system

    sys = StateSpace.from_json(entry)
    if quantised:
        sys = quantised_system(sys, "controller.json")
    G = gain * input_map(SimpleNamespace(compensation=entry.get("compensation")))
    return StateSpace(sys.A, sys.B[:, :4], G @ sys.C, G @ sys.D[:, :4], sys.states, sys.inputs[:4],
                      [f"i_c.{a}" for a in BEARING_AXES], sys.ts)


def _check_model_dir(model_dir: Path, parts) -> None:
    """The model folder must be gen's output of this config folder: plant.json's continuous
    model against the one gen assembles now (else the prediction is of another plant).

    Each entry within 1e-6 of itself (and 1e-9 of the matrix's largest, for the zeros): the model
    is built under gen's pinned BLAS kernel and this process may run another, under which the
    rotor fit lands ~1e-8 away (docs/architecture.md, "Across CPUs"; measured: every entry within
    1e-7 of itself between the generic, Haswell and Sandybridge kernels). The second bound
    makes small entries coarse: a mode's damping term (~4 beside ~6e7) is only checked to ~1e-2
    of itself, so a 20 % edit of a modal damping ratio is caught and a 0.06 % one is not."""
    from gen.statespace import overall_model

    path = model_dir / "plant.json"
    doc = _read_json(path, "plant model", "build the model: cmake --build build --target model")
    cfg = parts.cfg
    om = overall_model(parts.modal(cfg.flexible_modes_per_plane), parts.actuator, parts.rotor.stations, cfg,
                       speed_rpm=float(doc.get("speed_rpm", 0.0)))
    A = np.asarray(doc["continuous"]["A"], dtype=float)
    if A.shape != om.continuous.A.shape or not np.allclose(A, om.continuous.A, rtol=1e-6, atol=1e-9 * np.max(np.abs(A))):
        raise ConfigError(path, "continuous", "this model folder was not generated from the config folder the "
                          "prediction uses (give --config-dir, or rebuild the model from it)")


def load_loop(model_dir: Path | str, variant: str, speed_rpm: float = 0.0, design_speed_rpm: float = 0.0,
              plant_model: str = "reduced", config_dir: Path | str = CONFIG_DIR, quantised: bool = True,
              gain: float = 1.0, parts=None) -> Loop:
    """The loop of ``variant`` (designed at ``design_speed_rpm``, from ``model_dir``) with the
    plant at ``speed_rpm``. ``parts``: gen.control.load_parts(config_dir) to reuse."""
    from gen import control as ctl

    model_dir = Path(model_dir)
    if plant_model not in PLANT_MODELS:
        raise ConfigError(model_dir, "plant_model", f"unknown plant model {plant_model!r} (known: "
                                                    f"{', '.join(PLANT_MODELS)})")
    entry = _controller_entry(model_dir, variant, design_speed_rpm)
    parts = parts if parts is not None else ctl.load_parts(Path(config_dir))
    _check_model_dir(model_dir, parts)
    at = parts.at_speed(float(speed_rpm))
    if plant_model == "reduced":
        ep = at.plant
    else:
        from gen.statespace_cli import full_flexible_modes

        n = full_flexible_modes(parts.rotor, parts.cfg)
        ep = ctl.evaluation_plant(parts.modal(n), parts.actuator, parts.rotor.stations, at.cfg, parts.input_delay_s)
    ps = ep.system
    plant = StateSpace(ps.A, ps.B[:, :4], ps.C, ps.D[:, :4], ps.states, ps.inputs[:4], ps.outputs, ps.ts)
    K = controller_system(entry, quantised=quantised, gain=gain)
    return Loop(variant, float(speed_rpm), float(design_speed_rpm), plant_model, plant, K,
                dict(entry.get("analysis", {}).get("margins", {})), ps.ts, np.asarray(ep.mode_frequency_hz))


def sensitivity(loop: Loop, freqs_hz) -> tuple[np.ndarray, np.ndarray]:
    """(S, L): arrays (n_f, 4) of S_jj(f) = [(I - K P)^-1]_jj and L_j = 1 / S_jj - 1 per axis."""
    from gen.control import frequency_response

    f = np.asarray(freqs_hz, dtype=float)
    Pf = frequency_response(loop.plant, f)
    Kf = frequency_response(loop.controller, f)
    S = np.empty((len(f), 4), dtype=complex)
    eye = np.eye(4)
    for k in range(len(f)):
        S[k] = np.diag(np.linalg.inv(eye - Kf[k] @ Pf[k]))
    return S, 1.0 / S - 1.0


def dense_grid(loop: Loop) -> np.ndarray:
    """The frequencies the margins are computed on (gen.control.margin_frequencies)."""
    from gen.control import margin_frequencies

    return margin_frequencies(loop.ts, loop.mode_frequency_hz)


def predicted_peaks(loop: Loop, freqs_hz=None) -> dict:
    """Per axis key: the peak |S| (dB, Hz, zone) on ``freqs_hz`` (default: the dense grid)."""
    f = dense_grid(loop) if freqs_hz is None else np.asarray(freqs_hz, dtype=float)
    S, _ = sensitivity(loop, f)
    out = {}
    for j, key in enumerate(AXIS_KEYS):
        k = int(np.argmax(np.abs(S[:, j])))
        out[key] = {"peak_db": float(db(S[k, j])), "peak_hz": float(f[k]), "zone": zone(float(abs(S[k, j])))}
    return out


# ----------------------------------------------------------------------------------------------
# The bench's report
# ----------------------------------------------------------------------------------------------
def read_report(path: Path | str) -> dict:
    """A sweep report (hil_bench --scenario sweep), checked for what the comparison needs."""
    path = Path(path)
    rep = _read_json(path, "sweep report", "run: build/hil_bench --scenario sweep --report FILE")
    if not isinstance(rep, dict) or not rep:
        raise ConfigError(path, "<file>", "the report is empty (run hil_bench --scenario sweep again)")
    if rep.get("status") not in (None, "ok"):
        raise ConfigError(path, "status", f"the run did not finish ({rep.get('status')}: {rep.get('error')}); "
                                          "run the sweep again")
    fr = rep.get("frequency_response")
    if not isinstance(fr, dict) or not fr:
        raise ConfigError(path, "frequency_response", "the report has no frequency response (a report of "
                                                      "hil_bench --scenario sweep has)")
    for key, ax in fr.items():
        for k in ("frequencies", "magnitude_db", "phase_deg", "coherence"):
            if not isinstance(ax, dict) or not isinstance(ax.get(k), list) or not ax[k]:
                raise ConfigError(path, f"frequency_response.{key}.{k}", "missing or empty (run the sweep again)")
        n = len(ax["frequencies"])
        if any(len(ax[k]) != n for k in ("magnitude_db", "phase_deg", "coherence")):
            raise ConfigError(path, f"frequency_response.{key}", "its arrays differ in length (a corrupt report)")
    return rep


def loop_of_report(rep: dict, report_path: Path | str, model_dir: Path | str | None = None,
                   config_dir: Path | str = CONFIG_DIR, parts=None, quantised: bool = True,
                   gain: float = 1.0) -> Loop:
    """The predicted loop of a report's run: its variant, rotor and design speeds, plant model."""
    variant = rep.get("variant") or rep.get("controller")
    if not isinstance(variant, str):
        raise ConfigError(report_path, "variant", "the report names no controller variant (an HDL run's report does)")
    mdir = Path(model_dir) if model_dir is not None else Path(rep.get("model") or "build/model")
    return load_loop(mdir, variant, float(rep.get("speed_rpm") or 0.0),
                     float(rep.get("controller_design_speed_rpm") or 0.0),
                     rep.get("plant_model") or "reduced", config_dir, quantised=quantised, gain=gain, parts=parts)


def compare(rep: dict, loop: Loop) -> dict:
    """Per measured axis: the measurement, the prediction at its lines and on the dense grid."""
    limits = (rep.get("sweep") or {}).get("zone_limits") or ZONE_LIMITS
    dense = predicted_peaks(loop)
    out = {}
    for key, ax in rep["frequency_response"].items():
        if key not in AXIS_KEYS:
            raise ConfigError("report", f"frequency_response.{key}", f"not a bearing axis ({', '.join(AXIS_KEYS)})")
        j = AXIS_KEYS.index(key)
        f = np.asarray(ax["frequencies"], dtype=float)
        S, L = sensitivity(loop, f)
        mag = np.asarray(ax["magnitude_db"], dtype=float)
        k = int(np.nanargmax(mag))
        kp = int(np.argmax(np.abs(S[:, j])))
        out[key] = {
            "frequencies": f.tolist(),
            "measured": {"peak_db": float(ax.get("peak_db", mag[k])), "peak_hz": float(ax.get("peak_hz", f[k])),
                         "zone": ax.get("zone") or zone(10 ** (mag[k] / 20), limits),
                         "magnitude_db": mag.tolist(), "phase_deg": list(ax["phase_deg"]),
                         "coherence": list(ax["coherence"]), "averages": ax.get("averages")},
            "predicted": {"peak_db": float(db(S[kp, j])), "peak_hz": float(f[kp]),
                          "zone": zone(float(abs(S[kp, j])), limits),
                          "magnitude_db": db(S[:, j]).tolist(),
                          "phase_deg": np.degrees(np.angle(S[:, j])).tolist(),
                          "open_loop_magnitude_db": db(L[:, j]).tolist(),
                          "open_loop_phase_deg": np.degrees(np.angle(L[:, j])).tolist()},
            "predicted_dense": {**dense[key], "zone": zone(10 ** (dense[key]["peak_db"] / 20), limits)},
        }
    return out


def _fmt(x, spec=".2f"):
    return "-" if x is None else format(x, spec)


def print_comparison(rep: dict, loop: Loop, cmp: dict) -> None:
    m = loop.margins
    print(f"Input sensitivity S = u/d at the current-reference input: {loop.variant} (designed at "
          f"{loop.design_speed_rpm:g} rpm), rotor at {loop.speed_rpm:g} rpm, plant {loop.plant_model}")
    print(f"  design's disk margin {_fmt(m.get('disk_phase_margin_deg'), '.1f')} deg, min |I - KP| "
          f"{_fmt(m.get('min_return_difference'), '.3f')} at {_fmt(m.get('at_hz'), '.0f')} Hz "
          f"(controller.json analysis); zones ISO 14839-3: A < 9.5 dB <= B < 12.0 dB <= C < 14.0 dB <= D")
    print(f"  {'axis':<12} {'measured peak':>22} {'zone':>4}   {'predicted (lines)':>22} {'zone':>4}   "
          f"{'predicted (dense grid)':>24} {'zone':>4}")
    for key, c in cmp.items():
        me, pr, pd = c["measured"], c["predicted"], c["predicted_dense"]
        print(f"  {key:<12} {me['peak_db']:>9.2f} dB @ {me['peak_hz']:>7.1f} Hz {me['zone']:>4}   "
              f"{pr['peak_db']:>9.2f} dB @ {pr['peak_hz']:>7.1f} Hz {pr['zone']:>4}   "
              f"{pd['peak_db']:>9.2f} dB @ {pd['peak_hz']:>8.1f} Hz {pd['zone']:>4}")


def plot_comparison(rep: dict, loop: Loop, cmp: dict, path: Path | str) -> Path:
    """Per axis: |S| (dB) and phase, measured dots against the predicted line, the zone limits,
    and the coherence in a small panel."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    limits = (rep.get("sweep") or {}).get("zone_limits") or ZONE_LIMITS
    keys = list(cmp)
    fig, axes = plt.subplots(3, len(keys), figsize=(4.2 * len(keys), 7.5), squeeze=False,
                             gridspec_kw={"height_ratios": [3, 2, 1]}, sharex="col")
    fd = dense_grid(loop)
    Sd, _ = sensitivity(loop, fd)
    for col, key in enumerate(keys):
        c = cmp[key]
        j = AXIS_KEYS.index(key)
        f = np.asarray(c["frequencies"])
        am, ap, ac = axes[0, col], axes[1, col], axes[2, col]
        lo, hi = max(1.0, 0.8 * f.min()), min(0.5 / loop.ts, 1.25 * f.max())
        am.semilogx(fd, db(Sd[:, j]), "-", color="C0", lw=1, label="predicted (gen)")
        am.semilogx(f, c["measured"]["magnitude_db"], "o", ms=3, color="C3", label="measured (bench)")
        for name, color in (("A_B", "g"), ("B_C", "orange"), ("C_D", "r")):
            am.axhline(20 * math.log10(limits[name]), color=color, ls="--", lw=0.8)
            am.text(lo * 1.05, 20 * math.log10(limits[name]) + 0.3, f"zone {name.replace('_', '/')}", fontsize=6,
                    color=color)
        am.set_title(f"{key}: peak {c['measured']['peak_db']:.1f} dB ({c['measured']['zone']}), "
                     f"predicted {c['predicted_dense']['peak_db']:.1f} dB ({c['predicted_dense']['zone']})",
                     fontsize=8)
        am.set_ylabel("|S| (dB)")
        am.grid(True, which="both", lw=0.3)
        ap.semilogx(fd, np.degrees(np.angle(Sd[:, j])), "-", color="C0", lw=1)
        ap.semilogx(f, c["measured"]["phase_deg"], "o", ms=3, color="C3")
        ap.set_ylabel("phase S (deg)")
        ap.grid(True, which="both", lw=0.3)
        ac.semilogx(f, c["measured"]["coherence"], "o", ms=2, color="k")
        ac.set_ylim(0, 1.05)
        ac.set_ylabel("coherence")
        ac.set_xlabel("frequency (Hz)")
        ac.grid(True, which="both", lw=0.3)
        am.set_xlim(lo, hi)
        if col == 0:
            am.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Input sensitivity of {loop.variant} (design {loop.design_speed_rpm:g} rpm, rotor "
                 f"{loop.speed_rpm:g} rpm): bench (HDL in the loop) against gen's linear loop", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=110)
    plt.close(fig)
    write_output(path, png.getvalue())
    return path


# ----------------------------------------------------------------------------------------------
# Command line
# ----------------------------------------------------------------------------------------------
def add_arguments(p):
    p.add_argument("--report", type=PathArg("in"), default=None,
                   help="a sweep report (hil_bench --scenario sweep): compare its measurement with the prediction")
    p.add_argument("--plot", type=PathArg("out"), default=None, help="write the Bode plot (PNG) of measurement and prediction")
    p.add_argument("--json", type=PathArg("out"), default=None, help="write the comparison (or the prediction) as JSON")
    p.add_argument("--model", type=PathArg("in", folder=True), default=None, help="model folder (default: the report's, else build/model)")
    p.add_argument("--config-dir", type=PathArg("in", folder=True), default=CONFIG_DIR, help="folder of the TOML configs")
    p.add_argument("--variant", type=Text("a controller variant"), default=None, help="without --report: the variant to predict")
    p.add_argument("--speed", type=Float(-30000.0, 30000.0, unit="rpm"), default=0.0, help="without --report: rotor speed, rpm")
    p.add_argument("--design-speed", type=Float(0.0, 30000.0, unit="rpm"), default=0.0, help="without --report: the design's speed, rpm")
    p.add_argument("--plant", default="reduced", choices=PLANT_MODELS, help="without --report: the plant model")


def run(args) -> int:
    if args.report is None:
        if args.variant is None:
            raise ConfigError("gen sensitivity", "--report", "give a sweep report (--report FILE) or a --variant "
                                                            "to predict")
        if args.plot is not None:   # taken and ignored, it would end in exit 0 with no plot
            raise ConfigError("gen sensitivity", "--plot", "plots a sweep report against the prediction: give "
                                                          "--report FILE too, or drop --plot")
        model = args.model if args.model is not None else Path("build/model")
        loop = load_loop(model, args.variant, args.speed, args.design_speed, args.plant, args.config_dir)
        peaks = predicted_peaks(loop)
        m = loop.margins
        print(f"Predicted input sensitivity of {loop.variant} (design {loop.design_speed_rpm:g} rpm, rotor "
              f"{loop.speed_rpm:g} rpm, plant {loop.plant_model}); disk margin "
              f"{_fmt(m.get('disk_phase_margin_deg'), '.1f')} deg, min |I - KP| {_fmt(m.get('min_return_difference'), '.3f')}")
        for key, p in peaks.items():
            print(f"  {key:<12} peak {p['peak_db']:6.2f} dB @ {p['peak_hz']:7.1f} Hz  zone {p['zone']}")
        if args.json is not None:
            write_output(args.json, json.dumps({"variant": loop.variant, "speed_rpm": loop.speed_rpm,
                                                "design_speed_rpm": loop.design_speed_rpm, "peaks": peaks,
                                                "margins": m}, indent=1) + "\n")
        return 0
    rep = read_report(args.report)
    loop = loop_of_report(rep, args.report, args.model, args.config_dir)
    cmp = compare(rep, loop)
    print_comparison(rep, loop, cmp)
    if args.plot is not None:
        print(f"  plot {plot_comparison(rep, loop, cmp, args.plot)}")
    if args.json is not None:
        doc = {"variant": loop.variant, "speed_rpm": loop.speed_rpm, "design_speed_rpm": loop.design_speed_rpm,
               "plant_model": loop.plant_model, "margins": loop.margins, "axes": cmp}
        args.json.parent.mkdir(parents=True, exist_ok=True)
        write_output(args.json, json.dumps(doc, indent=1) + "\n")
    return 0
