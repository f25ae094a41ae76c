#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""The byte check of a change that must keep the bits (docs/speed.md): a fixed set of hil_bench runs
(every scenario, and the options that take other paths through the HDL and the wrapper), each
writing its report without the wall-clock keys and its CSV with the ADC/DAC words, compared file
by file with the same runs of another build:

    scripts/bench_bytes.py --out DIR [--build BUILD] [--duration S]          # record
    scripts/bench_bytes.py --out DIR2 --against DIR [--build BUILD2] ...     # record, then compare

Exit 0 when every file is the same as in --against (or, without it, when every run succeeded), 1
when a file differs or is missing, 2 on bad usage or a run that failed.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(1, str(ROOT))
from gen.bench_report import strip_wall_clock  # noqa: E402
from gen.cli_args import Float, OneLineParser, PathArg, os_error_line, output_folder, write_output  # noqa: E402


# name -> hil_bench arguments (--report, --csv, --csv-words and, but for the sweep, whose length its
# periods set, --duration are added)
RUNS = {
    "step": ["--scenario", "step"],
    "disturbance": ["--scenario", "disturbance"],
    "disturbance_cycle": ["--scenario", "disturbance", "--no-skip-idle"],
    "disturbance_lanes4": ["--scenario", "disturbance", "--lanes", "4"],
    "disturbance_lanes4_transition": ["--scenario", "disturbance", "--lanes", "4", "--plant-method", "transition"],
    "disturbance_compensated": ["--scenario", "disturbance", "--compensation", "on"],
    "disturbance_compensated_quadratic": ["--scenario", "disturbance", "--compensation", "on",
                                          "--interpolator", "quadratic"],
    "disturbance_noise_off": ["--scenario", "disturbance", "--noise", "off"],
    "rigid": ["--scenario", "rigid"],
    "compensation": ["--scenario", "compensation"],
    "compensation_quadratic": ["--scenario", "compensation", "--interpolator", "quadratic"],
    "unbalance": ["--scenario", "unbalance"],
    "unbalance_lanes4": ["--scenario", "unbalance", "--lanes", "4"],
    "runup": ["--scenario", "runup"],
    "runup_lanes4": ["--scenario", "runup", "--lanes", "4"],
    "sweep": ["--scenario", "sweep", "--sweep-axes", "0", "--sweep-periods", "2", "--sweep-period-samples", "256"],
    "emulator": ["--scenario", "disturbance", "--plant", "emulator", "--noise", "off", "--no-skip-idle"],
    "emulator_noise": ["--scenario", "disturbance", "--plant", "emulator"],
    "emulator_step": ["--scenario", "step", "--plant", "emulator", "--noise", "off"],
    "emulator_compensation": ["--scenario", "compensation", "--plant", "emulator", "--noise", "off"],
    "emulator_unbalance": ["--scenario", "unbalance", "--plant", "emulator", "--noise", "off"],
    "emulator_sweep": ["--scenario", "sweep", "--plant", "emulator", "--noise", "off", "--sweep-axes", "0",
                       "--sweep-periods", "2", "--sweep-period-samples", "256"],
}


def record(bench: Path, model: Path, out: Path, duration: float) -> int:
    for name, args in RUNS.items():
        report = out / f"{name}.json"
        length = [] if "--sweep-periods" in args else ["--duration", repr(duration)]
        # run in the output folder with relative names: the report quotes its CSV's path
        cmd = [str(bench.resolve()), *args, *length, "--model", str(model.resolve()),
               "--report", report.name, "--csv", f"{name}.csv", "--csv-words"]
        proc = subprocess.run(cmd, cwd=out, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if proc.returncode != 0:
            last = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
            print(f"bench_bytes.py: run {name} failed (exit {proc.returncode}): {last}", file=sys.stderr)
            return 2
        text = json.dumps(strip_wall_clock(json.loads(report.read_text())), indent=1) + "\n"
        write_output(report, text)
        print(f"recorded {name}")
    return 0


def compare(out: Path, against: Path) -> int:
    ours = sorted(p.name for p in out.iterdir() if p.suffix in (".json", ".csv"))
    theirs = sorted(p.name for p in against.iterdir() if p.suffix in (".json", ".csv"))
    bad = 0
    for name in sorted(set(ours) | set(theirs)):
        a, b = out / name, against / name
        if not a.is_file() or not b.is_file():
            print(f"MISSING   {name} (only in {out if a.is_file() else against})")
            bad += 1
        elif a.read_bytes() != b.read_bytes():
            print(f"DIFFERENT {name}")
            bad += 1
        else:
            print(f"same      {name}")
    print(f"bench_bytes.py: {len(set(ours) | set(theirs))} files, {bad} differ or missing "
          f"({out} against {against})")
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    ap = OneLineParser(prog="bench_bytes.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=PathArg("out", folder=True), required=True,
                    help="folder the reports and CSVs are written to (created)")
    ap.add_argument("--build", type=PathArg("in", folder=True), default=ROOT / "build",
                    help="build folder with hil_bench and model/ (default ROOT/build)")
    ap.add_argument("--against", type=PathArg("in", folder=True), default=None,
                    help="a folder recorded before (another build): compare every file with it")
    ap.add_argument("--duration", type=Float(min=0.001, max=1.0, unit="s"), default=0.03,
                    help="simulated seconds of each run")
    args = ap.parse_args(argv)
    bench, model = args.build / "hil_bench", args.build / "model"
    if not bench.is_file() or not model.is_dir():
        ap.error(f"--build {args.build}: no hil_bench and model/ there (cmake --build that folder first)")
    if args.against is not None and not args.against.is_dir():
        ap.error(f"--against {args.against}: not a folder (give one that bench_bytes.py --out wrote)")
    problem = output_folder(args.out)
    if problem:
        ap.error(f"--out {args.out}: {problem}")
    try:
        rc = record(bench, model, args.out, args.duration)
    except OSError as e:
        print(f"bench_bytes.py: {os_error_line(e)}", file=sys.stderr)
        return 2
    if rc or args.against is None:
        return rc
    return compare(args.out, args.against)


if __name__ == "__main__":
    sys.exit(main())
