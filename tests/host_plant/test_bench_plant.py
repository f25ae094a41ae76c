"""gen/force_field.py: config/bench_plant.toml validation, the force field and its test vectors."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from gen.actuator import load_actuator
from gen.config import CONFIG_DIR, ConfigError
from gen.force_field import force_field, grid_points, interpolation_vectors, load_bench_plant

ROOT = Path(__file__).resolve().parents[2]
CLOCK_HZ = 1e8


@pytest.fixture(scope="module")
def act():
    return load_actuator(CONFIG_DIR / "actuator.toml")


def write_variant(tmp_path: Path, edit) -> Path:
    """A copy of bench_plant.toml with one edit applied to its parsed data (written back as TOML)."""
    data = tomllib.loads((CONFIG_DIR / "bench_plant.toml").read_text())
    edit(data)
    lines = []

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    for key, table in data.items():
        entries = table if isinstance(table, list) else [table]
        for entry in entries:
            lines.append(f"[[{key}]]" if isinstance(table, list) else f"[{key}]")
            lines += [f"{k} = {value(v)}" for k, v in entry.items()]
    path = tmp_path / "bench_plant.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.unit
def test_defaults_load(act):
    s = load_bench_plant(CONFIG_DIR / "bench_plant.toml", act, CLOCK_HZ)
    assert s["integration"]["step_clocks"] * 1e-8 * 5 == pytest.approx(act.params.modulation_delay_s)
    assert s["touchdown"]["clearance_m"] == act.touchdown_clearance_m < act.base_position_m
    assert s["gravity"]["enabled"] is False  # the paper's simulated tests show no gravity
    assert s["integration"]["method"] == "rk4"  # the default (docs/speed.md: transition is less accurate)
    assert {u["station"] for u in s["unbalance"]} <= {"sensor_a", "bearing_a", "bearing_b", "sensor_b"}


@pytest.mark.unit
@pytest.mark.parametrize("edit, field, words", [
    (lambda d: d["integration"].update(step_clocks=300), "integration.step_clocks", "not a whole number"),
    (lambda d: d["integration"].update(method="euler"), "integration.method", "must be one of rk4, transition"),
    (lambda d: d["integration"].pop("method"), "integration.method", "missing"),
    (lambda d: d["adc"].update(bits=40), "adc.bits", "must be <= 24"),
    (lambda d: d["dac"].update(range_pu=2.5), "dac.range_pu", "must be <= 1.99"),
    (lambda d: d["unbalance"][0].update(station="coupling"), "unbalance[0].station", "must be one of"),
    (lambda d: d["force_field"].update(position_range_pu=0.4), "force_field.position_range_pu", "touchdown clearance"),
    (lambda d: d["touchdown"].update(enabled="yes"), "touchdown.enabled", "true or false"),
    (lambda d: d["noise"].pop("measurement_std_m"), "noise.measurement_std_m", "missing"),
    (lambda d: d["noise"].update(process_force_std_pu=-0.1), "noise.process_force_std_pu", "negative"),
])
def test_bad_config_names_the_field(tmp_path, act, edit, field, words):
    path = write_variant(tmp_path, edit)
    with pytest.raises(ConfigError) as err:
        load_bench_plant(path, act, CLOCK_HZ)
    text = str(err.value)
    print(f"    ConfigError: {text}")
    assert "\n" not in text
    assert text.startswith(f"{path}: {field}: ")
    assert words in text


@pytest.mark.unit
def test_cli_reports_one_line_and_exit_2(tmp_path):
    cfg = tmp_path / "config"
    shutil.copytree(CONFIG_DIR, cfg)
    text = (cfg / "bench_plant.toml").read_text().replace("step_clocks = 500", "step_clocks = 700")
    (cfg / "bench_plant.toml").write_text(text)
    run = subprocess.run([sys.executable, "-m", "gen", "build", "--out", str(tmp_path / "out"),
                          "--config-dir", str(cfg)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    print(f"    exit {run.returncode}: {run.stderr.strip()}")
    assert run.returncode == 2
    assert run.stderr.strip().count("\n") == 0
    assert "bench_plant.toml: integration.step_clocks:" in run.stderr


@pytest.mark.unit
def test_field_is_the_force_law_on_the_grid(act):
    s = load_bench_plant(CONFIG_DIR / "bench_plant.toml", act, CLOCK_HZ)
    f = force_field(act, s)
    i, x = grid_points(f["current_a"]), grid_points(f["position_m"])
    assert (len(i), len(x)) == tuple(s["force_field"]["points"])
    assert i[-1] == pytest.approx(s["force_field"]["current_range_pu"] * act.base_current_a)
    assert x[-1] == pytest.approx(s["force_field"]["position_range_pu"] * act.base_position_m)
    table = np.asarray(f["force_n"])
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = rng.integers(len(i)), rng.integers(len(x))
        assert table[a, b] == act.force(i[a], x[b])
    # +-1 pu of current lies on grid lines (the kink of the unipolar amplifiers)
    assert np.min(np.abs(i - act.base_current_a)) < 1e-12 * act.base_current_a
    v = interpolation_vectors(act, f)
    assert len(v["force_n"]) == len(v["current_a"]) == len(v["operating"]) >= 1000
    assert v == interpolation_vectors(act, f)  # seeded: the same file every build
