#!/usr/bin/env python3
"""Lint (``verilator --lint-only -Wall``) or compile (``iverilog -g2012``) every MAC-engine top
in each parameter set it is used with; prints one line per top and fails on any message.

    check_hdl.py --tool verilator|iverilog --hdl hdl/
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
    ("dp_bram", {}),
    ("dp_bram", {"WIDTH": "46", "DEPTH": "1024"}),
    ("mac_lane", {}),
    ("mac_lane", {"PROG_BANKS": "2"}),
    ("mac_engine", {"LANES": "1"}),
    ("mac_engine", {"LANES": "2"}),
    ("mac_engine", {"LANES": "4"}),
    ("mac_engine", {"LANES": "1", "PROG_BANKS": "2"}),   # amb_controller's engine
    ("mac_engine", {"LANES": "2", "PROG_BANKS": "2"}),
    ("mac_engine", {"LANES": "4", "PROG_BANKS": "2", "PROG_DEPTH": "4096"}),
    ("plant_emulator", {"LANES": "1", "IMAGE_DIR": '"images/lanes1"'}),
    ("plant_emulator", {"LANES": "2", "IMAGE_DIR": '"images/lanes2"'}),
    ("plant_emulator", {"LANES": "4", "IMAGE_DIR": '"images/lanes4"'}),
    ("plant_emulator_nonlinear", {"IMAGE_DIR": '"images/lanes4"', "TABLE_DIR": '"images/table"'}),
]
TOPS = [(top, hdl_files(top), params) for top, params in PARAMETER_SETS]


if __name__ == "__main__":
    sys.exit(hdl_lint.main(TOPS, "tops", __doc__.splitlines()[0]))
