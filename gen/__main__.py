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
    "build": ("gen.build", "write every model artefact into a folder (CMake runs this)"),
    "sensitivity": ("gen.sensitivity", "input sensitivity S and open loop L per bearing axis, predicted and "
                    "against a sweep report"),
    "report": ("gen.report", "print the model report (the main job until the bench exists)"),
    "contract": ("gen.contract", "the hardware contract (config/hardware.toml): print it, or write its C++ "
                 "header and CMake variables (CMake runs this at configure time)"),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gen", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND")
    modules = {}
    try:   # the modules read config/hardware.toml when imported (gen.contract)
        from gen.fixedpoint import FormatError
        for name, (module_name, help_text) in SUBCOMMANDS.items():
            p = sub.add_parser(name, help=help_text, description=help_text)
            module = importlib.import_module(module_name)
            module.add_arguments(p)
            modules[name] = module
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    try:
        return int(modules[args.command].run(args) or 0)
    except (ConfigError, FormatError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
