"""The FPGA timing flow itself (scripts/fpga_timing.py): a failing top stays in the report with a null
Fmax and an error naming it and its log, and the critical path is summed from nextpnr's report."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "fpga_timing.py"
sys.path.insert(0, str(SCRIPT.parent))
import fpga_timing  # noqa: E402


def test_failed_tops_are_reported_null_with_their_log(tmp_path):
    broken = tmp_path / "broken_top.sv"
    broken.write_text("module broken_top (input logic clk_i);\n  this is not verilog\nendmodule\n")
    tops = {"tops": [
        {"name": "broken_syntax", "top": "broken_top", "files": [str(broken)], "params": [], "data": []},
        {"name": "missing_tables", "top": "broken_top", "files": [str(broken)], "params": [],
         "data": [{"src": str(tmp_path / "no_such_tables"), "dest": "interp/bilinear"}]},
    ]}
    (tmp_path / "tops.json").write_text(json.dumps(tops))
    out = tmp_path / "report.json"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--tops", str(tmp_path / "tops.json"), "--out", str(out),
                           "--work", str(tmp_path / "work"), "--cache", str(tmp_path / "cache")],
                          capture_output=True, text=True)
    print(proc.stdout, proc.stderr)
    assert proc.returncode == 1
    report = json.loads(out.read_text())
    assert sorted(report) == ["broken_syntax", "missing_tables"]
    for name, entry in report.items():
        assert entry["fmax_mhz"] is None and entry["slack_ns"] is None and entry["cells"] is None
        assert entry["error"].startswith(name + ":")
        assert f"fpga_timing: {name}:" in proc.stderr
    assert "yosys synth_ecp5 failed" in report["broken_syntax"]["error"]
    assert "yosys.log" in report["broken_syntax"]["error"]
    assert "no memory images" in report["missing_tables"]["error"]
    assert not list((tmp_path / "cache").glob("*.json")), "a failed run must not be cached"


def test_critical_path_sums_logic_and_routing(tmp_path):
    def step(kind, delay, src="a", dst="b"):
        return {"type": kind, "delay": delay, "from": {"cell": src, "port": "Q"}, "to": {"cell": dst, "port": "D"}}
    report = {"fmax": {"clk_i": {"achieved": 80.0, "constraint": 100}},
              "critical_paths": [{"from": "posedge clk_i", "to": "posedge clk_i", "path": [
                  step("clk-to-q", 0.5, "ram"), step("routing", 2.0), step("logic", 4.0),
                  step("routing", 3.0), step("setup", 3.0, "x", "ff")]}],
              "utilization": {"TRELLIS_FF": {"used": 7, "available": 10}}}
    f = tmp_path / "r.json"
    f.write_text(json.dumps(report))
    r = fpga_timing.parse_report(f, tmp_path / "r.log")
    cp = r["critical_path"]
    assert r["fmax_mhz"] == 80.0 and r["utilisation"] == {"TRELLIS_FF": 7}
    assert (cp["logic_ns"], cp["routing_ns"], cp["total_ns"]) == (7.5, 5.0, 12.5)
    assert cp["from"] == "ram.Q" and cp["to"] == "ff.D"
