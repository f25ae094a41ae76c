"""``python -m gen rotor``: the rotor's totals and free-free frequencies against its config's [fit] targets.

``--json`` prints the same figures as JSON: ``nodes``, ``dof``, ``mass_kg``, ``ip_kgm2``,
``id_kgm2``, ``length_mm``, ``largest_diameter_mm``, ``z_centre_of_mass_mm``, ``free_free_hz``
(the four lowest bending frequencies, one per pair of planes), ``stations``, ``targets`` (the
rotor.toml [fit] targets given: the same keys, with ``free_free_calculated_hz`` and
``free_free_measured_hz``; the paper's for config/rotor.toml), ``targets_source`` ([fit] source),
``difference_percent`` (ours against the targets given; frequencies against the calculated and the
measured ones) and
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
    """The figures of the report, ours against the targets of the rotor config's [fit] (none: ours only)."""
    s = rotor.summary(4)
    t = rotor.spec.fit_targets
    ref = {k: t[k] for k in ("mass_kg", "ip_kgm2", "id_kgm2", "length_mm", "largest_diameter_mm") if k in t}
    for kind in ("calculated", "measured"):
        if f"frequencies_{kind}_hz" in t:
            ref[f"free_free_{kind}_hz"] = list(t[f"frequencies_{kind}_hz"])
    diff = {k: _percent(s[k], ref[k]) for k in ("mass_kg", "ip_kgm2", "id_kgm2", "length_mm", "largest_diameter_mm")
            if k in ref}
    for kind in ("calculated", "measured"):
        if f"free_free_{kind}_hz" in ref:
            diff[f"free_free_vs_{kind}"] = [_percent(o, p) for o, p in zip(s["free_free_hz"], ref[f"free_free_{kind}_hz"])]
    s["z_centre_of_mass_mm"] = s.pop("z_centre_of_mass_m") / MM
    out = {"config": _display_path(rotor.spec.path), **s, "stations": dict(rotor.stations),
           "targets_source": rotor.spec.fit_source or None, "targets": ref, "difference_percent": diff}
    if rotor.calibration is not None:
        out["calibration"] = rotor.calibration.to_json()
    return out


def format_report(data: dict) -> str:
    p, d = data["targets"], data["difference_percent"]
    heading = (data["targets_source"] or "target")[:10]
    lines = [f"Rotor FE model ({data['nodes']} nodes, {data['dof']} DOF, Timoshenko beams + rigid discs), "
             f"{data['config']}",
             f"  {'quantity':34s} {heading:>10s} {'ours':>10s} {'difference':>11s}"]

    def row(name, key, ours, fmt, ref=None, diff=None):
        ref = p.get(key) if ref is None else ref
        diff = d.get(key) if diff is None else diff
        if ref is None:
            lines.append(f"  {name:34s} {'-':>10s} {ours:>10{fmt}} {'-':>11s}")
        else:
            lines.append(f"  {name:34s} {ref:>10{fmt}} {ours:>10{fmt}} {diff:>+10.3f}%")

    row("mass (kg)", "mass_kg", data["mass_kg"], ".3f")
    row("length (mm)", "length_mm", data["length_mm"], ".1f")
    row("largest shaft diameter (mm)", "largest_diameter_mm", data["largest_diameter_mm"], ".1f")
    row("Ip, polar (kg m^2)", "ip_kgm2", data["ip_kgm2"], ".5f")
    row("Id, diametral about CoM (kg m^2)", "id_kgm2", data["id_kgm2"], ".4f")
    kinds = [k for k in ("calculated", "measured") if f"free_free_{k}_hz" in p]
    for kind in kinds:
        for k, (f, fr, df) in enumerate(zip(data["free_free_hz"], p[f"free_free_{kind}_hz"], d[f"free_free_vs_{kind}"])):
            row(f"bending mode {k + 1} vs {kind} (Hz)", None, f, ".2f", fr, df)
    if not kinds:
        for k, f in enumerate(data["free_free_hz"]):
            row(f"bending mode {k + 1} (Hz)", f"free_free_{k + 1}", f, ".2f")
    lines.append("  stations (node): " + ", ".join(f"{k} {v}" for k, v in data["stations"].items()))
    cal = data.get("calibration")
    if cal:
        if cal["unknowns"]:
            lines.append(f"  calibration (gen/rotor_fit.py, targets: [fit] totals + {cal['frequency_target']} "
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
        target = rotor.spec.fit_targets.get("frequencies_calculated_hz", ())
        ax.set_title(f"bending mode {k + 1}: {red.frequency_hz[col]:.1f} Hz "
                     f"({rotor.spec.fit_source or 'target'} calc. {target[k]:.1f} Hz)"
                     if k < len(target) else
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
