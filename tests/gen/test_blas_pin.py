"""The generator's command line pins OpenBLAS (gen/blas.py): the generic kernel and one thread,
whatever the environment had, so `gen build` gives the same bits on every x86-64 CPU."""
from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
# The kernel names are OpenBLAS's x86 ones; elsewhere the pin does not take (docs/architecture.md).
x86_only = pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="OpenBLAS x86 kernel names")
PROBE = "from gen import blas; blas.pin(); print(blas.kernel_name()); import os; print(os.environ['OPENBLAS_NUM_THREADS'])"


def run(code_or_args, **env):
    args = ["-c", code_or_args] if isinstance(code_or_args, str) else code_or_args
    e = {k: v for k, v in os.environ.items() if k != "AMB_GEN_BLAS"}
    e.update(env)
    return subprocess.run([sys.executable, *args], cwd=REPO, env=e, capture_output=True, text=True, timeout=120)


@pytest.mark.unit
@x86_only
def test_pin_overrides_the_environment():
    from gen.blas import PINNED_KERNEL
    r = run(PROBE, OPENBLAS_CORETYPE="Nehalem", OPENBLAS_NUM_THREADS="2")
    assert r.returncode == 0, r.stderr
    kernel, threads = r.stdout.split("\n")[:2]
    print(f"pinned: {kernel}, {threads} thread(s)")
    assert kernel == f"numpy {PINNED_KERNEL}, scipy {PINNED_KERNEL}"
    assert threads == "1"


@pytest.mark.unit
@x86_only
def test_native_leaves_the_environment():
    r = run(PROBE, OPENBLAS_CORETYPE="Nehalem", OPENBLAS_NUM_THREADS="2", AMB_GEN_BLAS="native")
    assert r.returncode == 0, r.stderr
    kernel, threads = r.stdout.split("\n")[:2]
    print(f"native: {kernel}, {threads} thread(s)")
    assert kernel == "numpy Nehalem, scipy Nehalem" and threads == "2"


@pytest.mark.unit
def test_the_command_line_pins_and_refuses_a_bad_mode():
    """`python -m gen` runs the pin (before numpy): a bad AMB_GEN_BLAS is refused there, one line, exit 2."""
    r = run(["-m", "gen", "contract"], AMB_GEN_BLAS="fast")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "AMB_GEN_BLAS='fast'" in r.stderr, r.stderr


@pytest.mark.unit
def test_pin_after_numpy_is_a_programming_error():
    r = run("import numpy; from gen import blas; blas.pin()")
    assert r.returncode != 0 and "after numpy was loaded" in r.stderr
