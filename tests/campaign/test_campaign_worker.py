"""How a worker classifies a point's outcome (marker ``unit``), by fault injection: small stand-in
executables that fail the ways a hil_bench run can (bad exit, no report, invalid report, missing
key, timeout, crash, stopped by a signal). The campaign against the real hil_bench is
test_campaign_run.py; these faults are hard to make the real one produce on purpose. Also: what the
runner ships to the workers unpickles in a Python that cannot import campaign (the plain function
does not), and the fingerprint the workers are checked with."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from campaign.worker import build_model, run_point  # noqa: E402

pytestmark = pytest.mark.unit

# argv of the stand-in: --report FILE somewhere; it does what BEHAVIOUR says.
STAND_IN = """#!{python}
import json, os, signal, sys, time
report = sys.argv[sys.argv.index("--report") + 1]
how = {behaviour!r}
good = {{"status": "ok", "error": None, "stable": True, "sensor1_peak_pu": 0.25, "runs": {{"a": {{"x": 1}}}}}}
if how == "ok":
    json.dump(good, open(report, "w")); sys.exit(0)
if how == "bad_exit":
    json.dump({{"status": "error", "error": "--speed 1e9: must be within +-30000 rpm"}}, open(report, "w")); sys.exit(2)
if how == "no_report":
    sys.exit(0)
if how == "garbage":
    open(report, "w").write('{{"status": "ok", "stab'); sys.exit(0)
if how == "status_error":
    json.dump({{"status": "error", "error": "diverged"}}, open(report, "w")); sys.exit(0)
if how == "sleep":
    time.sleep(30)
if how == "interrupted":
    json.dump({{"status": "error", "error": "interrupted (SIGINT)"}}, open(report, "w")); sys.exit(130)
if how == "sigterm":
    os.kill(os.getpid(), signal.SIGTERM)
if how == "segv":
    sys.stderr.write("about to crash\\n"); sys.stderr.flush(); os.kill(os.getpid(), signal.SIGSEGV)
