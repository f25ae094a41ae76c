"""docs/modal_damping.md's "Seeing the gates fail" recipe, as a test: the linear-regime gate must
fail on a model spoiled by tests/modal/spoil_mode2.py, also in a report folder where the gate has
just passed on the good model (its links there must not lead it back to the good model), and pass
again on the good model after it. What the spoiled run's gate compared on x2 (from the damping.gate.json
it wrote in the scratch folder) is written to $AMB_REPORT_DIR/modal/spoiled.gate.json, from which
docs/modal_damping.md's recipe quotes it (scripts/update_docs.py)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
from bench_paths import model_dir  # noqa: E402
sys.path.insert(0, str(ROOT / "tests" / "modal"))
from gate_figures import GateFigures  # noqa: E402
from test_modal_damping import report_dir  # noqa: E402

pytestmark = pytest.mark.accuracy
VARIANT = "flexible_balanced"
FIGURES = GateFigures(lambda: report_dir() / "spoiled.gate.json")


@pytest.fixture(scope="module", autouse=True)
def gate_figures():
    yield from FIGURES.written()


def gate(model: Path, reports: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, AMB_MODEL_DIR=str(model), AMB_REPORT_DIR=str(reports))
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider",
                           str(ROOT / "tests/modal/test_modal_damping.py"), "-m", "accuracy",
                           "-k", f"linear_regime and {VARIANT}"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)


def gate_lines(done: subprocess.CompletedProcess) -> str:
    return "\n".join(ln for ln in done.stdout.splitlines() if ln.startswith("GATE"))


def test_the_linear_regime_gate_fails_on_the_spoiled_model_and_only_there(tmp_path):
    good = model_dir()
    spoiled = tmp_path / "spoiled"
    made = subprocess.run([str(ROOT / "tests/modal/spoil_mode2.py"), str(good), str(spoiled), "--variant", VARIANT],
                          capture_output=True, text=True, timeout=600)
    assert made.returncode == 0, made.stderr
    reports = tmp_path / "reports"
    first = gate(good, reports)
    assert first.returncode == 0, f"the gate fails on the good model:\n{first.stdout[-3000:]}"
    spoilt = gate(spoiled, reports)
    print(gate_lines(spoilt))
    compared = reports / "modal" / "damping.gate.json"
    if compared.is_file():
        x2 = json.loads(compared.read_text()).get("linear_regime", {}).get(VARIANT, {}).get("x2")
        if x2:
            FIGURES.put(f"{VARIANT}.x2", x2)
    assert spoilt.returncode == 1, f"the gate passed on the spoiled model (exit {spoilt.returncode}):\n{gate_lines(spoilt)}"
    # It fails where the recipe says: mode 2, whose observer gains were zeroed.
    x2 = [ln for ln in gate_lines(spoilt).splitlines() if f"{VARIANT} x2" in ln]
    assert x2 and float(x2[0].rsplit("margin", 1)[1]) < 0, gate_lines(spoilt)
    again = gate(good, reports)
    assert again.returncode == 0, f"after the spoiled run the gate fails on the good model:\n{again.stdout[-3000:]}"
