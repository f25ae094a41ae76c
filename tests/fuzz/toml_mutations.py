"""Mutations of the project's real TOML configs, for the property tests of tests/fuzz.

A config is parsed into a document (nested dicts and lists), one node of it is mutated, and the
document is written back as TOML text (:func:`dumps`, every table inline: the loaders see the same
dict as from the original layout). Text-level mutations (empty file, cut at a random byte, random
bytes, a flipped byte) work on the raw bytes instead.

A node is addressed by a path of keys and list indices; :func:`field_name` spells it the way
``gen.config.Table`` names fields in its errors (``sections[2].z_to_mm``; a number inside a list of
numbers is named by the list).

>>> doc = {"a": {"b": [1.0, 2.0]}, "t": [{"x": 1}]}
>>> [field_name(p, doc) for p, _ in walk(doc)]
['a', 'a.b', 'a.b', 'a.b', 't', 't[0]', 't[0].x']
>>> dumps({"k": float("nan"), "s": "q\\"", "l": [1, {"z": True}]})
'k = nan\\ns = "q\\\\""\\nl = [1, { z = true }]\\n'
>>> import tomllib; tomllib.loads(dumps(doc)) == doc
True
"""
from __future__ import annotations

import copy
import datetime as dt
import math
from typing import Any, Iterator

from hypothesis import strategies as st

from gen import toml_writer

Path = tuple  # of str (table keys) and int (list indices)


# ------------------------------------------------------------------------------ document access

def walk(node: Any, prefix: Path = ()) -> Iterator[tuple[Path, Any]]:
    """Every node below ``node`` (not ``node`` itself), parents before children."""
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return
    for key, value in items:
        path = prefix + (key,)
        yield path, value
        yield from walk(value, path)


def get(doc: Any, path: Path) -> Any:
    for key in path:
        doc = doc[key]
    return doc


def replaced(doc: dict, path: Path, value: Any) -> dict:
    """A deep copy of ``doc`` with the node at ``path`` replaced by ``value``."""
    out = copy.deepcopy(doc)
    get(out, path[:-1])[path[-1]] = value
    return out


def deleted(doc: dict, path: Path) -> dict:
    """A deep copy of ``doc`` without the node at ``path``."""
    out = copy.deepcopy(doc)
    parent = get(out, path[:-1])
    if isinstance(parent, list):
        parent.pop(path[-1])
    else:
        del parent[path[-1]]
    return out


def field_name(path: Path, doc: dict) -> str:
    """The field a loader's ConfigError would name for ``path`` in ``doc``: tables dotted, arrays
    of tables indexed, entries of a list of scalars named by the list."""
    out = ""
    for n, key in enumerate(path):
        if isinstance(key, int):
            # an index into an array of tables stays; one into a list of scalars is the list
            if not isinstance(get(doc, path[:n + 1]), dict):
                break
            out += f"[{key}]"
        else:
            out = f"{out}.{key}" if out else key
    return out


def is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


# ------------------------------------------------------------------------------------ TOML writer
# gen/toml_writer.py (shared with the campaigns): every table inline, so a mutated document need
# not follow a header layout.
dumps = toml_writer.dumps_inline
_value = toml_writer.value


# ------------------------------------------------------------------------------------ strategies

EXTREMES = (1e308, -1e308, 5e-324, -5e-324, 1e-300, 1e300, 0.0, -0.0, 1e-12, 1e12)
BIG_INTEGERS = (0, -1, 2 ** 31, -(2 ** 31), 2 ** 63 - 1, -(2 ** 63), 10 ** 12)


def _other_types(value: Any) -> list:
    """Replacements of a different TOML type than ``value`` (the shapes of common mistakes)."""
    text = _value(value) if not isinstance(value, (dict, list)) else "x"
    candidates = [text.strip('"'), 1.0, 7, True, [], [value] if not isinstance(value, list) else value[:1],
                  {}, {"value": value}, dt.date(1979, 5, 27), "", "nan"]
    if isinstance(value, list):
        candidates += [value + value[-1:] if value else [0.0], value[:-1], [str(x) for x in value]]
    if isinstance(value, str):
        candidates += [value.upper(), value + "_typo"]

    def kind(v):
        return "number" if is_number(v) else type(v).__name__

    out = []
    for c in candidates:
        if kind(c) != kind(value) or (isinstance(value, list) and c != value) or (
                isinstance(value, str) and c != value):
            out.append(c)
    return out


