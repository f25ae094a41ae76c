#!/usr/bin/env python3
"""A stand-in for hil_bench that spoils its report: runs the real bench (AMB_REAL_HIL_BENCH) with
the same arguments, forwards SIGINT and SIGTERM to it, and when it has exited rewrites the report
it wrote (--report FILE) as AMB_REPORT_MUTATION says, then exits with the bench's code:

    none                 the report untouched (the baseline)
    null_to_zero:KEY     KEY, null in the report, written as 0 (a figure not measured read as 0)
    drop:KEY             KEY removed from the report

Used by run_mutations.py only (AMB_HIL_BENCH points here).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path


def main() -> int:
    real = os.environ.get("AMB_REAL_HIL_BENCH", "")
    mutation = os.environ.get("AMB_REPORT_MUTATION", "")
    if not real or not Path(real).is_file():
        print(f"report_mutant_bench: AMB_REAL_HIL_BENCH={real!r} is not a file (the real hil_bench)", file=sys.stderr)
        return 2
    if mutation != "none" and not (mutation.startswith("null_to_zero:") or mutation.startswith("drop:")):
        print(f"report_mutant_bench: AMB_REPORT_MUTATION={mutation!r}: give none, null_to_zero:KEY or drop:KEY",
              file=sys.stderr)
        return 2
    args = sys.argv[1:]
    proc = subprocess.Popen([real, *args])
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: proc.send_signal(s))
    code = proc.wait()
    if mutation != "none" and "--report" in args:
        path = Path(args[args.index("--report") + 1])
        report = json.loads(path.read_text())
        kind, key = mutation.split(":", 1)
        if kind == "null_to_zero" and key in report and report[key] is None:
            report[key] = 0
        elif kind == "drop":
            report.pop(key, None)
        path.write_text(json.dumps(report, indent=1))
    return code


if __name__ == "__main__":
    sys.exit(main())
