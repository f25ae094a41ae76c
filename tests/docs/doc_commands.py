"""The commands of README.md and docs/*.md, found by Sybil and run as written (docs/testing.md,
"The docs as tests").

Two kinds of region are commands:

- a fenced block whose language is ``sh`` (the whole block is one bash script) or ``console``
  (``$ `` lines are commands, the lines after them the output they must print);
- an inline code span in prose that starts like a command a user would type (``build/``,
  ``.venv/bin/``, ``scripts/``, ``ctest``, ``cmake`` ...).

Each runs from the repository root in its own process group (anything it leaves behind is
killed), and passes when

- its exit status is the one the docs imply (0, or the ``exit=N`` of its directive);
- every file it names after an output option (``--report``, ``--csv``, ``--out`` ...) exists and
  was written by the run;
- a console block's output shows every line the docs show, in order, with each figure equal at
  the precision written (``174.3`` matches 174.25 up to 174.35; ``...`` stands for any lines);
- it left the work tree as it found it (``git status``).

A directive in an HTML comment changes that: on the line before a fenced block, or right after an
inline span, ``<!-- docs: long -->`` (minutes: only ``scripts/check_docs.sh --all`` runs it),
``<!-- docs: skip "why" -->`` (never run: a GUI, a lab network, a second machine),
``<!-- docs: exit=2 -->``, ``<!-- docs: timeout=S -->``; ``<!-- docs: not-measured -->`` before a
paragraph says that its wall-clock figure is an example (wall_clock_gaps). Without one, the rules of LONG below
mark the commands known to take minutes, and a span with a placeholder (``DIR``, ``N``,
``[--json]``, ``...``) is a synopsis, reported as skipped with the placeholder named.
"""
from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from sybil import Region
from sybil.parsers.markdown.lexers import FencedCodeBlockLexer

ROOT = Path(__file__).resolve().parents[2]
ALL = os.environ.get("AMB_DOCS_ALL", "") == "1"

# Commands that take minutes, or that rebuild what the test suite runs on (cmake --build and gen
# build rewrite build/ under the other ctest entries): run by --all only.
LONG = [
    (re.compile(r"^ctest\b"), "runs ctest entries, which scripts/test.sh runs anyway"),
    (re.compile(r"^cmake --build\b"), "rebuilds build/ under the running tests"),
    (re.compile(r"^scripts/(test|run|setup|configure)\.sh\b"), "set-up and the whole suite"),
    (re.compile(r"^scripts/(fuzz_cli|build_speed|bench_speed|soak|portability_check)\.sh\b"), "minutes"),
    (re.compile(r"^\.venv/bin/python -m gen build\b"), "rewrites the model the tests run on"),
    (re.compile(r"^\.venv/bin/python -m gen design\b"), "searches controller weights for minutes"),
    (re.compile(r"^\.venv/bin/python -m campaign run (?!campaigns/small\.toml)"), "a campaign of minutes"),
    (re.compile(r"--realtime\b"), "runs at wall-clock pace"),
    (re.compile(r"^(AMB_FUZZ_SCALE=\S+ .*|tests/fuzz/cli_fuzz\.py\b.*)"), "a fuzzer's long form"),
]
# A span that only names a tool (``.venv/bin/python -m gen sensitivity``) is a mention, not a command line.
TOOL_NAME = re.compile(r"^\.venv/bin/python -m (gen|campaign)( [a-z_]+)?$")
# Inline spans that are commands: what a user types at the root.
COMMAND_HEAD = re.compile(r"^(build/[a-z_]+|\.venv/bin/[a-z]+|scripts/[a-z_]+\.(sh|py)|tests/[a-z_/]+\.py|"
                          r"ctest|cmake|AMB_[A-Z_]+=\S*)( |$)")
SELF = re.compile(r"^scripts/check_docs\.sh\b")
# A placeholder makes a span a synopsis: capitals words, optional parts, ellipses.
PLACEHOLDER = re.compile(r"\.\.\.|…|\[|\]|(?<![\w$/.=-])[A-Z][A-Z0-9_]+(?![\w=])|<[a-z]+>")
DIRECTIVE = re.compile(r"<!--\s*docs:\s*(.*?)\s*-->")
OUTPUT_OPTIONS = {"--report", "--csv", "--out", "--json", "--plot", "--lcm-log", "--fst"}
TIMEOUT_S = {False: 180, True: 3600}


