"""Command line of the generator: ``python -m gen SUBCOMMAND [options]``.

Each subcommand lives in its own module, which provides ``add_arguments(parser)`` and
``run(args) -> int``. A ConfigError or FormatError anywhere ends the run with one line on stderr and exit code 2.
"""
from __future__ import annotations

if __name__ == "__main__":   # before numpy is loaded: the same bits on every CPU (gen/blas.py)
    from gen import blas
    blas.pin()

import argparse
import importlib
import sys

from gen.config import ConfigError

# subcommand -> (module, one-line help)
SUBCOMMANDS = {
    "rotor": ("gen.rotor_cli", "FE model of the rotor: totals and free-free modes against the paper"),
    "actuator": ("gen.actuator_cli", "AMB actuator: force law, linearisation, force and inverse tables"),
    "statespace": ("gen.statespace_cli", "overall state-space model, ZOH, per-unit: prints its summary (build writes plant.json)"),
    "control": ("gen.control_cli", "LQ controllers (section V): design, closed-loop analysis: prints them (build writes controller.json)"),
    "design": ("gen.design", "search the LQ weights and prefilter of every variant for this rotor against "
               "controller.toml [design] (--write: into controller.toml)"),
    "build": ("gen.build", "write every model artefact into a folder (CMake runs this)"),
    "sensitivity": ("gen.sensitivity", "input sensitivity S and open loop L per bearing axis, predicted and "
                    "against a sweep report"),
    "report": ("gen.report", "print the model report (the main job until the bench exists)"),
    "contract": ("gen.contract", "the hardware contract (config/hardware.toml): print it, or write its C++ "
                 "header and CMake variables (CMake runs this at configure time)"),
}


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    """The command line's parser and the subcommands' modules. Raises ConfigError (a module reads
    config/hardware.toml when imported)."""
    from gen.cli_args import OneLineParser
    parser = OneLineParser(prog="python -m gen", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND")
    modules = {}
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        module = importlib.import_module(module_name)
        module.add_arguments(p)
        modules[name] = module
    return parser, modules


def main(argv: list[str] | None = None) -> int:
    try:
        from gen.fixedpoint import FormatError
        parser, modules = build_parser()
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    try:
        return int(modules[args.command].run(args) or 0)
    except (ConfigError, FormatError) as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be read or written (a full disk, a device, a folder in the way)
        from gen.cli_args import os_error_line
        print(f"error: python -m gen {args.command}: {os_error_line(exc, getattr(args, 'out', None))}", file=sys.stderr)
        return 2

if __name__ == "__main__":
    sys.exit(main())
