"""pytest plugin: README.md and docs/*.md as tests (Sybil; the parsing and running are in
doc_commands.py). Loaded by scripts/check_docs.sh and the ctest entry docs.commands:

    python -m pytest -p doc_plugin README.md docs      (with tests/docs on PYTHONPATH)

At the end it prints, per document, how many commands ran, were skipped (with the reasons) or
failed.
"""
from __future__ import annotations

from collections import Counter, defaultdict

from sybil import Sybil

from doc_commands import ROOT, parse_fenced, parse_inline

_sybil = Sybil(parsers=[parse_fenced, parse_inline], path=str(ROOT), patterns=["README.md", "docs/*.md"])
pytest_collect_file = _sybil.pytest()

_results: dict[str, Counter] = defaultdict(Counter)
_reasons: Counter = Counter()


def pytest_runtest_logreport(report):
    if report.when == "call" or (report.when == "setup" and report.skipped):
        doc = report.nodeid.split("::")[0]
        if report.skipped:
            _results[doc]["skipped"] += 1
            reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
            _reasons[reason.removeprefix("Skipped: ")] += 1
        else:
            _results[doc]["passed" if report.passed else "failed"] += 1


def pytest_terminal_summary(terminalreporter):
    tr = terminalreporter
    tr.section("docs as tests: commands per document")
    tr.write_line(f"{'document':<28} {'run':>4} {'failed':>6} {'skipped':>7}")
    totals = Counter()
    for doc in sorted(_results):
        c = _results[doc]
        totals.update(c)
        tr.write_line(f"{doc:<28} {c['passed'] + c['failed']:>4} {c['failed']:>6} {c['skipped']:>7}")
    tr.write_line(f"{'all':<28} {totals['passed'] + totals['failed']:>4} {totals['failed']:>6} {totals['skipped']:>7}")
    if _reasons:
        tr.write_line("skipped, by reason:")
        for reason, n in _reasons.most_common():
            tr.write_line(f"  {n:>3}  {reason}")
