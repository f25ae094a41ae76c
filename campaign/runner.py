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
import hashlib
import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

from campaign import worker
from campaign.plan import PLANT_FILES, Point, make_points
from campaign.progress import Progress
from campaign.spec import ROOT, Campaign, CampaignError, load_campaign
from campaign.table import load_points, rebuild


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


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
                "hil_bench": {"source": str(c.hil_bench), "sha256": _sha256(c.hil_bench)},
                "model": {"source": str(c.model)},
                "config_dir": {"source": str(c.config_dir)} if c.config_axes else None}
    else:
        src = Path(meta["hil_bench"]["source"])
        if src.is_file() and _sha256(src) != meta["hil_bench"]["sha256"]:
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
    for folder in (out, out / "points", out / "reports", out / "models"):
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
                 retry_failed: bool = False, progress_every: int = 10, plots: bool = True) -> int:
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
        finished = {k for k, r in done.items() if k in by_id and r.get("fingerprint") == by_id[k].fingerprint
                    and (r["status"] == "ok" or not retry_failed)}
        pending = [p for p in points if p.id not in finished]
        failed_before = sum(done[k]["status"] == "failed" for k in finished)
        print(f"campaign {c.name}: {len(points)} points, {len(finished)} already done, {len(pending)} to run "
              f"(output {out})", file=sys.stderr, flush=True)
        code = 0
        if pending:
            code = _execute(c, out, pending, scheduler=scheduler, workers=workers, already=len(finished),
                            failed_already=failed_before, total=len(points), progress_every=progress_every)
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
            print(f"{summary['points']['pending']} points were not finished (stopped runs); run the same command "
                  "again to finish them", file=sys.stderr)
            code = code or 1
        return code


def _execute(c: Campaign, out: Path, pending: list[Point], *, scheduler: str | None, workers: int | None,
             already: int, failed_already: int, total: int, progress_every: int) -> int:
    import warnings

    import cloudpickle
    from distributed import Client, LocalCluster, as_completed

    # The scheduler's HTTP server (health, metrics; localhost) moves to a free port when 8787 is taken.
    warnings.filterwarnings("ignore", message=r"Port \d+ is already in use")

    # The worker functions travel by value: the workers need no copy of this package.
    cloudpickle.register_pickle_by_value(worker)
    old_term = signal.signal(signal.SIGTERM, _on_sigterm)
    cluster = client = None
    progress = Progress(total=total, already=already, failed_already=failed_already, every=progress_every,
                        label=f"campaign {c.name}")
    futures = []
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
        _check_paths(client, [str(out / "bin" / "hil_bench"), str(out / "model"), str(out / "points"), sys.executable])

        session = uuid.uuid4().hex[:8]
        model_futures = {}
        point_of: dict[str, Point] = {}
        for p in pending:
            key = p.model.key
            if key != "base" and key not in model_futures:
                model_futures[key] = client.submit(worker.build_model, _model_spec(c, out, p), key=f"model-{key}-{session}",
                                                   pure=False, priority=10, resources=resources)
        for p in pending:
            mf = model_futures.get(p.model.key)
            f = client.submit(worker.run_point, _task(c, out, p), mf, key=f"point-{p.id}-{session}", pure=False,
                              resources=resources, priority=-p.index)
            futures.append(f)
            point_of[f.key] = p
        progress.t0 = progress.clock()  # the rate counts from here, not from the cluster's start-up
        for f in as_completed(futures):
            p = point_of[f.key]
            try:
                rec = f.result()
                status = rec["status"]
            except KeyboardInterrupt:
                raise
            except Exception as exc:  # the task itself broke (e.g. its worker died): the point failed
                status = "failed"
                task = _task(c, out, p)
                rec = dict(task["record"], status="failed", figures={}, exit_code=None, elapsed_s=None,
                           error=f"task error on the Dask worker: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
                worker.write_json_atomic(Path(task["point_file"]), rec)
            progress.update(status)
        progress.close()
        return 0
    except KeyboardInterrupt:
        progress.close()
        if client is not None:
            with contextlib.suppress(Exception):
                client.cancel(futures)
        return 130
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


def _check_paths(client, paths: list[str]) -> None:
    missing = client.run(worker.check_paths, paths)
    for address, lost in sorted(missing.items()):
        if lost:
            raise CampaignError(address, "worker", f"cannot see {lost[0]}: the workers need the same paths as this "
                                                   "machine (a shared folder)")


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
