"""Shared lint/compile checker for the HDL test folders: ``verilator --lint-only -Wall`` or
``iverilog -g2012 -Wall`` on each (top, files, parameters) a folder lists; one line per top, and a
failure on any message at all (no waivers). Used by tests/hdl_*/check_*hdl.py.
"""
from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

Top = tuple[str, list[str], dict[str, str]]


def command(tool: str, top: str, files: list[Path], params: dict[str, str], tmp: Path) -> list[str]:
    if tool == "verilator":
        return (["verilator", "--lint-only", "-Wall", "--top-module", top]
                + [f"-G{k}={v}" for k, v in params.items()] + [str(f) for f in files])
    return (["iverilog", "-g2012", "-Wall", "-s", top, "-o", str(tmp / "a.vvp")]
            + [f"-P{top}.{k}={v}" for k, v in params.items()] + [str(f) for f in files])


def main(tops: list[Top], what: str, description: str, argv=None) -> int:
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--tool", choices=("verilator", "iverilog"), required=True)
    ap.add_argument("--hdl", type=Path, required=True, help="the hdl/ folder")
    args = ap.parse_args(argv)
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for top, names, params in tops:
            files = [args.hdl / n for n in names]
            label = f"{top} {' '.join(f'{k}={v}' for k, v in params.items())}".strip()
            missing = [str(f) for f in files if not f.is_file()]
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
    print(f"{args.tool}: {len(tops) - failed}/{len(tops)} {what} clean")
    return 1 if failed else 0
