"""Campaigns against the real hil_bench on Dask (marker ``scenario``).

- campaigns/small.toml (3 speeds x 2 seeds, 20 ms) on a LocalCluster started here, passed with
  --scheduler: the table has every point and every row equals running that point's hil_bench
  command by hand (the whole report, wall-clock keys aside, and the table's cells bit for bit);
- the runner killed (SIGKILL of its process group) after k points and started again: the table is
  completed without duplicates, the points finished before the kill are not run again (their
  point and report files keep their inode and mtime);
- model errors: a point on an edited config that builds, one whose edit the generator refuses, and
  one whose cached model has a truncated plant.json: the two are failed with their messages, the
  rest finish;
- an unknown scenario or controller is refused with one line before anything runs.

hil_bench: $AMB_HIL_BENCH (CMake passes the built target), model: $AMB_MODEL_DIR.
"""
from __future__ import annotations

import csv
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from campaign.plan import make_points  # noqa: E402
from campaign.spec import load_campaign  # noqa: E402
from gen.bench_report import WALL_CLOCK_KEYS  # noqa: E402  (machine-dependent: wall clock, memory)
sys.path.insert(0, str(ROOT / "tests"))
from bench_paths import hil_bench, model_dir  # noqa: E402  (tests/bench_paths.py)

pytestmark = pytest.mark.scenario


def campaign_cmd(campaign: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "campaign", "run", str(campaign), "--out", str(out),
            "--hil-bench", str(hil_bench()), "--model", str(model_dir()), *extra]


def run_campaign(campaign: Path, out: Path, *extra: str, timeout: float = 240) -> subprocess.CompletedProcess:
    t0 = time.monotonic()
    r = subprocess.run(campaign_cmd(campaign, out, *extra), cwd=ROOT, capture_output=True, text=True,
                       timeout=timeout)
    sys.stdout.write(r.stdout)
    sys.stdout.write(r.stderr)
    print(f"campaign run: exit {r.returncode}, {time.monotonic() - t0:.1f} s")
    return r


def table(out: Path) -> list[dict]:
    return list(csv.DictReader(io.StringIO((out / "table.csv").read_text())))


def cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


@pytest.fixture(scope="module")
def dask_scheduler():
    """A LocalCluster of our own: the runner gets only its address (--scheduler)."""
    from distributed import LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           host="127.0.0.1")
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def test_small_campaign_rows_equal_hil_bench_by_hand(tmp_path, dask_scheduler):
    out = tmp_path / "small"
    r = run_campaign(ROOT / "campaigns" / "small.toml", out, "--scheduler", dask_scheduler)
    assert r.returncode == 0, r.stderr
    c = load_campaign(ROOT / "campaigns" / "small.toml")
    rows = table(out)
    plan = json.loads((out / "plan.json").read_text())["points"]
    assert len(rows) == len(plan) == 6
    assert [row["point"] for row in rows] == [p["id"] for p in plan]
    assert {(row["speed"], row["replicate"]) for row in rows} == {(s, k) for s in ("0", "3000", "6000") for k in "01"}
    assert all(row["status"] == "ok" for row in rows)
    assert len({row["seed"] for row in rows}) == 6
    for row in rows:
        point = json.loads((out / "points" / f"{row['point']}.json").read_text())
        by_hand = tmp_path / f"by_hand_{row['point']}.json"
        cmd = list(point["command"])
        cmd[cmd.index("--report") + 1] = str(by_hand)
        subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True)
        mine = json.loads(by_hand.read_text())
        theirs = json.loads((out / "reports" / f"{row['point']}.json").read_text())
        for k in WALL_CLOCK_KEYS:
            mine.pop(k, None)
            theirs.pop(k, None)
        assert mine == theirs, row["point"]
        for f in c.collect:
            assert row[f.name] == cell(mine[f.key]), (row["point"], f.name)
        assert row["seed"] == str(mine["seed"]) and float(row["speed"]) == mine["speed_rpm"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["points"]["done"] == 6 and summary["points"]["failed"] == 0
    peaks = [float(row["sensor1_peak_pu"]) for row in rows]
    print(f"small campaign: sensor1_peak_pu {min(peaks):.4f} .. {max(peaks):.4f}; "
          f"worst {summary['worst']['value']:.4f} at {summary['worst']['point']}")
    assert (out / "plots" / "figure_sensor1_peak_pu_vs_speed.png").stat().st_size > 5000
    # A second run has nothing to do and changes no point.
    before = {p.name: p.stat().st_mtime_ns for p in (out / "points").glob("p*.json")}
    r = run_campaign(ROOT / "campaigns" / "small.toml", out, "--scheduler", dask_scheduler)
    assert r.returncode == 0 and "6 already done, 0 to run" in r.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (out / "points").glob("p*.json")} == before


KILL_CAMPAIGN = """
[campaign]
scenario = "disturbance"
seed = 99
collect = ["stable", "sensor1_peak_pu", "max_current_a", "cycles"]
[options]
duration = 0.05
skip_idle = true
[seeds]
replicates = 2
[axes.speed]
values = [0, 1000, 2000, 3000, 4000]
"""


