#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../../.venv/bin/python" "$0" "$@"'
"""The force-field interpolators under a second simulator: Icarus Verilog (-g2012) runs
interp_bilinear and interp_quadratic on the corner grid and seeded random requests of the Verilated
bit-exact suite, and every result (current word, clamp and saturation flags, tag) must equal the
C++ golden model's (host/golden/interp_model.h, written by the interp_vectors tool), with the
accept-to-result latency the golden controller assumes (ControllerModel::k*Latency).

    iverilog_interp_sim.py --vectors-tool PATH --tables DIR [--hdl DIR] [--method bilinear|quadratic|both]

Prints the vectors compared and the mismatches per top; exits 1 on any mismatch, on zero vectors
or on a missing input, 2 on bad arguments.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))
from gen.hdl_sources import hdl_files  # noqa: E402  (hdl/sources.json: each top's files)
TB = HERE / "tb_interp.sv"
TOPS = {
    # method: (HDL files, random requests, corner stride, seed)
    "bilinear": (hdl_files("interp_bilinear"), 2000, 4, 1),
    "quadratic": (hdl_files("interp_quadratic"), 2000, 12, 2),
}


def fail(msg: str) -> None:
    print(f"iverilog_interp_sim: {msg}", file=sys.stderr)
    sys.exit(1)


def read_meta(path: Path) -> dict[str, int]:
    return {k: int(v) for k, v in (line.split() for line in path.read_text().splitlines() if line.strip())}


def run_method(method: str, tool: Path, tables: Path, hdl: Path, work: Path) -> tuple[int, int]:
    files, n_random, stride, seed = TOPS[method]
    for f in files:
        if not (hdl / f).is_file():
            fail(f"{hdl / f} is missing (give --hdl the folder with the interpolator HDL)")
    table_dir = tables / method
    if not (table_dir / "geometry.memh").is_file():
        fail(f"{table_dir}/geometry.memh is missing (build the model: cmake --build BUILD --target model)")
    out = work / method
    out.mkdir()
    subprocess.run([str(tool), "--method", method, "--tables", str(table_dir), "--out", str(out),
                    "--random", str(n_random), "--seed", str(seed), "--corner-stride", str(stride)],
                   check=True)
    meta = read_meta(out / "meta.txt")
    n = meta["requests"]
    if n == 0:
        fail(f"{method}: the vector tool wrote no request")
    vvp = out / "tb.vvp"
    params = {"QUADRATIC": int(method == "quadratic"), "REQUESTS": f'"{out}/requests.memh"',
              "RESULTS": f'"{out}/results.txt"', "N_REQUESTS": n}
    cmd = (["iverilog", "-g2012", "-s", "tb_interp", "-o", str(vvp)]
           + [f"-Ptb_interp.{k}={v}" for k, v in params.items()]
           + [str(hdl / f) for f in files] + [str(TB)])
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"{method}: iverilog failed:\n{r.stdout}{r.stderr}")
    t0 = time.monotonic()
    r = subprocess.run(["vvp", "-n", str(vvp), f"+interp_{method}_dir={table_dir}"],
                       capture_output=True, text=True)
    seconds = time.monotonic() - t0
    if r.returncode != 0 or "tb_interp: no result" in r.stdout:
        fail(f"{method}: vvp failed:\n{r.stdout}{r.stderr}")
    expected = (out / "expected.txt").read_text().splitlines()
    got = (out / "results.txt").read_text().splitlines() if (out / "results.txt").exists() else []
    mismatches, shown = 0, 0
    latencies = set()
    for k in range(max(len(expected), len(got))):
        want = expected[k] if k < len(expected) else "(none)"
        fields = got[k].split() if k < len(got) else []
        have = " ".join(fields[:4]) if fields else "(none)"
        latency = int(fields[4]) if len(fields) == 5 else None
        latencies.add(latency)
        if have != want or latency != meta["latency"]:
            mismatches += 1
            if shown < 10:
                shown += 1
                print(f"  {method} request {k}: golden '{want}' latency {meta['latency']}, "
                      f"Icarus '{have}' latency {latency}")
    clocks = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else ""
    print(f"{method}: {len(expected)} vectors ({meta['corners']} corner-grid, {meta['random']} random; "
          f"{meta['clamped']} clamped, {meta['saturated']} saturated) compared with the golden model, "
          f"{len(got)} results, {mismatches} mismatches; latency target {meta['latency']} clocks, "
          f"measured {sorted(x for x in latencies if x is not None)}; {clocks}; vvp {seconds:.1f} s")
    if meta["clamped"] == 0 or meta["saturated"] == 0:
        fail(f"{method}: the vectors reach no clamp or no saturation; they prove too little")
    return len(expected), mismatches


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vectors-tool", type=Path, required=True, help="the interp_vectors executable")
    ap.add_argument("--tables", type=Path, required=True, help="build/model/interp")
    ap.add_argument("--hdl", type=Path, default=ROOT / "hdl")
    ap.add_argument("--method", choices=["bilinear", "quadratic", "both"], default="both")
    a = ap.parse_args()
    if not a.vectors_tool.is_file():
        fail(f"{a.vectors_tool} is missing (build it: cmake --build BUILD --target interp_vectors)")
    methods = ["bilinear", "quadratic"] if a.method == "both" else [a.method]
    total = bad = 0
    with tempfile.TemporaryDirectory(prefix="amb_iverilog_interp_") as tmp:
        for m in methods:
            n, mm = run_method(m, a.vectors_tool, a.tables, a.hdl.resolve(), Path(tmp))
            total += n
            bad += mm
    print(f"Icarus interpolators: {total} vectors, {bad} mismatches (target 0)")
    if total == 0:
        fail("no vector compared")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
