"""Runs a campaign on Dask: one hil_bench process per point, resumable, with progress.

The output folder (``--out DIR``) holds everything a campaign needs and makes:

- ``campaign.toml`` (a copy of the file), ``campaign.json`` (sources of the snapshots below),
  ``plan.json`` (every point: id, axes, seed, hil_bench arguments, model, fingerprint);
- snapshots taken at the first run, so that a campaign continued later, or while others rebuild
  ``build/``, runs every point on the same bits: ``bin/hil_bench``, ``model/`` (the campaign's
  model, without its PNGs), ``config/`` (when there are model errors);
- ``models/<key>/``: models built from edited configs (cached by key, built once each);
- ``points/<id>.json``: one file per finished point, written atomically by the worker that ran
  it; ``reports/<id>.json``: hil_bench's own report of that point;
- ``table.csv``, ``summary.json``, ``summary.txt``, ``plots/*.png``: rebuilt from the point files.

Running it again continues: points with a point file (of the same fingerprint) are not run again
(``--retry-failed`` runs the failed ones again). A different campaign in the same folder is refused.

Execution: ``dask.distributed``. Without ``--scheduler`` a LocalCluster on this machine (``--workers``
worker processes, default the number of cores, one thread each: one hil_bench per worker at a
time). With ``--scheduler ADDRESS`` the same tasks go to an existing cluster; its workers must see
the same paths (a shared folder) — checked before anything runs — and should run one thread each
or offer the resource ``hil_bench=1`` (used when every worker has it).
"""
from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import time
import types
import uuid
from pathlib import Path

from campaign import worker
from campaign.plan import PLANT_FILES, Point, make_points
from campaign.progress import Progress
from campaign.spec import ROOT, Campaign, CampaignError, load_campaign
from campaign.table import load_points, rebuild


