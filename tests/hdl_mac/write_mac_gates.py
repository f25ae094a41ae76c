#!/usr/bin/env python3
"""Write the MAC part of the HDL gate report (build/reports/hdl_gates.d/mac.json).

    write_mac_gates.py --latency mac_latency.json --resources NAME=yosys.json ... --out mac.json

Keys: plant_update_cycles {"1","2","4"}, plant_nonzero_coefficients, plant_pipeline_overhead
(and the predicted clocks, output-ready clocks, lane lengths, padding), and
resources: {NAME: {slices, lut4, flip_flops, mult18x18, ramb16}} (plant_emulator = 1 lane, the
Table IV configuration; mac_engine = 1 lane, one program bank; mac_engine_banks2 = the
controller's double-buffered engine and plant_emulator_lanes2/4 reported, not gated against Table IV).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

KEEP = ("slices", "lut4", "flip_flops", "mult18x18", "ramb16")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--latency", type=Path, required=True)
    ap.add_argument("--resources", action="append", default=[], help="NAME=FILE of scripts/yosys_resources.py")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    try:
        report = json.loads(args.latency.read_text())
        resources = {}
        for item in args.resources:
            name, _, path = item.partition("=")
            data = json.loads(Path(path).read_text())
            resources[name] = {k: data[k] for k in KEEP}
            if data.get("cells", {}).get("$mul") or data.get("cells", {}).get("$__MUL18X18"):
                raise SystemExit(f"write_mac_gates: {name}: a multiplier was not mapped to MULT18X18")
    except (OSError, json.JSONDecodeError, KeyError) as exc:
        print(f"write_mac_gates: {exc}", file=sys.stderr)
        return 1
    report["resources"] = resources
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n")
    print(f"write_mac_gates: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
