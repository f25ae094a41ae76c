#!/usr/bin/env python3
"""Lint (``verilator --lint-only -Wall``) or compile (``iverilog -g2012``) every MAC-engine top
in each parameter set it is used with; prints one line per top and fails on any message.

    check_hdl.py --tool verilator|iverilog --hdl hdl/
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import hdl_lint  # noqa: E402  (tests/hdl_lint.py: the shared checker)

# (top, files, parameters)
ENGINE = ["mac_engine.sv", "mac_lane.sv", "dp_bram.sv"]
TOPS = [
    ("dp_bram", ["dp_bram.sv"], {}),
    ("dp_bram", ["dp_bram.sv"], {"WIDTH": "46", "DEPTH": "1024"}),
    ("mac_lane", ["mac_lane.sv", "dp_bram.sv"], {}),
    ("mac_lane", ["mac_lane.sv", "dp_bram.sv"], {"PROG_BANKS": "2"}),
    ("mac_engine", ENGINE, {"LANES": "1"}),
    ("mac_engine", ENGINE, {"LANES": "2"}),
    ("mac_engine", ENGINE, {"LANES": "4"}),
    ("mac_engine", ENGINE, {"LANES": "1", "PROG_BANKS": "2"}),   # amb_controller's engine
    ("mac_engine", ENGINE, {"LANES": "2", "PROG_BANKS": "2"}),
    ("mac_engine", ENGINE, {"LANES": "4", "PROG_BANKS": "2", "PROG_DEPTH": "4096"}),
    ("plant_emulator", ["plant_emulator.sv"] + ENGINE, {"LANES": "1", "IMAGE_DIR": '"images/lanes1"'}),
    ("plant_emulator", ["plant_emulator.sv"] + ENGINE, {"LANES": "2", "IMAGE_DIR": '"images/lanes2"'}),
    ("plant_emulator", ["plant_emulator.sv"] + ENGINE, {"LANES": "4", "IMAGE_DIR": '"images/lanes4"'}),
]


if __name__ == "__main__":
    sys.exit(hdl_lint.main(TOPS, "tops", __doc__.splitlines()[0]))
