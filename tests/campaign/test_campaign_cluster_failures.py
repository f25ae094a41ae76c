"""Infrastructure failures on a real Dask cluster (marker ``scenario``, ctest label ``cluster``).

A task that never ran hil_bench is no result of its point. tests/campaign/cluster.py starts the
cluster (``dask scheduler``, ``dask worker`` from the venv, nothing of the project importable); a
worker preload (``dask worker --preload FILE``) breaks the campaign's tasks on it:

- test_bad_task_*: the task cannot start hil_bench (fork refused): submitted 3 times, then left
  pending with its full error (the worker's traceback) in errors/<id>.json, exit 1; a plain rerun
  on a healthy cluster finishes it (exit 0, errors/ emptied);
- test_dead_worker_*: workers that die while they unpack the task (the nanny restarts them, they
  die again): the runner does not hang, it gives up within a bounded time, exit 1, points pending
  with the error;
- test_stalled_worker_*: one worker stopped (SIGSTOP) mid-run: its missing heartbeat is reported,
  it is taken out, the other worker finishes every point (exit 0, each point once).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from cluster import ROOT, Cluster, clean_env, run, runner, table  # noqa: E402

pytestmark = pytest.mark.scenario


def tiny_campaign(tmp: Path) -> Path:
    """campaigns/small.toml at two speeds, one seed each: 2 short points."""
    text = (ROOT / "campaigns" / "small.toml").read_text()
    text = text.replace("replicates = 2", "replicates = 1").replace("values = [0, 3000, 6000]", "values = [0, 3000]")
    assert "replicates = 1" in text and "values = [0, 3000]" in text, "campaigns/small.toml changed: update tiny_campaign"
    path = tmp / "tiny.toml"
    path.write_text(text)
    return path


def preload(tmp: Path, name: str, body: str) -> str:
    """A worker preload (dask worker --preload FILE) that breaks the campaign's tasks on that worker."""
    path = tmp / f"{name}.py"
    path.write_text(body)
    return str(path)


def test_bad_task_is_retried_then_left_pending_and_a_rerun_finishes_it(tmp_path):
    campaign = tiny_campaign(tmp_path)
    out = tmp_path / "out"
    no_fork = preload(tmp_path, "no_fork", (
        "import errno, subprocess\n"
        "class _Refused(subprocess.Popen):\n"
        "    def __init__(self, *a, **k):\n"
        "        raise OSError(errno.EAGAIN, 'Resource temporarily unavailable (test: fork refused)')\n"
        "subprocess.Popen = _Refused\n"))
    with Cluster(tmp_path / "bad", workers=2, worker_args=("--preload", no_fork)) as cl:
        r = run(campaign, out, "--scheduler", cl.address, timeout=120)
    assert r.returncode == 1, f"exit {r.returncode} (1: points left)"
    assert "2 points left (2 after infrastructure errors" in r.stderr
    rows = table(out)
    assert [r_["status"] for r_ in rows] == ["pending", "pending"]
    for row in rows:
        assert row["error"].startswith("infrastructure (3 attempts, hil_bench never ran): "), row["error"]
        assert "cannot start" in row["error"] and "fork refused" in row["error"], row["error"]
        err = json.loads((out / "errors" / f"{row['point']}.json").read_text())
        assert len(err["attempts"]) == 3
        assert "Traceback" in err["attempts"][-1]["full"], "the full error (the worker's traceback) is kept"
    assert not list((out / "points").glob("p*.json")), "a task that never ran hil_bench wrote a result"

    with Cluster(tmp_path / "healthy", workers=2) as cl:
        r = run(campaign, out, "--scheduler", cl.address, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "2 points, 0 already done, 2 to run" in r.stderr
    assert [row["status"] for row in table(out)] == ["ok", "ok"]
    assert not list((out / "errors").glob("*.json")), "errors of finished points are removed"


def test_dead_worker_is_reported_in_bounded_time_points_left(tmp_path):
    campaign = tiny_campaign(tmp_path)
    out = tmp_path / "out"
    die = preload(tmp_path, "die_on_unpack", (
        "import os\n"
        "import distributed.protocol.pickle as p\n"
        "if not hasattr(p, '_test_loads'):\n"
        "    p._test_loads = p.loads\n"
        "    def loads(x, *, buffers=()):\n"
        "        if b'run_point' in bytes(x):\n"
        "            os._exit(17)  # the worker process dies while it unpacks the task\n"
        "        return p._test_loads(x, buffers=buffers)\n"
        "    p.loads = loads\n"))
    with Cluster(tmp_path / "dying", workers=2, worker_args=("--preload", die)) as cl:
        r = run(campaign, out, "--scheduler", cl.address, "--stall-timeout", "10", timeout=150)
    assert r.returncode == 1, f"exit {r.returncode} (1: points left)"
    assert r.seconds < 120, f"{r.seconds:.0f} s: the runner should give up within a bounded time"
    rows = table(out)
    assert [row["status"] for row in rows] == ["pending", "pending"]
    for row in rows:
        assert row["error"].startswith("infrastructure ("), row["error"]
        assert "KilledWorker" in row["error"] or "no Dask worker" in row["error"], row["error"]
    assert not list((out / "points").glob("p*.json"))


def test_stalled_worker_is_taken_out_and_the_other_finishes(tmp_path):
    campaign = ROOT / "campaigns" / "small.toml"
    out = tmp_path / "out"
    with Cluster(tmp_path / "stall", workers=2) as cl:
        t0 = time.monotonic()
        proc = subprocess.Popen(runner(campaign, out, "--scheduler", cl.address, "--stall-timeout", "8"), cwd=ROOT,
                                env=clean_env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
        try:
            stopped = False
            while time.monotonic() - t0 < 150 and proc.poll() is None:
                if (out / "points").is_dir() and list((out / "points").glob("p*.json")):
                    cl.kill_worker(0, signal.SIGSTOP)
                    stopped = True
                    break
                time.sleep(0.05)
            stdout, stderr = proc.communicate(timeout=150)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        sys.stdout.write(stdout + stderr)
        print(f"stalled worker: exit {proc.returncode}, {time.monotonic() - t0:.1f} s")
    assert stopped
    assert "sent no heartbeat" in stderr, "the stopped worker was not reported"
    assert proc.returncode == 0, stderr[-2000:]
    assert "6/6 points done (6 this run), 0 failed" in stderr
    assert [row["status"] for row in table(out)] == ["ok"] * 6
