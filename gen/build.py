"""``python -m gen build --out DIR``: writes every model artefact into DIR and a manifest.

Each part of the generator has a ``write_artefacts(out_dir: Path, config_dir: Path) -> list[Path]``;
they run in data-flow order (rotor, actuator, state space, interpolator tables, MAC programs).
"""
from __future__ import annotations

import importlib
import json
import os
import sys
from pathlib import Path

from gen.cli_args import PathArg, output_folder
from gen.config import CONFIG_DIR, ConfigError

WRITERS = [
    "gen.rotor_cli",
    "gen.actuator_cli",
    "gen.force_field",
    "gen.statespace_cli",
    "gen.control_cli",
    "gen.interp_tables",
    "gen.emit",
    "gen.controller_programs",
]


def add_arguments(p):
    p.add_argument("--out", required=True, type=PathArg("out", folder=True), help="folder for the artefacts (build/model)")
    p.add_argument("--config-dir", type=PathArg("in", folder=True), default=CONFIG_DIR, help="folder of the TOML configs")


def _single_threaded_blas() -> None:
    """Run ``python -m gen build`` with one BLAS thread: re-executes the process once with
    OPENBLAS_NUM_THREADS=1 (it must be set before numpy loads OpenBLAS) unless the variable is set.

    The generator's linear algebra is many small problems (eigenvalues of ~130-state loops, Riccati
    equations): OpenBLAS's threads only contend, on a shared 2-core machine by a factor of 3-6
    (gen build: 21.5 s with the default threads, 7.0 s with one, before the controller schedule),
    and the analysis figures' last bits no longer depend on the number of cores (the controller
    matrices and images are the same either way). Only when gen is the program (``python -m gen``),
    never inside another process (pytest)."""
    main = sys.modules.get("__main__")
    spec = getattr(main, "__spec__", None)
    if os.environ.get("OPENBLAS_NUM_THREADS") is not None or spec is None or spec.name != "gen.__main__":
        return
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, "-m", "gen", *sys.argv[1:]],
              {**os.environ, "OPENBLAS_NUM_THREADS": "1"})


def run(args) -> int:
    _single_threaded_blas()
    out = args.out
    problem = output_folder(out)
    if problem:
        raise ConfigError(out, "--out", problem)
    written: list[str] = []
    for name in WRITERS:
        module = importlib.import_module(name)
        for path in module.write_artefacts(out, args.config_dir):
            written.append(str(Path(path).relative_to(out)))
    manifest = out / "manifest.json"
    manifest.write_text(json.dumps({"files": sorted(written)}, indent=1) + "\n")
    print(f"gen build: {len(written)} artefacts in {out}")
    return 0
