"""Bad .memh images for the generator's readers and writer, tried with hypothesis.

``gen.fixedpoint.read_memh`` (and ``gen.emit.read_program_image`` on top of it) must read exactly
what ``$readmemh`` and the C++ golden readers read of an image ``write_memh`` writes: one word of
hex digits a line, ``//`` comments and blank lines ignored, exactly ``depth`` words of at most
``bits`` bits. Everything else - a word too many or too few, a bad hex digit, a word wider than
the RAM, two words on a line, a ``0x`` prefix (``$readmemh`` would read ``x`` as an unknown digit),
a sign, non-ASCII digits, bytes that are not text - is a ``FormatError`` of one line that names
the image (and the line). The property is checked against a reference reader written here from
that rule, for images mutated from valid ones and for random text.

``write_memh`` either refuses (FormatError: too many words, a word that does not fit) or writes an
image that reads back to the same words, zero-filled to ``depth``.

>>> reference_read("0a\\n// c\\n\\nff // x\\n", 8, 2)
[10, -1]
"""
from __future__ import annotations

import collections
import re
from datetime import timedelta
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gen.emit import DEFAULT_LAYOUT, Instruction, read_program_image
from gen.fixedpoint import FormatError, from_word, read_memh, write_memh

MAX_EXAMPLES = 25   # per kind of image
SETTINGS = settings(max_examples=MAX_EXAMPLES, deadline=timedelta(seconds=5), derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                           HealthCheck.data_too_large])
WIDTHS = (18, 24, 46)           # interpolator entries, variables / geometry, MAC instructions
HEX_WORD = re.compile(r"[0-9a-fA-F]+")
TRIED: collections.Counter = collections.Counter()


class Refused(Exception):
    pass


def reference_read(text: str, bits: int, depth: int) -> list[int]:
    """The rule, plainly: the words of an image as signed integers, or Refused."""
    words = []
    for line in text.split("\n"):
        body = line.split("//")[0].strip(" \t\r\v\f")
        if not body:
            continue
        if not HEX_WORD.fullmatch(body):
            raise Refused(body)
        w = int(body, 16)
        if w >> bits:
            raise Refused(body)
        words.append(from_word(w, bits))
    if len(words) != depth:
        raise Refused(f"{len(words)} words")
    return words


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    words = TRIED.pop("instruction words re-encoded", 0)
    print(f"\nmemh fuzz: {sum(TRIED.values())} images tried: "
          + ", ".join(f"{n} {k}" for k, n in sorted(TRIED.items())) + f"; {words} instruction words re-encoded")


KINDS = ("valid", "comments", "fewer", "more", "wide", "bad_digit", "two_words", "0x", "sign", "unicode_digit",
         "random_text", "random_bytes")


@st.composite
def images(draw, kind: str):
    """(bits, depth, text, kind): a valid image, then one corruption of ``kind``."""
    bits = draw(st.sampled_from(WIDTHS))
    depth = draw(st.integers(1, 64))
    words = draw(st.lists(st.integers(0, (1 << bits) - 1), min_size=depth, max_size=depth))
    digits = (bits + 3) // 4
    lines = [f"{w:0{digits}x}" for w in words]
    at = draw(st.integers(0, depth - 1))
    if kind == "comments":      # valid: comments, blank lines, upper case, CRLF
        lines = ["// image"] + [ln.upper() + "  // w" if i % 3 == 0 else ln for i, ln in enumerate(lines)] + [""]
        text = "\r\n".join(lines)
        return bits, depth, text.encode(), kind
    if kind == "fewer":
        del lines[at]
    elif kind == "more":
        lines.insert(at, lines[at])
    elif kind == "wide":
        lines[at] = f"{draw(st.integers(1 << bits, (1 << (bits + 8)) - 1)):x}"
    elif kind == "bad_digit":
        pos = draw(st.integers(0, len(lines[at]) - 1))
        lines[at] = lines[at][:pos] + draw(st.sampled_from("gGxXzZ!-+._")) + lines[at][pos + 1:]
    elif kind == "two_words":
        lines[at] = lines[at] + " " + lines[at]
    elif kind == "0x":
        lines[at] = "0x" + lines[at]
    elif kind == "sign":
        lines[at] = draw(st.sampled_from("+-")) + lines[at]
    elif kind == "unicode_digit":   # Python's int() takes these as digits; $readmemh does not
        lines[at] = lines[at][:-1] + draw(st.sampled_from(["\u0663", "\uff11", "\u0b6b"]))
    elif kind == "random_text":
        lines[at] = draw(st.text(min_size=1, max_size=20))
    if kind == "random_bytes":
        data = ("\n".join(lines) + "\n").encode()
        pos = draw(st.integers(0, len(data) - 1))
        return bits, depth, data[:pos] + draw(st.binary(min_size=1, max_size=8)) + data[pos:], kind
    return bits, depth, ("\n".join(lines) + "\n").encode("utf-8", "surrogatepass"), kind


