"""``python -m gen report``: the model report, the main job until the bench exists."""
from __future__ import annotations

import importlib

from gen.cli_args import PathArg
from gen.config import CONFIG_DIR

PARTS = ["gen.rotor_cli", "gen.actuator_cli", "gen.statespace_cli"]


def add_arguments(p):
    p.add_argument("--config-dir", type=PathArg("in", folder=True), default=CONFIG_DIR, help="folder of the TOML configs")


def run(args) -> int:
    for name in PARTS:
        module = importlib.import_module(name)
        module.print_report(args.config_dir)
        print()
    return 0