def test_killed_campaign_continues_without_rerunning(tmp_path):
    campaign = tmp_path / "kill.toml"
    campaign.write_text(KILL_CAMPAIGN)
    out = tmp_path / "kill"
    total = 10
    proc = subprocess.Popen(campaign_cmd(campaign, out, "--workers", "2", "--no-plots"), cwd=ROOT,
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    done: list[Path] = []
    while time.monotonic() < deadline and proc.poll() is None:
        done = sorted((out / "points").glob("p*.json")) if (out / "points").is_dir() else []
        if len(done) >= 2:
            break
        time.sleep(0.02)
    assert proc.poll() is None, f"the runner ended before it could be killed: {proc.stderr.read()}"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    time.sleep(0.3)
    finished = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in (out / "points").glob("p*.json")}
    reports = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in (out / "reports").glob("p*.json")
               if p.name in finished}
    print(f"killed the runner after {len(finished)} of {total} points")
    assert 2 <= len(finished) < total
    for name in finished:
        json.loads((out / "points" / name).read_text())  # whole files only
    r = run_campaign(campaign, out, "--workers", "2", "--no-plots")
    assert r.returncode == 0, r.stderr
    assert f"{len(finished)} already done, {total - len(finished)} to run" in r.stderr
    rows = table(out)
    assert len(rows) == total and len({row["point"] for row in rows}) == total
    assert all(row["status"] == "ok" for row in rows)
    assert sorted(p.name for p in (out / "points").glob("p*.json")) == [f"p{n:06d}.json" for n in range(total)]
    assert not list((out / "points").glob(".*.tmp"))
    for name, stamp in finished.items():
        p = out / "points" / name
        assert (p.stat().st_ino, p.stat().st_mtime_ns) == stamp, f"{name} was run again"
    for name, stamp in reports.items():
        p = out / "reports" / name
        assert (p.stat().st_ino, p.stat().st_mtime_ns) == stamp, f"report {name} was written again"


MODEL_CAMPAIGN = """
[campaign]
scenario = "disturbance"
seed = 5
timeout_s = 180
collect = ["stable", "sensor1_peak_pu", "steady_state_error_pu", "cycles"]
[options]
duration = 0.02
skip_idle = true
[seeds]
policy = "fixed"
value = 3
[axes.speed]
values = [0, 3000]
# A model error on the sensors' noise: 1 = the campaign's model, 2 = an edited model the generator
# builds, 3 = a model the test corrupts in the cache, -1 = a value the generator refuses.
[axes.sensor_noise]
config = "bench_plant.toml"
key = "noise.measurement_std_m"
values = [1.0, 2.0, 3.0, -1.0]
"""


def test_model_errors_and_corrupt_models_fail_alone(tmp_path, dask_scheduler):
    campaign = tmp_path / "models.toml"
    campaign.write_text(MODEL_CAMPAIGN)
    out = tmp_path / "models"
    c = load_campaign(campaign, model=model_dir())
    points = make_points(c)
    keys = {p.axes["sensor_noise"]: p.model.key for p in points}
    assert keys[1.0] == "base" and len(set(keys.values())) == 4
    # Corrupt the cached model of sensor_noise = 3: a truncated plant.json in a folder marked built.
    bad = out / "models" / keys[3.0]
    shutil.copytree(model_dir(), bad, ignore=shutil.ignore_patterns("*.png"))
    text = (bad / "plant.json").read_text()
    (bad / "plant.json").write_text(text[: len(text) // 3])
    (bad / "model.json").write_text(json.dumps({"key": keys[3.0], "corrupted_by": "the test"}))

    r = run_campaign(campaign, out, "--scheduler", dask_scheduler, "--no-plots")
    assert r.returncode == 0, r.stderr
    rows = {(row["speed"], row["sensor_noise"]): row for row in table(out)}
    assert len(rows) == 8
    for speed in ("0", "3000"):
        assert rows[(speed, "1.0")]["status"] == "ok"
        assert rows[(speed, "2.0")]["status"] == "ok"
        truncated = rows[(speed, "3.0")]
        refused = rows[(speed, "-1.0")]
        print(f"speed {speed}: truncated plant.json -> {truncated['error']}")
        print(f"speed {speed}: refused edit -> {refused['error']}")
        assert truncated["status"] == "failed" and "plant.json" in truncated["error"] and truncated["exit_code"] == "2"
        assert refused["status"] == "failed" and "measurement_std_m" in refused["error"]
        assert "must not be negative" in refused["error"] and "\n" not in refused["error"]
        # the edit reached the plant: another noise, other bits
        assert rows[(speed, "2.0")]["steady_state_error_pu"] != rows[(speed, "1.0")]["steady_state_error_pu"]
    built = out / "models" / keys[2.0]
    nominal = json.loads((model_dir() / "bench_plant.json").read_text())["noise"]["measurement_std_m"]
    assert json.loads((built / "bench_plant.json").read_text())["noise"]["measurement_std_m"] == 2.0 * nominal
    # part = "plant": the controller is the campaign model's, the plant files are the edited model's
    assert (built / "controller.json").is_symlink()
    assert (built / "controller.json").resolve() == (out / "model" / "controller.json").resolve()
    assert not (built / "bench_plant.json").is_symlink()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["points"]["ok"] == 4 and summary["points"]["failed"] == 4


def test_unknown_scenario_and_controller_are_refused_before_running(tmp_path):
    for name, text, fragment in [
        ("scenario", "[campaign]\nscenario = \"spin\"\n[axes.speed]\nvalues = [0]\n", "campaign.scenario: hil_bench has no scenario 'spin'"),
        ("controller", "[campaign]\nscenario = \"disturbance\"\n[axes.controller]\nvalues = [\"rigid\", \"lqg\"]\n",
         "axes.controller.values[1]: no controller 'lqg' in the model"),
    ]:
        campaign = tmp_path / f"{name}.toml"
        campaign.write_text(text)
        out = tmp_path / name
        r = run_campaign(campaign, out, "--workers", "1", timeout=120)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], r.stderr
        assert not (out / "points").exists() or not any((out / "points").iterdir())
