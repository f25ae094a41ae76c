"""``python -m gen build --out DIR``: writes every model artefact into DIR and a manifest.

Each part of the generator has a ``write_artefacts(out_dir: Path, config_dir: Path) -> list[Path]``;
they run in data-flow order (rotor, actuator, state space, interpolator tables, MAC programs).
"""
from __future__ import annotations

import importlib
import json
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
    "gen.plant_emulator",
    "gen.controller_programs",
]


def add_arguments(p):
    p.add_argument("--out", required=True, type=PathArg("out", folder=True), help="folder for the artefacts (build/model)")
    p.add_argument("--config-dir", type=PathArg("in", folder=True), default=CONFIG_DIR, help="folder of the TOML configs")


def run(args) -> int:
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
