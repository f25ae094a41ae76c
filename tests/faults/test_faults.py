"""hil_bench under faults (host/bench/faults.h), SIGINT and bad command lines (docs/guarantees.md).

Marker ``scenario``: each injected fault, the saturation counters per block, and the outcome the
report gives (touchdown / recovered, with the time). Marker ``unit``: SIGINT flushes the CSV, the
LCM log and a partial report marked interrupted; a table of bad command lines, each one clear line
and a non-zero exit. Every test prints what it tried and what it saw.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "host_lcm"))
import lcm_log_check  # noqa: E402
sys.path.insert(0, str(ROOT / "tests"))
from bench_paths import hil_bench  # noqa: E402  (tests/bench_paths.py)


def run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([str(hil_bench()), *args], capture_output=True, text=True, timeout=timeout)


def run_report(tmp_path: Path, *args: str) -> dict:
    report = tmp_path / "r.json"
    result = run("--skip-idle", *args, "--report", str(report))
    assert result.returncode == 0, result.stderr
    data = json.loads(report.read_text())
    assert data["status"] == "ok" and data["interrupted"] is False
    return data


# ---- faults: (arguments, expected outcome, what the fault must have altered) --------------------
# The unbalance scenario (6000 rpm, 0.05 s here) levitates stably without a fault (checked by
# test_the_baseline_levitates), so each outcome below is the fault's doing; onset 5 ms.
U = ["--scenario", "unbalance", "--duration", "0.05"]
FAULTS = {
    "stuck sensor A x": (U + ["--fault", "sensor-stuck", "--fault-axis", "0"], "touchdown", "altered_samples"),
    "noisy sensor B y, 0.05 pu": (U + ["--fault", "sensor-noise", "--fault-axis", "3"], "recovered", "altered_samples"),
    "noisy sensor B y, 0.2 pu": (U + ["--fault", "sensor-noise", "--fault-axis", "3", "--fault-value", "0.2"],
                                 "touchdown", "altered_samples"),
    # severities chosen for the retuned controllers (b2184bb): they keep unbalance currents below
    # 0.3 pu, so the limit must bite (0.12 pu) to test a recovery, and a slew limit of 0.01 pu per
    # sample no longer loses the rotor, 0.002 does
    "coil current limit 0.12 pu": (U + ["--fault", "current-limit", "--fault-value", "0.12"], "recovered",
                                   "altered_dac_writes"),
    "coil current limit 0.05 pu": (U + ["--fault", "current-limit", "--fault-value", "0.05"], "touchdown",
                                   "altered_dac_writes"),
    "amplifier saturation 0.01 pu/sample": (U + ["--fault", "amplifier-saturation"], "recovered",
                                            "altered_dac_writes"),
    "amplifier saturation 0.002 pu/sample": (U + ["--fault", "amplifier-saturation", "--fault-value", "0.002"],
                                             "touchdown", "altered_dac_writes"),
    "blade loss 1 pu": (U + ["--fault", "blade-loss", "--fault-value", "1.0"], "touchdown", None),
    "blade loss 0.1 pu": (U + ["--fault", "blade-loss", "--fault-value", "0.1"], "recovered", None),
}


@pytest.mark.scenario
def test_the_baseline_levitates(tmp_path):
    r = run_report(tmp_path, *U)
    print(f"baseline: {r['fault']}, stable {r['stable']}, touchdown {r['touchdown']}, saturations {r['saturations']}")
    assert r["fault"]["kind"] == "none" and r["fault"]["outcome"] == "recovered"
    assert r["stable"] and not r["touchdown"] and r["saturations"] == 0


@pytest.mark.scenario
@pytest.mark.parametrize("case", sorted(FAULTS))
def test_fault_outcome_is_reported(case, tmp_path):
    args, expected, altered = FAULTS[case]
    r = run_report(tmp_path, *args)
    f = r["fault"]
    print(f"FAULT {case}: outcome {f['outcome']} at {f['outcome_time_s']} s (onset {f['onset_s']} s), "
          f"max deviation {f['max_deviation_pu']:.3g} pu, altered samples {f['altered_samples']}, "
          f"DAC writes {f['altered_dac_writes']}, touchdown {r['touchdown']} at {r['touchdown_time_s']}, "
          f"saturations {r['saturation_detail']}")
    assert f["kind"] == args[args.index("--fault") + 1]
    assert f["outcome"] == expected
    assert f["onset_s"] == pytest.approx(0.005)
    assert f["outcome_time_s"] is not None
    if expected == "touchdown":
        assert r["touchdown"] is True and f["outcome_time_s"] >= f["onset_s"]
        assert f["outcome_time_s"] == pytest.approx(r["touchdown_time_s"], abs=1e-5) or \
            r["touchdown_time_s"] < f["outcome_time_s"]
        assert r["stable"] is False
    else:
        # back within the stable band at the last sample and since outcome_time_s (a noisy sensor
        # still jitters, so the report's "stable", a max over the final window, may say no)
        assert r["touchdown"] is False and f["outcome_time_s"] >= f["onset_s"]
    if altered:
        assert f[altered] > 0, f"the fault changed nothing ({altered} = 0)"
    print(f"tried 1 fault case: {case}")


@pytest.mark.scenario
def test_saturation_is_counted_per_block(tmp_path):
    """A step force beyond 1 pu drives the MAC engine into saturation; the report counts it per
    block (mac, interp), and the paper's 0.6 pu load does not saturate at all."""
    rows = []
    for name, args in {"unbalance alone": ["--scenario", "unbalance"],
                       "1.5 pu": ["--scenario", "unbalance", "--force", "1.5"],
                       "1.5 pu, compensation": ["--scenario", "compensation", "--compensation", "on",
                                                "--force", "1.5"]}.items():
        r = run_report(tmp_path, *args, "--duration", "0.03")
        rows.append((name, r["saturation_detail"], r["saturations"]))
        print(f"SATURATION {name}: {r['saturation_detail']} (total {r['saturations']}), touchdown {r['touchdown']}")
        assert r["saturations"] == r["saturation_detail"]["mac"] + r["saturation_detail"]["interp"]
    assert rows[0][2] == 0, "the unbalance alone saturates nothing"
    assert rows[1][1]["mac"] > 0, "1.5 pu saturates the MAC write-back"
    assert rows[2][1]["mac"] + rows[2][1]["interp"] + rows[2][1]["interp_clamps"] > 0
    print(f"tried {len(rows)} loads")


