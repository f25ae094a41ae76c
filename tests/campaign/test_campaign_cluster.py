"""Campaigns on a real Dask cluster (marker ``scenario``, ctest label ``cluster``).

``dask scheduler`` and two ``dask worker`` from the venv as subprocesses on 127.0.0.1, ephemeral
ports, a temporary working folder and an environment without PYTHONPATH: nothing of the project is
importable on them, as on a cluster a user starts (tests/campaign/cluster.py starts it).

campaigns/small.toml (points ten times longer) on that cluster, one worker SIGKILLed (nanny and worker) while points run:
every point ends done exactly once (one point file each, 6 this run), and the table equals a
LocalCluster run of the same file, cell for cell (wall-clock column aside).

The failure behaviours (bad task, dead worker, stalled worker): test_campaign_cluster_failures.py.
"""
from __future__ import annotations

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
WALL_CLOCK_COLUMNS = {"elapsed_s"}


def small_campaign_with_longer_points(tmp_path: Path) -> Path:
    """campaigns/small.toml with 0.2 s instead of 0.02 s simulated a point.

    On an idle machine a 20 ms point takes ~0.2 s and the six are done before the scheduler has
    noticed a killed worker, so the kill tests nothing; at 0.2 s a point takes about a second
    and the killed worker still holds points when it dies."""
    text = (ROOT / "campaigns" / "small.toml").read_text()
    assert "\nduration = 0.02 " in text, "campaigns/small.toml no longer sets duration = 0.02: update this test"
    path = tmp_path / "small_longer.toml"
    path.write_text(text.replace("\nduration = 0.02 ", "\nduration = 0.2 ", 1))
    return path


def test_real_cluster_kill_worker_mid_run_equals_local_cluster(tmp_path):
    campaign = small_campaign_with_longer_points(tmp_path)
    out = tmp_path / "cluster_out"
    with Cluster(tmp_path / "cluster", workers=2) as cl:
        t0 = time.monotonic()
        proc = subprocess.Popen(runner(campaign, out, "--scheduler", cl.address, "--stall-timeout", "20"), cwd=ROOT,
                                env=clean_env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
        try:
            # Kill worker 0 (its nanny too: nothing restarts it) once a point is done and others run.
            killed_after = None
            while time.monotonic() - t0 < 150 and proc.poll() is None:
                done = len(list((out / "points").glob("p*.json"))) if (out / "points").is_dir() else 0
                if done >= 1:
                    killed_after = done
                    cl.kill_worker(0)
                    break
                time.sleep(0.05)
            stdout, stderr = proc.communicate(timeout=180)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        sys.stdout.write(stdout + stderr)
        print(f"real cluster: exit {proc.returncode}, {time.monotonic() - t0:.1f} s, worker 0 killed after "
              f"{killed_after} of 6 points")
    assert killed_after is not None and killed_after < 6, "the worker was not killed while points were left"
    assert "left the cluster" in stderr, "the runner did not notice the killed worker"
    assert proc.returncode == 0, f"exit {proc.returncode}: {stderr[-2000:]}"
    assert "6/6 points done (6 this run), 0 failed" in stderr
    files = sorted(p.name for p in (out / "points").glob("p*.json"))
    assert files == [f"p{n:06d}.json" for n in range(6)], files
    assert not list((out / "errors").glob("*.json")) if (out / "errors").is_dir() else True
    rows = table(out)
    assert [r["point"] for r in rows] == [f"p{n:06d}" for n in range(6)]
    assert all(r["status"] == "ok" for r in rows), [(r["point"], r["status"], r["error"]) for r in rows]

    local = tmp_path / "local_out"
    r = run(campaign, local, "--workers", "2")
    assert r.returncode == 0, r.stderr[-2000:]
    local_rows = table(local)
    assert len(local_rows) == len(rows) == 6
    for a, b in zip(rows, local_rows):
        for col in a:
            if col not in WALL_CLOCK_COLUMNS:
                assert a[col] == b[col], f"{a['point']} {col}: real cluster {a[col]!r}, LocalCluster {b[col]!r}"
    print(f"real cluster vs LocalCluster: {len(rows)} rows x {len(rows[0]) - len(WALL_CLOCK_COLUMNS)} columns equal")


