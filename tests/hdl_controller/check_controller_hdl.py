#!/usr/bin/env python3
"""Lint (``verilator --lint-only -Wall``) or compile (``iverilog -g2012 -Wall``) the controller tops
(hdl/amb_controller.sv and its sub-modules) in every parameter set they are used with; one line per
top, and a failure on any message at all (no waivers).

    check_controller_hdl.py --tool verilator|iverilog --hdl hdl/
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import hdl_lint  # noqa: E402  (tests/hdl_lint.py: the shared checker)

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


if __name__ == "__main__":
    sys.exit(hdl_lint.main(TOPS, "controller tops", __doc__.splitlines()[0]))
