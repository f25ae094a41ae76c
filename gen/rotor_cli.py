"""``python -m gen rotor``: the rotor's totals and free-free frequencies against the paper.

``--json`` prints the same figures as JSON: ``nodes``, ``dof``, ``mass_kg``, ``ip_kgm2``,
``id_kgm2``, ``length_mm``, ``largest_diameter_mm``, ``z_centre_of_mass_mm``, ``free_free_hz``
(the four lowest bending frequencies, one per pair of planes), ``stations``, ``paper`` (the same
keys, with ``free_free_calculated_hz`` and ``free_free_measured_hz``), ``difference_percent``
(ours against the paper; frequencies against the calculated and the measured ones) and
``calibration`` (what the fit moved, its residuals).

Artefacts (``write_artefacts``, run by ``python -m gen build``):

* ``rotor.json``: ``summary`` (the JSON above), ``dof`` (order and sign convention),
  ``node_z_m``, ``stations``, ``discs`` (with their ``node``), ``sections`` (EI, kappa G A,
  rho A, rho I per section), ``free_free_hz`` (8 lowest bending frequencies),
  ``fe`` {``M``, ``G``, ``K``} (full matrices, G multiplies Omega in rad/s), ``modal`` (the
  reduction with 6 bending modes a plane: ``phi``, ``mass``, ``damping``, ``gyroscopic``,
  ``stiffness``, ``frequency_hz``, ``damping_ratio``, ``plane``, ``kind``);
* ``rotor_modes.png``: the first four bending mode shapes along z with the stations marked
  (like the paper's Fig. 2).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gen.cli_args import PathArg
from gen import rotor_fit as paper
from gen.config import CONFIG_DIR
from gen.rotor import MM, RotorModel, load_rotor

DEFAULT_CONFIG = CONFIG_DIR / "rotor.toml"
ARTEFACT_FLEXIBLE_MODES_PER_PLANE = 6   # the plant emulator's 12 flexible modes (Table IV)


def _percent(ours: float, ref: float) -> float:
    return 100.0 * (ours / ref - 1.0)


def _display_path(path: str) -> str:
    """The config path relative to the repository when inside it (artefacts do not depend on where
    the checkout lives)."""
    try:
        return str(Path(path).resolve().relative_to(CONFIG_DIR.parent))
    except ValueError:
        return str(path)


def report_data(rotor: RotorModel) -> dict:
    """The figures of the report, ours against the paper."""
    s = rotor.summary(4)
    ref = {"mass_kg": paper.PAPER_MASS_KG, "ip_kgm2": paper.PAPER_IP_KGM2, "id_kgm2": paper.PAPER_ID_KGM2,
           "length_mm": paper.PAPER_LENGTH_MM, "largest_diameter_mm": paper.PAPER_LARGEST_DIAMETER_MM,
           "free_free_calculated_hz": list(paper.PAPER_FREQUENCIES_CALCULATED_HZ),
           "free_free_measured_hz": list(paper.PAPER_FREQUENCIES_MEASURED_HZ)}
    diff = {k: _percent(s[k], ref[k]) for k in ("mass_kg", "ip_kgm2", "id_kgm2", "length_mm", "largest_diameter_mm")}
    diff["free_free_vs_calculated"] = [_percent(o, p) for o, p in zip(s["free_free_hz"], ref["free_free_calculated_hz"])]
    diff["free_free_vs_measured"] = [_percent(o, p) for o, p in zip(s["free_free_hz"], ref["free_free_measured_hz"])]
    s["z_centre_of_mass_mm"] = s.pop("z_centre_of_mass_m") / MM
    out = {"config": _display_path(rotor.spec.path), **s, "stations": dict(rotor.stations), "paper": ref,
           "difference_percent": diff}
    if rotor.calibration is not None:
        out["calibration"] = rotor.calibration.to_json()
    return out


def format_report(data: dict) -> str:
    p, d = data["paper"], data["difference_percent"]
    lines = [f"Rotor FE model ({data['nodes']} nodes, {data['dof']} DOF, Timoshenko beams + rigid discs), "
             f"{data['config']}",
             f"  {'quantity':34s} {'paper':>10s} {'ours':>10s} {'difference':>11s}"]

    def row(name, ref, ours, diff, fmt):
        lines.append(f"  {name:34s} {ref:>10{fmt}} {ours:>10{fmt}} {diff:>+10.3f}%")

    row("mass (kg)", p["mass_kg"], data["mass_kg"], d["mass_kg"], ".3f")
    row("length (mm)", p["length_mm"], data["length_mm"], d["length_mm"], ".1f")
    row("largest shaft diameter (mm)", p["largest_diameter_mm"], data["largest_diameter_mm"],
        d["largest_diameter_mm"], ".1f")
    row("Ip, polar (kg m^2)", p["ip_kgm2"], data["ip_kgm2"], d["ip_kgm2"], ".5f")
    row("Id, diametral about CoM (kg m^2)", p["id_kgm2"], data["id_kgm2"], d["id_kgm2"], ".4f")
    for k, (f, fc, dc) in enumerate(zip(data["free_free_hz"], p["free_free_calculated_hz"],
                                        d["free_free_vs_calculated"])):
        row(f"bending mode {k + 1} vs calculated (Hz)", fc, f, dc, ".2f")
    for k, (f, fm, dm) in enumerate(zip(data["free_free_hz"], p["free_free_measured_hz"],
                                        d["free_free_vs_measured"])):
        row(f"bending mode {k + 1} vs measured (Hz)", fm, f, dm, ".2f")
    lines.append("  stations (node): " + ", ".join(f"{k} {v}" for k, v in data["stations"].items()))
    cal = data.get("calibration")
    if cal:
        if cal["unknowns"]:
            lines.append(f"  calibration (gen/rotor_fit.py, targets: totals + {cal['frequency_target']} "
                         f"frequencies; {cal['evaluations']} FE builds):")
            for u in cal["unknowns"]:
                flag = "  AT BOUND" if u["at_bound"] else ""
                lines.append(f"    {u['name']:22s} {u['start']:10.5g} -> {u['value']:10.5g}   "
                             f"[{u['lo']:g}, {u['hi']:g}]{flag}")
            lines.append(f"    residual: rms {100 * cal['rms_relative_error']:.3f} %, "
                         f"max {100 * cal['max_relative_error']:.3f} % over {len(cal['targets'])} targets")
        else:
            lines.append("  calibration: none (no parameter is marked fit = true)")
    return "\n".join(lines)


def add_arguments(p):
    p.add_argument("--config", type=PathArg("in"), default=DEFAULT_CONFIG, help="rotor config (default config/rotor.toml)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")


def run(args) -> int:
    data = report_data(load_rotor(args.config))
    print(json.dumps(data, indent=1) if args.json else format_report(data))
    return 0


def print_report(config_dir: Path = CONFIG_DIR) -> None:
    print(format_report(report_data(load_rotor(Path(config_dir) / "rotor.toml"))))


# --------------------------------------------------------------------------------------------
# Artefacts
# --------------------------------------------------------------------------------------------

def rotor_json(rotor: RotorModel, n_flexible_per_plane: int = ARTEFACT_FLEXIBLE_MODES_PER_PLANE) -> dict:
    red = rotor.modal_reduction(n_flexible_per_plane=n_flexible_per_plane)
    return {
        "summary": report_data(rotor),
        "dof": {"per_node": ["x", "y", "rot_x", "rot_y"], "index": "4 * (node - 1) + offset, nodes 1-based",
                "convention": "x, y in m; rot_x, rot_y right-handed about +x, +y in rad: rot_y = +dx/dz, "
                              "rot_x = -dy/dz; spin Omega about +z; M q'' + (C + Omega G) q' + K q = F"},
        "node_z_m": rotor.z_nodes_m.tolist(),
        "stations": dict(rotor.stations),
        "discs": [{"name": d.name, "node": rotor.disc_nodes[d.name], "z_m": d.z_m, "mass_kg": d.mass_kg,
                   "ip_kgm2": d.ip_kgm2, "id_kgm2": d.id_kgm2} for d in rotor.spec.discs],
        "sections": [{"name": s.name, "z_from_m": s.z_from_m, "z_to_m": s.z_to_m, "elements": s.n_elements,
                      "outer_diameter_m": s.outer_diameter_m, "bending_stiffness_nm2": s.bending_stiffness,
                      "shear_stiffness_n": s.shear_stiffness, "mass_per_length_kgm": s.mass_per_length,
                      "rotary_inertia_per_length_kgm": s.rotary_inertia_per_length,
                      "layers": [{"od_m": l.outer_diameter_m, "id_m": l.inner_diameter_m,
                                  "material": l.material.name} for l in s.layers]}
                     for s in rotor.spec.sections],
        "parameters": dict(rotor.spec.parameters),
        "free_free_hz": rotor.free_free_hz(8).tolist(),
        "fe": {"M": rotor.M.tolist(), "G": rotor.G.tolist(), "K": rotor.K.tolist()},
        "modal": red.to_json(),
    }


def plot_modes(rotor: RotorModel, path: Path, n_modes: int = 4) -> Path:
    """The first bending mode shapes along z, stations marked (paper, Fig. 2)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    red = rotor.modal_reduction(n_flexible_per_plane=n_modes)
    z_mm = rotor.z_nodes_m / MM
    fig, axes = plt.subplots(n_modes, 1, figsize=(8.0, 1.9 * n_modes + 0.6), sharex=True)
    style = {"sensor": ("tab:blue", "--"), "bearing": ("tab:red", "-.")}
    for k, ax in enumerate(np.atleast_1d(axes)):
        col = 2 + k      # plane x: rigid, rigid, flexible 1..
        zc, w = rotor.deflection_curve(red.phi[:, col], "x")
        ax.axhline(0.0, color="0.7", lw=0.8)
        ax.plot(zc / MM, w, color="k", lw=1.4)
        ax.plot(z_mm, red.phi[0::4, col], "o", color="k", ms=3)
        for name, node in rotor.stations.items():
            kind = name.split("_")[0]
            color, ls = style.get(kind, ("tab:green", ":"))
            ax.axvline(z_mm[node - 1], color=color, ls=ls, lw=1.0,
                       label=f"{kind} (node {node})" if k == 0 and name.endswith("_a") else None)
            ax.annotate(str(node), (z_mm[node - 1], 1.0), xycoords=("data", "axes fraction"),
                        xytext=(2, -2), textcoords="offset points", ha="left", va="top",
                        fontsize=7, color=color)
        ax.set_ylim(-1.25, 1.25)
        ax.set_ylabel("shape")
        ax.set_title(f"bending mode {k + 1}: {red.frequency_hz[col]:.1f} Hz "
                     f"(paper calc. {paper.PAPER_FREQUENCIES_CALCULATED_HZ[k]:.1f} Hz)"
                     if k < len(paper.PAPER_FREQUENCIES_CALCULATED_HZ) else
                     f"bending mode {k + 1}: {red.frequency_hz[col]:.1f} Hz", fontsize=9)
    axes = np.atleast_1d(axes)
    axes[0].legend(loc="lower right", fontsize=7)
    axes[-1].set_xlabel("z (mm)")
    fig.suptitle("Free-free bending modes, x-z plane (max deformation 1 m; dots: FE nodes)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)
    return path


def write_artefacts(out_dir: Path, config_dir: Path) -> list[Path]:
    out_dir = Path(out_dir)
    rotor = load_rotor(Path(config_dir) / "rotor.toml")
    js = out_dir / "rotor.json"
    js.write_text(json.dumps(rotor_json(rotor), indent=1) + "\n")
    png = plot_modes(rotor, out_dir / "rotor_modes.png")
    return [js, png]
