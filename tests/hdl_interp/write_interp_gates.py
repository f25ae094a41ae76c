#!/usr/bin/env python3
"""The interpolators' part of the HDL gate report: build/reports/hdl_gates.d/interp.json.

    write_interp_gates.py --bench interp_bench --model-dir build/model \\
        --resources interp_bilinear=FILE.json --resources interp_quadratic=FILE.json \\
        --out build/reports/hdl_gates.d/interp.json [--grid 301] [--config-dir config]

- latency: ``interp_bench latency``: the HDL's own batch clock counters for 1 and 5 requests;
- accuracy: the Verilated HDL (``interp_bench run``) over the dense ``grid`` x ``grid`` operating
  grid of ``Actuator.operating_points``; the force error ``F(i_hdl(F, x), x) - F`` (N) at its
  attainable points, with the current clamped to +-1 pu as the amplifier does
  (``gen.actuator_tables.force_errors_n``); beside it the float tables' own error on the same
  grid and the number of points where the HDL differs from ``gen.interp_tables``'s integer model
  (must be 0);
- resources: the Yosys estimates (scripts/yosys_resources.py).

Keys: ``bilinear_latency_1``, ``bilinear_latency_5``, ``quadratic_latency_1``,
``quadratic_latency_5``, ``bilinear_rms_n``, ``bilinear_max_n``, ``quadratic_rms_n``,
``quadratic_max_n``, ``force_1pu_n``, ``resources`` {``interp_bilinear``, ``interp_quadratic``:
{``slices``, ``mult18x18``, ``ramb16``, ``lut4``, ``flip_flops``}} and ``interp_details``
(grid, points, float-table errors, percentages of 1 pu, integer-model mismatches, clamps).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from gen.actuator import load_actuator  # noqa: E402
from gen.actuator_tables import force_errors_n, table_errors  # noqa: E402
from gen.config import CONFIG_DIR  # noqa: E402
from gen.interp_tables import (bilinear_image, evaluate_bilinear, evaluate_quadratic,  # noqa: E402
                               quadratic_image)

FLOAT_NAMES = {"bilinear": "sum_of_areas", "quadratic": "quadratic_surface"}


def run_hdl(bench: str, method: str, table_dir: Path, x_words, f_words, tmp: Path):
    """(current words, clamped, saturated) of the Verilated HDL for the requests."""
    req = tmp / f"{method}_requests.bin"
    res = tmp / f"{method}_results.bin"
    np.stack([x_words, f_words], axis=1).astype("<i4").tofile(req)
    proc = subprocess.run([bench, "run", "--method", method, "--table-dir", str(table_dir),
                           "--in", str(req), "--out", str(res)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"write_interp_gates: interp_bench run {method} failed: {proc.stderr.strip()}")
    print(proc.stdout.strip())
    raw = np.fromfile(res, dtype="<u4").astype(np.int64)
    if raw.size != len(x_words):
        raise SystemExit(f"write_interp_gates: {method}: {raw.size} results for {len(x_words)} requests")
    current = raw & 0xFFFFFF
    current = np.where(current >= 1 << 23, current - (1 << 24), current)
    return current, (raw >> 24 & 1).astype(bool), (raw >> 25 & 1).astype(bool)


def accuracy(bench: str, model_dir: Path, config_dir: Path, grid: int) -> dict:
    from gen.actuator_tables import quadratic_surface_table, sum_of_areas_table

    act = load_actuator(config_dir / "actuator.toml")
    f_pu, x_pu, ok = act.operating_points(grid)
    x_words = np.round(x_pu * (1 << 22)).astype(np.int64)
    f_words = np.round(f_pu * (1 << 22)).astype(np.int64)
    tables = {"sum_of_areas": sum_of_areas_table(act), "quadratic_surface": quadratic_surface_table(act)}
    floats = table_errors(act, grid, tables)
    images = {"bilinear": (bilinear_image(tables["sum_of_areas"]), evaluate_bilinear),
              "quadratic": (quadratic_image(tables["quadratic_surface"]), evaluate_quadratic)}
    out = {"force_1pu_n": act.force_1pu_n, "grid": [grid, grid], "points": int(ok.sum()),
           "attainable_fraction": float(ok.mean())}
    with tempfile.TemporaryDirectory() as tmp:
        for method, (image, evaluate) in images.items():
            current, clamped, saturated = run_hdl(bench, method, model_dir / "interp" / method,
                                                  x_words, f_words, Path(tmp))
            ref, ref_clamped, ref_saturated = evaluate(image, x_words, f_words)
            mismatches = int(np.sum((current != ref) | (clamped != ref_clamped) | (saturated != ref_saturated)))
            err = force_errors_n(act, current[ok] / (1 << 22), f_pu[ok], x_pu[ok])
            rms, worst = float(np.sqrt(np.mean(err ** 2))), float(np.max(np.abs(err)))
            at = int(np.argmax(np.abs(err)))
            fl = floats[FLOAT_NAMES[method]]
            out[method] = {
                "rms_n": rms, "max_n": worst,
                "rms_pct_of_1pu": 100.0 * rms / act.force_1pu_n,
                "max_pct_of_1pu": 100.0 * worst / act.force_1pu_n,
                "max_at": {"position_pu": float(x_pu[ok][at]), "force_pu": float(f_pu[ok][at])},
                "float_table_rms_n": fl["rms_n"], "float_table_max_n": fl["max_n"],
                "integer_model_mismatches": mismatches,
                "clamped_points": int(clamped.sum()), "saturated_points": int(saturated.sum()),
            }
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", required=True, help="the interp_bench executable")
    ap.add_argument("--model-dir", type=Path, required=True)
    ap.add_argument("--config-dir", type=Path, default=CONFIG_DIR)
    ap.add_argument("--resources", action="append", default=[], metavar="TOP=FILE")
    ap.add_argument("--grid", type=int, default=301, help="grid points per axis (>= 200)")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    if args.grid < 200:
        ap.error("--grid must be >= 200 (the gate evaluates at least 200 x 200 points)")

    with tempfile.TemporaryDirectory() as tmp:
        lat_path = Path(tmp) / "latency.json"
        proc = subprocess.run([args.bench, "latency", "--model-dir", str(args.model_dir), "--out", str(lat_path)],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"write_interp_gates: interp_bench latency failed: {proc.stderr.strip()}")
        print(proc.stdout.strip())
        latency = json.loads(lat_path.read_text())

    acc = accuracy(args.bench, args.model_dir, args.config_dir, args.grid)
    resources = {}
    for item in args.resources:
        top, _, path = item.partition("=")
        data = json.loads(Path(path).read_text())
        resources[top] = {k: data[k] for k in ("slices", "mult18x18", "ramb16", "lut4", "flip_flops")}
    if set(resources) != {"interp_bilinear", "interp_quadratic"}:
        raise SystemExit("write_interp_gates: need --resources for interp_bilinear and interp_quadratic")

    report = {
        "bilinear_latency_1": latency["bilinear"]["latency_1"],
        "bilinear_latency_5": latency["bilinear"]["latency_5"],
        "quadratic_latency_1": latency["quadratic"]["latency_1"],
        "quadratic_latency_5": latency["quadratic"]["latency_5"],
        "bilinear_rms_n": acc["bilinear"]["rms_n"],
        "bilinear_max_n": acc["bilinear"]["max_n"],
        "quadratic_rms_n": acc["quadratic"]["rms_n"],
        "quadratic_max_n": acc["quadratic"]["max_n"],
        "force_1pu_n": acc["force_1pu_n"],
        "resources": resources,
        "interp_details": acc,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n")
    for m in ("bilinear", "quadratic"):
        a = acc[m]
        print(f"{m}: force error rms {a['rms_n']:.3f} N / max {a['max_n']:.3f} N "
              f"(float table {a['float_table_rms_n']:.3f} / {a['float_table_max_n']:.3f} N), "
              f"integer-model mismatches {a['integer_model_mismatches']}")
    print(f"write_interp_gates: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
