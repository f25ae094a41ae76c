#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Fill the figures that README.md and docs/*.md quote from the reports they come from, or check
them (docs/testing.md, "Figures in the docs"):

    scripts/update_docs.py            # rewrite every marked figure from its report
    scripts/update_docs.py --check    # exit 1 (one line per figure) when a figure differs or its report is missing

A figure is marked in the Markdown as

    <!-- fig SOURCE KEY [xSCALE] [FORMAT] -->41.34<!-- /fig -->

SOURCE is a JSON report under build/ (``build/reports/controller_gates.json``) or ``run:"ARGS"``,
a hil_bench run with those arguments (run once per distinct ARGS, into a scratch folder); KEY is a
dotted path into the report (``flexible_balanced.compute_cycles``, ``tops.0.fmax_mhz``); xSCALE
multiplies (``x1000`` for seconds quoted in ms); FORMAT is a Python format spec (default: as is).
The marked text is rendered as it stands: the comments are invisible.
"""
from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(1, str(ROOT))
from gen.cli_args import OneLineParser, PathArg, os_error_line, write_output  # noqa: E402
MARK = re.compile(r"<!-- fig (?P<spec>[^>]*?) -->(?P<value>.*?)<!-- /fig -->", re.S)


class Missing(Exception):
    pass


def docs(root: Path) -> list[Path]:
    return [root / "README.md"] + sorted((root / "docs").glob("*.md"))


def lookup(report: dict, key: str):
    node = report
    for part in key.split("."):
        if isinstance(node, list) and part.lstrip("-").isdigit():
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            raise Missing(f"no key {key!r} (at {part!r})")
    return node


class Sources:
    def __init__(self, root: Path, build: Path, scratch: Path):
        self.root, self.build, self.scratch = root, build, scratch
        self.cache: dict[str, dict] = {}

    def report(self, source: str) -> dict:
        if source not in self.cache:
            try:
                self.cache[source] = self._load(source)
            except Missing as e:
                self.cache[source] = e
                raise
        if isinstance(self.cache[source], Missing):
            raise Missing(f"(as above: {source})")
        return self.cache[source]

    def _load(self, source: str) -> dict:
        if source.startswith("run:"):
            bench = self.build / "hil_bench"
            if not bench.exists():
                raise Missing(f"no {bench} (cmake --build {self.build})")
            out = self.scratch / f"run{len(self.cache)}.json"
            cmd = [str(bench), *shlex.split(source[4:]), "--report", str(out)]
            done = subprocess.run(cmd, cwd=self.root, capture_output=True, text=True)
            if done.returncode != 0 or not out.exists():
                raise Missing(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr.strip()[-300:]}")
            return json.loads(out.read_text())
        path = self.root / source
        if not path.exists():
            raise Missing(f"no {source} (scripts/test.sh, or the ctest entry that writes it, makes it)")
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise Missing(f"{source} is not JSON ({e})")


def render(value, scale: float | None, fmt: str | None) -> str:
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if scale is not None:
        value = value * scale
    return format(value, fmt) if fmt else str(value)


def parse_spec(spec: str) -> tuple[str, str, float | None, str | None]:
    words = shlex.split(spec)
    if len(words) < 2:
        raise ValueError(f"fig marker {spec!r}: needs SOURCE and KEY")
    source, key, rest = words[0], words[1], words[2:]
    scale = fmt = None
    for w in rest:
        if re.fullmatch(r"x[-+0-9.e]+", w):
            scale = float(w[1:])
        else:
            fmt = w
    if source.startswith("run:"):
        source = "run:" + source[4:]
    return source, key, scale, fmt


def main(argv: list[str] | None = None) -> int:
    ap = OneLineParser(prog="update_docs.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 when a figure differs")
    ap.add_argument("--root", type=PathArg("in", folder=True), default=ROOT,
                    help="the checkout whose docs to read (default this one)")
    ap.add_argument("--build", type=PathArg("in", folder=True), default=None,
                    help="the build folder (default ROOT/build)")
    args = ap.parse_args(argv)
    root = args.root.resolve()
    build = (args.build or root / "build").resolve()
    if not (root / "README.md").is_file() or not (root / "docs").is_dir():
        ap.error(f"--root {args.root}: no README.md and docs/ there (give the checkout's folder)")
    if args.build is not None and not build.is_dir():
        ap.error(f"--build {args.build}: not a folder (give the build folder)")
    bad = figures = 0
    with tempfile.TemporaryDirectory(prefix="amb-docs-") as tmp:
        sources = Sources(root, build, Path(tmp))
        for doc in docs(root):
            text = doc.read_text()
            out, pos = [], 0
            for m in MARK.finditer(text):
                figures += 1
                line = text.count("\n", 0, m.start()) + 1
                where = f"{doc.relative_to(root)}:{line}"
                try:
                    source, key, scale, fmt = parse_spec(m.group("spec"))
                    new = render(lookup(sources.report(source), key), scale, fmt)
                except (Missing, ValueError, TypeError) as e:
                    print(f"{where}: {e}", file=sys.stderr)
                    bad += 1
                    continue
                if new != m.group("value"):
                    if args.check:
                        print(f"{where}: the docs say {m.group('value')!r}, {source} {key} gives {new!r} "
                              f"(scripts/update_docs.py rewrites it)", file=sys.stderr)
                        bad += 1
                    out.append(text[pos:m.start("value")] + new)
                    pos = m.end("value")
            if pos and not args.check:
                out.append(text[pos:])
                try:
                    write_output(doc, "".join(out))   # whole or not at all
                except OSError as e:
                    print(f"update_docs.py: {os_error_line(e)}", file=sys.stderr)
                    return 2
    if figures == 0:
        print("update_docs.py: no marked figure in README.md or docs/*.md", file=sys.stderr)
        return 1
    verb = "differ or cannot be read" if args.check else "cannot be read"
    print(f"update_docs.py: {figures} figures, {bad} {verb}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
