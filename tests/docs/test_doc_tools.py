"""The docs tester's own parts (tests/docs/doc_commands.py, scripts/update_docs.py): how a
directive, a figure and an output line are read, and that a figure changed on purpose, in a doc or
in a report, makes the figure check fail (docs/testing.md, "The docs as tests")."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_commands as dc  # noqa: E402

ROOT = dc.ROOT
UPDATE = ROOT / "scripts" / "update_docs.py"

pytestmark = pytest.mark.unit


def test_a_figure_matches_at_the_precision_written():
    assert dc.line_matches("peak 41.34 um", "peak 41.3449 um")
    assert dc.line_matches("peak 41.34 um", "peak 41.335 um")
    assert not dc.line_matches("peak 41.34 um", "peak 41.346 um")
    assert not dc.line_matches("peak 41 um", "peak 41.6 um")
    assert dc.line_matches("rate 1.2e-05", "rate 1.24e-05")
    assert not dc.line_matches("rate 1.2e-05", "rate 1.26e-05")
    assert not dc.line_matches("peak 41.34 um", "peak 41.34 mm")      # the words must be the same


def test_shown_output_lines_in_order_with_ellipsis():
    out = ["a 1", "b 2.04", "c 3", "d 4"]
    assert dc.match_output(["a 1", "b 2.0"], out) is None
    assert dc.match_output(["a 1", "...", "d 4"], out) is None
    assert dc.match_output(["a 1", "c 3"], out) is not None                # a line left out needs '...'
    assert dc.match_output(["d 4", "a 1"], out) is not None                # order counts
    assert dc.match_output(["e 5"], out) is not None


def test_directives_and_classes():
    assert dc.parse_directive('skip "a GUI"') == {"skip": "a GUI"}
    assert dc.parse_directive("long timeout=900") == {"long": True, "timeout": 900}
    assert dc.parse_directive("exit=2") == {"exit": 2}
    for bad in ("skip", "fast", "exit=x"):
        with pytest.raises(ValueError):
            dc.parse_directive(bad)
    assert dc.classify(dc.Command("inline", "build/hil_bench --model DIR/model"))[0] == "skip"
    assert dc.classify(dc.Command("inline", ".venv/bin/python -m gen rotor [--json]"))[0] == "skip"
    assert dc.classify(dc.Command("inline", "ctest --test-dir build --no-tests=error -L unit"))[0] == "long"
    assert dc.classify(dc.Command("sh", "build/hil_bench --scenario step --lcm memq://"))[0] == "run"
    assert dc.classify(dc.Command("sh", "build/hil_bench --scenario step", directive={"long": True}))[0] == "long"
    assert dc.named_outputs("build/hil_bench --report build/r.json --lcm memq:// \\\n  --csv build/r.csv") == [
        ROOT / "build/r.json", ROOT / "build/r.csv"]


def test_a_ctest_line_that_could_pass_vacuously_is_found():
    assert dc.bare_ctest("ctest -L emulator") == ["ctest -L emulator"]
    assert dc.bare_ctest("cd build\nctest --test-dir build -L rotors") == ["ctest --test-dir build -L rotors"]
    assert dc.bare_ctest("ctest --test-dir build --no-tests=error -L unit") == []
    assert dc.bare_ctest("build/hil_bench --scenario step  # not ctest -L x") == []


def test_a_wall_clock_figure_needs_its_date_machine_and_load():
    good = "The run took 86.4 s wall on this machine at load 5 (2026-12-17).\n"
    assert dc.wall_clock_gaps(good) == []
    assert [g[2] for g in dc.wall_clock_gaps("The run took 86.4 s wall.\n")] == [["a date", "the load", "the machine"]]
    assert dc.wall_clock_gaps("x\n\nIt ran at 0.24 × real time at load ~1, this machine.\n")[0][:2] == (3, "0.24 × real time")
    # a table with its caption; an example marked as one; a figure inside a code block or comment
    assert dc.wall_clock_gaps("On this machine, idle, 2026-12-25:\n\n| a | b |\n|---|---|\n| run | 12 s wall |\n") == []
    assert dc.wall_clock_gaps("<!-- docs: not-measured -->\nA run at 0.4× real time shows 400 messages.\n") == []
    assert dc.wall_clock_gaps("```\nreal 12 s wall\n```\n<!-- docs: skip \"30 s at wall pace\" -->\n") == []


def test_a_command_runs_without_what_check_docs_adds_to_the_environment():
    ours = str(dc.ROOT / "tests" / "docs")
    env = dc.user_environment({"PYTHONPATH": f"{ours}:/opt/lib", "AMB_DOCS_ALL": "1", "HOME": "/root"})
    assert env == {"PYTHONPATH": "/opt/lib", "HOME": "/root"}
    assert "PYTHONPATH" not in dc.user_environment({"PYTHONPATH": ours})


def test_every_wall_clock_figure_in_the_docs_says_when_where_and_the_load():
    gaps = [f"{path.relative_to(ROOT)}:{line}: {figure!r} without {', '.join(missing)}"
            for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
            for line, figure, missing in dc.wall_clock_gaps(path.read_text())]
    assert not gaps, "wall-clock figures need their date, machine and load:\n" + "\n".join(gaps)


def _scratch_root(tmp_path: Path, report: dict) -> Path:
    """A checkout of two files: one doc quoting a report's figure."""
    root = tmp_path / "root"
    (root / "docs").mkdir(parents=True)
    (root / "build" / "reports").mkdir(parents=True)
    (root / "build" / "reports" / "r.json").write_text(json.dumps(report))
    (root / "README.md").write_text("# x\n")
    (root / "docs" / "a.md").write_text(
        "The update takes <!-- fig build/reports/r.json cycles.1 -->525<!-- /fig --> clocks, "
        "settles in <!-- fig build/reports/r.json t_s x1000 .1f -->13.1<!-- /fig --> ms.\n")
    return root


