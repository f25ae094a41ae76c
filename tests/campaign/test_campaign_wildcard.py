"""A ``*`` in a collected key (marker ``unit``; ctest campaign.wildcard, registered in tests/sweep):
``frequency_response.*.peak_db`` becomes one column per bearing axis when the campaign is read,
named ``peak_db_bearing_a_x`` ...; malformed wildcards are one line; a stand-in hil_bench's sweep
report is collected by the worker (and a report without an axis fails naming the axes it has); the
table has the columns; campaigns/stability_margin_map.toml loads. No hil_bench, no cluster."""
from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from campaign.plan import make_points  # noqa: E402
from campaign.spec import CampaignError, load_campaign, point_count  # noqa: E402
from campaign.table import rebuild  # noqa: E402
from campaign.worker import run_point, write_json_atomic  # noqa: E402

pytestmark = pytest.mark.unit

AXES = ["bearing_a_x", "bearing_a_y", "bearing_b_x", "bearing_b_y"]

SWEEP = """
[campaign]
scenario = "sweep"
collect = ["stable", "frequency_response.*.peak_db", "frequency_response.*.zone",
           {{ name = "at", key = "frequency_response.*.peak_hz" }}]
{extra}
[options]
sweep_periods = 4
sweep_period_samples = 1024
lanes = 4
[axes.speed]
values = [0, 3000]
"""


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


def test_wildcard_columns_are_known_when_read(tmp_path):
    c = load_campaign(write(tmp_path, SWEEP.format(extra='pass = "peak_db_bearing_a_x < 12.04 and zone_bearing_b_y != \\"D\\""')))
    names = [f.name for f in c.collect]
    assert names == (["stable"] + [f"peak_db_{a}" for a in AXES] + [f"zone_{a}" for a in AXES]
                     + [f"at_{a}" for a in AXES])
    assert c.collect[1].key == "frequency_response.bearing_a_x.peak_db"
    assert c.collect[-1].key == "frequency_response.bearing_b_y.peak_hz"
    pts = make_points(c)
    assert "--sweep-periods" in pts[0].args and "--lanes" in pts[0].args


@pytest.mark.parametrize("collect,fragment", [
    ('["frequency_response.*.*"]', "at most one * in a key"),
    ('["*.peak_db"]', "'the top level' is not one"),
    ('["sweep.*"]', "'sweep' is not one"),
    ('["frequency_response.bearing*.peak_db"]', "a * for a whole segment"),
    ('[{ name = "p*", key = "frequency_response.*.peak_db" }]', "one without *"),
    ('["frequency_response.*.peak_db", { name = "peak_db", key = "frequency_response.*.peak_db" }]',
     "'peak_db_bearing_a_x' is collected twice"),
])
def test_malformed_wildcards_are_one_line(tmp_path, collect, fragment):
    text = SWEEP.replace(SWEEP[SWEEP.index("collect"):SWEEP.index("{extra}")], f"collect = {collect}\n")
    with pytest.raises(CampaignError) as exc:
        load_campaign(write(tmp_path, text.replace("{extra}", "").replace("{{", "{").replace("}}", "}")))
    msg = str(exc.value)
    print(msg)
    assert fragment in msg and "\n" not in msg and "collect[" in msg


STAND_IN = """#!{python}
import json, sys
report = sys.argv[sys.argv.index("--report") + 1]
axes = {axes!r}
fr = {{a: {{"peak_db": 6.0 + i, "peak_hz": 370.0 + i, "zone": "AB"[i % 2], "frequencies": [10.0]}}
      for i, a in enumerate(axes)}}
json.dump({{"status": "ok", "error": None, "stable": True, "scenario": "sweep", "frequency_response": fr}},
          open(report, "w"))
"""


def run_stand_in(tmp_path: Path, c, axes) -> dict:
    exe = tmp_path / "bench_sweep"
    exe.write_text(STAND_IN.format(python=sys.executable, axes=axes))
    exe.chmod(0o755)
    report = tmp_path / "reports" / "p000000.json"
    report.parent.mkdir(exist_ok=True)
    argv = [str(exe), "--scenario", "sweep", "--report", str(report)]
    task = {"argv": argv, "report": str(report), "point_file": str(tmp_path / "points" / "p000000.json"),
            "timeout_s": 30.0, "collect": [[f.name, f.key] for f in c.collect], "cwd": str(tmp_path),
            "record": {"id": "p000000", "index": 0, "fingerprint": "f", "axes": {"speed": 0}, "seed": 1,
                       "command": argv}}
    return run_point(task, None)


def test_worker_collects_every_axis_and_names_what_is_missing(tmp_path):
    c = load_campaign(write(tmp_path, SWEEP.format(extra="")))
    rec = run_stand_in(tmp_path, c, AXES)
    assert rec["status"] == "ok", rec["error"]
    assert rec["figures"]["peak_db_bearing_b_x"] == 8.0 and rec["figures"]["zone_bearing_a_y"] == "B"
    assert rec["figures"]["at_bearing_a_x"] == 370.0
    rec = run_stand_in(tmp_path, c, AXES[:2])
    print(rec["error"])
    assert rec["status"] == "failed"
    assert rec["error"] == ("the report has no key frequency_response.bearing_b_x.peak_db (frequency_response has "
                            "bearing_a_x, bearing_a_y; check campaign.collect)")


def test_table_has_the_wildcard_columns(tmp_path):
    c = load_campaign(write(tmp_path, SWEEP.format(extra='pass = "peak_db_bearing_a_x < 7.5"')))
    pts = make_points(c)
    out = tmp_path / "out"
    write_json_atomic(out / "plan.json", {"points": [p.record() for p in pts]})
    for p in pts:
        figs = {"stable": True}
        for i, a in enumerate(AXES):
            figs.update({f"peak_db_{a}": 6.0 + p.axes["speed"] / 1000 + i, f"zone_{a}": "A", f"at_{a}": 372.0})
        write_json_atomic(out / "points" / f"{p.id}.json",
                          dict(p.record(), status="ok", error=None, exit_code=0, elapsed_s=0.1, figures=figs))
    rebuild(c, out)
    table = list(csv.DictReader(io.StringIO((out / "table.csv").read_text())))
    assert [r["peak_db_bearing_a_x"] for r in table] == [repr(6.0), repr(9.0)]
    assert [r["zone_bearing_b_y"] for r in table] == ["A", "A"]
    assert [r["pass"] for r in table] == ["true", "false"]


def test_stability_margin_map_campaign_loads():
    c = load_campaign(ROOT / "campaigns" / "stability_margin_map.toml")
    names = [f.name for f in c.collect]
    assert c.scenario == "sweep"
    assert all(f"peak_db_{a}" in names and f"zone_{a}" in names for a in AXES)
    assert [a.name for a in c.axes][:1] == ["speed"]
    assert point_count(c) == 18
    print(f"{c.name}: {point_count(c)} points, columns {', '.join(names)}")


def test_stability_margin_map_passes_only_stable_points():
    """The map's pass rule reads `stable` as well as the zones: an unstable run's sweep can still
    report zones (its peaks are of a diverging loop), and such a point must not pass."""
    c = load_campaign(ROOT / "campaigns" / "stability_margin_map.toml")
    figures = {"stable": True, **{f"zone_{a}": "A" for a in AXES}}
    assert c.criteria.evaluate(figures) is True
    assert c.criteria.evaluate(dict(figures, stable=False)) is False
    assert c.criteria.evaluate(dict(figures, zone_bearing_b_y="C")) is False
