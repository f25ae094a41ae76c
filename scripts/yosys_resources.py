#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Resource estimate of one HDL top for the paper's part (Virtex-II Pro) with Yosys.

    yosys_resources.py --top NAME --out FILE.json [--param NAME=VALUE ...] [--define D ...] FILES...

Runs ``synth_xilinx -family xc2vp -noiopad -flatten`` (flattened: one module to count, and Yosys 0.23
``stat -json`` breaks on a hierarchy) and ``stat -json`` and writes
{"top", "slices", "lut4", "flip_flops", "mult18x18", "ramb16", "cells": {...}}.
Slices are estimated: a Virtex-II Pro slice holds 2 LUT4s and 2 flip-flops, so
slices = ceil(max(LUT-equivalents, flip-flops) / 2) (a lower bound a good packer approaches).
Distributed RAM and shift registers are counted in LUT-equivalents; carry cells are free.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

# cell type -> LUT4 equivalents
LUT_CELLS = {"LUT1": 1, "LUT2": 1, "LUT3": 1, "LUT4": 1, "SRL16": 1, "SRL16E": 1,
             "RAM16X1S": 1, "RAM16X1D": 2, "RAM32X1S": 2, "RAM32X1D": 4, "RAM64X1S": 4,
             "RAM64X1D": 8, "RAM128X1S": 8, "MUXF5": 0, "MUXF6": 0, "MUXF7": 0, "MUXF8": 0}
FF_PREFIXES = ("FD",)


def estimate(cells: dict[str, int]) -> dict:
    luts = sum(n * LUT_CELLS.get(t, 0) for t, n in cells.items())
    ffs = sum(n for t, n in cells.items() if t.startswith(FF_PREFIXES))
    mult = sum(n for t, n in cells.items() if t.startswith("MULT18X18"))
    bram = sum(n for t, n in cells.items() if t.startswith("RAMB16"))
    unknown_luts = [t for t in cells if t.startswith("LUT") and t not in LUT_CELLS]
    if unknown_luts:
        raise SystemExit(f"yosys_resources: unexpected LUT cells {unknown_luts} for xc2vp")
    return {"slices": math.ceil(max(luts, ffs) / 2), "lut4": luts, "flip_flops": ffs,
            "mult18x18": mult, "ramb16": bram}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--top", required=True)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--param", action="append", default=[], help="NAME=VALUE top-level parameter")
    ap.add_argument("--define", action="append", default=[], help="preprocessor define")
    ap.add_argument("--include", action="append", default=[], help="include directory")
    ap.add_argument("--yosys", default="yosys")
    ap.add_argument("files", nargs="+", type=Path)
    args = ap.parse_args(argv)
    for f in args.files:
        if not f.is_file():
            print(f"yosys_resources: {f}: no such HDL file", file=sys.stderr)
            return 2
    defines = " ".join(f"-D{d}" for d in args.define)
    incs = " ".join(f"-I{i}" for i in args.include)
    reads = "; ".join(f"read_verilog -sv {defines} {incs} {f}" for f in args.files)
    chparam = ""
    if args.param:
        sets = " ".join(f"-set {p.split('=', 1)[0]} {p.split('=', 1)[1]}" for p in args.param)
        chparam = f"; chparam {sets} {args.top}"
    with tempfile.TemporaryDirectory() as tmp:
        stat = Path(tmp) / "stat.json"
        log = Path(tmp) / "yosys.log"
        script = (f"{reads}{chparam}; synth_xilinx -family xc2vp -noiopad -flatten -top {args.top}; "
                  f"tee -q -o {stat} stat -json")
        proc = subprocess.run([args.yosys, "-q", "-l", str(log), "-p", script],
                              capture_output=True, text=True)
        if proc.returncode != 0 or not stat.exists():
            tail = (proc.stderr or log.read_text() if log.exists() else "").strip().splitlines()[-5:]
            print(f"yosys_resources: yosys failed on {args.top}: " + " | ".join(tail), file=sys.stderr)
            return 1
        data = json.loads(stat.read_text())
    mods = data.get("modules", {})
    # the top by its name, or as Yosys names it with parameters set: $paramod\TOP\NAME=VALUE...
    # (or, with long parameter lists, $paramod$HASH\TOP)
    key = next((k for k in mods if k.lstrip("\\") == args.top or k.startswith(f"$paramod\\{args.top}\\")
                or (k.startswith("$paramod$") and k.endswith(f"\\{args.top}"))), None)
    if key is None:   # counting nothing would pass every "<=" gate on zeros
        print(f"yosys_resources: top {args.top!r} not in Yosys's statistics (modules: {', '.join(mods) or 'none'}): "
              "give the top module's name", file=sys.stderr)
        return 1
    cells = mods[key].get("num_cells_by_type", {})
    if not cells:
        print(f"yosys_resources: top {args.top!r} has no cells after synthesis: the design was optimised away "
              "(check its outputs are connected)", file=sys.stderr)
        return 1
    result = {"top": args.top, "params": args.param, **estimate(cells), "cells": cells}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"{args.top}: slices {result['slices']} (LUT4 {result['lut4']}, FF {result['flip_flops']}), "
          f"MULT18X18 {result['mult18x18']}, RAMB16 {result['ramb16']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
