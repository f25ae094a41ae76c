"""An example rotor (examples/rotors/NAME/rotor.toml, NAME from $AMB_ROTOR) through the flow a user
with their own rotor follows (docs/your_rotor.md), as ctest ``rotors.NAME`` (label ``rotors``):

1. a copy of config/ with the rotor's file as rotor.toml (nothing else changed);
2. ``python -m gen design --config-dir DIR --write`` (the weights and prefilter for this rotor);
3. ``python -m gen build --config-dir DIR --out DIR/model`` (refuses what it does not accept);
4. ``hil_bench --model DIR/model`` with the scenarios step, disturbance, rigid and compensation
   (their own controllers) and ``--scenario disturbance --controller V`` for every flexible variant:
   each run stable, no touchdown;
5. gen's acceptance agrees with the bench: every variant the build accepted (stable with the
   design's spectral-radius margin at every design speed, quantised) runs stable on the bench.

The work folder is $AMB_ROTORS_WORK/NAME (build/rotors/NAME), made anew each run.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ROTOR = os.environ.get("AMB_ROTOR", "long_soft")
WORK = Path(os.environ.get("AMB_ROTORS_WORK", ROOT / "build" / "rotors")) / ROTOR
HIL_BENCH = os.environ.get("AMB_HIL_BENCH", str(ROOT / "build" / "hil_bench"))
FLEXIBLE = ("flexible_balanced", "flexible_attenuating", "flexible_compensated")
# (scenario, controller or None for the scenario's own)
RUNS = [("step", None), ("disturbance", None), ("rigid", None), ("compensation", None)] + \
       [("disturbance", v) for v in FLEXIBLE]


def gen(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gen", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=1100)


@pytest.fixture(scope="module")
def model() -> Path:
    if WORK.exists():
        shutil.rmtree(WORK)
    WORK.mkdir(parents=True)
    for f in (ROOT / "config").glob("*.toml"):
        shutil.copy(f, WORK / f.name)
    shutil.copy(ROOT / "examples" / "rotors" / ROTOR / "rotor.toml", WORK / "rotor.toml")
    d = gen("design", "--config-dir", str(WORK), "--write")
    sys.stdout.write(d.stdout)
    assert d.returncode == 0, f"gen design failed: {d.stderr.strip()}"
    b = gen("build", "--config-dir", str(WORK), "--out", str(WORK / "model"))
    assert b.returncode == 0, f"gen build failed: {b.stderr.strip()}"
    return WORK / "model"


def bench(model: Path, scenario: str, controller: str | None) -> dict:
    name = f"{scenario}_{controller or 'default'}"
    report = WORK / f"{name}.json"
    args = [HIL_BENCH, "--model", str(model), "--scenario", scenario, "--skip-idle", "--report", str(report)]
    if controller:
        args += ["--controller", controller]
    r = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"hil_bench {' '.join(args[1:])} failed ({r.returncode}): {r.stderr.strip()}"
    return json.loads(report.read_text())


def runs_of(report: dict) -> list[dict]:
    """The runs of a report: `compensation` holds two (``runs``: compensated and uncompensated)."""
    runs = report.get("runs")
    return list(runs.values()) if isinstance(runs, dict) and runs else [report]


def accepted(model: Path, variant: str) -> dict:
    """gen's acceptance of a variant: every design speed's analysis (schedule.json) with the
    [design] margin of the config the model was built from."""
    specs = tomllib.loads((WORK / "controller.toml").read_text()).get("design", {})
    margin = specs.get("spectral_radius_max", 0.99995)
    rows = json.loads((model / "controller_schedule" / "schedule.json").read_text())["analysis"][variant]
    return {"stable_with_margin": all(r["closed_loop_stable"] and r["quantised_closed_loop_stable"]
                                      and r["spectral_radius"] <= margin for r in rows),
            "worst_radius": max(r["spectral_radius"] for r in rows), "margin": margin}


@pytest.mark.rotors
@pytest.mark.parametrize("scenario,controller", RUNS, ids=[f"{s}-{c or 'own'}" for s, c in RUNS])
def test_bench_runs_what_gen_accepts(model, scenario, controller):
    report = bench(model, scenario, controller)
    for run in runs_of(report):
        variant = run["variant"]
        acc = accepted(model, variant)
        print(f"GATE rotor {ROTOR}, {scenario}, {variant}: gen accepts {acc['stable_with_margin']} (worst "
              f"spectral radius {acc['worst_radius']:.6f} <= {acc['margin']}); bench stable {run['stable']}, "
              f"touchdown {run['touchdown']}, final error {run.get('final_window_max_error_pu')} pu")
        assert acc["stable_with_margin"], f"{variant}: the build accepted a design outside the margin"
        assert run["touchdown"] is False, f"{variant} in {scenario}: touchdown at {run['touchdown_time_s']} s"
        assert run["stable"] is True, f"{variant} in {scenario}: gen accepted it, the bench ran it unstable"
