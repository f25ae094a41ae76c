"""Campaign files, points, seeds, draws, model variants, expressions, table and summary — without
hil_bench (marker ``unit``). The runs against the real hil_bench are in test_campaign_run.py."""
from __future__ import annotations

import csv
import doctest
import importlib
import io
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from campaign import plan as plan_mod  # noqa: E402
from campaign.expr import Expression, ExpressionError  # noqa: E402
from campaign.plan import derive_seed, make_points  # noqa: E402
from campaign.progress import Progress  # noqa: E402
from campaign.spec import CampaignError, load_campaign  # noqa: E402
from campaign.table import rebuild  # noqa: E402
from campaign.tomledit import KeyPathError, dumps, get_path, set_path  # noqa: E402
from campaign.worker import write_json_atomic  # noqa: E402

pytestmark = pytest.mark.unit

BASE = """
[campaign]
scenario = "disturbance"
seed = 7
[options]
duration = 0.02
[axes.speed]
values = [0, 3000]
"""


def write(tmp_path: Path, text: str, name: str = "c.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def fake_model(tmp_path: Path) -> Path:
    """A model folder with the one file planning reads (the nominal rotor calibration)."""
    m = tmp_path / "model"
    m.mkdir(exist_ok=True)
    (m / "rotor.json").write_text(json.dumps({"parameters": {
        "core_diameter_mm": 56.25, "neck_diameter_mm": 44.5, "coupling_mass_kg": 3.5,
        "coupling_ip_kgm2": 0.0097, "coupling_id_kgm2": 0.0068}}))
    (m / "plant.json").write_text("{}")
    return m


# ---- malformed campaigns: one line naming the field and the problem ----------------------------

MALFORMED = [
    ("no [campaign]", "[axes.speed]\nvalues = [0]\n", "campaign: missing table [campaign]"),
    ("missing scenario", "[campaign]\nseed = 1\n[axes.speed]\nvalues = [0]\n", "campaign.scenario: missing"),
    ("unknown axis", BASE + "[axes.sped]\nvalues = [1]\n", "axes.sped: unknown axis"),
    ("no axes", "[campaign]\nscenario = \"step\"\n", "axes: missing"),
    ("bad value type", BASE.replace("[0, 3000]", "[0, \"fast\"]"), "axes.speed.values[1]: must be a finite number"),
    ("two sources", BASE + "linspace = [0, 1, 3]\n", "give exactly one of"),
    ("linspace count", BASE.replace("values = [0, 3000]", "linspace = [0, 6000, 0]"), "count must be a positive integer"),
    ("uniform order", BASE.replace("values = [0, 3000]", "uniform = [5, 1]"), "needs lo < hi"),
    ("normal std", BASE.replace("values = [0, 3000]", "normal = [1, 0]"), "needs std > 0"),
    ("random needs samples", BASE.replace("values = [0, 3000]", "uniform = [0, 1]"), "campaign.samples: missing"),
    ("bad choice", BASE + "[axes.compensation]\nvalues = [\"maybe\"]\n", "must be one of on, off"),
    ("negative duration", BASE.replace("duration = 0.02", "duration = -1"), "options.duration: must be positive"),
    ("option twice", BASE.replace("duration = 0.02", "speed = 5"), "options.speed: is also an axis"),
    ("unknown option", BASE.replace("duration = 0.02", "durration = 0.02"), "options.durration: unknown key"),
    ("unknown table", BASE + "[extra]\na = 1\n", "extra: unknown key"),
    ("fixed replicates", BASE + "[seeds]\npolicy = \"fixed\"\nvalue = 3\nreplicates = 2\n", "seeds.replicates"),
    ("fixed needs value", BASE + "[seeds]\npolicy = \"fixed\"\n", "seeds.value: missing"),
    ("bad policy", BASE + "[seeds]\npolicy = \"random\"\n", "seeds.policy: must be one of"),
    ("seed axis and policy", BASE + "[axes.seed]\nvalues = [1, 2]\n[seeds]\npolicy = \"fixed\"\nvalue = 1\n",
     "seeds: the seeds are an axis"),
    ("unknown figure in pass", BASE.replace("seed = 7", "seed = 7\npass = \"stabel == true\""),
     "campaign.pass: unknown name stabel"),
    ("bad expression", BASE.replace("seed = 7", "seed = 7\npass = \"__import__('os')\""), "campaign.pass:"),
    ("syntax", BASE.replace("seed = 7", "seed = 7\npass = \"stable ==\""), "campaign.pass: not a valid expression"),
    ("config key", BASE + "[axes.al]\nconfig = \"rotor.toml\"\nkey = \"materials.aluminum.youngs_modulus_gpa\"\nvalues = [1.1]\n",
     "axes.al.key: rotor.toml:"),
    ("config file", BASE + "[axes.al]\nconfig = \"motor.toml\"\nkey = \"a\"\nvalues = [1.1]\n", "axes.al.config: no motor.toml"),
    ("scale a string", BASE + "[axes.it]\nconfig = \"actuator.toml\"\nkey = \"magnetic.iron_model\"\nvalues = [1.1]\n",
     "axes.it.mode: scale needs a number"),
    ("set wrong type", BASE + "[axes.it]\nconfig = \"actuator.toml\"\nkey = \"magnetic.iron_model\"\nmode = \"set\"\nvalues = [1]\n",
     "axes.it.values[0]"),
    ("collect clash", BASE.replace("seed = 7", "seed = 7\ncollect = [\"speed\"]"), "campaign.collect[0]: 'speed' is already a column"),
    ("map axis", BASE + "[[plots]]\nkind = \"map\"\nx = \"speed\"\ny = \"force\"\n", "plots[0].y"),
    ("figure y", BASE + "[[plots]]\nkind = \"figure\"\nx = \"speed\"\ny = \"peak\"\n", "plots[0].y: 'peak' is not collected"),
    ("worst", BASE + "[summary]\nworst = \"peak\"\n", "summary.worst: 'peak' is not collected"),
    ("boundary axis", BASE + "[summary]\nboundary_axes = [\"force\"]\n", "summary.boundary_axes"),
    ("toml syntax", "[campaign\nscenario = 1\n", "<syntax>: not valid TOML"),
    ("repeated values", BASE.replace("[0, 3000]", "[0, 0]"), "has repeated values"),
]


@pytest.mark.parametrize("label,text,fragment", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_campaign_is_one_line(tmp_path, label, text, fragment):
    path = write(tmp_path, text)
    with pytest.raises(CampaignError) as err:
        load_campaign(path)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(str(path) + ": ")
    assert fragment in message, message


def test_cli_errors_are_one_line_exit_2(tmp_path):
    path = write(tmp_path, "[campaign]\nseed = 1\n[axes.speed]\nvalues = [0]\n")
    r = subprocess.run([sys.executable, "-m", "campaign", "run", str(path), "--out", str(tmp_path / "out")],
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "campaign.scenario: missing" in lines[0]
    r = subprocess.run([sys.executable, "-m", "campaign", "run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")],
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "no such campaign file" in r.stderr
    r = subprocess.run([sys.executable, "-m", "campaign", "status", str(tmp_path)], cwd=ROOT, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "not a campaign output folder" in r.stderr
    for argv, fragment in [(["run", str(path)], "the following arguments are required: --out"),
                           (["run", str(path), "--out", "o", "--workers", "0"], "--workers: 0 is out of range"),
                           (["run", str(path), "--out", "o", "--workers", "2", "--scheduler", "tcp://h:1"],
                            "with --scheduler the cluster brings its own workers")]:
        r = subprocess.run([sys.executable, "-m", "campaign", *argv], cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and fragment in r.stderr, r.stderr


def test_example_campaigns_load():
    for p in sorted((ROOT / "campaigns").glob("*.toml")):
        c = load_campaign(p)
        points = make_points(c)
        print(f"{p.name}: {len(points)} points, {len({q.model.key for q in points})} models")
        assert points


# ---- points, seeds, draws ----------------------------------------------------------------------

def test_grid_order_seeds_and_arguments(tmp_path):
    c = load_campaign(write(tmp_path, BASE + "[axes.force]\nlinspace = [0.2, 0.6, 3]\n[seeds]\nreplicates = 2\n"))
    pts = make_points(c)
    assert len(pts) == 2 * 3 * 2
    assert [(p.axes["speed"], p.axes["force"], p.replicate) for p in pts[:4]] == [
        (0, 0.2, 0), (0, 0.2, 1), (0, 0.4, 0), (0, 0.4, 1)]
    assert [p.axes["force"] for p in pts[::2][:3]] == [0.2, 0.4, 0.6]
    assert [p.seed for p in pts] == [derive_seed(7, n) for n in range(12)]
    assert len({p.seed for p in pts}) == 12
    p = pts[3]
    assert p.args == ["--scenario", "disturbance", "--duration", "0.02", "--speed", "0", "--force", "0.4",
                      "--seed", str(p.seed)]
    assert [q.id for q in pts][:2] == ["p000000", "p000001"]
    # same file, same points (fingerprints included)
    again = make_points(load_campaign(write(tmp_path, BASE + "[axes.force]\nlinspace = [0.2, 0.6, 3]\n[seeds]\nreplicates = 2\n", "d.toml")))
    assert [q.record() for q in again] == [q.record() for q in pts]


def test_seed_policies(tmp_path):
    per_rep = make_points(load_campaign(write(tmp_path, BASE + "[seeds]\npolicy = \"per_replicate\"\nreplicates = 3\n")))
    by_rep = {}
    for p in per_rep:
        by_rep.setdefault(p.replicate, set()).add(p.seed)
    assert all(len(s) == 1 for s in by_rep.values()) and len({next(iter(s)) for s in by_rep.values()}) == 3
    fixed = make_points(load_campaign(write(tmp_path, BASE + "[seeds]\npolicy = \"fixed\"\nvalue = 42\n", "f.toml")))
    assert {p.seed for p in fixed} == {42}
    axis = make_points(load_campaign(write(tmp_path, BASE + "[axes.seed]\nvalues = [11, 12]\n", "a.toml")))
    assert [p.seed for p in axis] == [11, 12, 11, 12]
    assert all(p.args.count("--seed") == 1 for p in axis)


def test_monte_carlo_draws_are_deterministic_and_shared(tmp_path):
    text = BASE.replace("seed = 7", "seed = 7\nsamples = 5") + "[axes.force]\nuniform = [0.1, 0.7]\n"
    a = make_points(load_campaign(write(tmp_path, text)))
    b = make_points(load_campaign(write(tmp_path, text, "b.toml")))
    assert [p.axes for p in a] == [p.axes for p in b]
    assert len(a) == 2 * 5
    # sample k has the same draw at every grid point; draws lie in the range
    for k in range(5):
        assert len({p.axes["force"] for p in a if p.sample == k}) == 1
    assert all(0.1 <= p.axes["force"] < 0.7 for p in a)
    # another random axis does not change this one's draws; another campaign seed does
    c = make_points(load_campaign(write(tmp_path, text + "[axes.reference]\nnormal = [0.0, 0.01]\n", "c.toml")))
    assert [p.axes["force"] for p in c] == [p.axes["force"] for p in a]
    d = make_points(load_campaign(write(tmp_path, text.replace("seed = 7", "seed = 8"), "d.toml")))
    assert [p.axes["force"] for p in d] != [p.axes["force"] for p in a]


def test_model_variants_share_builds_and_keep_the_calibration(tmp_path):
    model = fake_model(tmp_path)
    text = BASE + (
        "[axes.al]\nconfig = \"rotor.toml\"\nkey = \"materials.aluminium.youngs_modulus_gpa\"\nvalues = [1.0, 1.1]\n"
        "[axes.bias]\nconfig = \"actuator.toml\"\nkey = \"currents.bias_current_a\"\nmode = \"offset\"\nvalues = [0.0, 0.5]\n")
    text = text.replace("seed = 7", f"seed = 7\nmodel = \"{model}\"")
    c = load_campaign(write(tmp_path, text))
    pts = make_points(c)
    keys = {(p.axes["al"], p.axes["bias"]): p.model.key for p in pts}
    assert keys[(1.0, 0.0)] == "base"                       # no change: the campaign's own model
    assert len({k for k in keys.values() if k != "base"}) == 3
    assert all(p.model.key == keys[(p.axes["al"], p.axes["bias"])] for p in pts)  # both speeds share it
    v = next(p.model for p in pts if p.axes == {"speed": 0, "al": 1.1, "bias": 0.0})
    rotor = tomllib.loads(v.configs["rotor.toml"])
    nominal = tomllib.loads((ROOT / "config" / "rotor.toml").read_text())
    assert rotor["materials"]["aluminium"]["youngs_modulus_gpa"] == nominal["materials"]["aluminium"]["youngs_modulus_gpa"] * 1.1
    # the fitted unknowns are frozen at the nominal model's calibration (no new fit absorbs the error)
    assert rotor["parameters"]["core_diameter_mm"] == 56.25 and rotor["parameters"]["neck_diameter_mm"] == 44.5
    assert v.configs["actuator.toml"] == (ROOT / "config" / "actuator.toml").read_text()  # untouched file verbatim
    w = next(p.model for p in pts if p.axes == {"speed": 0, "al": 1.0, "bias": 0.5})
    assert tomllib.loads(w.configs["actuator.toml"])["currents"]["bias_current_a"] == nominal_bias() + 0.5
    assert w.configs["rotor.toml"] == (ROOT / "config" / "rotor.toml").read_text()
    # refit = true leaves the fit to the generator
    r = make_points(load_campaign(write(tmp_path, text + "[model]\nrefit = true\n", "r.toml")))
    vr = next(p.model for p in r if p.axes == {"speed": 0, "al": 1.1, "bias": 0.0})
    assert tomllib.loads(vr.configs["rotor.toml"])["parameters"]["core_diameter_mm"]["fit"] is True
    assert vr.key != v.key


def nominal_bias() -> float:
    return tomllib.loads((ROOT / "config" / "actuator.toml").read_text())["currents"]["bias_current_a"]


def test_fingerprint_follows_the_run_not_the_generator(tmp_path, monkeypatch):
    model = fake_model(tmp_path)
    text = BASE.replace("seed = 7", f"seed = 7\nmodel = \"{model}\"") + (
        "[axes.al]\nconfig = \"rotor.toml\"\nkey = \"materials.aluminium.youngs_modulus_gpa\"\nvalues = [1.1]\n")
    a = make_points(load_campaign(write(tmp_path, text)))
    monkeypatch.setattr(plan_mod, "sources_hash", lambda folder=None: "another generator")
    b = make_points(load_campaign(write(tmp_path, text)))
    assert [p.fingerprint for p in a] == [p.fingerprint for p in b]
    assert a[0].model.key != b[0].model.key      # but the model cache is not reused
    c = make_points(load_campaign(write(tmp_path, text.replace("[0, 3000]", "[0, 3001]"))))
    assert c[1].fingerprint != a[1].fingerprint and c[0].fingerprint == a[0].fingerprint


# ---- TOML edits, expressions --------------------------------------------------------------------

def test_toml_round_trip_of_every_config():
    for p in sorted((ROOT / "config").glob("*.toml")):
        doc = tomllib.loads(p.read_text())
        assert tomllib.loads(dumps(doc)) == doc, p.name


def test_key_paths():
    doc = tomllib.loads((ROOT / "config" / "bench_plant.toml").read_text())
    set_path(doc, "unbalance[1].phase_deg", 90.0)
    assert get_path(doc, "unbalance[1].phase_deg") == 90.0
    assert tomllib.loads(dumps(doc))["unbalance"][1]["phase_deg"] == 90.0
    for bad, fragment in [("noise.sed", "no key 'sed' in noise (keys there:"), ("unbalance[5].x", "past the end"),
                          ("noise..seed", "is not a key"), ("noise.seed.x", "is not a table")]:
        with pytest.raises(KeyPathError) as err:
            get_path(doc, bad)
        assert fragment in str(err.value) and "\n" not in str(err.value)


def test_expressions():
    env = {"stable": True, "sensor1_peak_pu": 0.3, "settling_time_s": None, "controller": "rigid", "speed": 3000}
    assert Expression("stable == true and sensor1_peak_pu < 0.5", "p").evaluate(env)
    assert not Expression("settling_time_s < 0.1", "p").evaluate(env)
    assert Expression("settling_time_s == null", "p").evaluate(env)
    assert Expression("controller == \"rigid\" or speed > 1e4", "p").evaluate(env)
    assert Expression("max(sensor1_peak_pu, 0.1) * 2 <= 0.6", "p").evaluate(env)
    assert not Expression("not stable", "p").evaluate(env)
    assert Expression("0 < sensor1_peak_pu < 0.5", "p").evaluate(env)
    for bad in ["a.b", "x[0]", "lambda: 1", "open('f')", "a if b else c", "x ** 2"]:
        with pytest.raises(ExpressionError):
            Expression(bad, "p")


# ---- table and summary from point files ---------------------------------------------------------

def test_table_and_summary_from_point_files(tmp_path):
    """A synthetic campaign: force 0.2..0.8 at two speeds; the runs go unstable from a force that
    depends on the speed, one point failed, one pending."""
    text = BASE.replace("seed = 7", "seed = 7\ncollect = [\"stable\", \"sensor1_peak_pu\"]\npass = \"stable and sensor1_peak_pu < 0.5\"") + \
        "[axes.force]\nvalues = [0.2, 0.4, 0.6, 0.8]\n"
    c = load_campaign(write(tmp_path, text))
    pts = make_points(c)
    out = tmp_path / "out"
    write_json_atomic(out / "plan.json", {"points": [p.record() for p in pts]})
    limit = {0: 0.6, 3000: 0.4}
    for p in pts:
        speed, force = p.axes["speed"], p.axes["force"]
        if (speed, force) == (0, 0.8):
            continue  # pending
        rec = dict(p.record(), status="ok", error=None, exit_code=0, elapsed_s=0.1,
                   figures={"stable": force < limit[speed], "sensor1_peak_pu": force * 0.9 + speed * 1e-5})
        if (speed, force) == (3000, 0.2):
            rec.update(status="failed", error="hil_bench exit 2: boom", figures={}, exit_code=2)
        write_json_atomic(out / "points" / f"{p.id}.json", rec)
    # a stale point file of another campaign is not taken
    write_json_atomic(out / "points" / "p000099.json", {"id": "p000099", "status": "ok", "fingerprint": "x"})
    rows, s = rebuild(c, out)
    table = list(csv.DictReader(io.StringIO((out / "table.csv").read_text())))
    assert [r["point"] for r in table] == [p.id for p in pts]
    assert table[0]["sensor1_peak_pu"] == repr(0.2 * 0.9) and table[0]["pass"] == "true"
    assert [r["status"] for r in table].count("pending") == 1 and [r["status"] for r in table].count("failed") == 1
    assert s["points"] == {"planned": 8, "done": 7, "ok": 6, "failed": 1, "pending": 1, "passed": 2, "not_passed": 4}
    bounds = {b["others"]["speed"]: b for b in s["boundary"]["force"]}
    print(json.dumps(s["boundary"]["force"]))
    assert bounds[0]["first_unstable"] == 0.6 and bounds[0]["last_stable_below"] == 0.4
    assert bounds[3000]["first_unstable"] == 0.4 and bounds[3000]["last_stable_below"] is None
    speed_bounds = {b["others"]["force"]: b for b in s["boundary"]["speed"]}
    assert speed_bounds[0.4]["first_unstable"] == 3000 and speed_bounds[0.2]["first_unstable"] is None
    assert s["worst"]["point"] == next(p.id for p in pts if p.axes == {"speed": 3000, "force": 0.8})
    per_speed = {e["value"]: e for e in s["per_axis"]["speed"]}
    assert per_speed[3000]["failed"] == 1 and per_speed[0]["pending"] == 1
    assert s["failures"][0]["error"] == "hil_bench exit 2: boom"
    text_summary = (out / "summary.txt").read_text()
    assert "first unstable at 0.6" in text_summary and "hil_bench exit 2: boom" in text_summary
    from campaign.plots import make_plots
    written = make_plots(c, rows, out)
    assert {p.name for p in written} == {"figure_sensor1_peak_pu_vs_speed.png", "map_speed_force.png"}
    assert all(p.stat().st_size > 5000 for p in written)


def test_progress_lines_when_not_a_terminal():
    out = io.StringIO()
    p = Progress(total=20, already=5, stream=out, every=5, tty=False)
    for n in range(15):
        p.update("failed" if n == 3 else "ok")
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and lines[-1].startswith("campaign: 20/20 points done (15 this run), 1 failed")
    tty = io.StringIO()
    p = Progress(total=4, stream=tty, tty=True)
    p.update("ok")
    p.close()
    assert tty.getvalue().startswith("\r[######------------------] campaign: 1/4 points done")


def test_doctests():
    for name in ("campaign.expr", "campaign.tomledit", "campaign.plan", "campaign.progress"):
        result = doctest.testmod(importlib.import_module(name))
        assert result.failed == 0 and result.attempted > 0, name


def test_plot_axes_carry_units():
    """Plot labels: an option axis with its unit, a figure with its report key's unit, a model error
    as the factor it applies."""
    from campaign.plots import axis_label
    c = load_campaign(ROOT / "campaigns" / "disturbance_speed_model_error.toml")
    assert axis_label(c, "speed") == "speed (rpm)"
    assert axis_label(c, "force") == "force (pu of the force base)"
    assert axis_label(c, "sensor1_peak_pu") == "sensor1_peak_pu (pu of the air gap)"
    assert axis_label(c, "sensor1_peak_um") == "sensor1_peak_um (µm)"
    assert axis_label(c, "max_current_a") == "max_current_a (A)"
    assert axis_label(c, "disturbance_n") == "disturbance_n (N)"
    assert axis_label(c, "saturations") == "saturations"
    assert axis_label(c, "aluminium_modulus").startswith("aluminium_modulus (× nominal rotor.toml ")
