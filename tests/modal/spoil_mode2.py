#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../../.venv/bin/python" "$0" "$@"'
"""Make a model folder whose controller has its 2nd-bending-mode damping spoiled, to watch the
linear-regime gate of tests/modal fail (docs/modal_damping.md, "Seeing the gates fail").

    tests/modal/spoil_mode2.py MODEL_DIR OUT_DIR [--variant flexible_balanced] [--what observer|regulator]

Copies MODEL_DIR to OUT_DIR, designs the variant from config/ as gen/control does but with the
observer's gains of the 2nd bending mode (position and velocity, both planes) set to zero -- the
observer then never corrects its estimate of that mode from the measurements, as if it were built
without it -- or, with ``--what regulator``, the regulator's gains on those states set to zero (the
loop then leaves the mode to the other feedback paths, which the analysis finds destabilising:
damping -0.003 for flexible_balanced, x) -- stores that controller in OUT_DIR/controller.json with the original state scaling,
and recompiles OUT_DIR's program images (gen.controller_programs). Then

    AMB_MODEL_DIR=OUT_DIR python -m pytest tests/modal/test_modal_damping.py -m accuracy -k linear_regime

runs the bench on the spoiled controller against the prediction for the configured design.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("model", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--variant", default="flexible_balanced")
    ap.add_argument("--what", choices=["observer", "regulator"], default="observer")
    args = ap.parse_args(argv)
    from gen.control import (assemble_controller, design_model, kalman_design, load_controller_config, load_parts,
                             lq_design, notches_from_rotor, scale_states)
    from gen.controller_programs import write_artefacts

    config = ROOT / "config"
    if args.out.exists():
        shutil.rmtree(args.out)
    shutil.copytree(args.model, args.out, symlinks=False)
    cc = load_controller_config(config / "controller.toml")
    parts = load_parts(config)
    spec = notches_from_rotor(cc.variants[args.variant], parts)
    modal = parts.modal(spec.flexible_modes_per_plane)
    model = design_model(modal, parts.actuator, parts.rotor.stations, parts.cfg, spec, parts.input_delay_s)
    lq = lq_design(model, spec, parts.cfg.ts_s)
    est = kalman_design(model, spec.noise)
    # The design model's flexible modes in order; the 2nd of each plane.
    flexible = [j for j, k in enumerate(model.mode_kind) if k == "flexible"]
    second = [j for plane in ("x", "y") for j in [f for f in flexible if model.mode_plane[f] == plane][1:2]]
    rows = np.concatenate([model.index["flexible_position"][[flexible.index(j) for j in second]],
                           model.index["flexible_velocity"][[flexible.index(j) for j in second]]])
    if args.what == "observer":
        L_p, L_c = est.L_p.copy(), est.L_c.copy()
        L_p[rows] = 0.0
        L_c[rows] = 0.0
        est = replace(est, L_p=L_p, L_c=L_c)
    else:
        K_s = lq.K_s.copy()
        K_s[:, rows] = 0.0
        lq = replace(lq, K_s=K_s)
    ctrl = assemble_controller(args.variant, spec, model, lq, est, parts.cfg.ts_s, parts.actuator)
    doc_path = args.out / "controller.json"
    doc = json.loads(doc_path.read_text())
    entry = doc[args.variant]
    ctrl = scale_states(ctrl, np.asarray(entry["bases"]["state_scale"], dtype=float))
    s = ctrl.system
    if list(s.states) != list(entry["states"]):
        print(f"spoil_mode2: the design's states differ from {doc_path}'s {args.variant}", file=sys.stderr)
        return 2
    for key, m in (("A", s.A), ("B", s.B), ("C", s.C), ("D", s.D)):
        entry[key] = m.tolist()
    doc_path.write_text(json.dumps(doc, indent=1) + "\n")
    write_artefacts(args.out, config)
    print(f"{args.out}: {args.variant} with the {args.what}'s 2nd-mode gains zeroed (states {rows.tolist()})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
