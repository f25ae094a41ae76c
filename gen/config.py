"""Loading of the TOML configuration files, with one-line errors that name the file and field."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"


def artefact_path(path: Path | str) -> str:
    """A config's path as an artefact records it: relative to the repository when inside it, so
    that the same configs give the same bytes in any checkout."""
    try:
        return str(Path(path).resolve().relative_to(CONFIG_DIR.parent))
    except ValueError:
        return str(path)

# Every number of the configs is a physical quantity in the units its key names (SI, mm, GPa, pu):
# all of them lie within 1e-9..1e10. A non-zero magnitude outside 1e-30..1e30 is a typo in the
# exponent, and 1e300 or 5e-324 make the models overflow into inf/NaN (tests/fuzz found it).
MIN_MAGNITUDE = 1e-30
MAX_MAGNITUDE = 1e30


def _check_magnitude(path: Path | str, field: str, value: float, what: str = "") -> None:
    if value != 0 and not MIN_MAGNITUDE <= abs(value) <= MAX_MAGNITUDE:
        raise ConfigError(path, field, f"{what}{value:g} is outside any physical magnitude (0 or "
                          f"{MIN_MAGNITUDE:g} <= |value| <= {MAX_MAGNITUDE:g}): fix the exponent")


class ConfigError(Exception):
    """A configuration that is malformed or physically impossible.

    ``str(err)`` is one line: ``FILE: FIELD: problem (fix)``.
    """

    def __init__(self, path: Path | str, field: str, problem: str):
        self.path = str(path)
        self.field = field
        self.problem = problem
        super().__init__(f"{self.path}: {field}: {problem}")


def load_toml(path: Path | str) -> dict:
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(path, "<file>", "file not found (give an existing config file)") from None
    except OSError as exc:   # a folder, no permission, ...
        raise ConfigError(path, "<file>", f"cannot be read: {exc.strerror or exc} (give a readable config file)") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(path, "<syntax>", f"not UTF-8 text (byte {exc.start}): TOML files are UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(path, "<syntax>", f"not valid TOML: {exc}") from None


class Table:
    """A view of one TOML table that knows its file and dotted field path, for error messages."""

    def __init__(self, data: dict, path: Path | str, prefix: str = ""):
        if not isinstance(data, dict):
            raise ConfigError(path, prefix or "<root>", f"must be a table, got {type(data).__name__}")
        self.data = data
        self.path = path
        self.prefix = prefix

    def field(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def has(self, key: str) -> bool:
        return key in self.data

    def only_known(self, known) -> "Table":
        """A key nothing reads is a typo: a misspelt optional key would otherwise silently take its
        default (tests/fuzz renames every key to find such). Returns the table, for chaining."""
        for key in self.data:
            if key not in known:
                raise ConfigError(self.path, self.field(key), f"unknown key (known here: {', '.join(known)})")
        return self

    def table(self, key: str) -> "Table":
        if key not in self.data:
            raise ConfigError(self.path, self.field(key), "missing table (add it)")
        return Table(self.data[key], self.path, self.field(key))

    def tables(self, key: str) -> list["Table"]:
        if key not in self.data:
            raise ConfigError(self.path, self.field(key), "missing array of tables (add it)")
        items = self.data[key]
        if not isinstance(items, list) or not items:
            raise ConfigError(self.path, self.field(key), "must be a non-empty array of tables")
        return [Table(t, self.path, f"{self.field(key)}[{n}]") for n, t in enumerate(items)]

    def number(self, key: str, default: Any = ..., *, positive: bool = False,
               nonnegative: bool = False, lo: float | None = None, hi: float | None = None) -> float:
        if key not in self.data:
            if default is ...:
                raise ConfigError(self.path, self.field(key), "missing number (add it)")
            return default
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(self.path, self.field(key), f"must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(self.path, self.field(key), f"must be finite, got {value}")
        _check_magnitude(self.path, self.field(key), value)
        if positive and value <= 0:
            raise ConfigError(self.path, self.field(key), f"must be positive, got {value:g}")
        if nonnegative and value < 0:
            raise ConfigError(self.path, self.field(key), f"must not be negative, got {value:g}")
        if lo is not None and value < lo:
            raise ConfigError(self.path, self.field(key), f"must be >= {lo:g}, got {value:g}")
        if hi is not None and value > hi:
            raise ConfigError(self.path, self.field(key), f"must be <= {hi:g}, got {value:g}")
        return value

    def integer(self, key: str, default: Any = ..., *, lo: int | None = None, hi: int | None = None) -> int:
        if key not in self.data:
            if default is ...:
                raise ConfigError(self.path, self.field(key), "missing integer (add it)")
            return default
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(self.path, self.field(key), f"must be an integer, got {value!r}")
        if lo is not None and value < lo:
            raise ConfigError(self.path, self.field(key), f"must be >= {lo}, got {value}")
        if hi is not None and value > hi:
            raise ConfigError(self.path, self.field(key), f"must be <= {hi}, got {value}")
        return value

    def string(self, key: str, default: Any = ..., *, choices: tuple[str, ...] | None = None) -> str:
        if key not in self.data:
            if default is ...:
                raise ConfigError(self.path, self.field(key), "missing string (add it)")
            return default
        value = self.data[key]
        if not isinstance(value, str):
            raise ConfigError(self.path, self.field(key), f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise ConfigError(self.path, self.field(key), f"must be one of {', '.join(choices)}; got {value!r}")
        return value

    def numbers(self, key: str, default: Any = ..., *, length: int | None = None,
                positive: bool = False) -> list[float]:
        if key not in self.data:
            if default is ...:
                raise ConfigError(self.path, self.field(key), "missing list of numbers (add it)")
            return default
        value = self.data[key]
        if not isinstance(value, list) or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
            raise ConfigError(self.path, self.field(key), f"must be a list of numbers, got {value!r}")
        if length is not None and len(value) != length:
            raise ConfigError(self.path, self.field(key), f"must have {length} entries, got {len(value)}")
        out = [float(v) for v in value]
        for v in out:
            if not math.isfinite(v):
                raise ConfigError(self.path, self.field(key), f"entries must be finite, got {v}")
            _check_magnitude(self.path, self.field(key), v, "entry ")
            if positive and v <= 0:
                raise ConfigError(self.path, self.field(key), f"entries must be positive, got {v:g}")
        return out
