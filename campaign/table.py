"""The campaign's table and summary, rebuilt from the point files at any time.

``table.csv``: one row per planned point (finished or not) — ``point``, ``index``, the axes,
``sample`` / ``replicate`` (when the campaign has them), ``seed``, the collected figures, ``pass``,
``status`` (ok | failed | pending), ``error`` (of a pending point: the infrastructure error that left
it not done, from ``errors/<id>.json``), ``exit_code``, ``elapsed_s``, ``model_key``.
``summary.json`` / ``summary.txt``: counts, the worst case overall and per axis value, the
stability boundary along each numeric axis, the failed points with their errors.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import uuid
from pathlib import Path
from typing import Any

from campaign.spec import Campaign


def load_points(out: Path) -> dict[str, dict]:
    """The point files of ``out/points`` by point id (unreadable ones are skipped: not finished)."""
    found: dict[str, dict] = {}
    folder = out / "points"
    if not folder.is_dir():
        return found
    for p in folder.glob("p*.json"):
        try:
            rec = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(rec, dict) and rec.get("id") == p.stem and rec.get("status") in ("ok", "failed"):
            found[p.stem] = rec
    return found


def load_errors(out: Path) -> dict[str, dict]:
    """Infrastructure errors of points left not done (``errors/<id>.json``, written by the runner)."""
    found: dict[str, dict] = {}
    folder = out / "errors"
    for p in sorted(folder.glob("p*.json")) if folder.is_dir() else []:
        try:
            rec = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(rec, dict) and rec.get("id") == p.stem:
            found[p.stem] = rec
    return found


def _figure_value(rec: dict, out: Path, name: str, key: str) -> Any:
    figs = rec.get("figures") or {}
    if name in figs:
        return figs[name]
    # A figure added to collect after the point ran: read it from the point's saved report.
    report = out / "reports" / f"{rec['id']}.json"
    try:
        node = json.loads(report.read_text())
        for part in key.split("."):
            node = node[part]
        return node if not isinstance(node, (dict, list)) else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def build_rows(c: Campaign, plan: list[dict], records: dict[str, dict], out: Path) -> list[dict]:
    rows = []
    errors = load_errors(out)
    for p in plan:
        rec = records.get(p["id"])
        if rec is not None and rec.get("fingerprint") != p["fingerprint"]:
            rec = None
        row: dict[str, Any] = {"point": p["id"], "index": p["index"]}
        row.update(p["axes"])
        if c.samples:
            row["sample"] = p["sample"]
        if c.replicates > 1:
            row["replicate"] = p["replicate"]
        row["seed"] = p["seed"]
        ok = rec is not None and rec["status"] == "ok"
        for f in c.collect:
            row[f.name] = _figure_value(rec, out, f.name, f.key) if ok else None
        env = dict(row)
        row["pass"] = c.criteria.evaluate(env) if (ok and c.criteria) else None
        row["_unstable"] = c.unstable.evaluate(env) if (ok and c.unstable) else None
        row["status"] = rec["status"] if rec else "pending"
        left = errors.get(p["id"]) if rec is None else None
        if left is not None and left.get("fingerprint") != p["fingerprint"]:
            left = None
        row["error"] = rec.get("error") if rec else (left or {}).get("error")
        row["exit_code"] = rec.get("exit_code") if rec else None
        row["elapsed_s"] = rec.get("elapsed_s") if rec else None
        row["model_key"] = rec.get("model_key", p["model_key"]) if rec else p["model_key"]
        rows.append(row)
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_atomic(path: Path, text: str) -> None:
    tmp = path.parent / f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"
    tmp.write_text(text)
    os.replace(tmp, path)


def table_csv(rows: list[dict]) -> str:
    if not rows:
        return ""
    columns = [k for k in rows[0] if not k.startswith("_")]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell(r[k]) for k in columns])
    return buf.getvalue()


def _numeric(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _verdict(row: dict) -> bool | None:
    """Pass of a finished point: the criteria if any, else 'not unstable', else ran ok."""
    if row["status"] != "ok":
        return None
    if row["pass"] is not None:
        return row["pass"]
    if row["_unstable"] is not None:
        return not row["_unstable"]
    return True


def _worst(rows: list[dict], figure: str | None, worst_is: str, axes: list[str]) -> dict | None:
    cands = [r for r in rows if r["status"] == "ok" and _numeric(r.get(figure))] if figure else []
    if not cands:
        return None
    pick = (max if worst_is == "max" else min)(cands, key=lambda r: (r[figure], -r["index"]))
    return {"point": pick["point"], "value": pick[figure], "axes": {a: pick[a] for a in axes}, "seed": pick["seed"]}


def summarise(c: Campaign, rows: list[dict]) -> dict:
    axes = [a.name for a in c.axes]
    extra = (["sample"] if c.samples else []) + (["replicate"] if c.replicates > 1 else [])
    ok = [r for r in rows if r["status"] == "ok"]
    failed = [r for r in rows if r["status"] == "failed"]
    passed = [r for r in ok if _verdict(r) is True]
    numeric_figures = [f.name for f in c.collect if any(_numeric(r.get(f.name)) for r in ok)]

    def counts(group: list[dict]) -> dict:
        g_ok = [r for r in group if r["status"] == "ok"]
        return {"points": len(group), "ok": len(g_ok), "failed": sum(r["status"] == "failed" for r in group),
                "pending": sum(r["status"] == "pending" for r in group),
                "passed": sum(_verdict(r) is True for r in g_ok),
                "not_passed": sum(_verdict(r) is False for r in g_ok),
                "unstable": sum(r["_unstable"] is True for r in g_ok)}

    per_axis: dict[str, Any] = {}
    for a in c.axes:
        if a.random:
            vals = [r[a.name] for r in rows]
            per_axis[a.name] = {
                "random": a.draw[0], "parameters": list(a.draw[1:]), "draws": c.samples,
                "min": min(vals), "max": max(vals),
                "not_passed_at": sorted({r[a.name] for r in ok if _verdict(r) is False}),
                "worst": _worst(rows, c.worst, c.worst_is, axes + extra)}
            continue
        entries = []
        for v in a.values:
            group = [r for r in rows if r[a.name] == v and type(r[a.name]) is type(v)]
            e = {"value": v, **counts(group), "worst": _worst(group, c.worst, c.worst_is, axes + extra)}
            figs = {}
            for f in numeric_figures:
                xs = [r[f] for r in group if r["status"] == "ok" and _numeric(r.get(f))]
                if xs:
                    figs[f] = {"min": min(xs), "max": max(xs), "mean": sum(xs) / len(xs)}
            e["figures"] = figs
            entries.append(e)
        per_axis[a.name] = entries

    boundary: dict[str, Any] = {}
    if c.unstable is not None:
        for name in c.boundary_axes:
            others = [x for x in axes if x != name] + extra
            groups: dict[str, list[dict]] = {}
            keys: dict[str, dict] = {}
            for r in rows:
                k = json.dumps([r[x] for x in others])
                groups.setdefault(k, []).append(r)
                keys[k] = {x: r[x] for x in others}
            lines = []
            for k, group in groups.items():
                tested = sorted((r for r in group if r["status"] == "ok"), key=lambda r: r[name])
                first = next((r for r in tested if r["_unstable"] is True), None)
                entry: dict[str, Any] = {"others": keys[k], "tested": len(tested),
                                         "failed": sum(r["status"] == "failed" for r in group),
                                         "pending": sum(r["status"] == "pending" for r in group)}
                if first is None:
                    entry.update(first_unstable=None, point=None,
                                 stable_up_to=tested[-1][name] if tested else None)
                else:
                    below = [r for r in tested if r[name] < first[name] and r["_unstable"] is False]
                    entry.update(first_unstable=first[name], point=first["point"],
                                 last_stable_below=below[-1][name] if below else None)
                lines.append(entry)
            boundary[name] = lines

    return {
        "campaign": c.name, "scenario": c.scenario,
        "points": {"planned": len(rows), "done": len(ok) + len(failed), "ok": len(ok), "failed": len(failed),
                   "pending": len(rows) - len(ok) - len(failed), "passed": len(passed),
                   "not_passed": sum(_verdict(r) is False for r in ok)},
        "criteria": c.criteria.source if c.criteria else None,
        "unstable": c.unstable.source if c.unstable else None,
        "worst_figure": c.worst, "worst_is": c.worst_is,
        "worst": _worst(rows, c.worst, c.worst_is, axes + extra),
        "per_axis": per_axis,
        "boundary": boundary,
        "failures": [{"point": r["point"], "axes": {a: r[a] for a in axes + extra}, "error": r["error"]}
                     for r in failed],
    }


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def _where(d: dict) -> str:
    return ", ".join(f"{k}={_fmt(v)}" for k, v in d.items()) or "-"


def summary_text(s: dict) -> str:
    p = s["points"]
    out = [f"campaign {s['campaign']} (scenario {s['scenario']}): {p['planned']} points, {p['done']} done "
           f"({p['ok']} ok, {p['failed']} failed), {p['pending']} pending"]
    if s["criteria"]:
        out.append(f"  pass ({s['criteria']}): {p['passed']} passed, {p['not_passed']} not passed")
    elif s["unstable"]:
        out.append(f"  stable: {p['passed']}, unstable: {p['not_passed']} (unstable: {s['unstable']})")
    w = s["worst"]
    if w:
        out.append(f"  worst {s['worst_figure']} ({s['worst_is']}): {_fmt(w['value'])} at {w['point']} ({_where(w['axes'])})")
    for axis, entries in s["per_axis"].items():
        if isinstance(entries, dict):
            ww = entries["worst"]
            out.append(f"  {axis}: {entries['random']}{entries['parameters']}, {entries['draws']} draws in "
                       f"[{_fmt(entries['min'])}, {_fmt(entries['max'])}]"
                       + (f"; not passed at {', '.join(_fmt(v) for v in entries['not_passed_at'])}" if entries['not_passed_at'] else ""))
            continue
        out.append(f"  per {axis}:")
        for e in entries:
            line = (f"    {axis} = {_fmt(e['value'])}: {e['ok']}/{e['points']} ok, {e['passed']} passed"
                    + (f", {e['failed']} failed" if e["failed"] else "")
                    + (f", {e['pending']} pending" if e["pending"] else ""))
            if e["worst"]:
                line += f"; worst {s['worst_figure']} {_fmt(e['worst']['value'])} ({e['worst']['point']})"
            out.append(line)
    if s["boundary"]:
        out.append(f"  stability boundary (unstable: {s['unstable']}; every line in summary.json):")
        for axis, lines in s["boundary"].items():
            # The same outcome along the axis for several combinations of the others: one line.
            outcomes: dict[tuple, list[dict]] = {}
            for b in lines:
                if b["first_unstable"] is None:
                    key = (1, b["stable_up_to"] is None, b["stable_up_to"] or 0, None)
                else:
                    key = (0, b["first_unstable"], b["last_stable_below"] is None, b["last_stable_below"] or 0)
                outcomes.setdefault(key, []).append(b)
            for key in sorted(outcomes, key=lambda k: tuple(str(x) if x is None else x for x in k)):
                group = outcomes[key]
                b = group[0]
                if b["first_unstable"] is None:
                    what = (f"stable up to {_fmt(b['stable_up_to'])}" if b["stable_up_to"] is not None
                            else "no finished point")
                else:
                    what = f"first unstable at {_fmt(b['first_unstable'])}"
                    what += (f", last stable {_fmt(b['last_stable_below'])}" if b["last_stable_below"] is not None
                             else ", none stable below")
                where = "; ".join(_where(g["others"]) for g in group[:3]) + ("; ..." if len(group) > 3 else "")
                out.append(f"    {axis}: {what} — {len(group)} of {len(lines)} lines [{where}]")
    if s["failures"]:
        out.append(f"  failed points ({len(s['failures'])}):")
        for f in s["failures"][:50]:
            out.append(f"    {f['point']} ({_where(f['axes'])}): {f['error']}")
        if len(s["failures"]) > 50:
            out.append(f"    ... and {len(s['failures']) - 50} more (summary.json)")
    return "\n".join(out) + "\n"


def rebuild(c: Campaign, out: Path) -> tuple[list[dict], dict]:
    """Rebuilds table.csv, summary.json and summary.txt in ``out`` from its plan and point files."""
    plan = json.loads((out / "plan.json").read_text())["points"]
    rows = build_rows(c, plan, load_points(out), out)
    s = summarise(c, rows)
    write_atomic(out / "table.csv", table_csv(rows))
    write_atomic(out / "summary.json", json.dumps(s, indent=1) + "\n")
    write_atomic(out / "summary.txt", summary_text(s))
    return rows, s