@pytest.mark.scenario
def test_on_overrun_option_and_no_overrun_in_the_bench(tmp_path):
    """The bench's programs fit the period (4096-word program RAM, 5000 clocks), so a real run has
    no overrun; --on-overrun stop then changes nothing. The stop itself is tested with a controller
    that overruns (faults.overrun, GoogleTest)."""
    r = run_report(tmp_path, "--scenario", "unbalance", "--duration", "0.02", "--on-overrun", "stop")
    print(f"overruns {r['overruns']}, first {r['overrun_first_s']}, stopped {r['stopped']}")
    assert r["overruns"] == 0 and r["overrun_first_s"] is None and r["stopped"] is None


# ---- SIGINT --------------------------------------------------------------------------------------
@pytest.mark.unit
def test_sigint_flushes_csv_lcm_log_and_a_partial_report(tmp_path):
    report, table, log = tmp_path / "r.json", tmp_path / "r.csv", tmp_path / "r.lcm"
    proc = subprocess.Popen([str(hil_bench()), "--scenario", "unbalance", "--duration", "30", "--realtime",
                             "--report", str(report), "--csv", str(table), "--lcm-log", str(log),
                             "--lcm-rate", "20000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # The CSV is written beside its name (.r.csv.tmp.XXXXXX, docs/hil_bench.md "Output files") and
    # put in place when the run ends: wait for its first rows there.
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and not any(p.stat().st_size > 0 for p in tmp_path.glob(".r.csv.tmp.*")):
        time.sleep(0.1)
    time.sleep(0.8)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    r = json.loads(report.read_text())
    rows = table.read_text().splitlines()
    decoded, problems = lcm_log_check.check(log, table, None)
    messages = decoded[lcm_log_check.SIGNALS_CHANNEL]
    print(f"SIGINT: exit {proc.returncode}, stderr {err.strip()!r}, stopped at {r.get('simulated_s')} s, "
          f"CSV {len(rows) - 1} rows, LCM log {len(messages)} messages, {len(problems)} differences")
    assert proc.returncode == 130
    assert r["interrupted"] is True and r["status"] == "error" and "interrupted" in r["error"]
    assert r["stopped"] and 0 < r["simulated_s"] < 30
    assert len(rows) - 1 == r["outputs"]["csv_rows"] == r["samples"], "the CSV is complete up to the stop"
    assert len(messages) == len(rows) - 1 and not problems, "the LCM log holds every row, equal to the CSV"
    assert decoded[lcm_log_check.COUNTERS_CHANNEL], "the final counters were published"
    assert len(err.strip().splitlines()) == 1


# ---- bad command lines: (arguments, a word the one-line message must contain) ---------------------
BAD_COMMAND_LINES = [
    # wrong type
    (["--duration", "abc"], "--duration"), (["--speed", "fast"], "--speed"), (["--seed", "-x"], "--seed"),
    (["--seed", "1.5"], "--seed"), (["--force", "big"], "--force"), (["--reference", "up"], "--reference"),
    (["--plant-step", "ten"], "--plant-step"), (["--plant-step", "2.5"], "--plant-step"),
    (["--lcm-rate", "often"], "--lcm-rate"), (["--fault-time", "soon"], "--fault-time"),
    (["--fault-axis", "x"], "--fault-axis"), (["--fault-value", "lots"], "--fault-value"),
    # value not among the choices
    (["--scenario", "levitate"], "levitate"), (["--compensation", "yes"], "--compensation"),
    (["--touchdown", "maybe"], "--touchdown"), (["--interpolator", "cubic"], "--interpolator"),
    (["--controller", "pid"], "pid"), (["--fault", "meltdown"], "--fault"),
    (["--on-overrun", "ignore"], "--on-overrun"),
    # out of range
    (["--duration", "0"], "--duration"), (["--duration", "-1"], "--duration"), (["--duration", "61"], "--duration"),
    (["--duration", "nan"], "--duration"), (["--speed", "1e9"], "--speed"), (["--speed", "-40000"], "--speed"),
    (["--force", "3"], "--force"), (["--reference", "0.95"], "--reference"), (["--plant-step", "0"], "--plant-step"),
    (["--plant-step", "300"], "--plant-step"), (["--plant-step", "-500"], "--plant-step"),
    (["--lcm-rate", "0"], "--lcm-rate"), (["--lcm-rate", "1e6"], "--lcm-rate"),
    (["--fault", "sensor-stuck", "--fault-axis", "4"], "--fault-axis"),
    (["--fault", "sensor-noise", "--fault-axis", "-1"], "--fault-axis"),
    (["--fault", "sensor-noise", "--fault-value", "0"], "--fault-value"),
    (["--fault", "current-limit", "--fault-value", "1.5"], "--fault-value"),
    (["--fault", "amplifier-saturation", "--fault-value", "-0.1"], "--fault-value"),
    (["--fault", "blade-loss", "--speed", "6000", "--fault-value", "5"], "--fault-value"),
    (["--fault", "current-limit", "--fault-time", "1"], "--fault-time"),
    (["--fault", "current-limit", "--fault-time", "-0.1"], "--fault-time"),
    # bad combinations
    (["--fault", "blade-loss"], "blade-loss"), (["--fault-time", "0.01"], "--fault"),
    (["--fault", "current-limit", "--fault-axis", "1"], "--fault-axis"),
    (["--fault", "sensor-stuck", "--fault-value", "0.2"], "--fault-value"),
    (["--controller", "float", "--trace", "t.fst"], "--trace"),
    (["--controller", "float", "--compare-float"], "--compare-float"),
    # missing argument
    (["--scenario"], "--scenario"), (["--duration"], "--duration"), (["--fault"], "--fault"),
    (["--fault-value"], "--fault-value"), (["--on-overrun"], "--on-overrun"), (["--report"], "--report"),
    (["--csv"], "--csv"), (["--model"], "--model"),
    # unknown option, stray argument
    (["--durtion", "1"], "--durtion"), (["extra"], "extra"),
]


@pytest.mark.unit
def test_bad_command_lines_are_one_line_and_non_zero(tmp_path):
    failures = []
    for args, word in BAD_COMMAND_LINES:
        extra = [] if "--duration" in args else ["--duration", "0.01"]
        result = run(*extra, *args, timeout=60)  # args last: a missing argument is at the end
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        ok = (result.returncode == 2 and len(lines) == 1 and lines[0].startswith("hil_bench: error:")
              and word in lines[0])
        if not ok:
            failures.append(f"{args}: exit {result.returncode}, stderr {lines}")
        else:
            print(f"  {' '.join(args):55s} -> {lines[0][:110]}")
    print(f"tried {len(BAD_COMMAND_LINES)} bad command lines, {len(failures)} failed")
    assert not failures, "\n".join(failures)
