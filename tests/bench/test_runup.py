"""The run-up with gain scheduling over speed (ctest bench.runup, label ``scenario``).

`runup`: the rotor from 0 to 6000 rpm over 1 s with config/bench_plant.toml's unbalance,
flexible_balanced, HDL in the loop. With the schedule on, the bench streams each next design's
program image into the shadow bank while the controller runs and swaps at a sample boundary; the
float controller in the loop and the float shadow switch at the same sample. With it off the
standstill design is kept all the way: what that does is what the report says (it touches down).
The per-sample, bit-exact check of the HDL's DAC words against the golden controller on the same
design schedule is bench.runup.golden (tests/bench/test_runup_golden.cpp).
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_hil_bench import gate, report_dir, run_ok  # noqa: E402
from test_unbalance import check_vibration_zones, clearance_pu  # noqa: E402

SAMPLE_CLOCKS = 5000
DESIGNS = [0.0, 1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]   # config/controller.toml [schedule]


def print_swaps(r: dict) -> None:
    g = r["gain_schedule"]
    for w in g["swaps"]:
        print(f"  swap at {w['time_s']:.5f} s, {w['speed_rpm']:7.1f} rpm: design {w['from_design_rpm']:g} -> "
              f"{w['to_design_rpm']:g} rpm, {w['words']} words from clock {w['first_word_clock']}, request at clock "
              f"{w['request_clock']}, effect at tick {w['effect_clock']} ({w['effect_time_s']} s)")


_cache: dict[str, dict] = {}


def runup(schedule: str) -> dict:
    if schedule not in _cache:
        _cache[schedule] = run_ok(f"runup_schedule_{schedule}", "--scenario", "runup", "--skip-idle", "--schedule",
                                  schedule, *(["--compare-float"] if schedule == "on" else []))
    return _cache[schedule]


@pytest.mark.scenario
def test_runup_with_gain_schedule_swaps_in_order_and_levitates():
    r = runup("on")
    g = r["gain_schedule"]
    print_swaps(r)
    clear, base = clearance_pu(r), r["position_base_um"]
    peak = g["peak_bearing_displacement_pu"]
    gate(f"runup 0 -> {r['speed_rpm']:g} rpm in {r['simulated_s']:g} s, gain schedule on",
         f"retainer clearance {clear:.3f} pu ({clear * base:.0f} um), no touchdown",
         f"{len(g['swaps'])} swaps, peak bearing displacement {peak:.4f} pu ({peak * base:.2f} um), touchdown "
         f"{g['touchdown']}", f"{clear - peak:.4f} pu ({(clear - peak) * base:.0f} um)")
    assert g["enabled"] is True and g["start_design_rpm"] == 0.0 and g["final_design_rpm"] == 6000.0
    # every expected swap, in order: 0 -> 1000 -> ... -> 6000, each past its midpoint + hysteresis
    assert [(w["from_design_rpm"], w["to_design_rpm"]) for w in g["swaps"]] == list(zip(DESIGNS, DESIGNS[1:]))
    for w in g["swaps"]:
        midpoint = 0.5 * (w["from_design_rpm"] + w["to_design_rpm"])
        assert midpoint + g["hysteresis_rpm"] < w["speed_rpm"] < midpoint + g["hysteresis_rpm"] + 1.0
        assert w["words"] == 4096 and w["request_clock"] == w["first_word_clock"] + w["words"] - 1
        # effective at a sample tick: the first one at or after the request
        assert w["effect_clock"] % SAMPLE_CLOCKS == 0
        assert 0 <= w["effect_clock"] - w["request_clock"] < SAMPLE_CLOCKS
    effects = [w["effect_clock"] for w in g["swaps"]]
    assert effects == sorted(effects)
    # the HDL's own view: its samples changed bank exactly at those ticks, its counter has every swap
    assert g["hdl_bank_change_clocks"] == effects
    assert g["hdl_bank_swap_count"] == 1 + len(g["swaps"])   # and the start-up load's swap
    assert g["hdl_streamed_words"] == 4096 * len(g["swaps"])
    # the float controller in the loop switched at the same samples
    assert [w["effect_clock"] for w in r["float"]["gain_schedule"]["swaps"]] == effects
    # HDL vs float in the loop: the existing gate (rms within 1 % of the peak at sensor one)
    rms, speak = r["hdl_vs_float_rms_pu"], r["sensor1_peak_pu"]
    gate("runup: HDL vs float controller in the loop, same design schedule", "rms within 1 % of the sensor-one peak",
         f"{rms:.3g} pu = {100 * rms / speak:.3g} % of {speak:.3g} pu; open-loop shadow DAC difference rms "
         f"{r['hdl_vs_float_current_rms_pu']:.3g} pu, max {r['hdl_vs_float_current_max_pu']:.3g} pu",
         f"{0.01 * speak - rms:.3g} pu")
    assert r["hdl_vs_float_samples"] == r["samples"]
    assert rms <= 0.01 * speak
    assert r["touchdown"] is False and g["touchdown"] is False and g["touchdown_time_s"] is None
    assert peak < clear and g["peak_over_clearance"] < 1.0
    assert r["overruns"] == 0 and r["saturations"] == 0
    check_vibration_zones(r, "run-up with the gain schedule")
    # the CSV's design column: each sample's design, switching at the effect ticks
    with open(report_dir() / "runup_schedule_on.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == r["samples"]
    for row in rows:
        clock = int(row["cycle"])
        expected = DESIGNS[sum(1 for e in effects if e <= clock)]
        assert float(row["controller_design_speed_rpm"]) == expected, clock
    assert float(rows[-1]["rotor_speed_rpm"]) == r["speed_rpm"]


@pytest.mark.scenario
def test_runup_without_gain_schedule_reports_what_happens():
    off = runup("off")
    g = off["gain_schedule"]
    clear, base = clearance_pu(off), off["position_base_um"]
    peak = g["peak_bearing_displacement_pu"]
    on_peak = runup("on")["gain_schedule"]["peak_bearing_displacement_pu"]
    gate("runup 0 -> 6000 rpm, gain schedule off (the 0 rpm design kept)", "what the report says",
         f"touchdown {g['touchdown']} at {g['touchdown_time_s']} s ({g['touchdown_speed_rpm']} rpm), peak bearing "
         f"displacement {peak:.3f} pu ({peak * base:.0f} um) vs clearance {clear:.3f} pu; with the schedule "
         f"{on_peak:.4f} pu ({on_peak * base:.1f} um)", "-")
    assert g["enabled"] is False and g["swaps"] == [] and g["hdl_bank_swap_count"] == 1
    assert g["start_design_rpm"] == g["final_design_rpm"] == 0.0
    assert off["controller_design_speed_rpm"] == 0.0
    # the report is consistent with itself: the section's figures are the run's
    assert g["touchdown"] == off["touchdown"] and g["touchdown_time_s"] == off["touchdown_time_s"]
    assert g["peak_bearing_displacement_pu"] == off["max_bearing_displacement_pu"]
    # what happens (measured, docs/hil_bench.md): the standstill design loses the rotor on the way up
    assert off["touchdown"] is True and off["stable"] is False
    assert 0.0 < g["touchdown_time_s"] < off["simulated_s"]
    assert g["touchdown_speed_rpm"] == pytest.approx(6000.0 * g["touchdown_time_s"] / off["simulated_s"])
    assert peak > clear > on_peak


@pytest.mark.scenario
def test_schedule_option_only_for_a_run_up():
    from test_hil_bench import run
    result = run("--scenario", "unbalance", "--schedule", "on", "--duration", "0.001")
    assert result.returncode == 2
    assert "--schedule on: only for a scenario whose speed changes" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    result = run("--scenario", "runup", "--plant-method", "transition", "--duration", "0.001")
    assert result.returncode == 2 and "use --plant-method rk4" in result.stderr
