#!/usr/bin/env python3
"""Lint (``verilator --lint-only -Wall``) or compile (``iverilog -g2012 -Wall``) both force-field
interpolator tops with their sub-modules; one line per top; fails on any message.

    check_interp_hdl.py --tool verilator|iverilog --hdl hdl/
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
import hdl_lint  # noqa: E402  (tests/hdl_lint.py: the shared checker)
from gen.hdl_sources import hdl_files  # noqa: E402  (hdl/sources.json: each top's files)

TOPS = [(top, hdl_files(top), {}) for top in ("interp_bilinear", "interp_quadratic")]


if __name__ == "__main__":
    sys.exit(hdl_lint.main(TOPS, "interpolator tops", __doc__.splitlines()[0]))