def _check(root: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(UPDATE), "--root", str(root), *extra], capture_output=True, text=True)


def test_the_figure_check_passes_then_fails_on_a_changed_figure(tmp_path):
    root = _scratch_root(tmp_path, {"cycles": {"1": 525}, "t_s": 0.0131})
    done = _check(root, "--check")
    assert done.returncode == 0, done.stderr
    assert "2 figures, 0 differ" in done.stdout
    # A figure changed in the doc
    doc = root / "docs" / "a.md"
    doc.write_text(doc.read_text().replace("-->525<", "-->524<"))
    done = _check(root, "--check")
    assert done.returncode == 1 and "docs/a.md:1" in done.stderr and "'524'" in done.stderr, done.stderr
    # The generator puts it back; a figure changed in the report then fails the check
    assert _check(root).returncode == 0 and "-->525<" in doc.read_text()
    (root / "build" / "reports" / "r.json").write_text(json.dumps({"cycles": {"1": 525}, "t_s": 0.0142}))
    done = _check(root, "--check")
    assert done.returncode == 1 and "'14.2'" in done.stderr, done.stderr


def test_the_figure_check_fails_on_a_missing_report_or_key(tmp_path):
    root = _scratch_root(tmp_path, {"cycles": {}, "t_s": 0.0131})
    done = _check(root, "--check")
    assert done.returncode == 1 and "no key 'cycles.1'" in done.stderr, done.stderr
    shutil.rmtree(root / "build" / "reports")
    done = _check(root, "--check")
    assert done.returncode == 1 and "no build/reports/r.json" in done.stderr, done.stderr
    (root / "docs" / "a.md").write_text("no figures\n")
    assert _check(root, "--check").returncode == 1                       # nothing to check is a failure


def test_the_repository_docs_have_marked_figures_and_directives_that_parse():
    figures = sum(p.read_text().count("<!-- fig ") for p in [ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
    assert figures >= 40, f"only {figures} marked figures in the docs"
    for p in [ROOT / "README.md", *(ROOT / "docs").glob("*.md")]:
        for m in dc.DIRECTIVE.finditer(p.read_text()):
            dc.parse_directive(m.group(1))
