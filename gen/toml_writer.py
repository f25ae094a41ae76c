"""A small TOML writer for the project's edited config copies (tomllib reads, nothing in the
standard library writes).

Two layouts of the same values:

* :func:`dumps` - tables as ``[a.b]`` / ``[[a]]`` headers, as a person would write the file; used
  by the campaigns (campaign/tomledit.py) for the edited copies of the generator's configs. It
  checks that the text reads back as the same document.
* :func:`dumps_inline` - one ``key = value`` line per root key, every table inline; used by the
  property tests (tests/fuzz), whose mutated documents need not follow a header layout (a table
  inside a list, an empty table, a key that needs quotes).

Strings are TOML basic strings with every control character escaped (TOML forbids U+0000-U+001F
but tab, and U+007F, raw); floats are written as Python's shortest round-trip ``repr`` (the same
bits back), NaN and infinities as ``nan`` / ``inf`` / ``-inf``; dates and times in ISO form.

>>> print(dumps({"a": {"b": 1.5, "c": [1, 2]}, "t": [{"x": "q\\"\\u007f"}]}), end="")
[a]
b = 1.5
c = [1, 2]
<BLANKLINE>
[[t]]
x = "q\\"\\u007F"
>>> dumps_inline({"k": float("nan"), "odd key": {}, "l": [1, {"z": True}]})
'k = nan\\n"odd key" = {}\\nl = [1, { z = true }]\\n'
"""
from __future__ import annotations

import datetime as dt
import math
import re
import tomllib
from typing import Any

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def string(text: str) -> str:
    """A TOML basic string: quotes and backslashes escaped, control characters as \\uXXXX."""
    out = ['"']
    for ch in text:
        code = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif (code < 0x20 and ch != "\t") or code == 0x7F:
            out.append(f"\\u{code:04X}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def key(k: Any) -> str:
    k = str(k)
    return k if _BARE_KEY.match(k) else string(k)


def value(v: Any) -> str:
    """The TOML text of one value (tables inline)."""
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
        return string(v)
    if isinstance(v, (dt.datetime, dt.date, dt.time)):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(value(x) for x in v) + "]"
    if isinstance(v, dict):
        if not v:
            return "{}"
        return "{ " + ", ".join(f"{key(k)} = {value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML form for {type(v).__name__}")


def dumps_inline(doc: dict) -> str:
    """TOML text of a document: one ``key = value`` line per root key, tables inline."""
    return "".join(f"{key(k)} = {value(v)}\n" for k, v in doc.items())


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _emit(table: dict, prefix: str, lines: list[str]) -> None:
    # Plain values first (they belong to this table's header), then sub-tables, then arrays of tables.
    for k, v in table.items():
        if not isinstance(v, dict) and not _is_table_array(v):
            lines.append(f"{key(k)} = {value(v)}")
    for k, v in table.items():
        name = f"{prefix}.{key(k)}" if prefix else key(k)
        if isinstance(v, dict):
            plain = [x for x in v.values() if not isinstance(x, dict) and not _is_table_array(x)]
            if plain or not v:
                lines.append("")
                lines.append(f"[{name}]")
            _emit(v, name, lines)
    for k, v in table.items():
        name = f"{prefix}.{key(k)}" if prefix else key(k)
        if _is_table_array(v):
            for item in v:
                lines.append("")
                lines.append(f"[[{name}]]")
                _emit(item, name, lines)


def dumps(doc: dict) -> str:
    """TOML text of ``doc`` with table headers; ``tomllib.loads(dumps(doc)) == doc`` (checked:
    ValueError otherwise, e.g. for a NaN, which never equals itself)."""
    lines: list[str] = []
    _emit(doc, "", lines)
    while lines and lines[0] == "":
        lines.pop(0)
    text = "\n".join(lines) + "\n"
    if tomllib.loads(text) != doc:  # a guard: the generator must read exactly what we edited
        raise ValueError("TOML writer: the written text does not read back as the same document")
    return text
