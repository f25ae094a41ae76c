"""Table IV gates of the plant emulator, read from build/reports/hdl_gates.json (written by the
`hdl_gates` target; the ctest fixture hdl.gates.build builds it first). Each prints the paper's
figure, ours and the margin."""
from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from gen.emit import PIPELINE_OVERHEAD  # noqa: E402  (the one source of the engine's pipeline depth)

REPORT = Path(os.environ.get("AMB_REPORT_DIR", Path(__file__).resolve().parents[2] / "build" / "reports"))
PAPER_UPDATE_CLOCKS = 1007                                     # Table IV, one ZOH update
PAPER_SLICES, PAPER_MULT18X18, PAPER_RAMB16 = 1078, 4, 6       # Table IV
SLICE_ALLOWANCE = 1.5                                          # our slice estimate may be 1.5x the paper
MULTS_PER_LANE = 4                                             # 24 x 28 bits = 2 x 2 MULT18X18
# Lower bounds, so that a gate cannot pass on an empty or optimised-away design:
# block RAM: the 1024 x 46 program in 1024 x 18 RAMB16 (3) + the 512 x 24 variables (1);
MIN_RAMB16_ONE_LANE = 3 + 1
# slices: the datapath's registers alone are 24 + 28 operand bits, a 48-bit accumulator, a 24-bit
# write-back word and two 10-bit addresses = 144 flip-flops = 72 slices of 2 flip-flops.
MIN_SLICES_ONE_LANE = (24 + 28 + 48 + 24 + 2 * 10) // 2


@pytest.fixture(scope="module")
def gates() -> dict:
    path = REPORT / "hdl_gates.json"
    if not path.is_file():
        pytest.fail(f"{path} missing: run `cmake --build build --target hdl_gates` (ctest fixture hdl.gates.build)")
    data = json.loads(path.read_text())
    for key in ("plant_update_cycles", "plant_nonzero_coefficients", "plant_pipeline_overhead", "resources"):
        if key not in data:
            pytest.fail(f"{path}: no '{key}' (the hdl_gates_mac part did not run)")
    return data


@pytest.mark.latency
def test_one_lane_update_within_table_iv(gates):
    ours = gates["plant_update_cycles"]["1"]
    nnz = gates["plant_nonzero_coefficients"]
    print(f"\n[gate] plant ZOH update, 1 lane: paper {PAPER_UPDATE_CLOCKS} clk, ours {ours} clk "
          f"({nnz} non-zero coefficients), margin {PAPER_UPDATE_CLOCKS - ours} clk")
    # an empty program would pass the bound: the update does one MAC per non-zero coefficient
    assert nnz > 0 and ours > nnz
    assert ours <= PAPER_UPDATE_CLOCKS


@pytest.mark.latency
def test_update_is_nonzeros_per_lane_plus_overhead(gates):
    nnz = gates["plant_nonzero_coefficients"]
    overhead = gates["plant_pipeline_overhead"]
    # The compiler's figure (gen/emit.py, written into the image's manifest) is the engine's pipeline:
    # a run of L instructions takes L + overhead clocks; the clocks measured on the HDL must match it.
    print(f"\n[gate] pipeline overhead: compiler (gen/emit.py) {PIPELINE_OVERHEAD} clk, image {overhead} clk")
    assert overhead == PIPELINE_OVERHEAD, "the image was built by another compiler: rebuild the model"
    clocks = {int(k): v for k, v in gates["plant_update_cycles"].items()}
    assert sorted(clocks) == [1, 2, 4]
    print(f"\n[gate] non-zero coefficients {nnz}, pipeline overhead {overhead} clk")
    assert clocks[1] == nnz + overhead
    for lanes in (2, 4):
        ideal = math.ceil(nnz / lanes) + overhead
        print(f"[gate] {lanes} lanes: paper - (one MAC), ours {clocks[lanes]} clk, ideal nnz/{lanes} + {overhead} = "
              f"{ideal} clk, excess {clocks[lanes] - ideal} clk (whole rows, one write port)")
        assert ideal <= clocks[lanes] < clocks[1]
        assert clocks[lanes] == gates["plant_update_cycles_predicted"][str(lanes)]


@pytest.mark.accuracy
@pytest.mark.parametrize("block", ["plant_emulator", "mac_engine"])
def test_resources_within_table_iv(gates, block):
    r = gates["resources"][block]
    limit = int(SLICE_ALLOWANCE * PAPER_SLICES)
    print(f"\n[gate] {block} (1 lane, Yosys xc2vp): paper {PAPER_SLICES} slices / {PAPER_MULT18X18} MULT18X18 / "
          f"{PAPER_RAMB16} RAMB16; ours {r['slices']} / {r['mult18x18']} / {r['ramb16']}; margin "
          f"{limit - r['slices']} slices (limit {limit}), {PAPER_MULT18X18 - r['mult18x18']} MULT18X18, "
          f"{PAPER_RAMB16 - r['ramb16']} RAMB16")
    print(f"[gate] {block}: lower bounds {MIN_SLICES_ONE_LANE} slices (datapath registers), {MULTS_PER_LANE} "
          f"MULT18X18, {MIN_RAMB16_ONE_LANE} RAMB16 (program + variables)")
    assert r["mult18x18"] <= PAPER_MULT18X18
    assert r["mult18x18"] == MULTS_PER_LANE, "the 24x28 multiply must sit in MULT18X18s, not LUTs"
    assert MIN_RAMB16_ONE_LANE <= r["ramb16"] <= PAPER_RAMB16, "program and variables must sit in block RAM"
    assert MIN_SLICES_ONE_LANE <= r["slices"] <= limit
    assert r["flip_flops"] >= 2 * MIN_SLICES_ONE_LANE


