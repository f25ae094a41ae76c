#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../../.venv/bin/python" "$0" "$@"'
"""amb_controller under a second simulator: Icarus Verilog (-g2012) runs the controller HDL in the
builds the Verilated bit-exact suites use (sum of areas with one MAC lane for every variant of
controller.json, the 2nd-order surfaces for the compensated variants, four lanes for every
variant) on a few hundred samples each, and every DAC write (clock offset from the tick, channel,
word), the compute / ADC-to-DAC / MAC clocks of every sample and the counters at the end must
equal the C++ golden controller's. Each run also swaps the program banks once: the next variant's
image is written into the shadow bank while the samples run and the swap is requested in the input
load of a sample (the engine idle, the sample not over), so the new coefficients must take effect
from the next sample on (the boundary rule); a second swap a few samples later brings the
variant's own set back for the rest of the run (host/golden/controller_model.h, written by the
controller_vectors tool).

    iverilog_controller_sim.py --vectors-tool PATH --model DIR [--hdl DIR] [--images-under-test DIR]
                               [--kind lanes1|quadratic|lanes4|all] [--shard I/N] [--samples N]
                               [--only NAME]

--images-under-test: the HDL loads its program images from this copy of DIR/controller (the
golden model always reads DIR/controller, the compiler's images); the mutation check uses it.
--kind: the builds of one kind (lanes1: sum of areas, one lane, every variant; quadratic: the
2nd-order surfaces, one lane, the compensated variants; lanes4: sum of areas, four lanes, every
variant), SAMPLES_BY_KIND samples each unless --samples; --shard I/N: the builds whose index
modulo N is I (ctest splits a kind so that each entry stays well under a minute). --only: run one build (e.g.
rigid/sum_of_areas/lanes1). Prints vectors compared and mismatches
per build; exits 1 on any mismatch, on zero vectors or on a missing input, 2 on bad arguments.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))
from gen.hdl_sources import hdl_files  # noqa: E402  (hdl/sources.json: each top's files)
TB = HERE / "tb_amb_controller.sv"
FILES = hdl_files("amb_controller")
# samples a build: Icarus runs this controller at ~4-10 k evaluated clocks/s here (an idle-skipped
# sample is ~1300 clocks on one lane, ~340 on four), so each kind stays well under a minute
SAMPLES_BY_KIND = {"lanes1": 80, "quadratic": 100, "lanes4": 100}
KINDS = {"lanes1": ("sum_of_areas", 1), "quadratic": ("quadratic", 1), "lanes4": ("sum_of_areas", 4)}
# one seed for every build (same seed, same vectors); the full-scale segment saturates rows of the
# flexible variants in every build, the rigid controller's rarely
SEED = 3
MIN_VARIANTS = 4   # config/controller.toml: rigid, flexible_balanced, flexible_attenuating, flexible_compensated


def fail(msg: str) -> None:
    print(f"iverilog_controller_sim: {msg}", file=sys.stderr)
    sys.exit(1)


def read_meta(path: Path) -> dict[str, int]:
    return {k: int(v) for k, v in (line.split() for line in path.read_text().splitlines() if line.strip())}


def builds(model: Path) -> list[tuple[str, str, int, str]]:
    path = model / "controller.json"
    if not path.is_file():
        fail(f"{path} is missing (build the model: cmake --build BUILD --target model)")
    variants = json.loads(path.read_text()).get("variants", [])
    if len(variants) < MIN_VARIANTS:
        fail(f"{path}: {len(variants)} variants, expected at least {MIN_VARIANTS}")
    out = []
    for i, v in enumerate(variants):
        program = json.loads((model / "controller" / v / "lanes1" / "program.json").read_text())
        swap_to = variants[(i + 1) % len(variants)]   # the set the mid-run swap brings in
        out.append((v, "sum_of_areas", 1, swap_to))
        if program.get("compensated"):
            out.append((v, "quadratic", 1, swap_to))
        out.append((v, "sum_of_areas", 4, swap_to))
    return out


def compile_tb(hdl: Path, lanes: int, quadratic: int, prefix: Path, stim: Path, results: Path,
               samples: int, swap_prefix: Path, swap_samples: tuple[int, int], vvp: Path) -> None:
    params = {"LANES": lanes, "INTERP_QUADRATIC": quadratic, "PROG_PREFIX": f'"{prefix}"',
              "STIMULUS": f'"{stim}"', "RESULTS": f'"{results}"', "N_SAMPLES": samples,
              "SWAP_PREFIX": f'"{swap_prefix}"', "SWAP_SAMPLE": swap_samples[0],
              "SWAP_BACK_SAMPLE": swap_samples[1]}
    cmd = (["iverilog", "-g2012", "-s", "tb_amb_controller", "-o", str(vvp)]
           + [f"-Ptb_amb_controller.{k}={v}" for k, v in params.items()]
           + [str(hdl / f) for f in FILES] + [str(TB)])
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"iverilog failed:\n{r.stdout}{r.stderr}")


def run_build(variant: str, method: str, lanes: int, swap_to: str, samples: int, a: argparse.Namespace,
              work: Path) -> tuple[int, int]:
    name = f"{variant}/{method}/lanes{lanes}"
    golden_images = a.model / "controller" / variant / f"lanes{lanes}"
    golden_swap = a.model / "controller" / swap_to / f"lanes{lanes}"
    hdl_images = (a.images_under_test or a.model / "controller") / variant / f"lanes{lanes}"
    hdl_swap = (a.images_under_test or a.model / "controller") / swap_to / f"lanes{lanes}"
    swap_sample, swap_back_sample = samples // 8, samples // 4
    for d in (golden_images, hdl_images, golden_swap, hdl_swap):
        if not (d / "prog_lane0.memh").is_file():
            fail(f"{d}/prog_lane0.memh is missing (build the model: cmake --build BUILD --target model)")
    out = work / name.replace("/", "_")
    out.mkdir()
    seed = SEED
    subprocess.run([str(a.vectors_tool), "--images", str(golden_images), "--tables", str(a.model / "interp"),
                    "--method", method, "--samples", str(samples), "--seed", str(seed), "--out", str(out),
                    "--swap-images", str(golden_swap), "--swap-sample", str(swap_sample),
                    "--swap-back-sample", str(swap_back_sample)],
                   check=True, stdout=subprocess.DEVNULL)
    meta = read_meta(out / "meta.txt")
    vvp, results = out / "tb.vvp", out / "results.txt"
    compile_tb(a.hdl, lanes, int(method == "quadratic"), hdl_images / "prog_lane", out / "stimulus.memh",
               results, meta["samples"], hdl_swap / "prog_lane", (swap_sample, swap_back_sample), vvp)
    t0 = time.monotonic()
    r = subprocess.run(["vvp", "-n", str(vvp), f"+interp_bilinear_dir={a.model / 'interp' / 'bilinear'}",
                        f"+interp_quadratic_dir={a.model / 'interp' / 'quadratic'}"], capture_output=True, text=True)
    seconds = time.monotonic() - t0
    if r.returncode != 0 or "comes before the shadow image" in r.stdout:
        fail(f"{name}: vvp failed:\n{r.stdout}{r.stderr}")
    lines = results.read_text().splitlines() if results.exists() else []
    expected = (out / "expected.txt").read_text().splitlines()
    got = [x for x in lines if x[:2] in ("d ", "s ")]
    counters = [x for x in lines if x.startswith("c ")]
    mismatches, shown = 0, 0
    for k in range(max(len(expected), len(got))):
        want = expected[k] if k < len(expected) else "(none)"
        have = got[k] if k < len(got) else "(none)"
        if want != have:
            mismatches += 1
            if shown < 10:
                shown += 1
                print(f"  {name} line {k}: golden '{want}', Icarus '{have}'")
    want_c = (f"c {meta['samples']} 0 {meta['mac_saturations']} {meta['interp_saturations']} "
              f"{meta['interp_clamps']} {meta['dac_missing']} 0 {meta['swaps']}")
    have_c = counters[0] if counters else "(none)"
    if have_c != want_c:
        mismatches += 1
        print(f"  {name} counters (samples overruns mac_sat interp_sat clamps missing conflict swaps): "
              f"golden '{want_c}', Icarus '{have_c}'")
    clocks = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else ""
    print(f"{name}: {meta['samples']} samples, {len(expected)} vectors ({meta['dac_writes']} DAC writes, "
          f"{meta['samples']} clock-count records; swap to {swap_to} in sample {swap_sample} and back in "
          f"{swap_back_sample}; saturations mac/interp {meta['mac_saturations']}/"
          f"{meta['interp_saturations']}, clamps {meta['interp_clamps']}, missing {meta['dac_missing']}) "
          f"compared with the golden model, {mismatches} mismatches; {clocks}; vvp {seconds:.1f} s")
    if meta["dac_writes"] == 0:
        fail(f"{name}: the vectors write no DAC word; they prove too little")
    if method == "quadratic" and meta["interp_clamps"] == 0:
        fail(f"{name}: no interpolator clamp exercised")
    return len(expected), mismatches, meta["mac_saturations"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vectors-tool", type=Path, required=True, help="the controller_vectors executable")
    ap.add_argument("--model", type=Path, required=True, help="build/model")
    ap.add_argument("--hdl", type=Path, default=ROOT / "hdl")
    ap.add_argument("--images-under-test", type=Path, default=None)
    ap.add_argument("--kind", choices=list(KINDS) + ["all"], default="all")
    ap.add_argument("--samples", type=int, default=0, help="samples a build (0: SAMPLES_BY_KIND)")
    ap.add_argument("--shard", default="0/1")
    ap.add_argument("--only", default="")
    a = ap.parse_args()
    if not a.vectors_tool.is_file():
        fail(f"{a.vectors_tool} is missing (build it: cmake --build BUILD --target controller_vectors)")
    if a.samples and a.samples < 3:
        print("iverilog_controller_sim: --samples must be at least 3", file=sys.stderr)
        return 2
    a.hdl = a.hdl.resolve()
    for f in FILES:
        if not (a.hdl / f).is_file():
            fail(f"{a.hdl / f} is missing (give --hdl the folder with the controller HDL)")
    todo = builds(a.model)
    if a.kind != "all":
        todo = [b for b in todo if (b[1], b[2]) == KINDS[a.kind]]
    try:
        shard, shards = (int(x) for x in a.shard.split("/"))
        if not 0 <= shard < shards:
            raise ValueError
    except ValueError:
        print(f"iverilog_controller_sim: --shard {a.shard}: give I/N with 0 <= I < N, e.g. 0/2", file=sys.stderr)
        return 2
    todo = [b for i, b in enumerate(todo) if i % shards == shard]
    if a.only:
        todo = [b for b in todo if f"{b[0]}/{b[1]}/lanes{b[2]}" == a.only]
        if not todo:
            fail(f"--only {a.only}: no such build (variant/sum_of_areas|quadratic/lanes1|4)")
    total = bad = saturations = 0
    with tempfile.TemporaryDirectory(prefix="amb_iverilog_controller_") as tmp:
        for variant, method, lanes, swap_to in todo:
            kind = next(k for k, v in KINDS.items() if v == (method, lanes))
            n, mm, sat = run_build(variant, method, lanes, swap_to, a.samples or SAMPLES_BY_KIND[kind], a, Path(tmp))
            total += n
            bad += mm
            saturations += sat
    print(f"Icarus amb_controller (kind {a.kind}, shard {a.shard}): {len(todo)} builds, {total} vectors, {bad} mismatches (target 0)")
    if total == 0:
        fail("no vector compared")
    # the saturating rows must be reached (the rigid controller alone rarely saturates: its builds
    # share an entry with a flexible one)
    if saturations == 0:
        fail("no MAC row saturated in any build of this run; the vectors prove too little")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