@pytest.mark.unit
@pytest.mark.parametrize("kind", KINDS)
def test_read_memh_is_the_rule(kind, tmp_path):
    @SETTINGS
    @given(case=images(kind))
    def check(case):
        _check_image(case, tmp_path)
    check()


def _check_image(case, tmp_path):
    bits, depth, data, kind = case
    path = tmp_path / "image.memh"
    path.write_bytes(data)
    try:
        expected = reference_read(data.decode("utf-8"), bits, depth)
    except (Refused, UnicodeDecodeError):
        expected = None
    try:
        words = read_memh(path, bits, depth)
    except FormatError as exc:
        msg = str(exc)
        assert expected is None, f"{kind}: refused a valid image: {msg}"
        assert "\n" not in msg and msg.startswith(str(path)), f"{kind}: {msg!r}"
        TRIED[f"{kind} refused"] += 1
        return
    assert expected is not None, f"{kind}: accepted an image the rule refuses: {data[:200]!r}"
    assert words == expected, kind
    TRIED[f"{kind} read"] += 1


@pytest.mark.unit
@SETTINGS
@given(bits=st.sampled_from(WIDTHS), depth=st.integers(1, 64),
       words=st.lists(st.integers(-(1 << 50), 1 << 50), max_size=80))
def test_write_memh_refuses_or_round_trips(bits, depth, words, tmp_path):
    path = tmp_path / "out.memh"
    try:
        write_memh(path, words, bits, depth, "image")
    except FormatError as exc:
        fits = len(words) <= depth and all(-(1 << (bits - 1)) <= w <= (1 << bits) - 1 for w in words)
        assert not fits, f"refused an image that fits: {exc}"
        assert "\n" not in str(exc) and str(exc).startswith("image: ")
        TRIED["write refused"] += 1
        return
    back = read_memh(path, bits, depth)
    assert back == [from_word(w, bits) for w in words] + [0] * (depth - len(words))
    TRIED["write round trip"] += 1


@st.composite
def programs(draw):
    """(text, valid, description) of a program image for the default MAC engine layout."""
    layout = DEFAULT_LAYOUT
    bits, depth = layout.instruction_bits, layout.prog_depth
    # a few distinct random words, repeated to fill the RAM (drawing 1024 would be slow)
    pool = draw(st.lists(st.integers(0, (1 << bits) - 1), min_size=1, max_size=16))
    words = [pool[n % len(pool)] for n in range(depth)]
    kind = draw(st.sampled_from(["valid", "short", "long", "wide"]))
    if kind == "short":
        words = words[:draw(st.integers(0, depth - 1))]
    elif kind == "long":
        words = words + pool[:draw(st.integers(1, len(pool)))]
    elif kind == "wide":
        words[draw(st.integers(0, depth - 1))] = draw(st.integers(1 << bits, (1 << (bits + 4)) - 1))
    digits = (bits + 3) // 4
    return "".join(f"{w:0{digits}x}\n" for w in words), kind == "valid", kind


@pytest.mark.unit
@SETTINGS
@given(case=programs())
def test_program_image(case, tmp_path):
    """read_program_image: exactly prog_depth instruction words; each decodes to an instruction
    that encodes back to its word; the program ends at the first stop."""
    text, valid, kind = case
    layout = DEFAULT_LAYOUT
    path = tmp_path / "prog_lane0.memh"
    path.write_text(text)
    try:
        program = read_program_image(path, layout)
    except FormatError as exc:
        assert not valid, f"refused a valid image: {exc}"
        assert "\n" not in str(exc) and str(path) in str(exc), str(exc)
        TRIED[f"program {kind} refused"] += 1
        return
    assert valid, f"{kind}: accepted"
    words = [int(line, 16) for line in text.split()]
    for ins, w in zip(program, words):
        assert ins.word(layout) == w
    assert program[-1].stop or len(program) == layout.prog_depth
    assert not any(ins.stop for ins in program[:-1])
    TRIED[f"program {kind} read"] += 1


@pytest.mark.unit
def test_missing_image_is_a_format_error(tmp_path):
    with pytest.raises(FormatError, match="missing.memh"):
        read_memh(tmp_path / "missing.memh", 24, 8)
    TRIED["missing file refused"] += 1


@pytest.mark.unit
def test_instruction_words_round_trip():
    """Every 46-bit word decodes to an instruction that encodes back to it (no field is lost)."""
    import random
    rng = random.Random(7)
    for _ in range(2000):
        w = rng.getrandbits(DEFAULT_LAYOUT.instruction_bits)
        assert Instruction.decode(w).word() == w
    TRIED["instruction words re-encoded"] += 2000
