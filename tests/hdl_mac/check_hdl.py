#!/usr/bin/env python3
"""Lint (``verilator --lint-only -Wall``) or compile (``iverilog -g2012``) every MAC-engine top
in each parameter set it is used with; prints one line per top and fails on any message.

    check_hdl.py --tool verilator|iverilog --hdl hdl/
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

# (top, files, parameters)
ENGINE = ["mac_engine.sv", "mac_lane.sv", "dp_bram.sv"]
TOPS = [
    ("dp_bram", ["dp_bram.sv"], {}),
    ("dp_bram", ["dp_bram.sv"], {"WIDTH": "46", "DEPTH": "1024"}),
    ("mac_lane", ["mac_lane.sv", "dp_bram.sv"], {}),
    ("mac_engine", ENGINE, {"LANES": "1"}),
    ("mac_engine", ENGINE, {"LANES": "2"}),
    ("mac_engine", ENGINE, {"LANES": "4"}),
    ("plant_emulator", ["plant_emulator.sv"] + ENGINE, {"LANES": "1", "IMAGE_DIR": '"images/lanes1"'}),
    ("plant_emulator", ["plant_emulator.sv"] + ENGINE, {"LANES": "2", "IMAGE_DIR": '"images/lanes2"'}),
    ("plant_emulator", ["plant_emulator.sv"] + ENGINE, {"LANES": "4", "IMAGE_DIR": '"images/lanes4"'}),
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
            proc = subprocess.run(command(args.tool, top, files, params, Path(tmp)),
                                  capture_output=True, text=True)
            text = (proc.stdout + proc.stderr).strip()
            label = f"{top} {' '.join(f'{k}={v}' for k, v in params.items())}".strip()
            if proc.returncode != 0 or text:
                failed += 1
                print(f"FAIL {args.tool}: {label}\n{text}")
            else:
                print(f"ok   {args.tool}: {label}")
    print(f"{args.tool}: {len(TOPS) - failed}/{len(TOPS)} tops clean")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
