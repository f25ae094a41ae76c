"""gen/controller_programs.py: the controller variants compiled for hdl/amb_controller.sv, and the
budget it refuses with one line naming the budget."""
from __future__ import annotations

import doctest
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gen import controller_programs as cp
from gen.config import ConfigError
from gen.emit import read_program_image

ROOT = Path(__file__).resolve().parents[2]
MODEL = Path(os.environ.get("AMB_MODEL_DIR", ROOT / "build" / "model"))
INPUTS = [f"x_m.{a}" for a in "abcd"] + [f"x_ref.{a}" for a in "abcd"]


def system(n: int = 3, outputs: list[str] | None = None, density: float = 1.0, seed: int = 1) -> dict:
    rng = np.random.default_rng(seed)
    outputs = outputs or [f"i_c.{a}" for a in "abcd"]
    p = len(outputs)

    def mat(r, c):
        m = rng.uniform(-0.5, 0.5, (r, c))
        m[rng.uniform(size=(r, c)) > density] = 0.0
        return m.tolist()

    return {"states": [f"s{i}" for i in range(n)], "inputs": INPUTS, "outputs": outputs,
            "A": mat(n, n), "B": mat(n, 8), "C": mat(p, n), "D": mat(p, 8), "ts_s": 5e-5}


def config(tmp_path: Path, lanes: int = 1, depth: int = 4096) -> Path:
    d = tmp_path / "config"
    d.mkdir(exist_ok=True)
    (d / "controller.toml").write_text(f"[budget]\nlanes = {lanes}\nprogram_depth = {depth}\n")
    return d


@pytest.mark.unit
def test_doctests():
    assert doctest.testmod(cp).failed == 0


@pytest.mark.unit
def test_writes_images_and_description(tmp_path):
    out = tmp_path / "model"
    out.mkdir()
    doc = {"variants": ["plain", "comp"], "plain": system(),
           "comp": system(outputs=[f"F_r.{a}" for a in "abcd"] + [f"x_b.{a}" for a in "abcd"])}
    (out / "controller.json").write_text(json.dumps(doc))
    written = cp.write_artefacts(out, config(tmp_path))
    assert out / "controller" / "programs.json" in written
    for variant, compensated in (("plain", False), ("comp", True)):
        folder = out / "controller" / variant / "lanes1"
        desc = json.loads((folder / "program.json").read_text())
        assert desc["variant"] == variant and desc["compensated"] is compensated
        assert desc["prog_depth"] == 4096 and desc["lanes"] == 1
        assert desc["inputs"] == INPUTS
        ins = read_program_image(folder / "prog_lane0.memh", cp.EngineLayout(prog_depth=4096, index_bits=7))
        assert len(ins) == desc["lane_lengths"][0]
        interp = max(cp.INTERPOLATION_CLOCKS.values()) if compensated else 0
        assert desc["predicted_compute_cycles"] == cp.LOAD_CLOCKS + desc["cycles_predicted"] + 1 + interp
        assert desc["budget_margin_cycles"] == cp.SAMPLE_CLOCKS - desc["predicted_compute_cycles"]
        # other lane counts for the record; the four lanes share the bank: a quarter each
        assert (out / "controller" / variant / "lanes4" / "prog_lane3.memh").is_file()
        four = json.loads((out / "controller" / variant / "lanes4" / "program.json").read_text())
        assert four["prog_depth"] == 1024 and four["lanes"] == 4


@pytest.mark.unit
def test_refuses_a_controller_over_the_sample_period(tmp_path):
    # 4 + 70 rows of 78 terms on one lane: about 5800 MACs > 5000 clocks, but within 8192 words
    big = system(n=70, seed=3)
    with pytest.raises(ConfigError) as err:
        cp.compile_variant("big", big, lanes=1, bank_depth=8192, path="controller.json")
    text = str(err.value)
    print("\n" + text)
    assert "\n" not in text
    assert "big" in text and "budget of 5000 clocks" in text and "budget.lanes" in text
    # with 2 lanes it fits
    program, extra = cp.compile_variant("big", big, lanes=2, bank_depth=8192)
    assert extra["predicted_compute_cycles"] <= cp.SAMPLE_CLOCKS


@pytest.mark.unit
def test_refuses_a_program_over_the_bram(tmp_path):
    with pytest.raises(ConfigError) as err:
        cp.compile_variant("deep", system(n=40), lanes=1, bank_depth=1024, path="controller.json")
    text = str(err.value)
    print("\n" + text)
    assert "program RAM" in text and "budget.program_depth = 1024" in text and "\n" not in text
    # more lanes do not deepen the RAM: they share the bank's words (256 a lane here)
    with pytest.raises(ConfigError) as err:
        cp.compile_variant("deep", system(n=40), lanes=4, bank_depth=1024, path="controller.json")
    print(str(err.value))
    assert "program RAM" in str(err.value) and "holds 256" in str(err.value)


@pytest.mark.unit
@pytest.mark.parametrize("change, field", [
    (lambda s: s.pop("A"), "v.A"),
    (lambda s: s.update(inputs=INPUTS[::-1]), "v.inputs"),
    (lambda s: s.update(outputs=["y0", "y1", "y2", "y3"]), "v.outputs"),
    (lambda s: s.update(ts_s=1e-4), "v.ts_s"),
    (lambda s: s.update(B=[[1.0] * 7] * 3), "v.B"),
    (lambda s: s.update(C=[[100.0] * 3] * 4), "v"),
])
def test_bad_systems_name_the_field(change, field):
    s = system()
    change(s)
    with pytest.raises(ConfigError) as err:
        cp.compile_variant("v", s, lanes=1, bank_depth=4096, path="controller.json")
    print("\n" + str(err.value))
    assert err.value.field == field
    assert "\n" not in str(err.value)


@pytest.mark.unit
def test_cli_prints_one_line_and_exits_2(tmp_path):
    out = tmp_path / "model"
    out.mkdir()
    (out / "controller.json").write_text(json.dumps({"variants": ["v"], "v": system(n=40)}))
    cfg = config(tmp_path, depth=512)
    code = ("import sys; from pathlib import Path; from gen.config import ConfigError; "
            "from gen import controller_programs as cp\n"
            "try:\n    cp.write_artefacts(Path(sys.argv[1]), Path(sys.argv[2]))\n"
            "except ConfigError as e:\n    print(f'error: {e}', file=sys.stderr); sys.exit(2)\n")
    proc = subprocess.run([sys.executable, "-c", code, str(out), str(cfg)], capture_output=True, text=True,
                          cwd=ROOT)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    print("\n" + proc.stderr.strip())
    assert len(lines) == 1 and "budget.program_depth = 512" in lines[0]


@pytest.mark.unit
def test_the_build_has_every_variant_of_controller_json():
    source = MODEL / "controller.json"
    if not source.is_file():
        pytest.fail(f"{source} missing: build the model (cmake --build build --target model)")
    variants = cp.load_controllers(source)
    index = json.loads((MODEL / "controller" / "programs.json").read_text())
    lanes = index["budget"]["lanes"]
    for v in variants:
        desc = json.loads((MODEL / "controller" / v / f"lanes{lanes}" / "program.json").read_text())
        print(f"\n{v}: {desc['nonzero_coefficients']} MACs, predicted {desc['predicted_compute_cycles']} of "
              f"{desc['sample_clocks']} clocks, margin {desc['budget_margin_cycles']}")
        assert desc["predicted_compute_cycles"] <= cp.SAMPLE_CLOCKS
