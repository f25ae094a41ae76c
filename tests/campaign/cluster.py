"""A real Dask cluster for the tests: ``dask scheduler`` and ``dask worker`` as subprocesses.

Started the way a user starts one: the project's venv's ``dask`` command, on 127.0.0.1 with
ephemeral ports (the scheduler writes its address to a scheduler file), a clean environment without
PYTHONPATH, the working folder a temporary folder outside the checkout — so nothing of the project
is importable on the scheduler or the workers. Every process is stopped by its PID (its process
group: a worker's nanny and its worker process), also when the test fails.
"""
from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
from bench_paths import hil_bench, model_dir  # noqa: E402  (tests/bench_paths.py)
DASK = Path(sys.executable).parent / "dask"


def clean_env(tmp: Path) -> dict:
    """The environment of the cluster's processes: no PYTHONPATH, no Dask config of the caller."""
    keep = ("PATH", "HOME", "LANG", "LC_ALL", "TMPDIR", "USER")
    env = {k: os.environ[k] for k in keep if k in os.environ}
    env.update(DASK_CONFIG=str(tmp / "dask-config"), PYTHONDONTWRITEBYTECODE="1")
    return env


class Cluster:
    """``with Cluster(tmp, workers=2) as c: c.address``; ``c.kill_worker(0)`` SIGKILLs one worker."""

    def __init__(self, tmp: Path, workers: int = 2, worker_args: tuple[str, ...] = (), nanny: bool = True):
        self.tmp = Path(tmp)
        self.tmp.mkdir(parents=True, exist_ok=True)
        self.n_workers = workers
        self.worker_args = tuple(worker_args)
        self.nanny = nanny
        self.env = clean_env(self.tmp)
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []
        self.scheduler: subprocess.Popen | None = None
        self.address: str | None = None

    def _start(self, argv: list[str], log: str) -> subprocess.Popen:
        fh = open(self.tmp / log, "w")
        proc = subprocess.Popen(argv, cwd=self.tmp, env=self.env, stdout=fh, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        fh.close()
        self.procs.append(proc)
        return proc

    def log(self, name: str) -> str:
        path = self.tmp / name
        return path.read_text(errors="replace") if path.is_file() else ""

    def start(self) -> "Cluster":
        sched_file = self.tmp / "scheduler.json"
        self.scheduler = self._start([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0",
                                      "--dashboard-address", ":0", "--scheduler-file", str(sched_file)],
                                     "scheduler.log")
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if self.scheduler.poll() is not None:
                raise RuntimeError(f"dask scheduler exited {self.scheduler.returncode}: {self.log('scheduler.log')}")
            try:
                self.address = json.loads(sched_file.read_text())["address"]
                break
            except (OSError, ValueError, KeyError):
                time.sleep(0.2)
        else:
            raise RuntimeError(f"dask scheduler wrote no scheduler file in 60 s: {self.log('scheduler.log')}")
        for n in range(self.n_workers):
            self.add_worker(n)
        self.wait_workers(self.n_workers)
        return self

    def add_worker(self, n: int) -> subprocess.Popen:
        argv = [str(DASK), "worker", self.address, "--nthreads", "1", "--host", "127.0.0.1",
                "--dashboard-address", ":0", "--name", f"w{n}", *self.worker_args]
        if not self.nanny:
            argv.append("--no-nanny")
        proc = self._start(argv, f"worker{n}.log")
        self.workers.append(proc)
        return proc

    def worker_info(self) -> dict:
        from distributed import Client
        with Client(self.address, timeout=30) as client:
            return client.scheduler_info(n_workers=-1)["workers"]

    def wait_workers(self, n: int, timeout: float = 90) -> None:
        from distributed import Client
        with Client(self.address, timeout=30) as client:
            client.wait_for_workers(n, timeout=timeout)

    def kill_worker(self, n: int, sig: int = signal.SIGKILL) -> None:
        """Signals worker n's whole process group (the nanny and its worker process: nothing restarts it)."""
        os.killpg(self.workers[n].pid, sig)

    def stop(self) -> None:
        for proc in reversed(self.procs):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGCONT)
                    os.killpg(proc.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + 15
        for proc in self.procs:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(timeout=10)

    def __enter__(self) -> "Cluster":
        try:
            return self.start()
        except BaseException:
            self.stop()
            raise

    def __exit__(self, *exc) -> None:
        self.stop()


# The campaign runner as a user starts it (python -m campaign in the checkout), against such a cluster.

def runner(campaign: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "campaign", "run", str(campaign), "--out", str(out), "--no-plots",
            "--hil-bench", str(hil_bench()), "--model", str(model_dir()), *extra]


def run(campaign: Path, out: Path, *extra: str, timeout: float = 240) -> subprocess.CompletedProcess:
    t0 = time.monotonic()
    env = clean_env(out.parent)
    r = subprocess.run(runner(campaign, out, *extra), cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=timeout)
    sys.stdout.write(r.stdout + r.stderr)
    print(f"campaign run: exit {r.returncode}, {time.monotonic() - t0:.1f} s")
    r.seconds = time.monotonic() - t0
    return r


def table(out: Path) -> list[dict]:
    return list(csv.DictReader(io.StringIO((out / "table.csv").read_text())))
