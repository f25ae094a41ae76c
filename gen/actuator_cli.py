"""``python -m gen actuator [--config FILE] [--json]``: the actuator model against the paper.

Prints the parameters, k_i and k_x (nonlinear law vs the ideal eq. (1)), the 1 pu force, the lift
margin, the current-loop bandwidth, the table sizes and the float tables' own interpolation error
(before any quantisation) beside Table III. ``write_artefacts`` (run by ``python -m gen build``)
writes ``actuator.json``, ``actuator_force.png`` (like Fig. 1) and ``actuator_inverse.png``
(like Fig. 4).

Keys of ``actuator.json`` (SI unless ``_pu``): ``parameters`` (the config), ``bases``
{``position_m``, ``current_a``, ``force_n``}, ``bias_current_a``, ``current_stiffness_n_per_a``,
``position_stiffness_n_per_m``, ``ideal`` {same two + ``force_1pu_n``}, ``lift``, ``current_loop``
{``gain_v_per_a``, ``inductance_h``, ``resistance_ohm``, ``modulation_delay_s``, ``dc_gain``,
``bandwidth_hz``, ``bandwidth_with_delay_hz``, ``delay_model``, ``no_delay`` and ``with_delay``:
{``a``, ``b``, ``c``, ``d``, ``states``}}, ``tables`` {``position_range_pu``, ``force_range_pu``,
``node_current_limit_pu``, ``output_limit_pu``, ``sum_of_areas`` {``x_breaks``, ``f_breaks``,
``current`` [position][force], ``attainable``}, ``quadratic_surface`` {``x_edges``, ``f_edges``,
``coeffs`` [position][force][c0..c4], ``terms``, ``fit_samples_per_piece``}, ``float_error_n``}.
The forward force field for the plant is gen/force_field.py's (force_field.json).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gen.cli_args import PathArg
from gen.actuator import DISTURBANCE_PU, Actuator, load_actuator
from gen.actuator_tables import (QUADRATIC_TERMS, quadratic_surface_table, sum_of_areas_table,
                                 table_errors)
from gen.config import CONFIG_DIR

# Table III of the paper: rms / maximum implementation error of the force-field interpolation (N)
PAPER_TABLE_III = {
    "sum_of_areas": {"rms_n": 0.71, "max_n": 4.12, "size": "(30 x 50) x 1"},
    "quadratic_surface": {"rms_n": 0.72, "max_n": 8.88, "size": "(30 x 30) x 5"},
}
ERROR_GRID = 301  # 301 x 301 points: the grid lines fall on every edge of the 30 x 30 pieces
DELAY_MODEL = ("first-order lag 1/(1 + s*T_d) of the coil voltage inside the current loop "
               "(T_d = modulation delay); states [i_m (A), u (V)]")


def add_arguments(p):
    p.add_argument("--config", type=PathArg("in"), default=CONFIG_DIR / "actuator.toml",
                   help="actuator config (default config/actuator.toml)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def summary(act: Actuator, errors: dict | None = None) -> dict:
    """Scalars of the actuator report (the ``--json`` output)."""
    p = act.params
    if errors is None:
        errors = table_errors(act, ERROR_GRID)
    float_error = {"grid": errors["grid"], "points": errors["points"],
                   "attainable_fraction": errors["attainable_fraction"]}
    for name, paper in PAPER_TABLE_III.items():
        ours = errors[name]
        float_error[name] = {"rms_n": ours["rms_n"], "max_n": ours["max_n"],
                             "paper_rms_n": paper["rms_n"], "paper_max_n": paper["max_n"]}
    return {
        "parameters": p.as_dict(),
        "bases": {"position_m": act.base_position_m, "current_a": act.base_current_a,
                  "force_n": act.force_1pu_n},
        "bias_current_a": act.bias_current_a,
        "current_stiffness_n_per_a": act.current_stiffness,
        "position_stiffness_n_per_m": act.position_stiffness,
        "ideal": {"current_stiffness_n_per_a": act.ideal_current_stiffness,
                  "position_stiffness_n_per_m": act.ideal_position_stiffness,
                  "force_1pu_n": float(act.ideal_force(act.base_current_a, 0.0))},
        "lift": {"weight_per_bearing_n": act.weight_per_bearing_n,
                 "weight_per_bearing_pu": act.weight_per_bearing_n / act.force_1pu_n,
                 "disturbance_pu": DISTURBANCE_PU, "margin_pu": act.lift_margin_pu},
        "current_loop": {
            "gain_v_per_a": p.proportional_gain_v_per_a, "inductance_h": p.inductance_h,
            "resistance_ohm": p.resistance_ohm, "modulation_delay_s": p.modulation_delay_s,
            "dc_gain": act.current_loop_dc_gain,
            "bandwidth_hz": act.current_loop_bandwidth_hz(False),
            "bandwidth_with_delay_hz": act.current_loop_bandwidth_hz(True),
            "delay_model": DELAY_MODEL,
        },
        "tables": {
            "position_range_pu": list(act.position_range_pu), "force_range_pu": list(act.force_range_pu),
            "sum_of_areas": {"breakpoints": list(p.sum_of_areas_breakpoints),
                             "values": int(np.prod(p.sum_of_areas_breakpoints))},
            "quadratic_surface": {"pieces": list(p.quadratic_pieces), "coefficients_per_piece": 5,
                                  "values": int(np.prod(p.quadratic_pieces)) * 5},
            "node_current_limit_pu": p.node_current_limit_pu,
        },
        "float_error_n": float_error,
    }


def _state_space(act: Actuator, delay: bool) -> dict:
    a, b, c, d = act.current_loop(delay)
    return {"a": a.tolist(), "b": b.tolist(), "c": c.tolist(), "d": d.tolist(),
            "states": ["i_m", "u"] if delay else ["i_m"], "inputs": ["i_ref"], "outputs": ["i_m"]}


def model_json(act: Actuator) -> dict:
    """Everything of ``actuator.json``: the summary plus matrices and the float tables."""
    soa = sum_of_areas_table(act)
    quad = quadratic_surface_table(act)
    errors = table_errors(act, ERROR_GRID, {"sum_of_areas": soa, "quadratic_surface": quad})
    out = summary(act, errors)
    out["current_loop"]["no_delay"] = _state_space(act, False)
    out["current_loop"]["with_delay"] = _state_space(act, True)
    tables = out["tables"]
    tables["output_limit_pu"] = 1.0
    tables["sum_of_areas"].update({
        "x_breaks": soa["x_breaks"].tolist(), "f_breaks": soa["f_breaks"].tolist(),
        "current": soa["current"].tolist(), "attainable": soa["attainable"].tolist()})
    tables["quadratic_surface"].update({
        "x_edges": quad["x_edges"].tolist(), "f_edges": quad["f_edges"].tolist(),
        "coeffs": quad["coeffs"].tolist(), "terms": list(QUADRATIC_TERMS),
        "fit_samples_per_piece": act.params.fit_samples_per_piece})
    tables["float_error_n"] = out["float_error_n"]
    return out


def _plot_force(act: Actuator, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x0 = act.base_position_m
    i_c = np.linspace(-act.base_current_a, act.base_current_a, 201)
    fig, ax = plt.subplots(figsize=(7, 5), dpi=110)
    for x_pu in (-0.5, -0.25, 0.0, 0.25, 0.5):
        line, = ax.plot(i_c, act.force(i_c, x_pu * x0), label=f"x = {x_pu * x0 * 1e3:+.3f} mm")
        ax.plot(i_c, act.ideal_force(i_c, x_pu * x0), "--", color=line.get_color(), lw=0.8)
    ax.set_xlabel("control current $i_c$ (A)")
    ax.set_ylabel("force $F$ (N)")
    ax.set_title("Force vs current and position (solid: saturation + leakage, dashed: eq. (1))")
    ax.axhline(act.force_1pu_n, color="k", lw=0.5)
    ax.axhline(-act.force_1pu_n, color="k", lw=0.5)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _plot_inverse(act: Actuator, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x_pu, f_pu = np.meshgrid(np.linspace(*act.position_range_pu, 61), np.linspace(*act.force_range_pu, 61),
                             indexing="ij")
    i_pu = act.inverse_current_pu(f_pu, x_pu)
    fig = plt.figure(figsize=(7, 5.5), dpi=110)
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(f_pu, x_pu, i_pu, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel("force F (pu)")
    ax.set_ylabel("position x (pu)")
    ax.set_zlabel("current $i_c$ (pu)")
    ax.set_title(f"Inverse relation $i_c(F, x)$, clamped at ±1 pu; 1 pu = {act.force_1pu_n:.0f} N, "
                 f"{act.base_position_m * 1e3:.2f} mm, {act.base_current_a:.1f} A", fontsize=9)
    ax.view_init(elev=25, azim=-130)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_artefacts(out_dir: Path, config_dir: Path) -> list[Path]:
    act = load_actuator(Path(config_dir) / "actuator.toml")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "actuator.json"
    path.write_text(json.dumps(model_json(act), indent=1) + "\n")
    return [path, _plot_force(act, out_dir / "actuator_force.png"),
            _plot_inverse(act, out_dir / "actuator_inverse.png")]


def format_report(s: dict, config: Path | str) -> str:
    p = s["parameters"]
    cl = s["current_loop"]
    lines = [f"AMB actuator ({config}): eight-pole radial bearing, differential driving mode, one axis"]
    rows = [
        ("air gap x0 (1 pu position)", f"{p['air_gap_m'] * 1e3:.3f} mm"),
        ("touchdown clearance", f"{p['touchdown_clearance_m'] * 1e3:.3f} mm"
                                f" ({p['touchdown_clearance_m'] / p['air_gap_m']:.2f} x0)"),
        ("pole area A, angle zeta", f"{p['pole_area_m2'] * 1e6:.0f} mm^2, {p['pole_angle_deg']:.1f} deg"),
        ("turns N of one electromagnet", f"{p['turns']:.0f}"),
        ("leakage factor nu, slot leakage", f"{p['leakage_factor']:.3f}, {p['slot_leakage_ratio']:.3f}"),
        ("iron", f"{p['iron_model']}, B_sat {p['saturation_polarisation_t']:.2f} T, mu_r "
                 f"{p['initial_relative_permeability']:.0f}, path {p['iron_path_length_m'] * 1e3:.0f} mm"),
        ("bias i0, max control i_c,max", f"{p['bias_current_a']:.2f} A, {p['max_control_current_a']:.2f} A"),
        ("1 pu force (x = 0, i_c,max)", f"{s['bases']['force_n']:.1f} N   (eq. (1): {s['ideal']['force_1pu_n']:.1f} N)"),
        ("k_i current stiffness, eq. (2)", f"{s['current_stiffness_n_per_a']:.2f} N/A   (eq. (1): "
                                           f"{s['ideal']['current_stiffness_n_per_a']:.2f} N/A)"),
        ("k_x position stiffness, eq. (2)", f"{s['position_stiffness_n_per_m'] / 1e6:.4f} N/um   (eq. (1): "
                                            f"{s['ideal']['position_stiffness_n_per_m'] / 1e6:.4f} N/um)"),
        ("weight per bearing", f"{s['lift']['weight_per_bearing_n']:.1f} N = {s['lift']['weight_per_bearing_pu']:.3f} pu"),
        ("lift margin after 0.6 pu disturbance", f"{s['lift']['margin_pu']:+.3f} pu"),
        ("current loop L, R, Gp, T_d", f"{cl['inductance_h'] * 1e3:.1f} mH, {cl['resistance_ohm']:.2f} ohm, "
                                       f"{cl['gain_v_per_a']:.0f} V/A, {cl['modulation_delay_s'] * 1e6:.1f} us"),
        ("current loop DC gain Gp/(R+Gp)", f"{cl['dc_gain']:.5f}"),
        ("current loop bandwidth (-3 dB)", f"{cl['bandwidth_hz']:.0f} Hz, with delay {cl['bandwidth_with_delay_hz']:.0f} Hz"),
        ("table ranges x, F", f"{s['tables']['position_range_pu']} pu, {s['tables']['force_range_pu']} pu"),
    ]
    width = max(len(r[0]) for r in rows)
    lines += [f"  {name:<{width}}  {value}" for name, value in rows]
    fe = s["float_error_n"]
    lines.append(f"Float tables' own interpolation error |F(i_interp(F, x), x) - F| before quantisation, "
                 f"{fe['points']} attainable points of a {fe['grid'][0]} x {fe['grid'][1]} operating grid:")
    lines.append(f"  {'method':<22} {'table':<15} {'ours rms / max (N)':<20} {'paper Table III (N)':<20} margin rms / max (N)")
    names = {"sum_of_areas": "1) sum of areas", "quadratic_surface": "2) 2nd-order surfaces"}
    for key, label in names.items():
        e = fe[key]
        lines.append(f"  {label:<22} {PAPER_TABLE_III[key]['size']:<15} "
                     f"{e['rms_n']:.3f} / {e['max_n']:.3f}{'':<6} {e['paper_rms_n']:.2f} / {e['paper_max_n']:.2f}{'':<8} "
                     f"{e['paper_rms_n'] - e['rms_n']:+.3f} / {e['paper_max_n'] - e['max_n']:+.3f}")
    return "\n".join(lines)


def print_report(config_dir: Path) -> None:
    path = Path(config_dir) / "actuator.toml"
    print(format_report(summary(load_actuator(path)), path))


def run(args) -> int:
    act = load_actuator(args.config)
    s = summary(act)
    if args.json:
        print(json.dumps(s, indent=1))
    else:
        print(format_report(s, args.config))
    return 0
