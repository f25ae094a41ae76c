"""hil_bench end to end: the paper's tests as gates (marker ``scenario``) and the command line's
contracts (marker ``unit``): bad input, the LCM log against the CSV, determinism, the plot script.

Every gate prints one line ``GATE <name>: paper <figure or bound> | ours <figure> | margin <m>``.
The scenario gates run the HDL controller with ``--skip-idle`` (bench.scheduler proves it gives the
same bits as evaluating every clock) so that the set stays well under a minute; their reports and
CSVs stay in build/reports/bench/ for scripts/plot_run.py.
"""
from __future__ import annotations

import csv
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "host_lcm"))
import lcm_log_check  # noqa: E402
sys.path.insert(0, str(ROOT / "tests"))
import bench_paths  # noqa: E402  (tests/bench_paths.py)
from bench_paths import hil_bench  # noqa: E402
sys.path.insert(0, str(ROOT))
from gen.bench_report import strip_wall_clock  # noqa: E402



def report_dir() -> Path:
    return bench_paths.report_dir("bench")


def run(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([str(hil_bench()), *args], capture_output=True, text=True, timeout=timeout)


def run_ok(name: str, *args: str, csv_out: bool = True) -> dict:
    """Run hil_bench with a report (and CSV) named `name` in build/reports/bench; return the report."""
    report = report_dir() / f"{name}.json"
    extra = ["--report", str(report)]
    if csv_out:
        extra += ["--csv", str(report_dir() / f"{name}.csv")]
    result = run(*args, *extra)
    sys.stdout.write(result.stdout)
    if result.returncode != 0:
        pytest.fail(f"hil_bench {' '.join(args)} failed ({result.returncode}): {result.stderr.strip()}")
    data = json.loads(report.read_text())
    assert data["status"] == "ok" and data["error"] is None
    return data


def gate(name: str, paper: str, ours: str, margin: str) -> None:
    print(f"GATE {name}: paper {paper} | ours {ours} | margin {margin}")


def fmt(v) -> str:
    return "null" if v is None else f"{v:.4g}"


# ---- the paper's tests --------------------------------------------------------------------------
_cache: dict[str, dict] = {}


def scenario_report(name: str, *args: str) -> dict:
    key = " ".join((name,) + args)
    if key not in _cache:
        _cache[key] = run_ok(name if not args else name + "_" + "_".join(a.strip("-") for a in args),
                             "--scenario", name, "--skip-idle", *args)
    return _cache[key]


# The final window (the last 20 ms, at most half the time after the step) of the step and
# disturbance gates holds at least this many sample instants (5 ms): a run that stopped early has
# none, and its steady-state figures are null, not 0.
MIN_FINAL_WINDOW_SAMPLES = 100


def assert_ran_to_the_end(r: dict) -> None:
    """The run was not stopped, is stable, and its final window was measured."""
    print(f"  run: stopped {r['stopped']}, stable {r['stable']}, final window {r['final_window_samples']} samples "
          f"(at least {MIN_FINAL_WINDOW_SAMPLES})")
    assert r["stopped"] is None, f"the run stopped early: {r['stopped']}"
    assert r["final_window_samples"] >= MIN_FINAL_WINDOW_SAMPLES, \
        f"final window of {r['final_window_samples']} samples: its figures were not measured"
    assert r["stable"], f"unstable: final-window error {r['final_window_max_error_pu']} pu > {r['stable_band_pu']} pu"


@pytest.mark.scenario
def test_disturbance_flexible_holds_the_step_force():
    r = scenario_report("disturbance", "--duration", "0.1")
    assert_ran_to_the_end(r)
    band = r["settling_band_pu"]
    final_error = r["final_window_max_error_pu"]
    gate("disturbance 0.6 pu, flexible: peak displacement at sensor one", "Fig. 6 (no figure given)",
         f"{fmt(r['sensor1_peak_um'])} um ({fmt(r['sensor1_peak_pu'])} pu) at {fmt(r['sensor1_peak_time_s'])} s",
         f"{fmt(0.5 - r['sensor1_peak_pu'])} pu to the retainer clearance (0.5 pu)")
    gate("disturbance 0.6 pu, flexible: settling into +-1 % (of 1 pu) of the reference", "held, back to the reference",
         f"{fmt(r['settling_time_s'])} s; final-window error {fmt(final_error)} pu", f"band {band} pu")
    gate("disturbance 0.6 pu, flexible: overruns / touchdown", "0 / none",
         f"{r['overruns']} / {'yes' if r['touchdown'] else 'none'}", "exact")
    assert r["overruns"] == 0
    assert not r["touchdown"], f"the rotor touched the retainer bearings at {r['touchdown_time_s']} s"
    assert r["stable"], f"unstable: final-window error {final_error} pu > {r['stable_band_pu']} pu"
    assert r["settling_time_s"] is not None, "sensor one is not back within 1 % of its reference at the end"


@pytest.mark.scenario
def test_full_plant_shows_the_spillover_honestly():
    """The same disturbance test against plant_full.json: every bending mode below 10 kHz (14 per
    plane, the modes no controller models included) instead of the paper's 12-flexible-mode plant."""
    reduced = scenario_report("disturbance", "--duration", "0.1")
    full = scenario_report("disturbance", "--duration", "0.1", "--plant", "full")
    gate("disturbance 0.6 pu, flexible, full plant: modes in the plant", "12 flexible + 4 rigid (the paper's test plant)",
         f"{full['plant_modes']} (reduced: {reduced['plant_modes']})", "-")
    gate("disturbance 0.6 pu, flexible, full plant: peak at sensor one", f"reduced plant {fmt(reduced['sensor1_peak_pu'])} pu",
         f"{fmt(full['sensor1_peak_pu'])} pu, touchdown {'yes' if full['touchdown'] else 'none'}",
         f"{fmt(0.5 - full['sensor1_peak_pu'])} pu to the retainer clearance")
    assert full["plant_model"] == "full" and reduced["plant_model"] == "reduced"
    assert full["plant_modes"] > reduced["plant_modes"] == 16
    assert full["stable"] and not full["touchdown"] and full["overruns"] == 0


@pytest.mark.scenario
def test_rigid_at_40_percent_and_the_flexible_controller_peaks_lower_per_pu():
    rigid = scenario_report("rigid", "--duration", "0.1")
    flexible = scenario_report("disturbance", "--duration", "0.1")
    gate("rigid controller, 0.24 pu step force: stable", "stable (Fig. 5)",
         f"stable={rigid['stable']}, touchdown={rigid['touchdown']}, peak {fmt(rigid['sensor1_peak_um'])} um",
         f"final-window error {fmt(rigid['final_window_max_error_pu'])} pu of {rigid['stable_band_pu']} pu")
    f_per = flexible["sensor1_peak_per_pu_force"]
    r_per = rigid["sensor1_peak_per_pu_force"]
    gate("peak displacement per pu of force, flexible (0.6 pu) < rigid (0.24 pu)",
         "flexible tolerates bigger forces (section VIII)", f"flexible {fmt(f_per)} pu/pu, rigid {fmt(r_per)} pu/pu",
         f"ratio {fmt(f_per / r_per)} (< 1 passes)")
    assert rigid["stable"] and not rigid["touchdown"] and rigid["overruns"] == 0
    assert f_per < r_per


@pytest.mark.scenario
def test_compensation_reduces_the_peak_error():
    r = scenario_report("compensation", "--duration", "0.1")
    comp = r["runs"]["compensated"]
    plain = r["runs"]["uncompensated"]
    gate("0.66 pu step force: peak error at sensor one, compensated < uncompensated", "smaller (Fig. 7)",
         f"compensated {fmt(comp['sensor1_peak_error_um'])} um (touchdown {comp['touchdown']}), "
         f"uncompensated {fmt(plain['sensor1_peak_error_um'])} um (touchdown {plain['touchdown']})",
         f"ratio {fmt(r['compensation_peak_ratio'])} (< 1 without touchdown passes)")
    assert r["sensor1_peak_error_pu"] == comp["sensor1_peak_error_pu"], "top-level keys are the compensated run's"
    assert comp["compensation"] and not plain["compensation"]
    # A peak at the retainer bearings is their clearance, not the loop's response: the comparison
    # means something only while the compensated rotor stays off them.
    assert not comp["touchdown"], f"the compensated rotor touched the retainers at {comp['touchdown_time_s']} s"
    assert comp["sensor1_peak_error_pu"] < plain["sensor1_peak_error_pu"]


@pytest.mark.scenario
def test_step_reference_integral_action_removes_the_error():
    r = scenario_report("step")
    assert_ran_to_the_end(r)
    lsb = r["adc_lsb_pu"]
    gate("0.6 pu reference step at sensor one: overshoot", "Figs. 5-6 (no figure given)",
         f"{fmt(r['overshoot_pu'])} pu ({fmt(r['overshoot_percent'])} %)", "reported only")
    gate("0.6 pu reference step at sensor one: settling into +-0.01 pu", "Figs. 5-6 (no figure given)",
         f"{fmt(r['settling_time_s'])} s", "reported only")
    gate("0.6 pu reference step: steady-state error (mean of the final window)", f"< 1 ADC LSB = {lsb:.3g} pu",
         f"{fmt(r['steady_state_error_pu'])} pu ({fmt(r['steady_state_error_lsb'])} LSB)",
         f"{fmt(lsb - abs(r['steady_state_error_pu']))} pu")
    assert r["overruns"] == 0
    assert abs(r["steady_state_error_pu"]) < lsb


@pytest.mark.scenario
def test_hdl_and_float_in_the_loop_agree():
    r = scenario_report("disturbance", "--duration", "0.05", "--compare-float")
    rms, peak = r["hdl_vs_float_rms_pu"], r["sensor1_peak_pu"]
    gate("HDL vs float controller in the loop: rms difference at sensor one", "very good agreement (ModelSim vs Matlab)",
         f"{rms:.3g} pu = {100 * rms / peak:.3g} % of the {peak:.3g} pu peak (max {r['hdl_vs_float_max_pu']:.3g} pu)",
         f"bound 1 % of the peak: {fmt(0.01 * peak - rms)} pu")
    gate("HDL vs float controller on the same inputs (open-loop shadow): DAC outputs", "very good agreement",
         f"rms {r['hdl_vs_float_current_rms_pu']:.3g} pu, max {r['hdl_vs_float_current_max_pu']:.3g} pu "
         f"over {r['hdl_vs_float_current_samples']} samples ({r['saturations']} HDL saturations)", "reported only")
    assert r["float"]["implementation"] == "float"
    assert r["float"]["adc_to_dac_cycles"] == r["adc_to_dac_cycles"], "the float loop uses the HDL's latency"
    assert r["hdl_vs_float_samples"] == r["samples"]
    assert rms <= 0.01 * peak


# ---- the command line -----------------------------------------------------------------------------
def csv_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


@pytest.mark.unit
def test_lcm_log_matches_the_csv(tmp_path):
    log, table = tmp_path / "run.lcm", tmp_path / "run.csv"
    # Every sample published: the log and the CSV hold the same rows.
    # --compare-float: the HDL run's samples carry the float shadow's currents too.
    result = run("--scenario", "disturbance", "--duration", "0.01", "--csv", str(table), "--lcm-log", str(log),
                 "--lcm-rate", "20000", "--compare-float")
    assert result.returncode == 0, result.stderr
    decoded, problems = lcm_log_check.check(log, table, None)
    header, rows = csv_rows(table)
    messages = decoded[lcm_log_check.SIGNALS_CHANNEL]
    gate("LCM log vs CSV, every sample", "bit for bit", f"{len(messages)} messages, {len(rows)} rows, "
         f"{len(problems)} differences", "exact")
    assert not problems, problems
    assert len(messages) == len(rows) == 201
    assert decoded[lcm_log_check.COUNTERS_CHANNEL], "the counters channel was published too"
    assert messages[-1].cycle == 1_000_000 and any(m.disturbance_force_n[0] > 0 for m in messages)
    assert all(m.has_float_controller for m in messages[1:])
    assert all(math.isfinite(v) for m in messages for v in m.coil_current_a)
    assert (tmp_path / "run.float.csv").is_file(), "the float run's CSV"
    assert not lcm_log_check.check(log, table, None)[1]

    # At the default 1 kHz: one message every 20 samples, each equal to its CSV row.
    log2, table2 = tmp_path / "run2.lcm", tmp_path / "run2.csv"
    result = run("--scenario", "disturbance", "--duration", "0.01", "--csv", str(table2), "--lcm-log", str(log2))
    assert result.returncode == 0, result.stderr
    amb = lcm_log_check.import_types()
    decoded = lcm_log_check.read_log(log2, {lcm_log_check.SIGNALS_CHANNEL: amb.signals_t,
                                            lcm_log_check.COUNTERS_CHANNEL: amb.counters_t})
    header, rows = csv_rows(table2)
    by_clock = {int(row[header.index("cycle")]): row for row in rows}
    kinds = lcm_log_check.typenames(amb.signals_t)
    messages = decoded[lcm_log_check.SIGNALS_CHANNEL]
    assert [m.cycle for m in messages] == list(range(0, 1_000_001, 100_000))
    for m in messages:
        row = by_clock[m.cycle]
        got = lcm_log_check.flatten(m)
        for column, cell in zip(header, row):
            assert lcm_log_check.same_value(lcm_log_check.parse_cell(cell, kinds[column]), got[column]), column
    gate("LCM log vs CSV at 1 kHz", "one message per ms, equal to its row", f"{len(messages)} messages", "exact")


@pytest.mark.unit
def test_same_seed_same_report_and_csv(tmp_path):
    report, table = tmp_path / "r.json", tmp_path / "r.csv"
    outputs = []
    for seed in ("5", "5", "6"):
        result = run("--scenario", "disturbance", "--duration", "0.01", "--seed", seed, "--report", str(report),
                     "--csv", str(table))
        assert result.returncode == 0, result.stderr
        outputs.append((strip_wall_clock(json.loads(report.read_text())), table.read_bytes()))
    same = outputs[0] == outputs[1]
    gate("determinism: same seed, same report (wall-clock keys aside) and CSV", "identical",
         "identical" if same else "different", "exact")
    assert outputs[0][0] == outputs[1][0]
    assert outputs[0][1] == outputs[1][1]
    assert outputs[0][1] != outputs[2][1], "another seed gives other noise (else the test could not fail)"
    assert outputs[2][0]["seed"] == 6


def copy_model(tmp_path: Path) -> Path:
    src = Path(os.environ.get("AMB_MODEL_DIR", ROOT / "build" / "model"))
    dst = tmp_path / "model"
    shutil.copytree(src, dst)
    return dst


BAD_INPUTS = {
    "unknown scenario": (["--scenario", "levitate"], "levitate"),
    "bad duration": (["--duration", "-1"], "--duration"),
    "bad compensation": (["--compensation", "maybe"], "--compensation"),
    "bad controller": (["--controller", "pid"], "pid"),
    "bad speed": (["--speed", "1e9"], "--speed"),
    "duration before the step": (["--duration", "0.001"], "--duration"),
    "compensation off on a force controller": (["--controller", "flexible_compensated", "--compensation", "off"],
                                               "flexible_compensated"),
    "plant step that does not divide the sample": (["--plant-step", "300"], "--plant-step"),
    "missing model folder": (["--model", "/nonexistent/model"], "/nonexistent/model"),
    "LCM URL with an unknown provider": (["--lcm", "bogus://nowhere"], "bogus://nowhere"),
    "LCM log in a missing folder": (["--lcm-log", "/nonexistent/dir/run.lcm"], "/nonexistent/dir/run.lcm"),
    "design speed that is not a number": (["--design-speed", "fast"], "--design-speed fast"),
    "design speed without a design": (["--design-speed", "4500"], "--design-speed 4500"),
    "emulator at a speed it has no program for": (["--plant", "emulator", "--speed", "2500"],
                                                   "--plant emulator --speed 2500"),
    "emulator on a run-up": (["--plant", "emulator", "--scenario", "runup"], "--plant emulator --scenario runup"),
}


@pytest.mark.unit
@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_is_one_line_and_a_completed_report(case, tmp_path):
    args, expected = BAD_INPUTS[case]
    report, table = tmp_path / "bad.json", tmp_path / "bad.csv"
    result = run(*args, "--duration" if "--duration" not in args else "--seed",
                 "0.01" if "--duration" not in args else "1", "--report", str(report), "--csv", str(table))
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    print(f"{case}: exit {result.returncode}: {lines}")
    assert result.returncode != 0
    assert len(lines) == 1 and lines[0].startswith("hil_bench: error:"), result.stderr
    assert expected in lines[0]
    data = json.loads(report.read_text())
    assert data["status"] == "error" and expected in data["error"]
    assert not (tmp_path / "bad.json.tmp").exists()
    if table.exists():  # opened before the failure: closed, with its header and no half row
        lines = table.read_text().splitlines()
        assert len(lines) == 1 and lines[0].startswith("utime,cycle,sample,time_s,")


SWEEP_BAD_INPUTS = {
    "unknown sweep axis": (["--scenario", "sweep", "--sweep-axes", "bearing_c_x"], "bearing_c_x"),
    "one period": (["--scenario", "sweep", "--sweep-periods", "1"], "--sweep-periods 1"),
    "too large an excitation": (["--scenario", "sweep", "--sweep-amplitude", "0.5"], "--sweep-amplitude 0.5"),
    "an axis twice": (["--scenario", "sweep", "--sweep-axes", "0,bearing_a_x"], "given twice"),
    "a duration for the sweep": (["--scenario", "sweep", "--duration", "0.1"], "--duration"),
    "sweep options on another scenario": (["--scenario", "disturbance", "--sweep-periods", "4"], "--sweep-"),
    "a sweep longer than a run may be": (["--scenario", "sweep", "--sweep-periods", "64",
                                          "--sweep-period-samples", "65536"], "more than 60 s"),
}


@pytest.mark.unit
@pytest.mark.parametrize("case", sorted(SWEEP_BAD_INPUTS))
def test_sweep_bad_input_is_one_line_and_a_completed_report(case, tmp_path):
    args, expected = SWEEP_BAD_INPUTS[case]
    report = tmp_path / "bad.json"
    result = run(*args, "--report", str(report))
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    print(f"{case}: exit {result.returncode}: {lines}")
    assert result.returncode == 2
    assert len(lines) == 1 and lines[0].startswith("hil_bench: error:") and expected in lines[0], result.stderr
    assert json.loads(report.read_text())["status"] == "error"


@pytest.mark.unit
def test_sweep_estimate_is_welch_h1_of_its_csv(tmp_path):
    """The report's S, L and coherence are scipy's Welch estimates (rectangular window, one period a
    segment, no overlap) of the CSV's excitation, DAC current and plant input, at the excited lines."""
    import numpy as np
    from scipy import signal
    n = 512
    r = run_ok("sweep_welch", "--scenario", "sweep", "--sweep-axes", "bearing_b_y", "--sweep-periods", "3",
               "--sweep-period-samples", str(n), "--lanes", "4")
    header, rows = csv_rows(report_dir() / "sweep_welch.csv")
    col = {name: i for i, name in enumerate(header)}
    series = {k: np.array([float(row[col[f"{k}[3]"]]) for row in rows])
              for k in ("excitation_a", "dac_current_a", "current_reference_a")}
    fr = r["frequency_response"]["bearing_b_y"]
    assert list(r["frequency_response"]) == ["bearing_b_y"] and fr["averages"] == 3
    # CSV row k holds what the plant has at sample instant k: the DAC write (and excitation) of sample k - 1
    part = slice(fr["first_sample"] + 1, fr["last_sample"] + 2)
    d, c, u = (series[k][part] for k in ("excitation_a", "dac_current_a", "current_reference_a"))
    assert len(d) == 3 * n
    np.testing.assert_allclose(u, c + d, rtol=0, atol=1e-12)
    kw = dict(fs=r["sweep"]["sample_rate_hz"], window="boxcar", nperseg=n, noverlap=0, detrend=False)
    _, p_du = signal.csd(d, u, **kw)
    _, p_dc = signal.csd(d, c, **kw)
    _, p_dd = signal.welch(d, **kw)
    _, coh = signal.coherence(d, u, **kw)
    k = np.rint(np.array(fr["frequencies"]) * n / r["sweep"]["sample_rate_hz"]).astype(int)
    s_est, l_est = p_du[k] / p_dd[k], -p_dc[k] / p_du[k]
    worst = np.max(np.abs(20 * np.log10(np.abs(s_est)) - fr["magnitude_db"]))
    print(f"{len(k)} lines: |S| against scipy's Welch H1 within {worst:.2e} dB")
    np.testing.assert_allclose(fr["magnitude_db"], 20 * np.log10(np.abs(s_est)), atol=1e-9)
    np.testing.assert_allclose(fr["phase_deg"], np.degrees(np.angle(s_est)), atol=1e-7)
    np.testing.assert_allclose(fr["open_loop_magnitude_db"], 20 * np.log10(np.abs(l_est)), atol=1e-9)
    np.testing.assert_allclose(fr["coherence"], coh[k], atol=1e-9)
    m = int(np.argmax(fr["magnitude_db"]))
    assert fr["peak_hz"] == fr["frequencies"][m] and abs(fr["peak_db"] - fr["magnitude_db"][m]) < 1e-12
    limits = r["sweep"]["zone_limits"]
    # one set of ISO 14839-3 limits: the bench's (host/bench/iso14839.h) and the generator's
    # (gen/sensitivity.py, for predictions) must be the same numbers, or this fails
    sys.path.insert(0, str(ROOT))
    from gen.sensitivity import ZONE_LIMITS
    assert limits == ZONE_LIMITS, f"bench {limits} != gen {ZONE_LIMITS}"
    peak = 10 ** (fr["peak_db"] / 20)
    zone = "A" if peak < limits["A_B"] else "B" if peak < limits["B_C"] else "C" if peak < limits["C_D"] else "D"
    assert fr["zone"] == zone


@pytest.mark.unit
def test_unreadable_model_file(tmp_path):
    model = copy_model(tmp_path)
    (model / "plant.json").write_text('{"ts_s": 5e-05, "clock_hz": ')  # truncated
    report = tmp_path / "r.json"
    result = run("--model", str(model), "--duration", "0.01", "--report", str(report))
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    print(f"truncated plant.json: exit {result.returncode}: {lines}")
    assert result.returncode == 2
    assert len(lines) == 1 and "plant.json" in lines[0]
    assert json.loads(report.read_text())["status"] == "error"
    (model / "plant.json").unlink()
    (model / "controller.json").write_text("[]")
    shutil.copy(Path(os.environ.get("AMB_MODEL_DIR", ROOT / "build" / "model")) / "plant.json", model / "plant.json")
    result = run("--model", str(model), "--duration", "0.01")
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    print(f"controller.json not an object: exit {result.returncode}: {lines}")
    assert result.returncode == 2 and len(lines) == 1 and "controller.json" in lines[0]


@pytest.mark.unit
def test_list_scenarios():
    result = run("--list-scenarios")
    assert result.returncode == 0
    names = [line.split()[0] for line in result.stdout.splitlines() if line and not line.startswith(" ")]
    assert names == ["step", "disturbance", "rigid", "compensation", "unbalance", "runup", "sweep"]


@pytest.mark.unit
def test_plot_run(tmp_path):
    table = tmp_path / "run.csv"
    assert run("--scenario", "disturbance", "--duration", "0.01", "--csv", str(table)).returncode == 0
    other = tmp_path / "other.csv"
    assert run("--scenario", "disturbance", "--duration", "0.01", "--seed", "2", "--csv", str(other)).returncode == 0
    out = tmp_path / "plots"
    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "plot_run.py"), str(table), str(other),
                             "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    for name in ("response.png", "sensor1.png", "modal_weighting.png"):
        assert (out / name).stat().st_size > 10_000
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "plot_run.py"), str(bad), "--out", str(out)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert "missing columns" in result.stderr


