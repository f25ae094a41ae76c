"""tests/gen: one OpenBLAS thread, as ``python -m gen build`` runs (gen/build.py
_single_threaded_blas): the generator's linear algebra is many small problems, which OpenBLAS's
threads only slow down on a shared 2-core machine (3-6x). Set before numpy is first imported
(this conftest is loaded before the test modules); a value already in the environment is kept."""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
