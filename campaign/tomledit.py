"""Key-path edits of the generator's TOML configs, and a small TOML writer for the edited copies.

A model-error axis names a config file and a key path into it: ``materials.aluminium.youngs_modulus_gpa``,
``currents.bias_current_a``, ``unbalance[1].mass_eccentricity_kg_m`` (``[n]``: the n-th table of an
array of tables, or the n-th entry of an array). The campaign edits a parsed copy and writes it back
with :func:`dumps` (gen/toml_writer.py); comments are not kept (the copy is generated, the original stays as it is).

>>> doc = {"materials": {"aluminium": {"youngs_modulus_gpa": 10.3}}, "unbalance": [{"m": 1.0}, {"m": 2.0}]}
>>> get_path(doc, "unbalance[1].m")
2.0
>>> set_path(doc, "materials.aluminium.youngs_modulus_gpa", 11.33)
>>> print(dumps(doc), end="")
[materials.aluminium]
youngs_modulus_gpa = 11.33
<BLANKLINE>
[[unbalance]]
m = 1.0
<BLANKLINE>
[[unbalance]]
m = 2.0
"""
from __future__ import annotations

import re
from typing import Any

from gen import toml_writer

_PART = re.compile(r"^([A-Za-z0-9_-]+)((?:\[\d+\])*)$")


class KeyPathError(KeyError):
    """A key path that does not name a value of the document; ``str()`` is one line."""

    def __str__(self) -> str:  # KeyError quotes its message otherwise
        return str(self.args[0])


def parse_path(path: str) -> list[str | int]:
    """``"a.b[2].c"`` -> ``["a", "b", 2, "c"]``.

    >>> parse_path("unbalance[0].phase_deg")
    ['unbalance', 0, 'phase_deg']
    """
    if not isinstance(path, str) or not path:
        raise KeyPathError("empty key path (give e.g. materials.aluminium.youngs_modulus_gpa)")
    out: list[str | int] = []
    for part in path.split("."):
        m = _PART.match(part)
        if not m:
            raise KeyPathError(f"{path!r}: '{part}' is not a key (letters, digits, _ and -, optionally [index])")
        out.append(m.group(1))
        out.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return out


def _walk(doc: Any, steps: list[str | int], path: str) -> tuple[Any, str | int]:
    node = doc
    for n, step in enumerate(steps[:-1]):
        node = _step(node, step, steps[:n + 1], path)
    last = steps[-1]
    _step(node, last, steps, path)  # must exist
    return node, last


def _step(node: Any, step: str | int, done: list[str | int], path: str) -> Any:
    where = _format(done)
    if isinstance(step, int):
        if not isinstance(node, list):
            raise KeyPathError(f"{path}: {where} indexes something that is not an array")
        if step >= len(node):
            raise KeyPathError(f"{path}: {where} is past the end (the array has {len(node)} entries)")
        return node[step]
    if not isinstance(node, dict):
        raise KeyPathError(f"{path}: {_format(done[:-1]) or 'the file'} is not a table")
    if step not in node:
        known = ", ".join(sorted(node)) or "none"
        raise KeyPathError(f"{path}: no key '{step}' in {_format(done[:-1]) or 'the file'} (keys there: {known})")
    return node[step]


def _format(steps: list[str | int]) -> str:
    s = ""
    for step in steps:
        s += f"[{step}]" if isinstance(step, int) else (f".{step}" if s else step)
    return s


def get_path(doc: dict, path: str) -> Any:
    node, last = _walk(doc, parse_path(path), path)
    return node[last]


def set_path(doc: dict, path: str, value: Any) -> None:
    node, last = _walk(doc, parse_path(path), path)
    node[last] = value


# ---- writer: gen/toml_writer.py (shared with the property tests of tests/fuzz) ---------------
dumps = toml_writer.dumps
