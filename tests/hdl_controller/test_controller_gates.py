"""Controller gates of the HDL part, read from build/reports/controller_gates.json (the
`controller_gates` target merges controller_gates.d/*.json; the ctest fixture
controller.gates.build builds it first). Each prints the budget or paper figure, ours and the
margin.

The paper gives no controller latency or accuracy figure: the budget is the sample period
(Ts = 50 us = 5000 clocks at 100 MHz, section VI-B: "a simple pipelined MAC ... is sufficient"),
and the HDL-vs-float bound is the one derived from the formats (tests/hdl_controller/
test_controller_accuracy.cpp states the derivation).
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from gen.contract import CONTRACT  # noqa: E402

REPORT = Path(os.environ.get("AMB_REPORT_DIR", Path(__file__).resolve().parents[2] / "build" / "reports"))
MODEL = Path(os.environ.get("AMB_MODEL_DIR", Path(__file__).resolve().parents[2] / "build" / "model"))
SAMPLE_CLOCKS = CONTRACT.sample_clocks      # Ts = 50 us at 100 MHz (config/hardware.toml)
CLOCK_US = 1e6 / CONTRACT.clock_hz
HDL_KEYS = ("compute_cycles", "adc_to_dac_cycles", "nonzero_coefficients", "hdl_vs_float_max_pu")


# The controller variants of config/controller.toml (rigid, flexible_balanced,
# flexible_attenuating, flexible_compensated): fewer in controller.json means the model or its
# format moved, and a parametrised gate would pass on nothing.
MIN_VARIANTS = 4


def variant_names() -> list[str]:
    """The variants of build/model/controller.json; an error (at collection, so the ctest entry
    fails) when the file is missing or lists fewer than MIN_VARIANTS."""
    path = MODEL / "controller.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} missing: build the model first (`cmake --build build --target model`)")
    data = json.loads(path.read_text())
    names = list(data.get("variants") or [k for k, v in data.items() if isinstance(v, dict) and "A" in v])
    if len(names) < MIN_VARIANTS:
        raise ValueError(f"{path}: {len(names)} controller variants ({names}), expected at least {MIN_VARIANTS}: "
                         "the model or its format changed; rebuild it or update this gate")
    return names


VARIANTS = variant_names()


@pytest.fixture(scope="module")
def gates() -> dict:
    path = REPORT / "controller_gates.json"
    if not path.is_file():
        pytest.fail(f"{path} missing: run `cmake --build build --target controller_gates` "
                    f"(ctest fixture controller.gates.build)")
    return json.loads(path.read_text())


def figures(gates: dict, variant: str) -> dict:
    v = gates.get(variant)
    if not isinstance(v, dict):
        pytest.fail(f"controller_gates.json: no variant '{variant}' (the controller_gates_hdl part did not run)")
    missing = [k for k in HDL_KEYS if k not in v]
    if missing:
        pytest.fail(f"controller_gates.json: {variant}: no {', '.join(missing)} (controller_gates_hdl part)")
    return v


@pytest.mark.latency
@pytest.mark.parametrize("variant", VARIANTS)
def test_compute_within_sample_period(gates, variant):
    v = figures(gates, variant)
    ours = v["compute_cycles"]
    print(f"\n[gate] {variant}: compute + interpolation per sample: budget {SAMPLE_CLOCKS} clk (Ts = 50 us), "
          f"ours {ours} clk ({v['nonzero_coefficients']} MACs, max of {v['samples']} samples), "
          f"margin {SAMPLE_CLOCKS - ours} clk")
    assert 0 < ours <= SAMPLE_CLOCKS
    assert ours <= v["predicted_compute_cycles"], "gen/controller_programs.py's prediction is not an upper bound"
    assert v["hdl_overruns"] == 0


@pytest.mark.latency
@pytest.mark.parametrize("variant", VARIANTS)
def test_adc_to_dac_latency_beside_ts(gates, variant):
    v = figures(gates, variant)
    ours = v["adc_to_dac_cycles"]
    print(f"\n[gate] {variant}: ADC-to-DAC latency: Ts {SAMPLE_CLOCKS} clk = 50 us, ours {ours} clk = "
          f"{ours * CLOCK_US:.2f} us ({100.0 * ours / SAMPLE_CLOCKS:.1f} % of Ts), margin {SAMPLE_CLOCKS - ours} clk")
    # the DAC is written as soon as the output rows (or the interpolations) are done: before the
    # state update completes
    assert 0 < ours < v["compute_cycles"] <= SAMPLE_CLOCKS


@pytest.mark.accuracy
@pytest.mark.parametrize("variant", VARIANTS)
def test_hdl_against_float_reference(gates, variant):
    v = figures(gates, variant)
    one, one_bound = v["hdl_vs_float_one_step_max_pu"], v["hdl_vs_float_one_step_bound_pu"]
    print(f"\n[gate] {variant}: HDL vs float, one step: bound {one_bound:.3g} pu (formats), ours {one:.3g} pu, "
          f"margin {one_bound - one:.3g} pu, violations {v['hdl_vs_float_one_step_violations']}")
    assert v["hdl_vs_float_one_step_violations"] == 0
    assert v["hdl_saturations"] == 0, "the closed-loop run saturated: the bound does not apply"
    ours, bound = v["hdl_vs_float_max_pu"], v["hdl_vs_float_bound_pu"]
    compensated = v["interpolator"] != "none"
    if compensated:
        assert bound == "nonlinear loop", f"{variant}: compensated variant with bound {bound!r}"
        print(f"[gate] {variant}: HDL vs float, free running: ours {ours:.3g} pu (nonlinear interpolator in the "
              f"loop: no propagated bound; the one-step bound above covers every sample)")
    else:
        # a linear variant always has a propagated bound: "unstable" (spectral radius >= 1) fails
        rho = v["hdl_vs_float_spectral_radius"]
        assert isinstance(bound, (int, float)), \
            f"{variant}: HDL loop bound {bound!r} (spectral radius {rho}): the linear loop is unstable"
        print(f"[gate] {variant}: HDL vs float, free running: bound {bound:.3g} pu (propagated, spectral radius "
              f"{rho:.6f}), ours {ours:.3g} pu, margin {bound - ours:.3g} pu")
        assert rho < 1.0 and ours <= bound


@pytest.mark.latency
@pytest.mark.accuracy
def test_every_variant_measured(gates):
    """controller_gates.json has figures for every variant of controller.json (and no fewer than
    MIN_VARIANTS): a gate parametrised over the variants cannot pass on an empty list."""
    measured = sorted(k for k, v in gates.items() if isinstance(v, dict) and "compute_cycles" in v)
    print(f"\n[gate] controller variants: expected at least {MIN_VARIANTS}, controller.json {len(VARIANTS)}, "
          f"measured {len(measured)} ({', '.join(measured)})")
    assert len(VARIANTS) >= MIN_VARIANTS
    assert set(VARIANTS) <= set(measured), f"not measured: {sorted(set(VARIANTS) - set(measured))}"


@pytest.mark.accuracy
def test_resources_for_the_record(gates):
    r = gates.get("hdl_resources", {}).get("amb_controller")
    if r is None:
        pytest.fail("controller_gates.json: no hdl_resources.amb_controller (controller_gates_hdl part)")
    print(f"\n[record] amb_controller (1 lane, two 4096-word program banks, sum of areas), Yosys synth_xilinx xc2vp: "
          f"paper - (controller not given; Table IV plant 1078 slices / 4 mult / 6 BRAM), ours {r['slices']} slices "
          f"(LUT4 {r['lut4']}, FF {r['flip_flops']}), {r['mult18x18']} MULT18X18, {r['ramb16']} RAMB16")
    # one MAC (4 MULT18X18) + the sum-of-areas interpolator (4): what the design instantiates
    assert r["mult18x18"] == 8
    # program: two banks of 4096 x 46 (active + shadow) = 8192 x 46 in 23 RAMB16 of
    # 8192 x 2 (one bank was 12 of 4096 x 4); variables 512 x 24 (1); the table's two 1024 x 18 (2)
    assert r["ramb16"] == 26