@contextlib.contextmanager
def folder_lock(out: Path):
    """One runner per output folder (released by the kernel when the runner dies, even by SIGKILL)."""
    out.mkdir(parents=True, exist_ok=True)
    fh = open(out / ".lock", "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise CampaignError(out, "--out", "another campaign runner is using this folder (wait for it, or stop it)") from None
    try:
        yield
    finally:
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()


def folder_busy(out: Path) -> bool:
    try:
        with open(out / ".lock", "a+") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(fh, fcntl.LOCK_UN)
        return False
    except BlockingIOError:
        return True
    except OSError:
        return False


def _copy_tree_atomic(src: Path, dst: Path, ignore=None) -> None:
    tmp = dst.parent / f".{dst.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"
    shutil.copytree(src, tmp, symlinks=False, ignore=ignore)
    os.rename(tmp, dst)


def _copy_model(src: Path, dst: Path) -> None:
    """Copies a model folder (no PNGs) and checks it against its manifest: a folder caught while
    the build rewrites it is refused rather than copied half old, half new."""
    tmp = dst.parent / f".{dst.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"
    shutil.copytree(src, tmp, ignore=shutil.ignore_patterns("*.png", "*.tmp", ".*"))
    manifest = tmp / "manifest.json"
    if manifest.is_file():
        try:
            files = json.loads(manifest.read_text())["files"]
        except (ValueError, KeyError, TypeError):
            files = []
        missing = [f for f in files if not f.endswith(".png") and not (tmp / f).is_file()]
        if missing:
            shutil.rmtree(tmp, ignore_errors=True)
            raise CampaignError(src, "manifest.json", f"the model folder lacks {missing[0]} (being rebuilt? build it "
                                                      "again: cmake --build build --target model)")
    os.rename(tmp, dst)


def snapshot(c: Campaign, out: Path, log=print) -> dict:
    """Copies hil_bench, the model and (with model errors) the config folder into ``out`` once."""
    meta_path = out / "campaign.json"
    meta = json.loads(meta_path.read_text()) if meta_path.is_file() else None
    if meta is None:
        if not c.hil_bench.is_file() or not os.access(c.hil_bench, os.X_OK):
            raise CampaignError(c.path, "campaign.hil_bench",
                                f"{c.hil_bench}: no hil_bench there (build it: cmake --build build --target hil_bench, "
                                "or give --hil-bench PATH)")
        if not (c.model / "plant.json").is_file():
            raise CampaignError(c.path, "campaign.model",
                                f"{c.model}: not a model folder, no plant.json (build it: cmake --build build --target "
                                "model, or give --model DIR)")
        if c.config_axes and not c.config_dir.is_dir():
            raise CampaignError(c.path, "campaign.config_dir", f"{c.config_dir}: no such config folder")
        meta = {"name": c.name, "campaign_file": str(c.path), "created_unix": round(time.time(), 3),
                "hil_bench": {"source": str(c.hil_bench), "sha256": worker.fingerprint(str(c.hil_bench))},
                "model": {"source": str(c.model)},
                "config_dir": {"source": str(c.config_dir)} if c.config_axes else None}
    else:
        src = Path(meta["hil_bench"]["source"])
        if src.is_file() and worker.fingerprint(str(src)) != meta["hil_bench"]["sha256"]:
            log(f"note: {src} changed since this campaign started; it keeps running its own copy "
                f"{out / 'bin' / 'hil_bench'} (a new --out uses the new one)", file=sys.stderr)
    bin_dir = out / "bin"
    if not (bin_dir / "hil_bench").is_file():
        bin_dir.mkdir(parents=True, exist_ok=True)
        tmp = bin_dir / f".hil_bench.{os.getpid()}.tmp"
        shutil.copy2(c.hil_bench, tmp)
        os.replace(tmp, bin_dir / "hil_bench")
    if not (out / "model").is_dir():
        _copy_model(c.model, out / "model")
    if c.config_axes and not (out / "config").is_dir():
        if meta.get("config_dir") is None:
            meta["config_dir"] = {"source": str(c.config_dir)}
        _copy_tree_atomic(Path(meta["config_dir"]["source"]), out / "config",
                          ignore=lambda d, names: [n for n in names if not n.endswith(".toml")])
    worker.write_json_atomic(meta_path, meta)
    return meta


def scenarios(hil_bench: Path) -> list[str]:
    try:
        proc = subprocess.run([str(hil_bench), "--list-scenarios"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise CampaignError(hil_bench, "--list-scenarios", f"hil_bench does not run ({exc})") from None
    if proc.returncode != 0:
        raise CampaignError(hil_bench, "--list-scenarios", f"hil_bench failed: {proc.stderr.strip() or proc.returncode}")
    return [ln.split()[0] for ln in proc.stdout.splitlines() if ln.strip() and not ln[0].isspace()]


def _check_controllers(c: Campaign, model: Path) -> None:
    """Controller values against the model's variants (controller.json), before anything runs."""
    try:
        variants = json.loads((model / "controller.json").read_text())["variants"]
        if not isinstance(variants, list):
            return
    except (OSError, ValueError, KeyError, TypeError):
        return  # the points will say what is wrong with the model
    choices = [*variants, "float", *[f"float:{v}" for v in variants]]
    values = [("options.controller", c.options["controller"])] if "controller" in c.options else []
    for a in c.axes:
        if a.name == "controller":
            values += [(f"axes.controller.values[{n}]", v) for n, v in enumerate(a.values)]
    for where, v in values:
        if v not in choices:
            raise CampaignError(c.path, where, f"no controller {v!r} in the model {model} (it has {', '.join(variants)}; "
                                               "or float, float:VARIANT)")


def write_plan(c: Campaign, out: Path, points: list[Point]) -> None:
    """Writes plan.json, or checks that the folder's plan is this campaign's."""
    path = out / "plan.json"
    if path.is_file():
        old = json.loads(path.read_text())["points"]
        old_keys = [(p["id"], p["fingerprint"]) for p in old]
        new_keys = [(p.id, p.fingerprint) for p in points]
        if old_keys != new_keys:
            first = next((n for n, (a, b) in enumerate(zip(old_keys, new_keys)) if a != b), min(len(old_keys), len(new_keys)))
            where = old_keys[first][0] if first < len(old_keys) else new_keys[first][0]
            raise CampaignError(out, "plan.json",
                                f"this folder holds another campaign ({len(old_keys)} points; {len(new_keys)} now, "
                                f"first difference at {where}): give another --out, or delete the folder to start over")
    models = {p.model.key: {"part": p.model.part, "edits": p.model.edits} for p in points if p.model.key != "base"}
    worker.write_json_atomic(path, {"campaign": c.name, "scenario": c.scenario, "points": [p.record() for p in points],
                                    "models": models})
    (out / "campaign.toml").write_text(c.text)


def _remove_leftovers(out: Path) -> None:
    """Temporary files of a runner that was killed (we hold the folder's lock: none is in use)."""
    for folder in (out, out / "points", out / "reports", out / "models", out / "errors"):
        if folder.is_dir():
            for tmp in folder.glob(".*.tmp"):
                shutil.rmtree(tmp, ignore_errors=True) if tmp.is_dir() else tmp.unlink(missing_ok=True)
    for tmp in (out / "reports").glob("*.json.tmp"):  # hil_bench's own temporary report
        tmp.unlink(missing_ok=True)


def _model_dir(out: Path, key: str) -> Path:
    return out / "model" if key == "base" else out / "models" / key


def _task(c: Campaign, out: Path, p: Point) -> dict:
    model_dir = _model_dir(out, p.model.key)
    report = out / "reports" / f"{p.id}.json"
    argv = [str(out / "bin" / "hil_bench"), *p.args, "--model", str(model_dir), "--report", str(report)]
    record = {"id": p.id, "index": p.index, "fingerprint": p.fingerprint, "axes": p.axes, "sample": p.sample,
              "replicate": p.replicate, "seed": p.seed, "model_key": p.model.key, "model": str(model_dir),
              "command": argv, "report": f"reports/{p.id}.json"}
    return {"argv": argv, "report": str(report), "point_file": str(out / "points" / f"{p.id}.json"),
            "timeout_s": c.timeout_s, "collect": [[f.name, f.key] for f in c.collect], "cwd": str(out),
            "record": record}


def _model_spec(c: Campaign, out: Path, p: Point) -> dict:
    return {"key": p.model.key, "out": str(_model_dir(out, p.model.key)), "python": sys.executable,
            "repo": str(ROOT), "configs": p.model.configs, "part": p.model.part, "base_model": str(out / "model"),
            "plant_files": list(PLANT_FILES), "edits": p.model.edits, "timeout_s": c.timeout_s}


def _on_sigterm(signum, frame):  # noqa: ARG001
    raise KeyboardInterrupt


def run_campaign(c: Campaign, out: Path, *, scheduler: str | None = None, workers: int | None = None,
                 retry_failed: bool = False, progress_every: int = 10, plots: bool = True,
                 stall_s: float = 60.0) -> int:
    """Runs the pending points of ``c`` into ``out``; returns the exit code (0: every point done)."""
    out = out.resolve()
    with folder_lock(out):
        snapshot(c, out, log=print)
        known = scenarios(out / "bin" / "hil_bench")
        if c.scenario not in known:
            raise CampaignError(c.path, "campaign.scenario",
                                f"hil_bench has no scenario {c.scenario!r} (it has: {', '.join(known)})")
        _check_controllers(c, out / "model")
        points = make_points(c, out / "config", out / "model")
        write_plan(c, out, points)
        (out / "points").mkdir(exist_ok=True)
        (out / "reports").mkdir(exist_ok=True)
        _remove_leftovers(out)
        done = {k: r for k, r in load_points(out).items()}
        by_id = {p.id: p for p in points}
        # Earlier versions wrote an infrastructure error as a failed point ("task error on the Dask
        # worker: ..."): not a result, so it runs again.
        done = {k: r for k, r in done.items() if not str(r.get("error") or "").startswith(LEGACY_INFRA_ERROR)}
        finished = {k for k, r in done.items() if k in by_id and r.get("fingerprint") == by_id[k].fingerprint
                    and (r["status"] == "ok" or not retry_failed)}
        pending = [p for p in points if p.id not in finished]
        failed_before = sum(done[k]["status"] == "failed" for k in finished)
        print(f"campaign {c.name}: {len(points)} points, {len(finished)} already done, {len(pending)} to run "
              f"(output {out})", file=sys.stderr, flush=True)
        code, left = 0, []
        if pending:
            result = _execute(c, out, pending, scheduler=scheduler, workers=workers, already=len(finished),
                              failed_already=failed_before, total=len(points), progress_every=progress_every,
                              stall_s=stall_s)
            code, left = result["code"], result["left"]
        rows, summary = rebuild(c, out)
        written = []
        if plots:
            from campaign.plots import make_plots
            written = make_plots(c, rows, out)
        from campaign.table import summary_text
        sys.stdout.write(summary_text(summary))
        print(f"table {out / 'table.csv'}, summary {out / 'summary.json'}"
              + (f", plots {', '.join(str(p.relative_to(out)) for p in written)}" if written else ""))
        if code == 130:
            print(f"interrupted: {summary['points']['done']} of {len(points)} points done; run the same command "
                  "again to continue", file=sys.stderr)
        elif summary["points"]["pending"]:
            why = (f"{len(left)} after infrastructure errors (hil_bench never ran; full errors in "
                   f"{_errors_dir(out)}/), {summary['points']['pending'] - len(left)} stopped" if left else "stopped runs")
            print(f"{summary['points']['pending']} points left ({why}); run the same command again to finish them",
                  file=sys.stderr)
            code = code or 1
        return code


# A task that never ran hil_bench (the task graph cannot be unpacked, its worker died or was lost,
# it stalled) is not a result of its point: it is submitted again, at most this many times in all;
# then the point is left not done with its full error in errors/<id>.json (exit 1: points left).
ATTEMPTS = 3
LEGACY_INFRA_ERROR = "task error on the Dask worker:"
POLL_S = 1.0  # how often the runner looks at the cluster (heartbeats, stalled tasks)


def ship(fn):
    """``fn`` (a function of campaign/worker.py) as a copy that Dask must pickle by value.

    distributed pickles a task graph with the standard pickle first, which stores a function by
    reference (``campaign.worker.run_point``): the scheduler and the workers would then have to
    import ``campaign``, and a cluster started from the venv alone cannot. The standard pickle
    refuses a copy (it is not the object its module holds under that name), so distributed falls
    back to cloudpickle, which stores it by value, and with it the worker module's helpers it calls
    (the module is registered by value). The copy behaves exactly as ``fn``."""
    import cloudpickle

    cloudpickle.register_pickle_by_value(worker)
    copy = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__, fn.__defaults__, fn.__closure__)
    copy.__kwdefaults__ = fn.__kwdefaults__
    copy.__qualname__ = fn.__qualname__
    copy.__module__ = fn.__module__
    copy.__doc__ = fn.__doc__
    return copy


def _errors_dir(out: Path) -> Path:
    return out / "errors"


def _infra_record(task: dict, attempts: list[dict]) -> dict:
    """A point left not done after infrastructure errors: errors/<id>.json (the table shows the last
    error's line; ``attempts`` keeps each attempt's full error, the worker's traceback included)."""
    return {"id": task["record"]["id"], "fingerprint": task["record"]["fingerprint"], "status": "pending",
            "error": f"infrastructure ({len(attempts)} attempts, hil_bench never ran): {attempts[-1]['error']}",
            "attempts": attempts, "finished_unix": round(time.time(), 3)}


def _exception_texts(exc: BaseException) -> tuple[str, str]:
    """(the exception's line, the full error with the traceback the worker sent)."""
    import traceback
    line = " ".join("".join(traceback.format_exception_only(type(exc), exc)).split()) or type(exc).__name__
    cause = exc.__cause__ or exc.__context__
    if cause is not None:
        line += " (caused by " + " ".join("".join(traceback.format_exception_only(type(cause), cause)).split()) + ")"
    return line, "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)).strip()


def _written_since(point_file: Path, since: float) -> dict | None:
    """The point file a task wrote (after ``since``, wall clock), or None."""
    try:
        if point_file.stat().st_mtime < since - 1:
            return None
        return json.loads(point_file.read_text())
    except (OSError, ValueError):
        return None


class _Watch:
    """What the runner knows of the tasks in flight: since when each runs on which worker."""

    def __init__(self, client, stall_s: float, task_limit_s: float, label: str = "campaign"):
        self.client = client
        self.label = label
        self.stall_s = stall_s            # a worker silent (no heartbeat) this long is lost
        self.task_limit_s = task_limit_s  # a task processing this long has stalled
        self.since: dict[str, tuple[str, float]] = {}  # key -> (worker, first seen processing)
        self.no_worker_since: float | None = None
        self.workers: dict[str, str] = {}  # address -> name, of every worker seen
        self.gone: list[str] = []          # workers that left the cluster during the run

    def left_message(self) -> str:
        if not self.gone:
            return ""
        counts = {n: self.gone.count(n) for n in dict.fromkeys(self.gone)}
        return " (workers that left during the run: " + ", ".join(
            f"{n}" + (f" {k} times" if k > 1 else "") for n, k in counts.items()) + ")"

    def check(self, keys: set[str]) -> tuple[list[tuple[str, str]], list[tuple[str, str]], str | None]:
        """(lost workers [(address, why)], stalled tasks [(key, why)], no-worker message or None)."""
        now_wall, now = time.time(), time.monotonic()
        info = self.client.scheduler_info(n_workers=-1)["workers"]
        for address, name in list(self.workers.items()):
            if address not in info:
                del self.workers[address]
                self.gone.append(name)
                print(f"{self.label}: worker {address} ({name}) left the cluster (died, stopped or removed); its "
                      "tasks go to the others", file=sys.stderr, flush=True)
        self.workers.update({a: str(w.get("name")) for a, w in info.items()})
        lost = [(a, f"worker {a} ({w.get('name')}) sent no heartbeat for {now_wall - w['last_seen']:.0f} s "
                    f"(stopped, hung or cut off; limit {self.stall_s:g} s): taken out of the cluster")
                for a, w in info.items() if now_wall - w.get("last_seen", now_wall) > self.stall_s]
        if info:
            self.no_worker_since = None
        elif self.no_worker_since is None:
            self.no_worker_since = now
        no_worker = None
        if self.no_worker_since is not None and now - self.no_worker_since > self.stall_s:
            no_worker = (f"no Dask worker in the cluster for {now - self.no_worker_since:.0f} s (limit "
                         f"{self.stall_s:g} s; start workers: dask worker ADDRESS --nthreads 1)"
                         + self.left_message())
        processing = self.client.processing()
        seen = {}
        for address, ks in processing.items():
            for k in ks:
                if k in keys:
                    w, t = self.since.get(k, (address, now))
                    seen[k] = (address, t if w == address else now)
        self.since = seen
        stalled = [(k, f"task ran {now - t:.0f} s on worker {w} without finishing (limit {self.task_limit_s:g} s: "
                       "campaign.timeout_s plus the stall limit)")
                   for k, (w, t) in seen.items() if now - t > self.task_limit_s]
        return lost, stalled, no_worker


def _execute(c: Campaign, out: Path, pending: list[Point], *, scheduler: str | None, workers: int | None,
             already: int, failed_already: int, total: int, progress_every: int, stall_s: float) -> dict:
    """Runs ``pending``; returns {"code": 0 | 130, "left": [point ids left after infrastructure errors]}."""
    import warnings

    from distributed import Client, LocalCluster, wait

    # The scheduler's HTTP server (health, metrics; localhost) moves to a free port when 8787 is taken.
    warnings.filterwarnings("ignore", message=r"Port \d+ is already in use")

    old_term = signal.signal(signal.SIGTERM, _on_sigterm)
    cluster = client = None
    progress = Progress(total=total, already=already, failed_already=failed_already, every=progress_every,
                        label=f"campaign {c.name}")
    active: dict = {}  # future -> point
    left: list[str] = []
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout=30)
            except (OSError, TimeoutError, ValueError) as exc:
                raise CampaignError(scheduler, "--scheduler", f"cannot connect to the Dask scheduler ({exc})") from None
        else:
            n = workers or os.cpu_count() or 1
            # The worker processes start with SIGINT ignored (inherited): a Ctrl-C on the terminal
            # stops this runner (and the running hil_bench, which handle it), not the workers mid-task.
            old_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                       host="127.0.0.1", silence_logs=logging.ERROR)
            finally:
                signal.signal(signal.SIGINT, old_int)
            client = Client(cluster)
        try:
            client.wait_for_workers(1, timeout=120)
        except TimeoutError:
            raise CampaignError(scheduler or "LocalCluster", "workers", "no Dask worker joined within 120 s "
                                                                       "(start workers: dask worker ADDRESS --nthreads 1)") from None
        resources = _resources(client, scheduler)
        check_workers(client, out, needs_generator=any(p.model.key != "base" for p in pending))

        run_point, build_model = ship(worker.run_point), ship(worker.build_model)
        session = uuid.uuid4().hex[:8]
        model_futures: dict = {}
        attempts: dict[str, list[dict]] = {p.id: [] for p in pending}
        task_of = {p.id: _task(c, out, p) for p in pending}
        submitted: dict[str, float] = {}
        removed: set[str] = set()

        def model_future(p: Point):
            key = p.model.key
            if key == "base":
                return None
            f = model_futures.get(key)
            if f is None or f.status in ("error", "cancelled", "lost"):
                f = client.submit(build_model, _model_spec(c, out, p), key=f"model-{key}-{session}-{uuid.uuid4().hex[:6]}",
                                  pure=False, priority=10, resources=resources)
                model_futures[key] = f
            return f

        def submit(p: Point):
            f = client.submit(run_point, task_of[p.id], model_future(p),
                              key=f"point-{p.id}-{session}-{len(attempts[p.id])}", pure=False,
                              resources=resources, priority=-p.index)
            active[f] = p
            submitted[f.key] = time.time()

        def infrastructure_error(p: Point, key: str, line: str, full: str | None = None):
            attempts[p.id].append({"task": key, "error": line, "full": full or line})
            if len(attempts[p.id]) < ATTEMPTS:
                submit(p)
                return
            rec = _infra_record(task_of[p.id], attempts[p.id])
            worker.write_json_atomic(_errors_dir(out) / f"{p.id}.json", rec)
            left.append(p.id)
            print(f"{p.id}: left not done: {rec['error']} (full error: {_errors_dir(out) / (p.id + '.json')})",
                  file=sys.stderr, flush=True)

        for p in pending:
            submit(p)
        timeout_s = max(c.timeout_s, 1.0)
        # A point task runs at most timeout_s (hil_bench is killed then); its model build as long again.
        watch = _Watch(client, stall_s=stall_s, task_limit_s=2 * timeout_s + stall_s, label=f"campaign {c.name}")
        watch.workers = {a: str(w.get("name")) for a, w in client.scheduler_info(n_workers=-1)["workers"].items()}
        progress.t0 = progress.clock()  # the rate counts from here, not from the cluster's start-up
        last_check = 0.0
        while active:
            try:
                done, _ = wait(list(active), timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            for f in done:
                p = active.pop(f)
                try:
                    # The record is held by the worker that ran the task: one that stopped answering
                    # right after it would block a plain result() for ever.
                    rec = f.result(timeout=stall_s)
                except KeyboardInterrupt:
                    raise
                except TimeoutError:
                    rec = _written_since(Path(task_of[p.id]["point_file"]), submitted[f.key])
                    if rec is None:
                        infrastructure_error(p, f.key, f"the task finished on a worker that no longer answers "
                                                       f"(no result in {stall_s:g} s, no point file)")
                        continue
                except Exception as exc:  # the task never ran hil_bench: not a result of the point
                    infrastructure_error(p, f.key, *_exception_texts(exc))
                    continue
                if rec["status"] != "interrupted":
                    (_errors_dir(out) / f"{p.id}.json").unlink(missing_ok=True)
                progress.update(rec["status"])
            if not active:
                break
            if time.monotonic() - last_check < POLL_S:
                continue
            last_check = time.monotonic()
            lost, stalled, no_worker = watch.check({f.key for f in active})
            for address, why in lost:
                if address not in removed:
                    print(f"campaign {c.name}: {why}", file=sys.stderr, flush=True)
                    removed.add(address)
                try:
                    client.run_on_scheduler(ship(worker.remove_worker), address)
                except Exception as exc:
                    print(f"campaign {c.name}: cannot take {address} out of the cluster: {exc!r}", file=sys.stderr)
            by_key = {f.key: f for f in active}
            for key, why in stalled:
                f = by_key[key]
                p = active.pop(f)
                f.cancel()
                print(f"campaign {c.name}: {p.id}: {why}", file=sys.stderr, flush=True)
                infrastructure_error(p, key, f"stalled: {why}")
            if no_worker:
                print(f"campaign {c.name}: {no_worker}: {len(active)} points left", file=sys.stderr, flush=True)
                for f, p in list(active.items()):
                    f.cancel()
                    attempts[p.id].append({"task": f.key, "error": no_worker, "full": no_worker})
                    rec = _infra_record(task_of[p.id], attempts[p.id])
                    worker.write_json_atomic(_errors_dir(out) / f"{p.id}.json", rec)
                    left.append(p.id)
                active.clear()
        progress.close()
        return {"code": 0, "left": left}
    except KeyboardInterrupt:
        progress.close()
        if client is not None:
            with contextlib.suppress(Exception):
                client.cancel(list(active))
        return {"code": 130, "left": left}
    finally:
        signal.signal(signal.SIGTERM, old_term)
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=10)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=10)


