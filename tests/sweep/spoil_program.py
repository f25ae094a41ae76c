#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../../.venv/bin/python" "$0" "$@"'
"""Make a model folder whose HDL program image of one variant has one coefficient word scaled, to
watch the sweep gate fail on the bench's measurement (docs/commissioning.md, "Seeing the gate fail").

    tests/sweep/spoil_program.py MODEL_DIR OUT_DIR [--variant rigid] [--lanes 4] [--output 0] [--scale 1.5]

Copies MODEL_DIR to OUT_DIR and, in OUT_DIR/controller/<variant>/lanes<n>/prog_lane*.memh, multiplies
by ``scale`` the largest coefficient of the row that writes controller output ``output`` (0:
i_c.bearing_a.x; the word format of hdl/mac_engine.sv: [27:0] coefficient, [43:36] destination).
controller.json is left as it is, so the prediction is of the design, the bench runs the spoiled
image. Then

    build/hil_bench --scenario sweep --controller rigid --lanes 4 --model OUT_DIR --report R/sweep/rigid.json
    AMB_REPORT_DIR=R python -m pytest tests/sweep/test_sweep_gate.py -m accuracy -k "rigid and matches"
"""
from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

COEFFICIENT_BITS = 28
OUTPUT_BASE = 192          # logical address of output 0 (hdl/mac_engine.sv: 11iiiiii)


def _fields(word: int) -> tuple[int, int]:
    coef = word & ((1 << COEFFICIENT_BITS) - 1)
    if coef >> (COEFFICIENT_BITS - 1):
        coef -= 1 << COEFFICIENT_BITS
    return coef, (word >> 36) & 0xFF


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("model_dir", type=Path)
    p.add_argument("out_dir", type=Path)
    p.add_argument("--variant", default="rigid")
    p.add_argument("--lanes", type=int, default=4)
    p.add_argument("--output", type=int, default=0, help="controller output whose row is spoiled (0..3)")
    p.add_argument("--scale", type=float, default=1.5)
    a = p.parse_args()
    if a.out_dir.exists():
        shutil.rmtree(a.out_dir)
    shutil.copytree(a.model_dir, a.out_dir, symlinks=True)
    folder = a.out_dir / "controller" / a.variant / f"lanes{a.lanes}"
    prog = json.loads((folder / "program.json").read_text())
    best = None   # (|coef|, file, line)
    for name in prog["lane_files"]:
        lines = (folder / name).read_text().split()
        for n, text in enumerate(lines):
            coef, dest = _fields(int(text, 16))
            if dest == OUTPUT_BASE + a.output and (best is None or abs(coef) > best[0]):
                best = (abs(coef), name, n)
    if best is None:
        raise SystemExit(f"error: no instruction writes output {a.output} in {folder}")
    _, name, n = best
    lines = (folder / name).read_text().split("\n")
    word = int(lines[n], 16)
    coef, _ = _fields(word)
    new = int(round(coef * a.scale))
    if not -(1 << (COEFFICIENT_BITS - 1)) <= new < (1 << (COEFFICIENT_BITS - 1)):
        raise SystemExit(f"error: {coef} x {a.scale} does not fit the 28-bit coefficient (give a smaller --scale)")
    word = (word & ~((1 << COEFFICIENT_BITS) - 1)) | (new & ((1 << COEFFICIENT_BITS) - 1))
    lines[n] = f"{word:0{len(lines[n])}x}"
    (folder / name).write_text("\n".join(lines))
    print(f"{folder / name} line {n + 1}: coefficient {coef / 2 ** 22:.6f} -> {new / 2 ** 22:.6f} pu "
          f"(x{a.scale}) of the row of output {a.output} ({prog['outputs'][a.output]})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
