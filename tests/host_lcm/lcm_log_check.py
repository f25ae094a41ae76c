"""Check an LCM log of the bench against the CSV of what was published.

The publisher (host/lcm/publisher.h) can mirror every message it publishes into a CSV
(``Publisher::mirror_to_csv``; columns from host/lcm/sample_csv.h: the LCM field names, array
elements as ``name[i]``). This module decodes a ``file://`` log with the lcm-gen Python classes
(build/lcm/python, package ``amb``) and compares it with such CSVs, field by field and bit for bit.
tests/host_lcm uses it on ``lcm_publish_demo``; the bench's tests can use it on ``hil_bench``::

    python tests/host_lcm/lcm_log_check.py --log run.lcm --signals-csv s.csv --counters-csv c.csv

prints one line per channel and exits 0 when everything matches, 1 otherwise (2 on bad input).

Flattening a message into CSV columns:

>>> class Fake:
...     __slots__ = ["utime", "force", "ok"]
...     __typenames__ = ["int64_t", "double", "boolean"]
...     __dimensions__ = [None, [2], None]
...     def __init__(self):
...         self.utime, self.force, self.ok = 7, [1.5, -2.0], True
>>> columns(Fake)
['utime', 'force[0]', 'force[1]', 'ok']
>>> flatten(Fake())
{'utime': 7, 'force[0]': 1.5, 'force[1]': -2.0, 'ok': True}
"""

from __future__ import annotations

import argparse
import csv
import importlib
import math
import os
import struct
import sys
from pathlib import Path
from types import ModuleType
from typing import Any, Iterable

ROOT = Path(__file__).resolve().parents[2]
SIGNALS_CHANNEL = "AMB_SIGNALS"
COUNTERS_CHANNEL = "AMB_COUNTERS"


class CheckError(Exception):
    """Bad input to a check (missing file, wrong header): one line naming the problem and the fix."""


def types_dir() -> Path:
    """Where the lcm-gen Python types are: $AMB_LCM_PYTHON_DIR or build/lcm/python."""
    return Path(os.environ.get("AMB_LCM_PYTHON_DIR", ROOT / "build" / "lcm" / "python"))


def import_types(directory: Path | None = None) -> ModuleType:
    """Import the lcm-gen package ``amb`` (signals_t, counters_t) from ``directory``."""
    directory = Path(directory) if directory else types_dir()
    if not (directory / "amb" / "signals_t.py").is_file():
        raise CheckError(f"no lcm-gen Python types in {directory}: build them with "
                         "`cmake --build build --target amb_types_python`")
    if str(directory) not in sys.path:
        sys.path.insert(0, str(directory))
    return importlib.import_module("amb")


def columns(message_type: Any) -> list[str]:
    """CSV column names of an lcm-gen type: field names, array elements as ``name[i]``."""
    out: list[str] = []
    for name, dims in zip(message_type.__slots__, message_type.__dimensions__):
        if dims is None:
            out.append(name)
        elif len(dims) == 1 and isinstance(dims[0], int):
            out.extend(f"{name}[{i}]" for i in range(dims[0]))
        else:
            raise CheckError(f"field {name}: only scalars and fixed 1-D arrays are supported (dims {dims})")
    return out


def flatten(message: Any) -> dict[str, Any]:
    """One message as {column: value} in the order of ``columns``."""
    out: dict[str, Any] = {}
    for name, dims in zip(message.__slots__, message.__dimensions__):
        value = getattr(message, name)
        if dims is None:
            out[name] = value
        else:
            for i, element in enumerate(value):
                out[f"{name}[{i}]"] = element
    return out


def typenames(message_type: Any) -> dict[str, str]:
    """{column: LCM type name}."""
    out: dict[str, str] = {}
    for name, type_name, dims in zip(message_type.__slots__, message_type.__typenames__,
                                     message_type.__dimensions__):
        count = 1 if dims is None else dims[0]
        for column in ([name] if dims is None else [f"{name}[{i}]" for i in range(count)]):
            out[column] = type_name
    return out


def read_log(path: Path, types: dict[str, Any]) -> dict[str, list[Any]]:
    """Decode every event of an LCM log; ``types`` maps channel -> lcm-gen class.

    An event on a channel not in ``types`` is an error, and so is one that does not decode
    (wrong fingerprint: the log was written with other types)."""
    import lcm  # the wheel, in the venv

    if not Path(path).is_file():
        raise CheckError(f"no LCM log at {path}: write one with --lcm-log FILE (file://FILE?mode=w)")
    out: dict[str, list[Any]] = {channel: [] for channel in types}
    log = lcm.EventLog(str(path), "r")
    try:
        for event in log:
            if event.channel not in types:
                raise CheckError(f"{path}: unexpected channel {event.channel!r} (expected {sorted(types)})")
            out[event.channel].append(types[event.channel].decode(event.data))
    finally:
        log.close()
    return out


