"""Fixed-point formats and quantisation (Table IV), and .memh images for block RAM.

Variables are 24-bit signed, coefficients 28-bit signed, both with 22 fractional bits.
Quantisation is to the nearest value; a value outside its format is an error, never silently
clipped (FormatError names what and where). Write-back rounding in the HDL and the golden models
is round-half-up: (acc + 2**(s-1)) >> s.

>>> quantise([0.5, -1.0], Q_VARIABLE, "x").tolist()
[2097152, -4194304]
>>> to_word(-1, 24)
16777215
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gen.contract import CONTRACT


class FormatError(ValueError):
    """A value, table or image that does not fit its fixed-point format or memory."""


@dataclass(frozen=True)
class QFormat:
    bits: int   # total width, signed two's complement
    frac: int   # fractional bits
    name: str

    @property
    def max_int(self) -> int:
        return (1 << (self.bits - 1)) - 1

    @property
    def min_int(self) -> int:
        return -(1 << (self.bits - 1))

    @property
    def max_value(self) -> float:
        return self.max_int / (1 << self.frac)

    @property
    def min_value(self) -> float:
        return self.min_int / (1 << self.frac)

    @property
    def lsb(self) -> float:
        return 2.0 ** -self.frac


def _qformat(bits: int, frac: int, what: str) -> QFormat:
    return QFormat(bits, frac, f"{what} Q{bits - frac - 1}.{frac} ({bits}-bit)")


# Table IV, from config/hardware.toml: variable Q1.22 (24-bit), coefficient Q5.22 (28-bit)
Q_VARIABLE = _qformat(CONTRACT.variable_bits, CONTRACT.fraction_bits, "variable")
Q_COEFFICIENT = _qformat(CONTRACT.coefficient_bits, CONTRACT.fraction_bits, "coefficient")


def quantise(values, fmt: QFormat, what: str) -> np.ndarray:
    """Nearest integers of ``values * 2**frac`` as int64; FormatError if any is NaN or out of range."""
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise FormatError(f"{what}: entry {tuple(int(i) for i in bad)} is {arr[tuple(bad)]} "
                          f"(not finite); fix the model that produced it")
    scaled = np.round(arr * (1 << fmt.frac))
    over = (scaled > fmt.max_int) | (scaled < fmt.min_int)
    if np.any(over):
        idx = tuple(int(i) for i in np.argwhere(over)[0])
        raise FormatError(f"{what}: entry {idx} = {arr[idx]:.6g} is outside {fmt.name} "
                          f"[{fmt.min_value:g}, {fmt.max_value:g}); rescale (per-unit bases) or widen the format")
    return scaled.astype(np.int64)


def to_word(value: int, bits: int) -> int:
    """Signed integer to its ``bits``-bit two's-complement word."""
    return int(value) & ((1 << bits) - 1)


def from_word(word: int, bits: int) -> int:
    word &= (1 << bits) - 1
    return word - (1 << bits) if word >> (bits - 1) else word


def write_memh(path: Path | str, words, bits: int, depth: int, what: str) -> Path:
    """Write one word a line as hex for ``$readmemh``; FormatError if it does not fit.

    ``words`` are signed or unsigned integers that must fit in ``bits`` bits; the image must have
    at most ``depth`` words (the rest of the RAM is zero-filled explicitly, so nothing is left to
    the simulator's initial value).
    """
    words = [int(w) for w in words]
    if len(words) > depth:
        raise FormatError(f"{what}: {len(words)} words do not fit a RAM of depth {depth}; "
                          f"shorten the program/table or enlarge the RAM")
    lo, hi = -(1 << (bits - 1)), (1 << bits) - 1
    for n, w in enumerate(words):
        if w < lo or w > hi:
            raise FormatError(f"{what}: word {n} = {w} does not fit {bits} bits")
    digits = (bits + 3) // 4
    lines = [f"{to_word(w, bits):0{digits}x}" for w in words]
    lines += ["0" * digits] * (depth - len(words))
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


_HEX_WORD = re.compile(r"[0-9a-fA-F]+")


def read_memh(path: Path | str, bits: int, depth: int | None = None, what: str | None = None) -> list[int]:
    """Read a .memh image back as signed integers; FormatError on a malformed or wrong-size file."""
    path = Path(path)
    what = what or str(path)
    try:
        lines = path.read_bytes().decode("ascii").split("\n")   # lines as $readmemh and getline see them
    except OSError as exc:
        raise FormatError(f"{what}: cannot be read ({exc.strerror or exc}); regenerate it (python -m gen build)") from None
    except UnicodeDecodeError as exc:
        raise FormatError(f"{what}: byte {exc.start} is not ASCII: not a .memh image") from None
    words = []
    for lineno, line in enumerate(lines, 1):
        text = line.split("//")[0].strip(" \t\r\v\f")   # C's isspace, not Python's wider one
        if not text:
            continue
        # hex digits only, as write_memh writes them: int() would also take "0x1f", "+1f", "1_f"
        # and non-ASCII digits, which $readmemh and the C++ readers do not read the same way
        if not _HEX_WORD.fullmatch(text):
            raise FormatError(f"{what}: line {lineno}: {text!r} is not a hex word")
        w = int(text, 16)
        if w >> bits:
            raise FormatError(f"{what}: line {lineno}: {text} does not fit {bits} bits")
        words.append(from_word(w, bits))
    if depth is not None and len(words) != depth:
        raise FormatError(f"{what}: {len(words)} words, expected {depth}")
    return words
