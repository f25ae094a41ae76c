"""Key-path edits of the generator's TOML configs, and a small TOML writer for the edited copies.

A model-error axis names a config file and a key path into it: ``materials.aluminium.youngs_modulus_gpa``,
``currents.bias_current_a``, ``unbalance[1].mass_eccentricity_kg_m`` (``[n]``: the n-th table of an
array of tables, or the n-th entry of an array). The campaign edits a parsed copy and writes it back
with :func:`dumps`; comments are not kept (the copy is generated, the original stays as it is).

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

import json
import math
import re
import tomllib
from typing import Any

_PART = re.compile(r"^([A-Za-z0-9_-]+)((?:\[\d+\])*)$")
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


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


# ---- writer ---------------------------------------------------------------------------------

def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)  # shortest round trip: the same bits back
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _emit(table: dict, prefix: str, lines: list[str]) -> None:
    # Plain values first (they belong to this table's header), then sub-tables, then arrays of tables.
    for k, v in table.items():
        if not isinstance(v, dict) and not _is_table_array(v):
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in table.items():
        name = f"{prefix}.{_key(k)}" if prefix else _key(k)
        if isinstance(v, dict):
            plain = [x for x in v.values() if not isinstance(x, dict) and not _is_table_array(x)]
            if plain or not v:
                lines.append("")
                lines.append(f"[{name}]")
            _emit(v, name, lines)
    for k, v in table.items():
        name = f"{prefix}.{_key(k)}" if prefix else _key(k)
        if _is_table_array(v):
            for item in v:
                lines.append("")
                lines.append(f"[[{name}]]")
                _emit(item, name, lines)


def dumps(doc: dict) -> str:
    """TOML text of ``doc``; ``tomllib.loads(dumps(doc)) == doc`` (checked)."""
    lines: list[str] = []
    _emit(doc, "", lines)
    while lines and lines[0] == "":
        lines.pop(0)
    text = "\n".join(lines) + "\n"
    if tomllib.loads(text) != doc:  # a guard: the generator must read exactly what we edited
        raise ValueError("TOML writer: the written text does not read back as the same document")
    return text
