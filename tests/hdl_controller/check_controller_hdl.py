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
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
import hdl_lint  # noqa: E402  (tests/hdl_lint.py: the shared checker)
from gen.hdl_sources import hdl_files  # noqa: E402  (hdl/sources.json: each top's files)

# (top, parameters); each top's files are hdl/sources.json's
PARAMETER_SETS = [
    ("amb_sample_timer", {}),
    ("amb_sample_timer", {"SAMPLE_CLOCKS": "1024"}),
    ("amb_compensation", {"INTERP_QUADRATIC": "0"}),
    ("amb_compensation", {"INTERP_QUADRATIC": "1"}),
    ("amb_controller", {}),
    ("amb_controller", {"INTERP_QUADRATIC": "1"}),
    ("amb_controller", {"LANES": "2"}),
    ("amb_controller", {"LANES": "4", "PROG_DEPTH": "1024", "SAMPLE_CLOCKS": "2000"}),
]
TOPS = [(top, hdl_files(top), params) for top, params in PARAMETER_SETS]


if __name__ == "__main__":
    sys.exit(hdl_lint.main(TOPS, "controller tops", __doc__.splitlines()[0]))