def parse_cell(cell: str, type_name: str) -> Any:
    """A CSV cell as the value of an LCM field of type ``type_name``."""
    if type_name == "boolean":
        if cell not in ("0", "1"):
            raise ValueError(f"boolean cell {cell!r} is not 0 or 1")
        return cell == "1"
    if type_name in ("int8_t", "int16_t", "int32_t", "int64_t", "byte"):
        return int(cell)
    return float(cell)


def same_value(a: Any, b: Any) -> bool:
    """Equal bit for bit for doubles (NaN equals NaN, 0.0 differs from -0.0), == otherwise.

    >>> same_value(float("nan"), float("nan")), same_value(0.0, -0.0), same_value(3, 3)
    (True, False, True)
    """
    if isinstance(a, float) or isinstance(b, float):
        a, b = float(a), float(b)
        if math.isnan(a) and math.isnan(b):
            return True
        return struct.pack("<d", a) == struct.pack("<d", b)
    return a == b


def read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    """Header and rows of a CSV mirror."""
    if not Path(path).is_file():
        raise CheckError(f"no CSV at {path}: write one with Publisher::mirror_to_csv (demo: --signals-csv)")
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise CheckError(f"{path} is empty: it should start with the header row")
    return rows[0], rows[1:]


def compare(messages: Iterable[Any], message_type: Any, csv_path: Path, limit: int = 10) -> list[str]:
    """Problems found comparing decoded messages with a CSV mirror, at most ``limit`` (empty: equal)."""
    messages = list(messages)
    header, rows = read_csv(csv_path)
    expected_columns = columns(message_type)
    if header != expected_columns:
        missing = [c for c in expected_columns if c not in header]
        extra = [c for c in header if c not in expected_columns]
        return [f"{csv_path}: header differs from {message_type.__name__}: missing {missing}, extra {extra}"]
    problems: list[str] = []
    if len(rows) != len(messages):
        problems.append(f"{csv_path}: {len(rows)} rows but {len(messages)} messages in the log")
    kinds = typenames(message_type)
    for index, (row, message) in enumerate(zip(rows, messages)):
        got = flatten(message)
        for column, cell in zip(header, row):
            try:
                want = parse_cell(cell, kinds[column])
            except ValueError as e:
                problems.append(f"row {index + 1} {column}: {e}")
                continue
            if not same_value(want, got[column]):
                problems.append(f"row {index + 1} {column}: CSV {cell}, log {got[column]!r}")
            if len(problems) >= limit:
                return problems
    return problems


def check(log: Path, signals_csv: Path | None, counters_csv: Path | None,
          directory: Path | None = None) -> tuple[dict[str, list[Any]], list[str]]:
    """Decode ``log`` and compare each channel with its CSV (None: not compared)."""
    amb = import_types(directory)
    types = {SIGNALS_CHANNEL: amb.signals_t, COUNTERS_CHANNEL: amb.counters_t}
    decoded = read_log(log, types)
    problems: list[str] = []
    for channel, csv_path in ((SIGNALS_CHANNEL, signals_csv), (COUNTERS_CHANNEL, counters_csv)):
        if csv_path is not None:
            problems += [f"{channel}: {p}" for p in compare(decoded[channel], types[channel], csv_path)]
    return decoded, problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--log", type=Path, required=True, help="LCM log (file://FILE?mode=w)")
    parser.add_argument("--signals-csv", type=Path, help="CSV mirror of AMB_SIGNALS")
    parser.add_argument("--counters-csv", type=Path, help="CSV mirror of AMB_COUNTERS")
    parser.add_argument("--types", type=Path, help="lcm-gen Python types (default build/lcm/python)")
    args = parser.parse_args(argv)
    try:
        decoded, problems = check(args.log, args.signals_csv, args.counters_csv, args.types)
    except CheckError as e:
        print(f"lcm_log_check: {e}", file=sys.stderr)
        return 2
    for channel, messages in decoded.items():
        print(f"{channel}: {len(messages)} messages")
    for p in problems:
        print(p)
    print("log and CSV agree" if not problems else f"{len(problems)} difference(s) (first shown)")
    return 0 if not problems else 1


if __name__ == "__main__":
    sys.exit(main())