@st.composite
def mutations(draw, doc: dict, family: str):
    """(TOML bytes, description, mutated path or None) of one mutation of ``doc`` in ``family``.

    Families: ``delete``, ``rename``, ``retype``, ``nonfinite``, ``magnitude``, ``negative`` (document level)
    and ``text`` (empty file, cut at a random byte, random bytes, one byte changed or inserted).
    """
    nodes = list(walk(doc))
    numbers = [(p, v) for p, v in nodes if is_number(v)]
    if family == "delete":
        path, _ = draw(st.sampled_from(nodes))
        return dumps(deleted(doc, path)).encode(), f"delete {field_name(path, doc)} {list(path)}", path
    if family == "rename":   # a typo in a key: the loader must not silently ignore it
        path, _ = draw(st.sampled_from([(p, v) for p, v in nodes if isinstance(p[-1], str)]))
        key = path[-1]
        typo = draw(st.sampled_from([key + "_typo", key[:-1], key.upper(), key.replace("_", "-") + "x"]))
        out = copy.deepcopy(doc)
        parent = get(out, path[:-1])
        parent[typo] = parent.pop(key)
        return dumps(out).encode(), f"rename {field_name(path, doc)} -> {typo}", path
    if family == "retype":
        path, value = draw(st.sampled_from(nodes))
        new = draw(st.sampled_from(_other_types(value)))
        return (dumps(replaced(doc, path, new)).encode(),
                f"retype {field_name(path, doc)} {list(path)}: {value!r:.40} -> {new!r:.40}", path)
    if family in ("nonfinite", "magnitude", "negative"):
        path, value = draw(st.sampled_from(numbers))
        if family == "nonfinite":
            new = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        elif family == "negative":
            new = -value if value != 0 else draw(st.sampled_from([-1, -1.0, -1e-9]))
        elif isinstance(value, int):
            new = draw(st.one_of(st.sampled_from(BIG_INTEGERS),
                                 st.integers(1, 18).map(lambda k: value * 10 ** k)))
        else:
            new = draw(st.one_of(st.sampled_from(EXTREMES),
                                 # 10.0 ** 320 overflows; two halves give inf or 0 instead
                                 st.integers(-320, 320).map(lambda k: value * 10.0 ** (k // 2) * 10.0 ** (k - k // 2))))
        return (dumps(replaced(doc, path, new)).encode(),
                f"{family} {field_name(path, doc)} {list(path)}: {value!r} -> {new!r}", path)
    raise ValueError(f"unknown family {family!r}")


@st.composite
def text_mutations(draw, original: bytes):
    """(bytes, description) of a text-level corruption of a config file."""
    kind = draw(st.sampled_from(["empty", "truncate", "random_bytes", "random_text", "flip", "insert"]))
    if kind == "empty":
        return b"", "empty file"
    if kind == "truncate":
        cut = draw(st.integers(0, len(original) - 1))
        return original[:cut], f"cut at byte {cut} of {len(original)}"
    if kind == "random_bytes":
        data = draw(st.binary(min_size=1, max_size=2000))
        return data, f"{len(data)} random bytes"
    if kind == "random_text":
        text = draw(st.text(min_size=1, max_size=400))
        return text.encode("utf-8", "surrogatepass"), f"random text {text!r:.60}"
    at = draw(st.integers(0, len(original) - 1))
    byte = draw(st.integers(0, 255))
    if kind == "flip":
        data = original[:at] + bytes([byte]) + original[at + 1:]
        return data, f"byte {at} ({original[at:at + 1]!r}) -> {bytes([byte])!r}"
    data = original[:at] + bytes([byte]) + original[at:]
    return data, f"insert {bytes([byte])!r} at byte {at}"
