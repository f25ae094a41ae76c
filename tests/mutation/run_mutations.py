#!/usr/bin/env python3
"""Mutation check: break one thing at a time in a temporary copy (never in the source tree or in
build/model), run the gate that must catch it, and print the table mutation | gate | caught.
Every gate first runs on the unbroken copy and must pass there (so a gate that always fails
catches nothing); then on the broken copy it must fail the way it reports a real defect (its own
mismatch / assertion line, not a crash or a missing file).

    run_mutations.py --interp-vectors PATH --controller-vectors PATH --hil-bench PATH --model DIR

(ctest mutation.check passes the built tools with $<TARGET_FILE:...>.) Exits 1 if a baseline
fails or a mutation is not caught, 2 on bad arguments or a missing input.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
INTERP_SIM = ROOT / "tests" / "hdl_interp" / "iverilog_interp_sim.py"
CONTROLLER_SIM = ROOT / "tests" / "hdl_controller" / "iverilog_controller_sim.py"
BENCH_TEST = ROOT / "tests" / "bench" / "test_hil_bench.py"
WRAPPER = HERE / "report_mutant_bench.py"
# the build the controller gates run (four lanes: the cheapest clocks under Icarus)
CONTROLLER_BUILD = "flexible_balanced/sum_of_areas/lanes4"
CONTROLLER_SAMPLES = "40"   # the shadow image is written by sample 5, where the swap comes
MISMATCH = re.compile(r"\b[1-9]\d* mismatches \(target 0\)")


@dataclass
class Mutation:
    name: str          # what is broken
    gate: str          # the gate that must catch it
    apply: Callable[[Path], None]     # breaks the copy in the work folder
    run: Callable[[Path, bool], subprocess.CompletedProcess]   # the gate on the work folder (mutated?)
    caught_by: re.Pattern             # the gate's own failure line


def sh(cmd: list[str], env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, **(env or {})}, cwd=ROOT)


def replace_once(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    if text.count(old) != 1:
        raise SystemExit(f"run_mutations: {path.name}: the text to mutate ({old!r}) occurs {text.count(old)} times, "
                         f"not once: the HDL changed, update the mutation in {Path(__file__).name}")
    path.write_text(text.replace(old, new))


def flip_coefficient_bit(image: Path, bit: int) -> None:
    """Flips `bit` of the coefficient field ([27:0]) of the first non-zero instruction."""
    lines = image.read_text().splitlines()
    for i, line in enumerate(lines):
        word = int(line, 16)
        if word & ((1 << 28) - 1):
            lines[i] = f"{word ^ (1 << bit):0{len(line)}x}"
            image.write_text("\n".join(lines) + "\n")
            return
    raise SystemExit(f"run_mutations: {image}: no instruction with a non-zero coefficient")


def build_mutations(a: argparse.Namespace) -> list[Mutation]:
    def interp_gate(method: str) -> Callable[[Path], subprocess.CompletedProcess]:
        return lambda w, _mutated: sh([sys.executable, str(INTERP_SIM), "--vectors-tool", str(a.interp_vectors),
                             "--tables", str(a.model / "interp"), "--hdl", str(w / "hdl"), "--method", method])

    def controller_gate(w: Path, _mutated: bool) -> subprocess.CompletedProcess:
        return sh([sys.executable, str(CONTROLLER_SIM), "--vectors-tool", str(a.controller_vectors),
                   "--model", str(a.model), "--hdl", str(w / "hdl"), "--images-under-test", str(w / "controller"),
                   "--only", CONTROLLER_BUILD, "--samples", CONTROLLER_SAMPLES])

    def report_gate(mutation: str) -> Callable[[Path], subprocess.CompletedProcess]:
        # the baseline runs the same stand-in with the report untouched
        return lambda w, mutated: sh([sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider",
                             f"{BENCH_TEST}::test_sigint_completes_the_report"],
                            env={"AMB_HIL_BENCH": str(WRAPPER), "AMB_REAL_HIL_BENCH": str(a.hil_bench),
                                 "AMB_REPORT_MUTATION": mutation if mutated else "none", "AMB_MODEL_DIR": str(a.model),
                                 "AMB_REPORT_DIR": str(w / "reports"), "PYTHONDONTWRITEBYTECODE": "1"})

    variant, _, lanes = CONTROLLER_BUILD.split("/")
    controller_gate_name = f"hdl.iverilog.controller_sim ({CONTROLLER_BUILD}, {CONTROLLER_SAMPLES} samples)"
    bench_failed = re.compile(r"\b1 failed\b")
    return [
        Mutation("program image: coefficient bit 8 of the first non-zero instruction "
                 f"({variant}/{lanes}/prog_lane0.memh)",
                 controller_gate_name + ": HDL on the image vs golden on the compiler's",
                 lambda w: flip_coefficient_bit(w / "controller" / variant / lanes / "prog_lane0.memh", 8),
                 controller_gate, MISMATCH),
        Mutation("interp_bilinear rounding: + 2^9 - 1 (half down) instead of + 2^9 (half up)",
                 "hdl.iverilog.interp_sim (bilinear)",
                 lambda w: replace_once(w / "hdl" / "interp_bilinear.sv", "pair_even + SumBits'(1 << 9)",
                                        "pair_even + SumBits'((1 << 9) - 1)"),
                 interp_gate("bilinear"), MISMATCH),
        Mutation("interp_bilinear pipeline: res_valid_o from stage S7, one clock early (valid_q[Stages-2])",
                 "hdl.iverilog.interp_sim (bilinear, latency)",
                 lambda w: replace_once(w / "hdl" / "interp_bilinear.sv", "assign res_valid_o = valid_q[Stages-1];",
                                        "assign res_valid_o = valid_q[Stages-2];"),
                 interp_gate("bilinear"), MISMATCH),
        Mutation("program banks: swap at any edge (swap_boundary = 1), not at a sample boundary",
                 controller_gate_name + ": a swap requested in a sample's input load",
                 lambda w: replace_once(w / "hdl" / "amb_controller.sv",
                                        "assign swap_boundary = (state_q == StIdle) || sample_end;",
                                        "assign swap_boundary = 1'b1;"),
                 controller_gate, MISMATCH),
        Mutation("latency counter: compute_clocks_o one clock short (elapsed_q for elapsed_now)",
                 controller_gate_name + ": clock counts of every sample",
                 lambda w: replace_once(w / "hdl" / "amb_controller.sv", "compute_clocks_q    <= elapsed_now;",
                                        "compute_clocks_q    <= elapsed_q;"),
                 controller_gate, MISMATCH),
        Mutation("hil_bench report: steady_state_error_pu 0 where it is null (not measured)",
                 "bench.unit test_sigint_completes_the_report",
                 lambda w: None, report_gate("null_to_zero:steady_state_error_pu"), bench_failed),
        Mutation("hil_bench report: key final_window_samples missing",
                 "bench.unit test_sigint_completes_the_report",
                 lambda w: None, report_gate("drop:final_window_samples"), bench_failed),
    ]


def fresh_copy(a: argparse.Namespace, work: Path) -> None:
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    shutil.copytree(ROOT / "hdl", work / "hdl")
    shutil.copytree(a.model / "controller", work / "controller")
    (work / "reports").mkdir()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--interp-vectors", type=Path, required=True)
    ap.add_argument("--controller-vectors", type=Path, required=True)
    ap.add_argument("--hil-bench", type=Path, required=True)
    ap.add_argument("--model", type=Path, required=True, help="build/model")
    a = ap.parse_args()
    for what, p in (("--interp-vectors", a.interp_vectors), ("--controller-vectors", a.controller_vectors),
                    ("--hil-bench", a.hil_bench), ("--model", a.model / "controller.json")):
        if not p.is_file():
            print(f"run_mutations: {what}: {p} is missing (build the project: cmake --build BUILD)", file=sys.stderr)
            return 2
    rows, problems = [], []
    with tempfile.TemporaryDirectory(prefix="amb_mutation_") as tmp:
        work = Path(tmp) / "copy"
        baselines: dict[str, bool] = {}
        for m in build_mutations(a):
            t0 = time.monotonic()
            key = m.gate
            if key not in baselines:
                fresh_copy(a, work)
                r = m.run(work, False)
                baselines[key] = r.returncode == 0
                if not baselines[key]:
                    problems.append(f"baseline of {m.gate} fails on the unbroken copy:\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
            fresh_copy(a, work)
            m.apply(work)
            r = m.run(work, True)
            out = r.stdout + r.stderr
            caught = r.returncode != 0 and bool(m.caught_by.search(out))
            evidence = next((line.strip() for line in out.splitlines() if m.caught_by.search(line)), "")
            rows.append((m.name, m.gate, caught, baselines[key], time.monotonic() - t0, evidence))
            if not caught:
                problems.append(f"NOT CAUGHT: {m.name} ({m.gate}), exit {r.returncode}:\n{out[-2000:]}")
    print("\nmutation | gate | caught (baseline passes) | seconds | the gate's line")
    print("--- | --- | --- | --- | ---")
    for name, gate, caught, base, seconds, evidence in rows:
        print(f"{name} | {gate} | {'yes' if caught else 'NO'} ({'passes' if base else 'FAILS'}) | {seconds:.0f} | "
              f"{evidence[:140]}")
    n_caught = sum(1 for r in rows if r[2])
    print(f"\nmutation check: {n_caught} of {len(rows)} mutations caught (target all), "
          f"{sum(baselines.values())} of {len(baselines)} baselines pass (target all)")
    for p in problems:
        print(p, file=sys.stderr)
    return 0 if rows and not problems else 1


if __name__ == "__main__":
    sys.exit(main())
