"""Which BLAS the generator's numbers come from (docs/architecture.md, "Across CPUs").

numpy and scipy call OpenBLAS, which picks a kernel for the CPU it finds (Haswell code on a Zen or a
Haswell, SkylakeX code with AVX-512, ...). The kernels sum in different orders, so an LQ design or an
eigen-decomposition differs in its last bits from one CPU to the next, and a coefficient that lies on a
rounding boundary of Q5.22 becomes another program word. The command line of the generator
(``python -m gen``) therefore pins, before numpy is loaded, OpenBLAS's generic kernel and one thread:
the artefacts of ``gen build`` are then the same bits on every x86-64 CPU, as the C++ build targets the
baseline instruction set rather than the build machine's.

``AMB_GEN_BLAS=native`` leaves OPENBLAS_CORETYPE and OPENBLAS_NUM_THREADS as the environment has them
(scripts/portability_check.sh measures the kernels that way). Library use of ``gen`` (the tests, the
campaign workers) runs on whatever kernel the process already has: what the tests check must hold on
every kernel.
"""
from __future__ import annotations

import ctypes
import glob
import os
import sys

PINNED_KERNEL = "Katmai"   # OpenBLAS's generic x86 kernel: no instruction beyond the x86-64 baseline
PINNED_THREADS = "1"       # the generator's matrices are small; more threads only change the order
MODE_VARIABLE = "AMB_GEN_BLAS"


def pin() -> None:
    """Pin the kernel and the thread count for this process, unless AMB_GEN_BLAS=native. Must run
    before numpy or scipy is imported; afterwards it would not take, so it refuses."""
    mode = os.environ.get(MODE_VARIABLE, "pinned")
    if mode == "native":
        return
    if mode != "pinned":
        print(f"python -m gen: {MODE_VARIABLE}={mode!r} is neither 'pinned' nor 'native' "
              f"(unset it for the reproducible default)", file=sys.stderr)
        raise SystemExit(2)
    if "numpy" in sys.modules or "scipy" in sys.modules:
        raise RuntimeError("gen.blas.pin() after numpy was loaded: call it first")
    os.environ["OPENBLAS_CORETYPE"] = PINNED_KERNEL
    os.environ["OPENBLAS_NUM_THREADS"] = PINNED_THREADS


def kernel_name() -> str:
    """The OpenBLAS core that numpy's and scipy's libraries run in this process, as
    ``numpy K, scipy K`` ("?" where a library's name query is not found)."""
    import numpy
    import scipy

    def core(pattern: str, names: tuple[str, ...]) -> str:
        found = glob.glob(pattern)
        if not found:
            return "?"
        lib = ctypes.CDLL(found[0])
        for n in names:
            if hasattr(lib, n):
                f = getattr(lib, n)
                f.restype = ctypes.c_char_p
                return f().decode()
        return "?"

    n = core(os.path.join(os.path.dirname(numpy.__file__) + ".libs", "libscipy_openblas64_*.so"),
             ("scipy_openblas_get_corename64_", "openblas_get_corename64_"))
    s = core(os.path.join(os.path.dirname(scipy.__file__) + ".libs", "libscipy_openblas-*.so"),
             ("scipy_openblas_get_corename", "openblas_get_corename"))
    return f"numpy {n}, scipy {s}"
