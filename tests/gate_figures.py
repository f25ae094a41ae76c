"""What a test module's gates compare, written for the docs (scripts/update_docs.py fills the marked
figures of docs/*.md from these files; docs.figures checks them).

``put`` files a figure under a dotted key as it is measured (before the gate's assert, so a failing
gate's figures are there too); ``written`` (the body of a module fixture) removes an earlier run's
file first and writes the file when the module ends, whole or not at all (gen.cli_args.write_output).
A figure not measured is absent (the docs check names it), never 0.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Callable

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from gen.cli_args import write_output  # noqa: E402


class GateFigures:
    def __init__(self, path: Callable[[], Path], summarise: Callable[[dict], None] | None = None):
        """``path``: the file, asked for when the module starts (the report folder comes from the
        environment); ``summarise``: derives the figures the docs quote from the others, at the end."""
        self.path, self.summarise, self.data = path, summarise, {}

    def put(self, key: str, value) -> None:
        *parents, last = key.split(".")
        node = self.data
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = value

    def written(self):
        path = self.path()
        path.unlink(missing_ok=True)
        yield
        if self.data:
            if self.summarise:
                self.summarise(self.data)
            write_output(path, json.dumps(self.data, indent=1, sort_keys=True) + "\n")
