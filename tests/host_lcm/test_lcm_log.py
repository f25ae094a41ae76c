"""The demo publisher's LCM log, decoded with the lcm-gen Python types and checked field by field.

lcm_publish_demo (host/lcm/lcm_publish_demo.cpp) publishes samples whose every field is a known
function of the sample index; it writes a file:// log and a CSV mirror of what it published. Here
the log is decoded (lcm.EventLog + build/lcm/python/amb) and compared with the CSV bit for bit and
with the demo's formulas recomputed independently. udpm:// runs only inside a private network
namespace with multicast routed to lo (never out of this machine), skipped when that is not allowed.
"""

from __future__ import annotations

import doctest
import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import lcm_log_check  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from gen.contract import CONTRACT  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SAMPLE_CLOCKS = CONTRACT.sample_clocks   # Ts = 50 us at 100 MHz (config/hardware.toml)
CLOCK_HZ = float(CONTRACT.clock_hz)
OMEGA = 2.0 * math.pi * 50.0  # the demo's 50 Hz
AIR_GAP_UM = 500.0
UDPM_URL = "udpm://239.255.76.67:7667?ttl=0"


def demo_path() -> Path:
    path = Path(os.environ.get("AMB_LCM_DEMO", ROOT / "build" / "host" / "lcm" / "lcm_publish_demo"))
    if not path.is_file():
        pytest.fail(f"no lcm_publish_demo at {path}: cmake --build build --target lcm_publish_demo")
    return path


