"""tests/gen: one OpenBLAS thread, as ``python -m gen`` runs (gen/blas.py): the generator's linear
algebra is many small problems, which OpenBLAS's threads only slow down on a shared 2-core machine
(3-6x). The kernel is left as the environment has it: what the tests assert must hold on every
kernel. Set before numpy is first imported (this conftest is loaded before the test modules); a
value already in the environment is kept."""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