@pytest.mark.unit
def test_default_lcm_url_comes_from_the_environment(tmp_path):
    # --lcm without a URL: $LCM_DEFAULT_URL (a file:// log here; never udpm on this machine).
    log = tmp_path / "default.lcm"
    env = dict(os.environ, LCM_DEFAULT_URL=f"file://{log}?mode=w")
    result = subprocess.run([str(hil_bench()), "--duration", "0.01", "--lcm"], capture_output=True, text=True,
                            timeout=60, env=env)
    assert result.returncode == 0, result.stderr
    amb = lcm_log_check.import_types()
    decoded = lcm_log_check.read_log(log, {lcm_log_check.SIGNALS_CHANNEL: amb.signals_t,
                                           lcm_log_check.COUNTERS_CHANNEL: amb.counters_t})
    assert len(decoded[lcm_log_check.SIGNALS_CHANNEL]) == 11  # 10 ms at 1 kHz, both ends


@pytest.mark.unit
def test_trace_realtime_and_progress(tmp_path):
    trace, report = tmp_path / "run.fst", tmp_path / "r.json"
    result = run("--scenario", "disturbance", "--duration", "0.02", "--trace", str(trace), "--realtime",
                 "--report", str(report))
    assert result.returncode == 0, result.stderr
    r = json.loads(report.read_text())
    assert trace.stat().st_size > 10_000 and r["outputs"]["trace"] == str(trace)
    gate("--realtime: wall time >= simulated time", f">= {r['simulated_s']} s", f"{r['wall_s']:.4f} s",
         f"{r['wall_s'] - r['simulated_s']:.4f} s")
    assert r["wall_s"] >= r["simulated_s"] * 0.99
    assert result.stderr == "", "no progress bar when stderr is not a terminal"
    # On a terminal: a progress bar on stderr.
    import pty
    master, slave = pty.openpty()
    proc = subprocess.Popen([str(hil_bench()), "--duration", "0.01"], stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    proc.wait(timeout=60)
    os.close(master)
    text = b"".join(chunks).decode(errors="replace")
    assert proc.returncode == 0
    assert "\r" in text and "100%" in text and "simulated" in text


@pytest.mark.unit
def test_sigint_completes_the_report(tmp_path):
    import signal
    import time
    report, table = tmp_path / "r.json", tmp_path / "r.csv"
    proc = subprocess.Popen([str(hil_bench()), "--duration", "30", "--realtime", "--report", str(report),
                             "--csv", str(table)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    assert json.loads(report.read_text())["status"] == "running"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    r = json.loads(report.read_text())
    print(f"SIGINT: exit {proc.returncode}, {err.strip()}, stopped at {r.get('simulated_s')} s")
    assert proc.returncode == 130
    assert r["status"] == "error" and "interrupted" in r["error"] and r["stopped"]
    assert 0 < r["simulated_s"] < 30
    # stopped before its final window (the last 20 ms of 30 s): the steady-state figures were not
    # measured, and say so (null), instead of reading 0
    print(f"  final window {r['final_window_samples']} samples: steady_state_error_pu {r['steady_state_error_pu']}, "
          f"steady_state_rms_pu {r['steady_state_rms_pu']}, final_window_max_error_pu {r['final_window_max_error_pu']}, "
          f"stable {r['stable']}")
    assert r["final_window_samples"] == 0 and r["stable"] is False
    for key in ("steady_state_error_pu", "steady_state_error_lsb", "steady_state_rms_pu", "final_window_max_error_pu"):
        assert r[key] is None, f"{key} = {r[key]} although nothing was measured"
    rows = table.read_text().splitlines()
    assert len(rows) == r["outputs"]["csv_rows"] + 1, "the CSV is complete up to the stop"


@pytest.mark.unit
def test_unwritable_outputs(tmp_path):
    report = tmp_path / "r.json"
    result = run("--duration", "0.01", "--csv", "/nonexistent/dir/run.csv", "--report", str(report))
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    print(f"CSV in a missing folder: exit {result.returncode}: {lines}")
    assert result.returncode == 2 and len(lines) == 1 and "/nonexistent/dir/run.csv" in lines[0]
    assert json.loads(report.read_text())["status"] == "error"
    result = run("--duration", "0.01", "--report", "/nonexistent/dir/r.json")
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    print(f"report in a missing folder: exit {result.returncode}: {lines}")
    assert result.returncode == 2 and len(lines) == 1 and "/nonexistent/dir/r.json" in lines[0]


@pytest.mark.unit
def test_design_speed_selection(tmp_path):
    """--design-speed auto: the variant's design speed nearest the rotor speed (the lower on a tie;
    config/controller.toml [schedule]); a number: that design; the report says which
    (controller_design_speed_rpm), for the HDL and the float loop alike."""
    schedule = json.loads((Path(os.environ.get("AMB_MODEL_DIR", ROOT / "build" / "model"))
                           / "controller_schedule" / "schedule.json").read_text())
    speeds = {v: [d["speed_rpm"] for d in schedule["designs"] if v in d["variants"]]
              for v in ("flexible_balanced", "rigid")}

    def expected(variant, rpm):
        return min(speeds[variant], key=lambda s: (abs(s - rpm), s))

    report = tmp_path / "r.json"
    cases = [("flexible_balanced", "2400", "auto"), ("flexible_balanced", "2500", "auto"),
             ("flexible_balanced", "2600", "auto"), ("flexible_balanced", "-800", "auto"),
             ("rigid", "6000", "auto"), ("flexible_balanced", "6000", "1000"), ("float:flexible_balanced", "5600", "auto")]
    for controller, rpm, choice in cases:
        result = run("--scenario", "unbalance", "--controller", controller, f"--speed={rpm}", "--design-speed", choice,
                     "--duration", "0.001", "--report", str(report))
        assert result.returncode == 0, result.stderr
        r = json.loads(report.read_text())
        variant = controller.split(":")[-1]
        want = expected(variant, float(rpm)) if choice == "auto" else float(choice)
        gate(f"design speed for {controller} at {rpm} rpm ({choice})", f"{want:g} rpm",
             f"{r['controller_design_speed_rpm']:g} rpm", "exact")
        assert r["controller_design_speed_rpm"] == want and r["speed_rpm"] == float(rpm)
    # a standstill scenario runs the design it always ran (the top-level controller.json): the
    # same report whether auto or 0 is asked for, and against a model without the schedule
    plain = copy_model(tmp_path)
    shutil.rmtree(plain / "controller_schedule")
    got = []
    for extra in (["--design-speed", "auto"], ["--design-speed", "0"], ["--model", str(plain)]):
        result = run("--scenario", "disturbance", "--skip-idle", "--duration", "0.02", *extra, "--report", str(report))
        assert result.returncode == 0, result.stderr
        r = strip_wall_clock(json.loads(report.read_text()))
        r.pop("model")
        got.append(r)
    gate("standstill scenario: auto / 0 / no schedule", "identical reports",
         "identical" if got[0] == got[1] == got[2] else "different", "exact")
    assert got[0]["controller_design_speed_rpm"] == 0.0
    assert got[0] == got[1] == got[2]
