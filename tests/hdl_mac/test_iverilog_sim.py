"""The HDL under a second simulator: Icarus Verilog (-g2012) runs mac_engine on programs that
gen/emit.py compiled (images read by $readmemh, as in the plant emulator) and must give the
compiler's integer model bit for bit, with the predicted clock count."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from gen.emit import compile_state_space
from gen.fixedpoint import write_memh
from gen.hdl_sources import hdl_sources

ROOT = Path(__file__).resolve().parents[2]
HDL = ROOT / "hdl"
TB = Path(__file__).resolve().parent / "tb_mac_engine.sv"


def run_icarus(tmp: Path, prog, x0: list[int], us: list[list[int]]) -> list[str]:
    prog.write(tmp)
    stim = x0 + [w for u in us for w in u]
    write_memh(tmp / "stimulus.memh", stim, 24, max(len(stim), 1), "stimulus")
    params = {"LANES": prog.lanes, "PREFIX": f'"{tmp}/prog_lane"', "STIMULUS": f'"{tmp}/stimulus.memh"',
              "N_STATES": prog.n_states, "N_INPUTS": prog.n_inputs, "N_OUTPUTS": prog.n_outputs,
              "STEPS": len(us)}
    vvp = tmp / "tb.vvp"
    cmd = (["iverilog", "-g2012", "-s", "tb_mac_engine", "-o", str(vvp)]
           + [f"-Ptb_mac_engine.{k}={v}" for k, v in params.items()]
           + [str(f) for f in hdl_sources("mac_engine")] + [str(TB)])
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    out = subprocess.run(["vvp", "-n", str(vvp)], check=True, capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if line[:2] in ("y ", "x ", "c ")]


def signed24(text: str) -> int:
    w = int(text, 16)
    return w - (1 << 24) if w >> 23 else w


@pytest.mark.unit
@pytest.mark.parametrize("lanes", [1, 2, 4])
def test_icarus_matches_the_compiler(tmp_path, lanes):
    rng = np.random.default_rng(100 + lanes)
    n, m, p = 12, 3, 3
    A = rng.uniform(-0.6, 0.6, (n, n)) * (rng.random((n, n)) < 0.4)
    B = rng.uniform(-1, 1, (n, m)) * (rng.random((n, m)) < 0.5)
    C = rng.uniform(-1, 1, (p, n)) * (rng.random((p, n)) < 0.4)
    D = rng.uniform(-1, 1, (p, m)) * (rng.random((p, m)) < 0.3)
    A[0, 0] = 31.0                                 # a row that saturates
    prog = compile_state_space(A, B, C, D, lanes, f"icarus_l{lanes}")
    x0 = [int(v) for v in rng.integers(-(1 << 22), 1 << 22, n)]
    us = [[int(v) for v in rng.integers(-(1 << 22), 1 << 22, m)] for _ in range(4)]
    lines = run_icarus(tmp_path, prog, x0, us)
    x, sat_total = x0, 0
    for k, u in enumerate(us):
        x_next, y, sat = prog.step(x, u)
        sat_total += sat
        got_y = [signed24(s.split()[3]) for s in lines if s.startswith(f"y {k} ")]
        got_x = [signed24(s.split()[3]) for s in lines if s.startswith(f"x {k} ")]
        c = next(s.split() for s in lines if s.startswith(f"c {k} "))
        assert got_y == y, f"step {k}: outputs"
        assert got_x == x_next, f"step {k}: states"
        assert int(c[2]) == prog.clocks_predicted and int(c[3]) == sat_total and c[4] == "0"
        x = x_next
    assert sat_total > 0
    print(f"\n[info] Icarus, {lanes} lane(s): {len(us)} updates bit-exact with gen/emit, "
          f"{prog.clocks_predicted} clk each, {sat_total} saturations")
