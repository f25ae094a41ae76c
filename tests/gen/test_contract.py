"""The hardware contract (config/hardware.toml, gen/contract.py): its checks, the files it writes,
and the HDL's parameters and widths, which must be the contract's numbers (the HDL does not read
the contract yet, so this test is where a changed number fails)."""
from __future__ import annotations

import doctest
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import gen.contract
from gen.config import ConfigError
from gen.contract import CONTRACT, CONTRACT_PATH, cmake_variables, cpp_header, load_contract

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("AMB_MODEL_DIR", ROOT / "build" / "model")).parent


@pytest.mark.unit
def test_doctests():
    result = doctest.testmod(gen.contract)
    assert result.attempted > 0 and result.failed == 0


def _hdl_checks():
    c = CONTRACT
    ctrl = {"PROG_DEPTH": c.controller_program_depth, "INDEX_BITS": c.index_bits,
            "SAMPLE_CLOCKS": c.sample_clocks, "Axes": c.axes, "VarBits": c.variable_bits}
    engine = {"PROG_DEPTH": c.plant_program_depth, "INDEX_BITS": c.index_bits,
              "CoefBits": c.coefficient_bits, "VarBits": c.variable_bits}
    return [
        ("hdl/amb_controller.sv", ctrl),
        ("hdl/amb_sample_timer.sv", {"SAMPLE_CLOCKS": c.sample_clocks}),
        ("hdl/amb_compensation.sv", {"Axes": c.axes, "VarBits": c.variable_bits}),
        ("hdl/mac_engine.sv", engine),
        ("hdl/mac_lane.sv", {**engine, "FracBits": c.fraction_bits}),
        ("hdl/plant_emulator.sv", {"PROG_DEPTH": c.plant_program_depth, "AddrBits": c.address_bits,
                                   "InstrBits": c.instruction_bits}),
        ("hdl/interp_bilinear.sv", {"VarBits": c.variable_bits}),
        ("hdl/interp_quadratic.sv", {"VarBits": c.variable_bits}),
        ("tests/bench_speed/amb_controller_replay_tb.sv", {"SampleClocks": c.sample_clocks, "Axes": c.axes,
                                                           "VarBits": c.variable_bits}),
    ]


@pytest.mark.unit
@pytest.mark.parametrize("path,expected", _hdl_checks(), ids=[p for p, _ in _hdl_checks()])
def test_hdl_takes_the_contract(path, expected):
    text = (ROOT / path).read_text()
    for name, value in expected.items():
        found = [int(v) for v in re.findall(rf"\b(?:localparam|parameter)\s+int\s+{name}\s*=\s*(\d+)\b", text)]
        assert found, f"{path}: no `{name} = <number>` (the check is out of date)"
        assert all(v == value for v in found), \
            f"{path}: {name} = {found}, config/hardware.toml gives {value}: change the HDL with the contract"


@pytest.mark.unit
def test_controller_instruction_width_is_the_contracts():
    text = (ROOT / "hdl/amb_controller.sv").read_text()
    m = re.search(r"InstrBits = (\d+) \+ 2 \* AddrBits \+ 2", text)
    assert m and int(m.group(1)) == CONTRACT.coefficient_bits


@pytest.mark.unit
def test_the_build_has_the_contracts_files():
    """What configure wrote into build/contract/ is what the contract gives now."""
    d = BUILD / "contract"
    assert (d / "amb_contract.h").read_text() == cpp_header()
    assert (d / "amb_contract.cmake").read_text() == cmake_variables()


@pytest.mark.unit
@pytest.mark.parametrize("old,new,field", [
    ("sample_clocks = 5000", "sample_clocks = 0", "time_base.sample_clocks"),
    ("axes = 4 ", "axes = 4.5 ", "axes.axes"),
    ("controller_program_depth = 4096", "controller_program_depth = 3000", "mac_engine.controller_program_depth"),
    ("fraction_bits = 22", "fraction_bits = 24", "formats.fraction_bits"),
    ("write_back_delay = 10", "write_back_delay = 8", "mac_engine"),
    ("[axes]", "[axis]", "axis"),
])
def test_bad_contract_names_the_field(tmp_path, old, new, field):
    text = CONTRACT_PATH.read_text()
    assert text.count(old) == 1, old
    path = tmp_path / "hardware.toml"
    path.write_text(text.replace(old, new))
    with pytest.raises(ConfigError) as err:
        load_contract(path)
    print(err.value)
    assert err.value.field == field and "\n" not in str(err.value)


@pytest.mark.unit
def test_cli_prints_the_contract():
    r = subprocess.run([sys.executable, "-m", "gen", "contract"], cwd=ROOT, capture_output=True, text=True,
                       env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"), timeout=120)
    assert r.returncode == 0, r.stderr
    assert re.search(r"^INSTRUCTION_BITS\s+46\b", r.stdout, re.M)