def user_environment(environ=None) -> dict:
    """The environment a command of the docs runs in: the caller's, without what check_docs.sh adds
    for pytest itself (tests/docs on PYTHONPATH, AMB_DOCS_ALL). A user typing the command has neither,
    and a test that watches which paths a process opens (tests/fmi) would see tests/docs."""
    env = dict(os.environ if environ is None else environ)
    env.pop("AMB_DOCS_ALL", None)
    ours = str(ROOT / "tests" / "docs")
    kept = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and p != ours]
    if kept:
        env["PYTHONPATH"] = os.pathsep.join(kept)
    else:
        env.pop("PYTHONPATH", None)
    return env


@dataclass
class Command:
    kind: str                # "sh", "console" or "inline"
    script: str              # what bash runs
    expected: list[str] = field(default_factory=list)   # console: the output lines shown
    directive: dict = field(default_factory=dict)


def parse_directive(text: str) -> dict:
    """``long``, ``skip "why"``, ``exit=N``, ``timeout=S``, ``not-measured`` from a directive's body."""
    out: dict = {}
    for word in shlex.split(text):
        if word in ("long", "skip", "not-measured"):
            out[word] = True
        elif "=" in word and word.split("=", 1)[0] in ("exit", "timeout"):
            key, value = word.split("=", 1)
            out[key] = int(value)
        elif out.get("skip") is True:
            out["skip"] = word
        else:
            raise ValueError(f"unknown docs directive word {word!r} (long, skip \"why\", exit=N, timeout=S, not-measured)")
    if out.get("skip") is True:
        raise ValueError("a docs: skip directive needs its reason in quotes")
    return out


def directive_before(text: str, start: int) -> dict:
    line_end = text.rfind("\n", 0, start)
    prev_start = text.rfind("\n", 0, max(line_end, 0)) + 1
    m = DIRECTIVE.fullmatch(text[prev_start:line_end].strip()) if line_end > 0 else None
    return parse_directive(m.group(1)) if m else {}


DIRECTIVE_AFTER = re.compile(r"\s*" + DIRECTIVE.pattern)


def directive_after(text: str, end: int) -> dict:
    m = DIRECTIVE_AFTER.match(text, end)
    return parse_directive(m.group(1)) if m else {}


def console_commands(source: str) -> tuple[str, list[str]]:
    script, expected = [], []
    for line in source.splitlines():
        if line.startswith("$ "):
            script.append(line[2:])
        elif script and script[-1].endswith("\\"):
            script.append(line)
        else:
            expected.append(line)
    return "\n".join(script), expected


def parse_fenced(document):
    lexer = FencedCodeBlockLexer(language=r"sh|console")
    for lexed in lexer(document):
        source = str(lexed.lexemes["source"])
        language = lexed.lexemes["language"]
        directive = directive_before(document.text, lexed.start)
        if language == "console":
            script, expected = console_commands(source)
            cmd = Command("console", script, expected, directive)
        else:
            cmd = Command("sh", source, [], directive)
        yield Region(lexed.start, lexed.end, cmd, evaluate)


INLINE = re.compile(r"(?<!`)`([^`]+?)`(?!`)")   # a span may wrap onto the next line


def parse_inline(document):
    fences = [(m.start(), m.end()) for m in re.finditer(r"^```.*?^```", document.text, re.S | re.M)]
    for m in INLINE.finditer(document.text):
        if any(a <= m.start() < b for a, b in fences):
            continue
        if "\n\n" in m.group(1):
            continue
        span = " ".join(m.group(1).split())
        # A command line; a script's name alone (``scripts/plot_run.py``) is a mention in prose
        if not COMMAND_HEAD.match(span) or " " not in span:
            continue
        yield Region(m.start(), m.end(), Command("inline", span, [], directive_after(document.text, m.end())),
                     evaluate)