@pytest.mark.accuracy
def test_two_program_banks_reported(gates):
    # The Table IV engine above has one program bank (the paper's; the plant emulator keeps it).
    # amb_controller's engine double-buffers the program (glitch-free coefficient swaps):
    # the same engine with twice the program RAM, which is more than Table IV's 6 RAMB16 - so it
    # is reported, not gated against the paper; what is checked is that only the RAM grew.
    one, two = gates["resources"]["mac_engine"], gates["resources"].get("mac_engine_banks2")
    assert two is not None, "mac_engine_banks2 missing from the report"
    print(f"\n[info] mac_engine, 2 program banks (1 lane, Yosys xc2vp): paper - (one program), ours {two['slices']} "
          f"slices / {two['mult18x18']} MULT18X18 / {two['ramb16']} RAMB16; one bank {one['slices']} / "
          f"{one['mult18x18']} / {one['ramb16']}: +{two['ramb16'] - one['ramb16']} RAMB16, "
          f"+{two['slices'] - one['slices']} slices, +{two['flip_flops'] - one['flip_flops']} flip-flops")
    assert two["mult18x18"] == MULTS_PER_LANE
    # program 1024 x 46: 3 RAMB16 (1024 x 18) for one bank, 6 (2048 x 9) for two; variables 1
    assert one["ramb16"] == 4 and two["ramb16"] == 7
    # the bank logic: a bank bit, a pending flag and a 32-bit swap counter, nothing that scales
    assert two["slices"] - one["slices"] <= 40


@pytest.mark.accuracy
def test_more_lanes_reported(gates):
    for lanes in (2, 4):
        r = gates["resources"].get(f"plant_emulator_lanes{lanes}")
        assert r is not None, f"plant_emulator_lanes{lanes} missing from the report"
        print(f"\n[info] plant_emulator {lanes} lanes: {r['slices']} slices / {r['mult18x18']} MULT18X18 / "
              f"{r['ramb16']} RAMB16 (paper: one MAC only)")
        assert r["mult18x18"] == MULTS_PER_LANE * lanes
        assert r["ramb16"] >= MIN_RAMB16_ONE_LANE and r["slices"] >= MIN_SLICES_ONE_LANE * lanes


@pytest.mark.accuracy
@pytest.mark.parametrize("stat,ok", [
    ({"modules": {"\\other_top": {"num_cells_by_type": {"LUT4": 10}}}}, False),   # the top not among the modules
    ({"modules": {"\\mac_engine": {"num_cells_by_type": {}}}}, False),           # the top optimised away
    ({"modules": {"$paramod\\mac_engine\\LANES=2": {"num_cells_by_type": {"LUT4": 10, "FDRE": 6}}}}, True),
])
def test_resource_count_refuses_a_missing_top(tmp_path, stat, ok):
    """scripts/yosys_resources.py counts the named top (also under the name Yosys gives it with
    parameters set) or fails: all-zero counts would pass every "<=" gate above. A stand-in for
    yosys writes the statistics."""
    import subprocess
    import sys
    root = Path(__file__).resolve().parents[2]
    fake = tmp_path / "yosys"
    fake.write_text("#!/usr/bin/env python3\nimport json, re, sys\n"
                    "out = re.search(r'-o (\\S+) stat -json', sys.argv[-1]).group(1)\n"
                    f"json.dump({stat!r}, open(out, 'w'))\n")
    fake.chmod(0o755)
    hdl = tmp_path / "top.sv"
    hdl.write_text("module mac_engine; endmodule\n")
    proc = subprocess.run([sys.executable, str(root / "scripts" / "yosys_resources.py"), "--top", "mac_engine",
                           "--out", str(tmp_path / "r.json"), "--yosys", str(fake), str(hdl)],
                          capture_output=True, text=True)
    print(f"\n[gate] yosys_resources on {stat}: exit {proc.returncode}, {proc.stderr.strip()}")
    if ok:
        r = json.loads((tmp_path / "r.json").read_text())
        assert proc.returncode == 0 and r["lut4"] == 10 and r["flip_flops"] == 6 and r["slices"] == 5
        return
    assert proc.returncode == 1 and not (tmp_path / "r.json").exists()
    assert "mac_engine" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
