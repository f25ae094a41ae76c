"""Table III gates of the two force-field interpolators, read from build/reports/hdl_gates.json.

The figures are measured by the HDL itself (batch clock counters of the Verilated models, the
Verilated currents over the dense operating grid, Yosys on the RTL); ``hdl_gates`` writes them
(tests/hdl_interp/write_interp_gates.py) and ctest's fixture ``hdl.gates.build`` runs it first.
Every gate prints the paper's figure, ours and the margin.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

REPORT = Path(os.environ.get("AMB_REPORT_DIR", Path(__file__).resolve().parents[2] / "build" / "reports"))

# Table III of the paper
PAPER = {
    "bilinear": {"name": "sum of areas", "latency_1": 9, "latency_5": 17, "rms_n": 0.71, "max_n": 4.12,
                 "slices": 212, "mult18x18": 4, "ramb16": 2},
    "quadratic": {"name": "2nd-order surfaces", "latency_1": 10, "latency_5": 50, "rms_n": 0.72,
                  "max_n": 8.88, "slices": 151, "mult18x18": 1, "ramb16": 8},
}
SLICE_ALLOWANCE = 1.5  # slices may exceed the paper by half (Yosys estimate vs the paper's XST)
# Multipliers the RTL writes (interp_bilinear: m0..m3, interp_quadratic: one): all of them must
# be MULT18X18 (none in LUTs), and no more than the paper used.
DESIGN_MULTIPLIERS = {"bilinear": 4, "quadratic": 1}


@pytest.fixture(scope="module")
def gates() -> dict:
    path = REPORT / "hdl_gates.json"
    if not path.is_file():
        pytest.fail(f"{path} is missing: build the `hdl_gates` target (ctest runs hdl.gates.build first)")
    data = json.loads(path.read_text())
    if "bilinear_latency_1" not in data:
        pytest.fail(f"{path} has no interpolator figures: the hdl_gates_interp part did not run")
    return data


def gate(what: str, paper: float, ours: float, limit: float | None = None, unit: str = "") -> None:
    """Prints paper / ours / margin and fails when ours exceeds the limit (the paper by default)."""
    limit = paper if limit is None else limit
    margin = limit - ours
    print(f"GATE {what}: paper {paper:g}{unit}, ours {ours:.4g}{unit}, limit {limit:g}{unit}, "
          f"margin {margin:+.4g}{unit} -> {'ok' if margin >= 0 else 'OVER'}")
    assert ours <= limit, f"{what}: {ours:.4g}{unit} exceeds {limit:g}{unit}"


@pytest.mark.latency
@pytest.mark.parametrize("method", ["bilinear", "quadratic"])
@pytest.mark.parametrize("n", [1, 5])
def test_latency(gates, method, n):
    p = PAPER[method]
    gate(f"{p['name']} latency of {n} interpolation(s)", p[f"latency_{n}"], gates[f"{method}_latency_{n}"],
         unit=" clk")


@pytest.mark.latency
def test_latency_of_five_beats_serial_runs(gates):
    # pipelining: 5 requests take less than 5 single runs
    for method in ("bilinear", "quadratic"):
        one, five = gates[f"{method}_latency_1"], gates[f"{method}_latency_5"]
        print(f"{PAPER[method]['name']}: 5 requests {five} clk, 5 single runs {5 * one} clk")
        assert five < 5 * one


@pytest.mark.accuracy
@pytest.mark.parametrize("method", ["bilinear", "quadratic"])
@pytest.mark.parametrize("stat", ["rms", "max"])
def test_force_error(gates, method, stat):
    p = PAPER[method]
    d = gates["interp_details"][method]
    f1 = gates["force_1pu_n"]
    ours = gates[f"{method}_{stat}_n"]
    print(f"{p['name']}: 1 pu = {f1:.1f} N (default actuator); {stat} error {ours:.3f} N = "
          f"{100 * ours / f1:.4f} % of 1 pu; float table alone {d[f'float_table_{stat}_n']:.3f} N; "
          f"grid {gates['interp_details']['grid']}, {gates['interp_details']['points']} attainable points")
    gate(f"{p['name']} {stat} force error", p[f"{stat}_n"], ours, unit=" N")


@pytest.mark.accuracy
@pytest.mark.parametrize("method", ["bilinear", "quadratic"])
def test_hdl_matches_integer_model_on_the_grid(gates, method):
    d = gates["interp_details"][method]
    print(f"{PAPER[method]['name']}: {d['integer_model_mismatches']} of {gates['interp_details']['grid'][0] ** 2} "
          "grid points differ from gen.interp_tables' integer model")
    assert d["integer_model_mismatches"] == 0


@pytest.mark.accuracy
@pytest.mark.parametrize("method", ["bilinear", "quadratic"])
def test_resources(gates, method):
    p = PAPER[method]
    r = gates["resources"][f"interp_{method}"]
    gate(f"{p['name']} MULT18X18", p["mult18x18"], r["mult18x18"])
    gate(f"{p['name']} RAMB16", p["ramb16"], r["ramb16"])
    gate(f"{p['name']} slices (<= {SLICE_ALLOWANCE} x paper)", p["slices"], r["slices"],
         limit=SLICE_ALLOWANCE * p["slices"])
    print(f"{p['name']}: multipliers in the RTL {DESIGN_MULTIPLIERS[method]}, MULT18X18 {r['mult18x18']}")
    assert r["mult18x18"] == DESIGN_MULTIPLIERS[method], "a multiplication was not mapped to a MULT18X18"