def classify(cmd: Command) -> tuple[str, str]:
    """("run" | "long" | "skip", why)."""
    d = cmd.directive
    if "skip" in d:
        return "skip", d["skip"]
    if any(SELF.match(line) for line in logical_lines(cmd.script)):
        return "skip", "the docs check itself"
    if "long" in d:
        return "long", "marked long"
    if cmd.kind == "inline" and TOOL_NAME.match(cmd.script):
        return "skip", "names a tool, no command line"
    for line in logical_lines(cmd.script):
        p = PLACEHOLDER.search(line.split(" #", 1)[0])
        if p:
            return "skip", f"synopsis (placeholder {p.group(0)!r})"
    for line in logical_lines(cmd.script):
        for rule, why in LONG:
            if rule.search(line):
                return "long", why
    return "run", ""


def logical_lines(script: str) -> list[str]:
    joined = re.sub(r"\\\n\s*", " ", script)
    return [ln.strip() for ln in joined.splitlines() if ln.strip() and not ln.strip().startswith("#")]


# Wall-clock figures: measured times and real-time factors. Each paragraph that quotes one says
# when (a date), where (this machine) and under what load (a load figure, or "idle"); a paragraph
# whose figure is an example, not a measurement, says so with <!-- docs: not-measured -->.
WALL_FIGURE = re.compile(r"\d[\d.]*\s*(?:s|ms|min|h|minutes|seconds)\b[^.|\n]{0,12}\bwall\b"
                         r"|\bwall[- ]clock[^.\n]{0,40}\d|\d[\d.]*\s*[×x]\s*real[- ]time|real-time factor[^.\n]{0,30}\d", re.I)
WALL_CONTEXT = {"a date": re.compile(r"\b20\d\d-\d\d-\d\d\b"),
                "the load": re.compile(r"\bload\b|\bidle\b", re.I),
                "the machine": re.compile(r"this\s+machine|\b2-core\b|two\s+cores|\bEPYC\b", re.I)}


def wall_clock_gaps(text: str) -> list[tuple[int, str, list[str]]]:
    """(line, figure, what is missing) for each paragraph of a Markdown text that quotes a
    wall-clock figure without its date, machine and load. Code blocks and comments are left out;
    a table or an indented block counts with the paragraph before it (its caption)."""
    # blanked, not removed: the offsets stay those of ``text``
    blank = re.sub(r"```.*?```|<!--.*?-->", lambda m: re.sub(r"[^\n]", " ", m.group(0)), text, flags=re.S)
    gaps, previous, previous_raw = [], "", ""
    for block in re.finditer(r"(?:[^\n]|\n(?![ \t]*\n))+", blank):
        para = block.group(0).lstrip("\n")
        start = block.end() - len(para)
        if not para.strip():
            continue
        raw = text[start:block.end()]
        follows = para.lstrip().startswith("|") or para.startswith("    ")     # a table, an indented output
        context, context_raw = (previous + "\n" + para, previous_raw + raw) if follows else (para, raw)
        previous, previous_raw = para, raw
        m = WALL_FIGURE.search(para)
        if m is None or any("not-measured" in parse_directive(d.group(1)) for d in DIRECTIVE.finditer(context_raw)):
            continue
        missing = [what for what, rule in WALL_CONTEXT.items() if not rule.search(context)]
        if missing:
            gaps.append((text.count("\n", 0, start + m.start()) + 1, m.group(0), missing))
    return gaps


def bare_ctest(script: str) -> list[str]:
    """The ctest lines that could pass vacuously: without ``--test-dir`` and ``--no-tests=error``."""
    return [line for line in logical_lines(script)
            if re.match(r"^ctest\b", line) and not ("--test-dir" in line and "--no-tests=error" in line)]


def named_outputs(script: str) -> list[Path]:
    outs = []
    for line in logical_lines(script):
        try:
            words = shlex.split(line, comments=True)
        except ValueError:
            continue
        for opt, value in zip(words, words[1:]):
            if opt in OUTPUT_OPTIONS and "://" not in value:
                outs.append(ROOT / value)
    return outs


def work_tree_state() -> set[str]:
    out = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    return set(out.splitlines())


NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def line_matches(shown: str, actual: str) -> bool:
    """Text equal outside numbers; each number equal at the precision shown."""
    shown_parts, actual_parts = NUMBER.split(shown.strip()), NUMBER.split(actual.strip())
    if shown_parts != actual_parts:
        return False
    for s, a in zip(NUMBER.findall(shown), NUMBER.findall(actual)):
        decimals = len(s.split(".")[1].split("e")[0].split("E")[0]) if "." in s else 0
        if "e" in s.lower():
            mant, exp = s.lower().split("e")
            half = 0.5 * 10.0 ** (int(exp) - decimals)
        else:
            half = 0.5 * 10.0 ** (-decimals)
        if abs(float(s) - float(a)) > half * (1 + 1e-12):
            return False
    return True


def match_output(expected: list[str], actual: list[str]) -> str | None:
    """None when every shown line appears in order ('...' lines skip any number of lines)."""
    i = 0
    loose = False
    for shown in expected:
        if shown.strip() in ("...", "…"):
            loose = True
            continue
        while i < len(actual) and not line_matches(shown, actual[i]):
            if not loose:
                return f"expected {shown!r}, got {actual[i]!r}"
            i += 1
        if i == len(actual):
            return f"the output has no line like {shown!r}"
        i += 1
        loose = False
    return None


_passed: dict[str, str] = {}   # command -> where it passed first in this session


def evaluate(example):
    cmd: Command = example.parsed
    what, why = classify(cmd)
    bare = bare_ctest(cmd.script) if "skip" not in cmd.directive else []
    if bare:
        raise AssertionError(
            f"{bare[0]!r}: run from the root without --test-dir build it finds no tests, and without "
            "--no-tests=error it exits 0 then: write ctest --test-dir build --no-tests=error ...")
    if what == "skip":
        pytest.skip(why)
    if what == "long" and not ALL:
        pytest.skip(f"long ({why}): scripts/check_docs.sh --all runs it")
    key = f"{cmd.kind}\0{cmd.script}\0{cmd.expected}\0{cmd.directive}"
    if key in _passed:
        return                                   # the same command, passed above: not run twice
    before = work_tree_state()
    start = time.time() - 1.0
    timeout = cmd.directive.get("timeout", TIMEOUT_S[what == "long"])
    # Output to a file, not a pipe: what a block starts in the background (dask workers ...) would
    # hold a pipe open after the block has ended.
    with tempfile.TemporaryFile("w+") as log:
        proc = subprocess.Popen(["bash", "-o", "pipefail", "-e", "-c", cmd.script], cwd=ROOT, text=True,
                                env=user_environment(), stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            pass
        finally:
            try:
                os.killpg(proc.pid, signal.SIGKILL)   # what the block left running, or all of it
            except ProcessLookupError:
                pass
            proc.wait()
        log.seek(0)
        output = log.read()
    if proc.returncode == -signal.SIGKILL:
        raise AssertionError(f"timed out after {timeout} s:\n{cmd.script}\n{output[-2000:]}")
    want = cmd.directive.get("exit", 0)
    assert proc.returncode == want, (
        f"exit {proc.returncode}, the docs imply {want}:\n{cmd.script}\n--- output (tail) ---\n{output[-3000:]}")
    for path in named_outputs(cmd.script):
        assert path.exists(), f"{path.relative_to(ROOT)} named by the command was not written:\n{cmd.script}"
        if path.is_file():
            assert path.stat().st_mtime >= start, f"{path.relative_to(ROOT)} is older than the run"
    if cmd.kind == "console":
        problem = match_output(cmd.expected, output.splitlines())
        assert problem is None, f"{problem}\n{cmd.script}\n--- output ---\n{output[-3000:]}"
    # ctest from the wrong folder finds nothing and, without --no-tests=error, exits 0
    assert "No tests were found" not in output, f"ctest found no tests: the command tests nothing\n{cmd.script}"
    left = work_tree_state() - before
    assert not left, f"the command changed the work tree: {sorted(left)}\n{cmd.script}"
    _passed[key] = f"{example.path}:{example.line}"