"""


def stand_in(tmp_path: Path, behaviour: str) -> Path:
    exe = tmp_path / f"bench_{behaviour}"
    exe.write_text(STAND_IN.format(python=sys.executable, behaviour=behaviour))
    exe.chmod(0o755)
    return exe


def task(tmp_path: Path, exe: Path, collect=(("stable", "stable"), ("peak", "sensor1_peak_pu")), timeout=30.0) -> dict:
    report = tmp_path / "reports" / "p000003.json"
    report.parent.mkdir(exist_ok=True)
    argv = [str(exe), "--scenario", "disturbance", "--seed", "5", "--report", str(report)]
    return {"argv": argv, "report": str(report), "point_file": str(tmp_path / "points" / "p000003.json"),
            "timeout_s": timeout, "collect": [list(c) for c in collect], "cwd": str(tmp_path),
            "record": {"id": "p000003", "index": 3, "fingerprint": "f", "axes": {"speed": 0}, "seed": 5,
                       "command": argv}}


def run(tmp_path, behaviour, **kw):
    t = task(tmp_path, stand_in(tmp_path, behaviour), **kw)
    rec = run_point(t, None)
    path = Path(t["point_file"])
    written = json.loads(path.read_text()) if path.is_file() else None
    return rec, written


def test_ok_point_collects_figures(tmp_path):
    rec, written = run(tmp_path, "ok", collect=(("stable", "stable"), ("peak", "sensor1_peak_pu"), ("ax", "runs.a.x")))
    assert rec["status"] == "ok" and rec["error"] is None and rec["exit_code"] == 0
    assert rec["figures"] == {"stable": True, "peak": 0.25, "ax": 1}
    assert written == rec and written["seed"] == 5 and written["command"][0].endswith("bench_ok")
    assert not [p for p in (tmp_path / "points").iterdir() if p.name.startswith(".")]  # no temporary left


@pytest.mark.parametrize("behaviour,fragment,exit_code", [
    ("bad_exit", "hil_bench exit 2: --speed 1e9: must be within +-30000 rpm", 2),
    ("no_report", "hil_bench wrote no report", 0),
    ("garbage", "the report is not valid JSON", 0),
    ("status_error", "report status 'error': diverged", 0),
    ("segv", "hil_bench crashed (SIGSEGV): about to crash", -11),
])
def test_failed_points_are_written_with_one_line(tmp_path, behaviour, fragment, exit_code):
    rec, written = run(tmp_path, behaviour)
    assert rec["status"] == "failed" and written == rec
    assert fragment in rec["error"] and "\n" not in rec["error"]
    assert rec["exit_code"] == exit_code


def test_missing_and_non_figure_keys(tmp_path):
    rec, _ = run(tmp_path, "ok", collect=(("nope", "sensor2_peak_pu"),))
    assert rec["status"] == "failed" and "the report has no key sensor2_peak_pu" in rec["error"]
    rec, _ = run(tmp_path, "ok", collect=(("runs", "runs"),))
    assert rec["status"] == "failed" and "is not a figure" in rec["error"]


def test_timeout_is_a_failed_point(tmp_path):
    rec, written = run(tmp_path, "sleep", timeout=0.5)
    assert rec["status"] == "failed" and "timeout: hil_bench ran longer than 0.5 s" in rec["error"]
    assert written is not None and rec["elapsed_s"] < 10


@pytest.mark.parametrize("behaviour", ["interrupted", "sigterm"])
def test_stopped_runs_are_not_finished(tmp_path, behaviour):
    rec, written = run(tmp_path, behaviour)
    assert rec["status"] == "interrupted" and written is None  # the next run of the campaign runs it again


def test_model_outcomes(tmp_path):
    t = task(tmp_path, stand_in(tmp_path, "ok"))
    rec = run_point(t, {"ok": False, "interrupted": False, "error": "model error (x): generator: bad"})
    assert rec["status"] == "failed" and rec["error"] == "model error (x): generator: bad"
    assert not Path(t["report"]).exists()  # hil_bench never ran
    os.unlink(t["point_file"])
    rec = run_point(t, {"ok": False, "interrupted": True, "error": "model k: the generator was stopped"})
    assert rec["status"] == "interrupted" and not Path(t["point_file"]).exists()
    # a model already in the cache is not built again
    cached = tmp_path / "models" / "k1"
    cached.mkdir(parents=True)
    (cached / "model.json").write_text("{}")
    spec = {"key": "k1", "out": str(cached), "python": "/nonexistent/python", "repo": str(ROOT), "configs": {},
            "part": "plant", "base_model": str(tmp_path), "plant_files": [], "edits": [], "timeout_s": 5}
    result = build_model(spec)
    assert result["ok"] and not result["built"]


def _unpickle_elsewhere(tmp_path, data: bytes, call: str) -> "subprocess.CompletedProcess":
    """Unpickles ``data`` in a Python that cannot import campaign (-I: no cwd, no PYTHONPATH) and
    evaluates ``call`` on it (``f``)."""
    import subprocess
    (tmp_path / "fn.pkl").write_bytes(data)
    code = f"import pickle; f = pickle.load(open('fn.pkl', 'rb')); print({call})"
    return subprocess.run([sys.executable, "-I", "-c", code], cwd=tmp_path, capture_output=True, text=True,
                          timeout=60)


def test_shipped_worker_functions_need_no_campaign_package(tmp_path):
    """What the runner submits pickles by value through distributed's own pickler (the one task
    graphs go through); the plain function pickles by reference and fails where campaign is not
    importable (how a real cluster failed every point)."""
    from distributed.protocol.pickle import dumps

    from campaign import worker
    from campaign.runner import ship

    probe = tmp_path / "probe.bin"
    probe.write_bytes(b"amb")
    shipped = _unpickle_elsewhere(tmp_path, dumps([ship(worker.fingerprint), "graph"]), f"f[0]({str(probe)!r})")
    assert shipped.returncode == 0, shipped.stderr
    assert shipped.stdout.strip() == worker.fingerprint(str(probe))
    plain = _unpickle_elsewhere(tmp_path, dumps([worker.fingerprint, "graph"]), f"f[0]({str(probe)!r})")
    assert plain.returncode != 0 and "No module named 'campaign'" in plain.stderr, plain.stderr


def test_fingerprint_of_a_folder_follows_contents_not_pngs(tmp_path):
    from campaign.worker import fingerprint
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "plant.json").write_text("{}")
    (tmp_path / "m" / "plot.png").write_bytes(b"x")
    a = fingerprint(str(tmp_path / "m"))
    (tmp_path / "m" / "plot.png").write_bytes(b"y")
    assert fingerprint(str(tmp_path / "m")) == a
    (tmp_path / "m" / "plant.json").write_text("{ }")
    assert fingerprint(str(tmp_path / "m")) != a
