"""The nonlinear plant emulator (hdl/plant_emulator_nonlinear.sv) under Icarus Verilog (-g2012) on
the files gen compiles from the configs (gen/plant_emulator.py, written into a temporary folder):
its ADC words and engine outputs after every update equal gen.plant_emulator.IntegerModel's, bit
for bit, on random DAC words (some clipped), disturbances, noise on and off, and excitation words
(0 in half the updates; some off the DAC's grid, some that saturate the sum)."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from gen.config import CONFIG_DIR
from gen.fixedpoint import write_memh
from gen.hdl_sources import hdl_sources
from gen.interp_tables import write_image
from gen.plant_emulator import IntegerModel, build

TB = Path(__file__).resolve().parent / "tb_plant_emulator_nonlinear.sv"
UPDATES = 40
SEED = 4242


def signed24(text: str) -> int:
    w = int(text, 16)
    return w - (1 << 24) if w >> 23 else w


@pytest.mark.unit
@pytest.mark.parametrize("speed_rpm", [0.0, 6000.0])
def test_icarus_matches_the_integer_model(tmp_path, speed_rpm):
    """At 0 rpm the standstill program; at 6000 rpm the program the bench writes through the
    program port for the unbalance scenario (gyroscopic terms, the unbalance's two states, here
    from 0: the testbench does not use the variable port)."""
    parts = build(Path(CONFIG_DIR), speed_rpm=speed_rpm)
    fmt, program, image = parts["describe"], parts["program"], parts["image"]
    program.write(tmp_path / "lanes4")
    write_image(tmp_path / "table", image)
    rng = np.random.default_rng(27)
    stim, vectors = [], []
    for k in range(UPDATES):
        dac = [int(v) for v in rng.integers(-(1 << 21), 1 << 21, 4)]
        if k % 7 == 3:
            dac[k % 4] = (1 << 23) - 1            # beyond the DAC's range: clipped
        dist = [int(v) for v in rng.integers(-(1 << 20), 1 << 20, 2)]
        noise = (k // 10) % 2 == 0
        exc = [0] * 4 if (k // 5) % 2 == 0 else [int(v) for v in rng.integers(-(1 << 21), 1 << 21, 4)]
        if k % 10 == 7:
            exc[(k + 1) % 4] = (1 << 23) - 1        # the sum saturates (and its low bits are not read)
        vectors.append((dac, dist, noise, exc))
        stim += [w & 0xFFFFFF for w in dac + dist] + [int(noise)] + [w & 0xFFFFFF for w in exc]
    write_memh(tmp_path / "stimulus.memh", [w if w < (1 << 23) else w - (1 << 24) for w in stim], 24, len(stim),
               "stimulus")
    params = {"IMAGE_DIR": f'"{tmp_path}/lanes4"', "TABLE_DIR": f'"{tmp_path}/table"',
              "STIMULUS": f'"{tmp_path}/stimulus.memh"', "UPDATES": UPDATES, "SEED": SEED}
    params.update(fmt["hdl_parameters"])
    vvp = tmp_path / "tb.vvp"
    cmd = (["iverilog", "-g2012", "-s", "tb_plant_emulator_nonlinear", "-o", str(vvp)]
           + [f"-Ptb_plant_emulator_nonlinear.{k}={v}" for k, v in params.items()]
           + [str(f) for f in hdl_sources("plant_emulator_nonlinear")] + [str(TB)])
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    out = subprocess.run(["vvp", "-n", str(vvp)], check=True, capture_output=True, text=True).stdout
    model = IntegerModel(program, image, fmt)
    model.load_seed(SEED)
    clocks = []
    for k, (dac, dist, noise, exc) in enumerate(vectors):
        model.update(dac, dist, noise, exc)
        got_a = [signed24(s.split()[3]) for s in out.splitlines() if s.startswith(f"a {k} ")]
        got_y = [signed24(s.split()[3]) for s in out.splitlines() if s.startswith(f"y {k} ")]
        assert got_a == model.adc_words, f"update {k}: ADC words"
        assert got_y == model.outputs[:12], f"update {k}: outputs"
        clocks += [int(s.split()[2]) for s in out.splitlines() if s.startswith(f"c {k} ")]
    assert max(clocks) <= fmt["update_clocks"]
    print(f"\n[info] Icarus, {speed_rpm:g} rpm: {UPDATES} emulator updates bit-exact with gen.plant_emulator.IntegerModel, "
          f"{max(clocks)} clocks each (period {fmt['update_clocks']})")
