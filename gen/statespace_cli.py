"""``python -m gen statespace``: the overall model, its ZOH equivalent and ``plant.json``.

plant.json (read by the C++ plant and the HDL plant emulator; keys documented in docs/architecture.md):

* ``ts_s``, ``clock_hz``, ``clocks_per_sample``, ``speed_rpm``
* ``bases``: per-unit bases ``position_m``, ``current_a``, ``force_n``, and ``state`` / ``input`` /
  ``output`` (1 pu of each variable of ``continuous``, SI)
* ``stations``: name -> FE node; ``modal``: the reduced rotor (8): ``plane``, ``kind``,
  ``frequency_hz``, ``damping_ratio``, ``mass``, ``damping``, ``gyroscopic``, ``stiffness``, and
  ``shapes``: station -> axis -> mode-shape row (displacement per unit modal coordinate)
* ``actuator``: ``current_stiffness``, ``position_stiffness``, ``bias_current_a``,
  ``current_loop`` {A, B, C, D} (one axis, SI)
* ``sensor_filter``: ``order``, ``cutoff_hz``
* ``plant_full.json`` has the same keys with every bending mode below ``full_model_max_hz``
  (``hil_bench --plant full``: spillover of the modes no controller models)
* ``continuous``: the model (9)-(11) in SI; ``emulator``: its ZOH equivalent at Ts in per-unit (20)
  (what the HDL plant emulator runs), each {states, inputs, outputs, A, B, C, D, ts_s,
  nonzero_coefficients}
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gen.cli_args import PathArg
from gen.config import CONFIG_DIR
from gen.fixedpoint import Q_COEFFICIENT
from gen.statespace import emulator_model, load_plant_config, overall_model, write_json


def _load(config_dir: Path):
    from gen.actuator import load_actuator
    from gen.rotor import load_rotor

    cfg = load_plant_config(config_dir / "plant.toml")
    rotor = load_rotor(config_dir / "rotor.toml")
    act = load_actuator(config_dir / "actuator.toml")
    modal = rotor.modal_reduction(n_flexible_per_plane=cfg.flexible_modes_per_plane)
    return cfg, rotor, act, modal


def full_flexible_modes(rotor, cfg) -> int:
    """Bending modes per plane below ``full_model_max_hz`` (plant_full.json, the spillover plant)."""
    freqs = rotor.free_free_hz(2 * rotor.n_nodes - 2)   # all bending modes of one plane
    return int(sum(f < cfg.full_model_max_hz for f in freqs))


def build_plant(config_dir: Path, full: bool = False) -> dict:
    """plant.json; with ``full`` every bending mode below full_model_max_hz (plant_full.json)."""
    cfg, rotor, act, modal = _load(config_dir)
    if full:
        modal = rotor.modal_reduction(n_flexible_per_plane=full_flexible_modes(rotor, cfg))
    model = overall_model(modal, act, rotor.stations, cfg)
    emu = model.discrete_per_unit(cfg.ts_s)
    shapes = {name: {axis: np.asarray(modal.shape_at(node, axis), dtype=float).tolist() for axis in ("x", "y")}
              for name, node in rotor.stations.items()}
    A, B, C, D = act.current_loop(False)
    return {
        "ts_s": cfg.ts_s,
        "clock_hz": cfg.clock_hz,
        "clocks_per_sample": cfg.clocks_per_sample,
        "speed_rpm": cfg.speed_rpm,
        "bases": {"position_m": act.base_position_m, "current_a": act.base_current_a,
                  "force_n": act.force_1pu_n, "state": model.state_base.tolist(),
                  "input": model.input_base.tolist(), "output": model.output_base.tolist()},
        "stations": dict(rotor.stations),
        "modal": {"plane": list(modal.plane), "kind": list(modal.kind),
                  "frequency_hz": np.asarray(modal.frequency_hz).tolist(),
                  "damping_ratio": np.asarray(modal.damping_ratio).tolist(),
                  "mass": modal.mass.tolist(), "damping": modal.damping.tolist(),
                  "gyroscopic": modal.gyroscopic.tolist(), "stiffness": modal.stiffness.tolist(),
                  "shapes": shapes},
        "actuator": {"current_stiffness": act.current_stiffness,
                     "position_stiffness": act.position_stiffness,
                     "bias_current_a": act.bias_current_a,
                     "current_loop": {k: np.atleast_2d(np.asarray(v, dtype=float)).tolist()
                                      for k, v in zip("ABCD", (A, B, C, D))}},
        "sensor_filter": {"order": cfg.filter_order, "cutoff_hz": cfg.filter_cutoff_hz},
        "continuous": model.continuous.to_json(),
        "emulator": emu.to_json(tol=Q_COEFFICIENT.lsb / 2),
    }


def summary(config_dir: Path) -> dict:
    cfg, rotor, act, modal = _load(config_dir)
    model = overall_model(modal, act, rotor.stations, cfg)
    cont = model.continuous
    emu = emulator_model(modal, act, rotor.stations, cfg)
    poles = np.linalg.eigvals(cont.A)
    dpoles = np.linalg.eigvals(emu.A)
    coef = np.concatenate([m.ravel() for m in (emu.A, emu.B, emu.C, emu.D)])
    coef = coef[np.abs(coef) >= Q_COEFFICIENT.lsb / 2]   # what survives quantisation
    return {
        "states": len(cont.states), "inputs": len(cont.inputs), "outputs": len(cont.outputs),
        "flexible_modes": int(sum(k == "flexible" for k in modal.kind)),
        "rigid_modes": int(sum(k == "rigid" for k in modal.kind)),
        "unstable_poles": int(np.sum(poles.real > 1e-9)),
        "fastest_pole_hz": float(np.max(np.abs(poles)) / (2 * np.pi)),
        "max_discrete_pole_radius": float(np.max(np.abs(dpoles))),
        "emulator_nonzero_coefficients": emu.nonzero_coefficients(Q_COEFFICIENT.lsb / 2),
        "emulator_max_abs_coefficient": float(np.max(np.abs(coef))),
        "emulator_min_abs_coefficient": float(np.min(np.abs(coef))),
        "ts_s": cfg.ts_s, "clocks_per_sample": cfg.clocks_per_sample,
    }


def print_report(config_dir: Path = CONFIG_DIR) -> None:
    s = summary(config_dir)
    print("State-space model (9)-(11), ZOH at Ts, per-unit (20)")
    print(f"  states / inputs / outputs       {s['states']} / {s['inputs']} / {s['outputs']}")
    print(f"  rigid + flexible modes          {s['rigid_modes']} + {s['flexible_modes']} (both planes)")
    print(f"  open-loop unstable poles        {s['unstable_poles']} (negative position stiffness k_x)")
    print(f"  fastest pole                    {s['fastest_pole_hz']:.0f} Hz")
    print(f"  Ts / clocks per sample          {s['ts_s'] * 1e6:g} us / {s['clocks_per_sample']}")
    print(f"  emulator non-zero coefficients  {s['emulator_nonzero_coefficients']} "
          f"(|c| in [{s['emulator_min_abs_coefficient']:.3g}, {s['emulator_max_abs_coefficient']:.3g}] pu)")


def add_arguments(p):
    p.add_argument("--config-dir", type=PathArg("in", folder=True), default=CONFIG_DIR, help="folder of the TOML configs")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args) -> int:
    if args.json:
        print(json.dumps(summary(args.config_dir), indent=1))
    else:
        print_report(args.config_dir)
    return 0


def write_artefacts(out_dir: Path, config_dir: Path) -> list[Path]:
    return [write_json(out_dir / "plant.json", build_plant(config_dir)),
            write_json(out_dir / "plant_full.json", build_plant(config_dir, full=True))]