def run_demo(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    result = subprocess.run([str(demo_path()), *args], capture_output=True, text=True, timeout=30)
    if check and result.returncode != 0:
        pytest.fail(f"lcm_publish_demo {' '.join(args)} failed ({result.returncode}): {result.stderr.strip()}")
    return result


def published_clocks(samples: int, rate_hz: int) -> list[int]:
    """Clocks the decimator passes: the first sample of each period of 1e8 / rate_hz clocks."""
    seen: set[int] = set()
    out = []
    for k in range(samples):
        clock = k * SAMPLE_CLOCKS
        period = clock * rate_hz // int(CLOCK_HZ)
        if period not in seen:
            seen.add(period)
            out.append(clock)
    return out


def wave(amplitude: float, phase: float, t: float) -> float:
    return amplitude * math.sin(OMEGA * t + phase)


def expected_signals(k: int, n: int) -> dict[str, float | int | bool]:
    """The demo's AMB_SIGNALS sample k of n, column by column (formulas of lcm_publish_demo.cpp)."""
    clock = k * SAMPLE_CLOCKS
    t = clock / CLOCK_HZ
    out: dict[str, float | int | bool] = {"utime": clock // 100, "cycle": clock, "sample": k, "time_s": t}
    fields = [("sensor_position_um", 100.0, 0.0), ("bearing_position_um", 80.0, 0.1),
              ("current_reference_a", 2.0, 0.2), ("coil_current_a", 1.9, 0.3), ("bearing_force_n", 300.0, 0.4)]
    for name, amplitude, offset in fields:
        for j in range(4):
            out[f"{name}[{j}]"] = wave(amplitude, j * math.pi / 2.0 + offset, t)
    for j in range(4):
        out[f"sensor_position_pu[{j}]"] = out[f"sensor_position_um[{j}]"] / AIR_GAP_UM
        out[f"bearing_position_pu[{j}]"] = out[f"bearing_position_um[{j}]"] / AIR_GAP_UM
        for plane, offset in (("x", 0.5), ("y", 0.6)):
            value = wave(10.0 / 2 ** j, j * math.pi / 2.0 + offset, t)
            out[f"modal_weighting_{plane}_um[{j}]"] = value
            out[f"modal_weighting_{plane}_pu[{j}]"] = value / AIR_GAP_UM
    step = k >= n // 2
    out["disturbance_force_n[0]"] = 600.0 if step else 0.0
    out["disturbance_force_n[1]"] = -300.0 if step else 0.0
    out["has_float_controller"] = k % 2 == 0
    for j in range(4):
        out[f"float_current_reference_a[{j}]"] = (wave(2.1, j * math.pi / 2.0 + 0.7, t) if k % 2 == 0
                                                  else math.nan)
    return out


def expected_counters(k: int, n: int) -> dict[str, float | int | bool]:
    """The demo's AMB_COUNTERS sample k of n."""
    clock = k * SAMPLE_CLOCKS
    t = clock / CLOCK_HZ
    return {"utime": clock // 100, "cycle": clock, "samples": k + 1,
            "compute_cycles": 1000 + k % 7, "compute_cycles_max": 1000 + min(k, 6),
            "adc_to_dac_latency_clocks": 300 + k % 5, "adc_to_dac_latency_max_clocks": 300 + min(k, 4),
            "overruns": k // 1000, "saturations": k // 100, "touchdown": k >= n // 2,
            "real_time_factor": 0.5 + 0.25 * math.sin(OMEGA * t), "wall_time_s": 2.0 * t}


def formula_problems(messages, expected, n: int) -> list[str]:
    """Every field of every message against the demo's formula (1e-12 relative: libm vs Python sin)."""
    problems = []
    for message in messages:
        got = lcm_log_check.flatten(message)
        k = got["cycle"] // SAMPLE_CLOCKS
        want = expected(k, n)
        if set(want) != set(got):
            return [f"columns differ: {sorted(set(want) ^ set(got))}"]
        for column, value in want.items():
            if isinstance(value, float):
                ok = (math.isnan(value) and math.isnan(got[column])) or \
                    math.isclose(value, got[column], rel_tol=1e-12, abs_tol=1e-12)
            else:
                ok = value == got[column]
            if not ok:
                problems.append(f"k={k} {column}: formula {value!r}, log {got[column]!r}")
    return problems


@pytest.mark.unit
def test_module_doctests():
    failures, tried = doctest.testmod(lcm_log_check)
    assert tried > 0 and failures == 0


@pytest.mark.unit
def test_file_log_decodes_to_what_the_demo_published(tmp_path):
    n, rate, counters_rate = 2000, 1000, 100   # 0.1 s of simulated time
    log, signals_csv, counters_csv = tmp_path / "demo.lcm", tmp_path / "signals.csv", tmp_path / "counters.csv"
    out = run_demo("--url", f"file://{log}?mode=w", "--samples", str(n), "--rate", str(rate),
                   "--counters-rate", str(counters_rate), "--signals-csv", str(signals_csv),
                   "--counters-csv", str(counters_csv))
    print(" ", out.stdout.strip())
    decoded, problems = lcm_log_check.check(log, signals_csv, counters_csv)
    assert not problems, "\n".join(problems)

    amb = lcm_log_check.import_types()
    signals, counters = decoded["AMB_SIGNALS"], decoded["AMB_COUNTERS"]
    # The CSV mirror covers every field of the types (a field added to a .lcm file but not to the
    # publisher's CSV columns fails the header check above; this checks the count as well).
    header = lcm_log_check.read_csv(signals_csv)[0]
    assert header == lcm_log_check.columns(amb.signals_t) and len(header) == 55
    assert lcm_log_check.read_csv(counters_csv)[0] == lcm_log_check.columns(amb.counters_t)

    want_signals, want_counters = published_clocks(n, rate), published_clocks(n, counters_rate)
    print(f"  AMB_SIGNALS at {rate} Hz: expected {len(want_signals)}, got {len(signals)}; "
          f"AMB_COUNTERS at {counters_rate} Hz: expected {len(want_counters)}, got {len(counters)}")
    assert [m.cycle for m in signals] == want_signals
    assert [m.cycle for m in counters] == want_counters

    problems = formula_problems(signals, expected_signals, n) + formula_problems(counters, expected_counters, n)
    assert not problems, "\n".join(problems[:20])
    # Both halves of the run are in the log: the disturbance step, touchdown, NaN float references.
    assert signals[0].disturbance_force_n[0] == 0.0 and signals[-1].disturbance_force_n[0] == 600.0
    assert not counters[0].touchdown and counters[-1].touchdown
    assert all(m.has_float_controller for m in signals)  # published k are multiples of 20: even


@pytest.mark.unit
def test_odd_samples_carry_nan_and_the_check_catches_a_tampered_csv(tmp_path):
    # At 20 kHz every sample is published: odd ones have no float controller (NaN references).
    log, signals_csv = tmp_path / "all.lcm", tmp_path / "all.csv"
    run_demo("--url", f"file://{log}?mode=w", "--samples", "41", "--rate", "20000",
             "--signals-csv", str(signals_csv))
    decoded, problems = lcm_log_check.check(log, signals_csv, None)
    assert not problems, "\n".join(problems)
    signals = decoded["AMB_SIGNALS"]
    assert len(signals) == 41
    assert not signals[1].has_float_controller and all(math.isnan(x) for x in signals[1].float_current_reference_a)
    assert not formula_problems(signals, expected_signals, 41)

    # One changed digit in one cell must be found (the comparison is not vacuous).
    lines = signals_csv.read_text().splitlines()
    cells = lines[5].split(",")
    column = lines[0].split(",").index("bearing_force_n[2]")
    cells[column] = repr(float(cells[column]) * (1 + 1e-15))
    lines[5] = ",".join(cells)
    tampered = tmp_path / "tampered.csv"
    tampered.write_text("\n".join(lines) + "\n")
    _, problems = lcm_log_check.check(log, tampered, None)
    assert len(problems) == 1 and "bearing_force_n[2]" in problems[0], problems


@pytest.mark.unit
def test_decimation_of_rates_that_do_not_divide_the_sample_rate(tmp_path):
    n = 3000
    for rate, counters_rate in ((333, 7), (6000, 1)):
        log = tmp_path / f"r{rate}.lcm"
        run_demo("--url", f"file://{log}?mode=w", "--samples", str(n), "--rate", str(rate),
                 "--counters-rate", str(counters_rate))
        decoded, _ = lcm_log_check.check(log, None, None)
        got_s = [m.cycle for m in decoded["AMB_SIGNALS"]]
        got_c = [m.cycle for m in decoded["AMB_COUNTERS"]]
        print(f"  {rate} Hz / {counters_rate} Hz over {n} samples: signals expected "
              f"{len(published_clocks(n, rate))} got {len(got_s)}, counters expected "
              f"{len(published_clocks(n, counters_rate))} got {len(got_c)}")
        assert got_s == published_clocks(n, rate)
        assert got_c == published_clocks(n, counters_rate)


@pytest.mark.unit
@pytest.mark.parametrize("url, fix", [
    ("file:///nonexistent_amb_folder/x.lcm?mode=w", "create it or choose another --lcm-log FILE"),
    ("file://x.lcm", "add ?mode=w"),
    ("not-a-url", "use --lcm-log FILE or memq://"),
])
def test_bad_url_is_one_line_naming_it_and_exit_2(url, fix):
    result = run_demo("--url", url, "--samples", "3", check=False)
    ours = [line for line in result.stderr.splitlines() if line.startswith("lcm_publish_demo:")]
    print(f"  {url}: rc {result.returncode}: {ours}")
    assert result.returncode == 2
    assert len(ours) == 1 and url in ours[0] and fix in ours[0], result.stderr


# ------------------------------------------------------------------ udpm in a private netns

def private_netns_available() -> bool:
    if os.geteuid() != 0 or shutil.which("unshare") is None or shutil.which("ip") is None:
        return False
    probe = subprocess.run(["unshare", "-n", "sh", "-c", "ip link set lo up"], capture_output=True, timeout=10)
    return probe.returncode == 0


needs_netns = pytest.mark.skipif(not private_netns_available(),
                                 reason="udpm test needs root and `unshare -n` (a private network namespace)")

RECEIVER = textwrap.dedent("""
    import json, subprocess, sys
    import lcm
    sys.path.insert(0, sys.argv[1])
    import amb
    lc = lcm.LCM(sys.argv[2])
    got = {"AMB_SIGNALS": [], "AMB_COUNTERS": []}
    lc.subscribe("AMB_.*", lambda channel, data: got[channel].append(data))
    demo = subprocess.Popen(sys.argv[3:])
    while demo.poll() is None:
        lc.handle_timeout(50)
    while lc.handle_timeout(300) > 0:
        pass
    signals = [amb.signals_t.decode(d) for d in got["AMB_SIGNALS"]]
    counters = [amb.counters_t.decode(d) for d in got["AMB_COUNTERS"]]
    print(json.dumps({"rc": demo.returncode, "signal_clocks": [m.cycle for m in signals],
                      "counter_clocks": [m.cycle for m in counters],
                      "sensor_a_x_um": [m.sensor_position_um[0] for m in signals]}))
""")


@pytest.mark.unit
@needs_netns
def test_udpm_inside_a_private_network_namespace():
    n, rate, counters_rate = 400, 1000, 100
    script = ("ip link set lo up && ip route add 239.0.0.0/8 dev lo && exec \"$0\" \"$@\"")
    cmd = ["unshare", "-n", "sh", "-c", script, sys.executable, "-c", RECEIVER,
           str(lcm_log_check.types_dir()), UDPM_URL,
           str(demo_path()), "--url", UDPM_URL, "--samples", str(n), "--rate", str(rate),
           "--counters-rate", str(counters_rate)]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    print(f"  udpm in a private netns: {len(report['signal_clocks'])} AMB_SIGNALS "
          f"(expected {len(published_clocks(n, rate))}), {len(report['counter_clocks'])} AMB_COUNTERS "
          f"(expected {len(published_clocks(n, counters_rate))})")
    assert report["rc"] == 0
    assert report["signal_clocks"] == published_clocks(n, rate)
    assert report["counter_clocks"] == published_clocks(n, counters_rate)
    for clock, value in zip(report["signal_clocks"], report["sensor_a_x_um"]):
        assert math.isclose(value, expected_signals(clock // SAMPLE_CLOCKS, n)["sensor_position_um[0]"],
                            rel_tol=1e-12, abs_tol=1e-12)


@pytest.mark.unit
@needs_netns
def test_udpm_without_a_multicast_route_is_an_lcm_error():
    # A fresh namespace: lo down, no route at all, so LCM cannot find a multicast route.
    result = subprocess.run(["unshare", "-n", str(demo_path()), "--url", UDPM_URL, "--samples", "3"],
                            capture_output=True, text=True, timeout=30)
    ours = [line for line in result.stderr.splitlines() if line.startswith("lcm_publish_demo:")]
    print(f"  udpm with no route: rc {result.returncode}: {ours}")
    assert result.returncode == 2
    assert len(ours) == 1 and UDPM_URL in ours[0] and "add a multicast route" in ours[0], result.stderr


# ------------------------------------------------------------------ the jar lcm-spy needs

@pytest.mark.unit
def test_types_jar_holds_both_classes():
    """build/lcm/amb_types.jar (target amb_types_jar) is what scripts/lcm_spy.sh puts on lcm-spy's
    classpath; without it lcm-spy shows `?? <hash>` for our channels."""
    import zipfile

    jar = Path(os.environ.get("AMB_LCM_TYPES_JAR", ROOT / "build" / "lcm" / "amb_types.jar"))
    if not jar.is_file():
        if shutil.which("javac") is None or shutil.which("jar") is None:
            pytest.skip("no javac/jar on this machine: amb_types_jar is skipped (lcm-spy cannot decode)")
        pytest.fail(f"javac is here but {jar} is missing: cmake --build build --target amb_types_jar")
    names = set(zipfile.ZipFile(jar).namelist())
    print(f"  {jar.name}: {sorted(n for n in names if n.endswith('.class'))}")
    assert {"amb/signals_t.class", "amb/counters_t.class"} <= names
