#!/usr/bin/env python3
"""Lint (``verilator --lint-only -Wall``) or compile (``iverilog -g2012 -Wall``) both force-field
interpolator tops with their sub-modules; one line per top; fails on any message.

    check_interp_hdl.py --tool verilator|iverilog --hdl hdl/
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import hdl_lint  # noqa: E402  (tests/hdl_lint.py: the shared checker)

COMMON = ["interp_axis_clamp.sv", "interp_batch_stats.sv", "interp_limit.sv"]
TOPS = [
    ("interp_bilinear", ["interp_bilinear.sv"] + COMMON, {}),
    ("interp_quadratic", ["interp_quadratic.sv", "interp_saturate.sv"] + COMMON, {}),
]


if __name__ == "__main__":
    sys.exit(hdl_lint.main(TOPS, "interpolator tops", __doc__.splitlines()[0]))
