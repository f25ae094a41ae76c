"""docs/commissioning.md's "Seeing the gate fail" recipe, as a test: a program image with one
coefficient scaled by 1.5 (tests/sweep/spoil_program.py) is measured by the sweep of rigid, and the
sweep gate, reading that report from a scratch report folder, must fail on bearing_a_x."""
from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
from bench_paths import hil_bench, model_dir  # noqa: E402

pytestmark = pytest.mark.accuracy


def test_the_sweep_gate_fails_on_a_spoiled_program_image(tmp_path):
    args = shlex.split(os.environ.get("AMB_SWEEP_ARGS", ""))
    assert args, "AMB_SWEEP_ARGS (the sweep configuration of tests/sweep/CMakeLists.txt) is not set"
    spoiled = tmp_path / "spoiled_model"
    made = subprocess.run([str(ROOT / "tests/sweep/spoil_program.py"), str(model_dir()), str(spoiled),
                           "--variant", "rigid", "--lanes", "4", "--output", "0", "--scale", "1.5"],
                          capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stderr
    (tmp_path / "sweep").mkdir()
    run = subprocess.run([str(hil_bench()), "--model", str(spoiled), "--scenario", "sweep", "--controller", "rigid",
                          *args, "--sweep-amplitude", "0.05",
                          "--report", str(tmp_path / "sweep/rigid.json"), "--csv", str(tmp_path / "sweep/rigid.csv")],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert json.loads((tmp_path / "sweep/rigid.json").read_text())["model"] == str(spoiled)
    env = dict(os.environ, AMB_REPORT_DIR=str(tmp_path))
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider",
                           str(ROOT / "tests/sweep/test_sweep_gate.py"), "-m", "accuracy", "-k", "rigid and matches"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    gates = [ln for ln in done.stdout.splitlines() if ln.startswith("GATE")]
    print("\n".join(gates))
    assert done.returncode == 1, f"the sweep gate passed on the spoiled image (exit {done.returncode}):\n{done.stdout[-3000:]}"
    a_x = [ln for ln in gates if "bearing_a_x" in ln]
    assert a_x and float(a_x[0].rsplit("margin", 1)[1].split()[0]) < 0, "\n".join(gates)
