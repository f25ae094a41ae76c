"""Timing gates: every HDL top the bench uses closes the paper's 100 MHz clock in place and route.

Reads build/reports/fpga_timing.json (scripts/fpga_timing.py, target `fpga_timing`; the ctest
fixture timing.fpga.build writes it first). Per top it prints the target, the worst placer seed's
Fmax and the margin, the ECP5 cells and, where Yosys' Virtex-II Pro estimate exists
(build/reports/yosys/*.json), those figures beside them.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

REPORT = Path(os.environ.get("AMB_REPORT_DIR", Path(__file__).resolve().parents[2] / "build" / "reports"))
PAPER_CLOCK_MHZ = 100.0          # the paper's operational frequency (Virtex-II Pro, section VI)
DEVICE, SPEED_GRADE = "LFE5U-85F", 6
CONTROLLER_SEEDS = 3             # the controller tops count the worst of three placer seeds
# every top and parameter set the bench uses (hdl/fpga_timing.cmake defines how each is built)
EXPECTED_TOPS = [
    *(f"mac_engine_lanes{lanes}_banks{banks}" for lanes in (1, 2, 4) for banks in (1, 2)),
    "plant_emulator",
    "plant_emulator_nonlinear",     # the nonlinear emulator alone, and closed with the controller on one chip
    "hil_top",
    "interp_bilinear",
    "interp_quadratic",
    *(f"amb_controller_{method}_lanes{lanes}" for lanes in (1, 4) for method in ("sum_of_areas", "quadratic")),
]


@pytest.fixture(scope="module")
def report() -> dict:
    path = REPORT / "fpga_timing.json"
    if not path.is_file():
        pytest.fail(f"{path} missing: run `cmake --build build --target fpga_timing` (ctest fixture timing.fpga.build)")
    text = path.read_text().strip()
    if not text:
        pytest.fail(f"{path} is empty: re-run `cmake --build build --target fpga_timing`")
    data = json.loads(text)
    if not isinstance(data, dict) or not data:
        pytest.fail(f"{path} holds no tops: re-run `cmake --build build --target fpga_timing`")
    return data


def xc2vp_figures(entry: dict) -> str:
    path = entry.get("xc2vp_report")
    if not path:
        return "xc2vp: not estimated for this parameter set"
    p = Path(path)
    if not p.is_file():
        return f"xc2vp: {p.name} not built (target hdl_resources_*)"
    r = json.loads(p.read_text())
    return (f"xc2vp: {r['slices']} slices, {r['lut4']} LUT4, {r['flip_flops']} FF, "
            f"{r['mult18x18']} MULT18X18, {r['ramb16']} RAMB16")


@pytest.mark.parametrize("name", EXPECTED_TOPS)
def test_top_closes_the_paper_clock(report, name):
    if name not in report:
        pytest.fail(f"{name}: not in fpga_timing.json (has {sorted(report)}): hdl/fpga_timing.cmake must list it")
    e = report[name]
    if e.get("fmax_mhz") is None:
        pytest.fail(f"{name}: no Fmax measured: {e.get('error') or 'no error recorded'}")
    assert e["device"] == DEVICE and e["speed_grade"] == SPEED_GRADE, f"{name}: placed on {e['device']} -{e['speed_grade']}"
    assert e["target_mhz"] == PAPER_CLOCK_MHZ, f"{name}: constrained at {e['target_mhz']} MHz"
    by_seed = e["fmax_mhz_by_seed"]
    assert by_seed and None not in by_seed.values(), f"{name}: a seed has no Fmax: {by_seed}"
    assert e["fmax_mhz"] == min(by_seed.values()), f"{name}: fmax_mhz is not the worst seed's {by_seed}"
    if name.startswith("amb_controller"):
        assert len(by_seed) >= CONTROLLER_SEEDS, f"{name}: {len(by_seed)} seeds, the gate counts {CONTROLLER_SEEDS}"
    c, cp = e["cells"], e["critical_path"]
    # an optimised-away design would "close" any clock: it must keep its flip-flops and a real path
    assert c["ff"] > 0 and c["lut4"] > 0 and cp["logic_ns"] > 0, f"{name}: empty netlist {c}"
    margin = e["fmax_mhz"] - PAPER_CLOCK_MHZ
    print(f"\n[gate] {name}: target {PAPER_CLOCK_MHZ:.0f} MHz (paper), ours {e['fmax_mhz']:.2f} MHz worst of "
          f"seeds {by_seed} on {DEVICE} -{SPEED_GRADE}, margin {margin:+.2f} MHz (slack {e['slack_ns']:+.3f} ns)")
    print(f"[gate]   critical path {cp['from']} -> {cp['to']}: {cp['logic_ns']:.2f} ns logic + "
          f"{cp['routing_ns']:.2f} ns routing ({', '.join(cp.get('sources', [])) or 'no source lines'})")
    print(f"[gate]   ECP5: {c['lut4']} LUT4, {c['ff']} FF, {c['ccu2c']} CCU2C, {c['mult18x18d']} MULT18X18D, "
          f"{c['dp16kd']} DP16KD | {xc2vp_figures(e)}")
    assert e["fmax_mhz"] >= PAPER_CLOCK_MHZ, (
        f"{name}: {e['fmax_mhz']:.2f} MHz < {PAPER_CLOCK_MHZ:.0f} MHz on {DEVICE} -{SPEED_GRADE} "
        f"(critical path {cp['from']} -> {cp['to']})")