def _resources(client, scheduler: str | None) -> dict | None:
    if not scheduler:
        return None  # our LocalCluster: one thread per worker
    info = client.scheduler_info(n_workers=-1)["workers"]
    if info and all((w.get("resources") or {}).get("hil_bench", 0) >= 1 for w in info.values()):
        return {"hil_bench": 1}
    threads = {w.get("nthreads", 1) for w in info.values()}
    if any(t > 1 for t in threads):
        print(f"note: workers of {scheduler} run up to {max(threads)} threads and do not all offer the resource "
              "hil_bench: several hil_bench may run at once on one worker (start workers with --nthreads 1, or "
              "--resources hil_bench=1)", file=sys.stderr)
    return None


def check_workers(client, out: Path, needs_generator: bool = False) -> None:
    """Every worker sees the output folder (writable points/), the same hil_bench and model as this
    machine (fingerprints), and for model builds this Python and checkout; else one line naming
    the worker and what it lacks (CampaignError)."""
    points = str(out / "points")
    hashed = [str(out / "bin" / "hil_bench"), str(out / "model")]
    paths = [points, *hashed] + ([sys.executable, str(ROOT)] if needs_generator else [])
    here = {p: worker.fingerprint(p) for p in hashed}
    try:
        seen = client.run(ship(worker.inspect_worker), paths, hashed)
    except Exception as exc:  # noqa: BLE001 - any failure of the check is the cluster's
        line = " ".join(str(exc).split()) or type(exc).__name__
        raise CampaignError("cluster", "workers", f"the check of the workers failed ({type(exc).__name__}: {line}): "
                                                  "are the scheduler and the workers running the same Python and "
                                                  "dask versions as this machine?") from None
    for address, w in sorted(seen.items()):
        where = f"{address} (host {w['host']})"
        if w["missing"]:
            raise CampaignError(where, "worker", f"cannot see {w['missing'][0]}: every worker needs the output folder, "
                                                 "hil_bench and the model at the same paths as this machine (a shared "
                                                 "folder; docs/campaigns.md)")
        if not w["writable"]:
            raise CampaignError(where, "worker", f"cannot write {points}: the workers write the point files there "
                                                 "(mount the shared folder read-write)")
        for p in hashed:
            if w["hashes"].get(p) != here[p]:
                raise CampaignError(where, "worker", f"sees another {p} (fingerprint {w['hashes'].get(p, '')[:12]}, "
                                                     f"here {here[p][:12]}): the shared folder is not the same on it")


def load_output_campaign(out: Path) -> Campaign:
    """The campaign of an output folder (its copy), with the folder's snapshots as paths."""
    out = out.resolve()
    if not (out / "plan.json").is_file() or not (out / "campaign.toml").is_file():
        raise CampaignError(out, "<folder>", "not a campaign output folder (no plan.json; run python -m campaign run "
                                             "CAMPAIGN.toml --out DIR first)")
    c = load_campaign(out / "campaign.toml", hil_bench=out / "bin" / "hil_bench", model=out / "model",
                      config_dir=out / "config")
    c.name = json.loads((out / "plan.json").read_text()).get("campaign", c.name)  # not the copy's file name
    return c
