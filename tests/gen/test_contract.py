"""The hardware contract (config/hardware.toml, gen/contract.py): its checks, the files it writes
(the C++ header, the CMake variables, the HDL package amb_pkg), and the HDL's parameters and widths,
which must come from the package."""
from __future__ import annotations

import doctest
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import gen.contract
from gen.config import ConfigError
from gen.contract import CONTRACT_PATH, cmake_variables, cpp_header, load_contract, sv_package

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("AMB_MODEL_DIR", ROOT / "build" / "model")).parent


@pytest.mark.unit
def test_doctests():
    result = doctest.testmod(gen.contract)
    assert result.attempted > 0 and result.failed == 0


# (file, {HDL name: the amb_pkg constant it must take}): the HDL's parameter defaults and widths
# that are contract facts come from the package, never from a number written in the HDL
def _hdl_checks():
    ctrl = {"PROG_DEPTH": "ControllerProgramDepth", "INDEX_BITS": "IndexBits", "SAMPLE_CLOCKS": "SampleClocks",
            "Axes": "Axes", "VarBits": "VariableBits"}
    engine = {"PROG_DEPTH": "PlantProgramDepth", "INDEX_BITS": "IndexBits", "CoefBits": "CoefficientBits",
              "VarBits": "VariableBits"}
    return [
        ("hdl/amb_controller.sv", ctrl),
        ("hdl/amb_sample_timer.sv", {"SAMPLE_CLOCKS": "SampleClocks"}),
        ("hdl/amb_compensation.sv", {"Axes": "Axes", "VarBits": "VariableBits"}),
        ("hdl/mac_engine.sv", engine),
        ("hdl/mac_lane.sv", {**engine, "FracBits": "FractionBits"}),
        ("hdl/plant_emulator.sv", {"PROG_DEPTH": "PlantProgramDepth", "AddrBits": "AddressBits",
                                   "InstrBits": "InstructionBits"}),
        ("hdl/interp_axis_clamp.sv", {"VALUE_BITS": "VariableBits"}),
        ("hdl/interp_bilinear.sv", {"VarBits": "VariableBits"}),
        ("hdl/interp_quadratic.sv", {"VarBits": "VariableBits"}),
        ("tests/bench_speed/amb_controller_replay_tb.sv", {"SampleClocks": "SampleClocks", "Axes": "Axes",
                                                           "VarBits": "VariableBits"}),
        ("tests/hdl_controller/tb_amb_controller.sv", {"ProgDepth": "ControllerProgramDepth", "Axes": "Axes",
                                                       "VarBits": "VariableBits", "SampleClocks": "SampleClocks"}),
    ]


@pytest.mark.unit
@pytest.mark.parametrize("path,expected", _hdl_checks(), ids=[p for p, _ in _hdl_checks()])
def test_hdl_takes_the_contract(path, expected):
    text = (ROOT / path).read_text()
    package = sv_package()
    for name, constant in expected.items():
        assert re.search(rf"\blocalparam int {constant} = \d+;", package), f"amb_pkg has no {constant}"
        found = re.findall(rf"\b(?:localparam|parameter)\s+int\s+{name}\s*=\s*([^,;/]+?)\s*[,;/]", text)
        assert found, f"{path}: no `{name} = ...` (the check is out of date)"
        assert all(v == f"amb_pkg::{constant}" for v in found), \
            f"{path}: {name} = {found}: take it from the contract's package, amb_pkg::{constant}"


@pytest.mark.unit
def test_controller_instruction_width_is_the_contracts():
    text = (ROOT / "hdl/amb_controller.sv").read_text()
    assert re.search(r"InstrBits = amb_pkg::CoefficientBits \+ 2 \* AddrBits \+ 2", text)


@pytest.mark.unit
def test_the_hdl_package_is_the_contracts():
    """hdl/amb_pkg.sv is generated; configure refuses a copy that is not what the contract gives."""
    assert (ROOT / "hdl/amb_pkg.sv").read_text() == sv_package(), \
        "hdl/amb_pkg.sv is stale: run .venv/bin/python -m gen contract --hdl hdl"


@pytest.mark.unit
def test_every_top_reads_the_package_first():
    tops = json.loads((ROOT / "hdl/sources.json").read_text())["tops"]
    for top, files in tops.items():
        text = "".join((ROOT / "hdl" / f).read_text() for f in files)
        if "amb_pkg::" in text and top != "amb_pkg":
            assert files[0] == "amb_pkg.sv", f"hdl/sources.json: {top} uses amb_pkg but does not read it first"
        assert len(set(files)) == len(files), f"hdl/sources.json: {top} lists a file twice"


@pytest.mark.unit
def test_the_build_has_the_contracts_files():
    """What configure wrote into build/contract/ is what the contract gives now."""
    d = BUILD / "contract"
    assert (d / "amb_contract.h").read_text() == cpp_header()
    assert (d / "amb_contract.cmake").read_text() == cmake_variables()
    assert (d / "amb_pkg.sv").read_text() == sv_package()


@pytest.mark.unit
@pytest.mark.parametrize("old,new,field", [
    ("sample_clocks = 5000", "sample_clocks = 0", "time_base.sample_clocks"),
    ("axes = 4 ", "axes = 4.5 ", "axes.axes"),
    ("controller_program_depth = 4096", "controller_program_depth = 3000", "mac_engine.controller_program_depth"),
    ("fraction_bits = 22", "fraction_bits = 24", "formats.fraction_bits"),
    ("write_back_delay = 11", "write_back_delay = 8", "mac_engine"),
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


@pytest.mark.unit
def test_cli_writes_every_file_from_the_contract_it_is_given(tmp_path):
    """--config names the contract; --out gets the header, the CMake variables and the package,
    --hdl the package alone; a bad contract is one line on stderr and exit code 2."""
    text = CONTRACT_PATH.read_text().replace("sample_clocks = 5000", "sample_clocks = 4000")
    (tmp_path / "hardware.toml").write_text(text)
    (tmp_path / "hdl").mkdir()
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    r = subprocess.run([sys.executable, "-m", "gen", "contract", "--config", str(tmp_path / "hardware.toml"),
                        "--out", str(tmp_path / "out"), "--hdl", str(tmp_path / "hdl")],
                       cwd=ROOT, capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "localparam int SampleClocks = 4000;" in (tmp_path / "hdl" / "amb_pkg.sv").read_text()
    assert (tmp_path / "out" / "amb_pkg.sv").read_text() == (tmp_path / "hdl" / "amb_pkg.sv").read_text()
    assert "kSampleClocks = 4000;" in (tmp_path / "out" / "amb_contract.h").read_text()
    assert "set(AMB_CONTRACT_SAMPLE_CLOCKS 4000)" in (tmp_path / "out" / "amb_contract.cmake").read_text()
    (tmp_path / "hardware.toml").write_text(text.replace("axes = 4 ", "axes = -1 "))
    r = subprocess.run([sys.executable, "-m", "gen", "contract", "--config", str(tmp_path / "hardware.toml")],
                       cwd=ROOT, capture_output=True, text=True, env=env, timeout=120)
    print(r.stderr)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "axes.axes" in r.stderr
