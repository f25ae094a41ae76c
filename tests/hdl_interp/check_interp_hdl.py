#!/usr/bin/env python3
"""Lint (``verilator --lint-only -Wall``) or compile (``iverilog -g2012 -Wall``) both force-field
interpolator tops with their sub-modules; one line per top; fails on any message.

    check_interp_hdl.py --tool verilator|iverilog --hdl hdl/
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

COMMON = ["interp_axis_clamp.sv", "interp_batch_stats.sv", "interp_limit.sv"]
TOPS = [
    ("interp_bilinear", ["interp_bilinear.sv"] + COMMON),
    ("interp_quadratic", ["interp_quadratic.sv", "interp_saturate.sv"] + COMMON),
]


def command(tool: str, top: str, files: list[Path], tmp: Path) -> list[str]:
    if tool == "verilator":
        return ["verilator", "--lint-only", "-Wall", "--top-module", top] + [str(f) for f in files]
    return ["iverilog", "-g2012", "-Wall", "-s", top, "-o", str(tmp / "a.vvp")] + [str(f) for f in files]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tool", choices=("verilator", "iverilog"), required=True)
    ap.add_argument("--hdl", type=Path, required=True, help="the hdl/ folder")
    args = ap.parse_args(argv)
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for top, names in TOPS:
            files = [args.hdl / n for n in names]
            missing = [str(f) for f in files if not f.is_file()]
            if missing:
                print(f"{top}: missing {', '.join(missing)}")
                failed += 1
                continue
            proc = subprocess.run(command(args.tool, top, files, Path(tmp)), capture_output=True, text=True)
            messages = (proc.stdout + proc.stderr).strip()
            ok = proc.returncode == 0 and not messages
            print(f"{args.tool} {top}: {'clean' if ok else 'FAILED'}")
            if not ok:
                print(messages)
                failed += 1
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
