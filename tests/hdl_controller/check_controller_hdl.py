#!/usr/bin/env python3
"""Lint (``verilator --lint-only -Wall``) or compile (``iverilog -g2012 -Wall``) the controller tops
(hdl/amb_controller.sv and its sub-modules) in every parameter set they are used with; one line per
top, and a failure on any message at all (no waivers).

    check_controller_hdl.py --tool verilator|iverilog --hdl hdl/
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

ENGINE = ["mac_engine.sv", "mac_lane.sv", "dp_bram.sv"]
INTERP = ["interp_bilinear.sv", "interp_quadratic.sv", "interp_axis_clamp.sv", "interp_limit.sv",
          "interp_saturate.sv", "interp_batch_stats.sv"]
CONTROLLER = ["amb_controller.sv", "amb_sample_timer.sv", "amb_compensation.sv"] + ENGINE + INTERP
# (top, files, parameters)
TOPS = [
    ("amb_sample_timer", ["amb_sample_timer.sv"], {}),
    ("amb_sample_timer", ["amb_sample_timer.sv"], {"SAMPLE_CLOCKS": "1024"}),
    ("amb_compensation", ["amb_compensation.sv"] + INTERP, {"INTERP_QUADRATIC": "0"}),
    ("amb_compensation", ["amb_compensation.sv"] + INTERP, {"INTERP_QUADRATIC": "1"}),
    ("amb_controller", CONTROLLER, {}),
    ("amb_controller", CONTROLLER, {"INTERP_QUADRATIC": "1"}),
    ("amb_controller", CONTROLLER, {"LANES": "2"}),
    ("amb_controller", CONTROLLER, {"LANES": "4", "PROG_DEPTH": "1024", "SAMPLE_CLOCKS": "2000"}),
]


def command(tool: str, top: str, files: list[Path], params: dict[str, str], tmp: Path) -> list[str]:
    if tool == "verilator":
        return (["verilator", "--lint-only", "-Wall", "--top-module", top]
                + [f"-G{k}={v}" for k, v in params.items()] + [str(f) for f in files])
    return (["iverilog", "-g2012", "-Wall", "-s", top, "-o", str(tmp / "a.vvp")]
            + [f"-P{top}.{k}={v}" for k, v in params.items()] + [str(f) for f in files])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tool", choices=("verilator", "iverilog"), required=True)
    ap.add_argument("--hdl", type=Path, required=True)
    args = ap.parse_args(argv)
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for top, names, params in TOPS:
            files = [args.hdl / n for n in names]
            missing = [str(f) for f in files if not f.is_file()]
            label = f"{top} {' '.join(f'{k}={v}' for k, v in params.items())}".strip()
            if missing:
                failed += 1
                print(f"FAIL {args.tool}: {label}: missing {', '.join(missing)}")
                continue
            proc = subprocess.run(command(args.tool, top, files, params, Path(tmp)),
                                  capture_output=True, text=True)
            text = (proc.stdout + proc.stderr).strip()
            if proc.returncode != 0 or text:
                failed += 1
                print(f"FAIL {args.tool}: {label}\n{text}")
            else:
                print(f"ok   {args.tool}: {label}")
    print(f"{args.tool}: {len(TOPS) - failed}/{len(TOPS)} controller tops clean")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
