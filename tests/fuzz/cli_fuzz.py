#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../../.venv/bin/python" "$0" "$@"'
"""Grammar-driven fuzzer of the project's command lines (docs/testing.md, "The command-line fuzzer").

It reads each tool's option declarations -- ``hil_bench --help-json``, and the argparse parser
objects of ``python -m gen`` (gen.__main__.build_parser) and ``python -m campaign``
(campaign.__main__._parser) -- and generates command lines from them: valid values, boundaries
(min - 1 or one ulp, min, max, max + 1, 0, -1, 2^63, 2^64, NaN, +-inf, 1e400, empty, very long,
non-ASCII), wrong types, repeated options, options of another scenario or subcommand, missing
values and random combinations. Every path it generates lies in a scratch folder that it makes
(device nodes, FIFOs and symbolic links made there with mknod, mkfifo and symlink); it never names a
path under /dev, /proc or the repository.

Each run must end in exactly one of
  - exit 0, with every output the command line asked for present and complete;
  - exit 2, with one stderr line that names the option (or the offending word).
Anything else is a failure: another exit code (a crash, a traceback, exit 1), a run past its timeout,
exit 0 with an output missing or cut, a file written outside the output paths the command line
named (the scratch folder, the tools' working folder included, is compared before and after), or a
device node, FIFO or link that is no longer what it was.

    tests/fuzz/cli_fuzz.py --runs 300 --seed 1            # all tools, 100 command lines each
    tests/fuzz/cli_fuzz.py --tools hil_bench --runs 50 --regressions-only

The Python tools run in a forked child of this process (their modules imported once: the same
main() that ``python -m gen`` calls, at a fraction of the start-up cost); hil_bench runs as a
process. Exit status: 0 no failure, 1 failures (listed, with their command lines, on stdout).
"""
from __future__ import annotations

import argparse
import io
import json
import math
import os
import random
import re
import select
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
REGRESSIONS = Path(__file__).with_name("cli_regressions.json")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
# An --lcm without a URL publishes on $LCM_DEFAULT_URL: in-process only, never the network.
os.environ["LCM_DEFAULT_URL"] = "memq://"

HELP_FLAGS = {"--help", "-h", "--help-json"}
# Commands whose valid run takes minutes (gen build: ~1 min on a quiet machine, several on a busy
# one): their command lines read a broken copy of the configs (rotor.toml not TOML), so that they
# end at the first config read, after every option was parsed and the output folder made; only
# --full-runs of them run whole (and their outputs are checked).
SLOW = {"gen build"}


# ---------------------------------------------------------------------------------------------
# Declarations
# ---------------------------------------------------------------------------------------------
@dataclass
class Opt:
    name: str | None            # None: a positional
    dest: str
    kind: str                   # integer | number | choice | string | path_out | path_in | url | flag
    min: float | None = None
    max: float | None = None
    min_open: bool = False
    max_open: bool = False
    choices: list = field(default_factory=list)
    required: bool = False
    folder: bool = False        # a path that names a folder
    cost: bool = False          # the run time grows with the value
    scenarios: list | None = None
    requires: str | None = None
    examples: list = field(default_factory=list)
    seekable: bool = False
    negation: str | None = None
    value_optional: bool = False
    multi: bool = False         # nargs + / *: one or more values
    default: object = None


@dataclass
class Command:
    tool: str
    words: list                 # the subcommand (argparse) or []
    options: list               # Opt with a name
    positionals: list           # Opt without

    @property
    def label(self) -> str:
        return " ".join([self.tool, *self.words])


def hil_bench_commands(hil_bench: Path) -> list[Command]:
    out = subprocess.run([str(hil_bench), "--help-json"], capture_output=True, text=True, timeout=60, check=True)
    decl = json.loads(out.stdout)
    opts = []
    for d in decl["options"]:
        kind = d["type"]
        opts.append(Opt(name=d["name"], dest=d["name"], kind=kind, min=d.get("min"), max=d.get("max"),
                        min_open=d.get("min_open", False), max_open=d.get("max_open", False),
                        choices=d.get("choices", []), cost="cost" in d, scenarios=d.get("scenarios"),
                        requires=d.get("requires"), examples=d.get("examples", []), seekable=d.get("seekable", False),
                        negation=d.get("negation"), value_optional=d.get("value_optional", False),
                        default=d.get("default")))
    opts.append(Opt(name="--help-json", dest="--help-json", kind="flag"))
    return [Command("hil_bench", [], opts, [])]


def argparse_commands(tool: str, parser: argparse.ArgumentParser) -> list[Command]:
    from gen.cli_args import Float, Int, PathArg, Text
    commands = []

    def walk(p: argparse.ArgumentParser, words: list):
        opts, pos, subs = [], [], None
        for a in p._actions:
            if isinstance(a, argparse._HelpAction):
                continue
            if isinstance(a, argparse._SubParsersAction):
                subs = a
                continue
            t = a.type
            o = Opt(name=a.option_strings[0] if a.option_strings else None, dest=a.dest, kind="string",
                    required=bool(a.required), multi=a.nargs in ("+", "*"), default=a.default)
            if a.nargs == 0:
                o.kind = "flag"
            elif a.choices:
                o.kind, o.choices = "choice", list(a.choices)
            elif isinstance(t, Int):
                o.kind, o.min, o.max = "integer", t.min, t.max
            elif isinstance(t, Float):
                o.kind, o.min, o.max, o.min_open, o.max_open = "number", t.min, t.max, t.min_open, t.max_open
            elif isinstance(t, PathArg):
                o.kind, o.folder = ("path_out" if t.role == "out" else "path_in"), t.folder
            elif isinstance(t, Text) or t is None:
                o.kind = "string"
            elif t is int:
                o.kind = "integer"
            elif t is float:
                o.kind = "number"
            else:
                o.kind = "path_in" if "Path" in getattr(t, "__name__", "") else "string"
            (opts if o.name else pos).append(o)
        if subs is not None:
            for name, sp in subs.choices.items():
                walk(sp, words + [name])
        else:
            commands.append(Command(tool, words, opts, pos))

    walk(parser, [])
    return commands


# ---------------------------------------------------------------------------------------------
# The scratch folder: every path the fuzzer names lies in it
# ---------------------------------------------------------------------------------------------
class Scratch:
    def __init__(self, base: Path | None, model: Path | None, hil_bench: Path | None):
        self.root = Path(tempfile.mkdtemp(prefix="amb-cli-fuzz-", dir=base)).resolve()
        for bad in ("/dev", "/proc", "/sys", str(ROOT)):
            if str(self.root) == bad or str(self.root).startswith(bad.rstrip("/") + "/"):
                raise SystemExit(f"cli_fuzz: the scratch folder {self.root} lies under {bad}: give --scratch elsewhere")
        self.cwd = self.root / "cwd"
        self.log = self.root / "log"
        self.inputs = self.root / "inputs"
        for d in (self.cwd, self.log, self.inputs):
            d.mkdir()
        self.can_mknod = True
        # Inputs: copies, so that no path of the repository is ever named.
        self.config = self.inputs / "config"
        shutil.copytree(ROOT / "config", self.config)
        self.model = None
        if model is not None and model.is_dir():
            self.model = self.inputs / "model"
            shutil.copytree(model, self.model, symlinks=True)
        self.hil_bench = None
        if hil_bench is not None and hil_bench.exists():
            self.hil_bench = self.inputs / "hil_bench"
            shutil.copy2(hil_bench, self.hil_bench)
        self.broken_config = self.inputs / "broken-config"
        shutil.copytree(ROOT / "config", self.broken_config)
        (self.broken_config / "rotor.toml").write_text("this is [not TOML\n")
        self.campaign = self.inputs / "tiny.toml"
        self.campaign.write_text(
            '[campaign]\nscenario = "disturbance"\nseed = 7\ntimeout_s = 60\ncollect = ["stable", "sensor1_peak_pu"]\n'
            '[options]\nduration = 0.01\n[axes.speed]\nvalues = [0]\n')
        self.text_file = self.inputs / "notes.txt"
        self.text_file.write_text("not a campaign\n")
        self.reset()

    # The special files and output places, made anew before every run.
    def reset(self):
        for name in ("special", "targets", "out"):
            p = self.root / name
            if p.exists():
                _make_writable(p)
                shutil.rmtree(p)
            p.mkdir()
        for child in self.cwd.iterdir():
            _make_writable(child)
            shutil.rmtree(child) if child.is_dir() and not child.is_symlink() else child.unlink()
        s, t = self.root / "special", self.root / "targets"
        if self.can_mknod:
            try:
                os.mknod(s / "null", 0o666 | stat.S_IFCHR, os.makedev(1, 3))
                os.mknod(s / "full", 0o666 | stat.S_IFCHR, os.makedev(1, 7))
            except OSError:
                self.can_mknod = False
        os.mkfifo(s / "fifo")
        (t / "existing.out").write_text("old contents\n")
        (s / "file").write_text("a regular file\n")
        os.symlink("../targets/existing.out", s / "link")          # a link to a regular file
        os.symlink("../targets/new.out", s / "dangling")           # a link whose target does not exist yet
        os.symlink("../targets/missing/x.out", s / "dangling_dir")  # ... in a folder that does not exist
        os.symlink("loop_b", s / "loop_a")
        os.symlink("loop_a", s / "loop_b")
        os.symlink("fifo", s / "fifo_link")
        if self.can_mknod:
            os.symlink("null", s / "null_link")
        (s / "dir").mkdir()
        (s / "ro").mkdir()
        os.chmod(s / "ro", 0o555)
        self.special = {p.name: _kind(p) for p in s.iterdir()}

    def check_special(self) -> str | None:
        s = self.root / "special"
        for name, kind in self.special.items():
            now = _kind(s / name) if os.path.lexists(s / name) else "missing"
            if now != kind:
                return f"special/{name} was {kind}, is now {now}"
        return None

    def out_paths(self, rng: random.Random, n: int, folder: bool) -> str:
        """An output path: mostly fresh, often special."""
        r, s = self.root, self.root / "special"
        fresh = f"out/{n}{'' if folder else rng.choice(['.json', '.csv', '.fst', '.lcm', ''])}"
        choices = [
            (6, str(r / fresh)), (2, f"rel-{n}{'' if folder else '.out'}"),   # relative: in the working folder
            (1, str(s / "file")), (1, str(s / "link")), (1, str(s / "dangling")), (1, str(s / "dangling_dir")),
            (1, str(s / "loop_a")), (1, str(s / "fifo")), (1, str(s / "fifo_link")), (1, str(s / "dir")),
            (1, str(r / "out" / "missing" / "x")), (1, str(s / "file" / "x")), (1, str(s / "ro" / f"x{n}")),
            (1, str(r / "out" / ("n" * 300))), (1, str(r / "out" / f"ünï-ω-{n}")), (1, str(r / "out" / f"x{n}") + "/"),
            (1, ""), (1, "."),
        ]
        if self.can_mknod:
            choices += [(1, str(s / "null")), (1, str(s / "full")), (1, str(s / "null_link"))]
        return _weighted(rng, choices)

    def in_path(self, rng: random.Random, opt: Opt, valid: str | None) -> str:
        s = self.root / "special"
        choices = [(8, valid)] if valid else []
        choices += [(1, ""), (1, str(self.root / "missing")), (1, str(s / "dir")), (1, str(s / "file")),
                    (1, str(s / "fifo")), (1, str(self.text_file)), (1, str(self.root / ("m" * 300))),
                    (1, str(self.root / "ünï"))]
        if self.can_mknod:
            choices.append((1, str(s / "null")))
        return _weighted(rng, choices)

    def snapshot(self) -> dict:
        snap = {}
        for dirpath, dirnames, filenames in os.walk(self.root):
            rel = os.path.relpath(dirpath, self.root)
            if rel == "log" or rel.startswith("log/"):
                dirnames[:] = []
                continue
            for name in dirnames + filenames:
                p = os.path.join(dirpath, name)
                st = os.lstat(p)
                if stat.S_ISDIR(st.st_mode):
                    snap[p] = ("dir",)
                elif stat.S_ISLNK(st.st_mode):
                    snap[p] = ("link", os.readlink(p))
                elif stat.S_ISREG(st.st_mode):
                    snap[p] = ("file", st.st_size, st.st_mtime_ns, st.st_ino)
                else:
                    snap[p] = (_kind(Path(p)),)
        return snap

    def cleanup(self):
        _make_writable(self.root)
        shutil.rmtree(self.root, ignore_errors=True)


def _make_writable(p: Path):
    if p.is_dir() and not p.is_symlink():
        for dirpath, dirnames, _ in os.walk(p):
            for d in dirnames:
                q = os.path.join(dirpath, d)
                if not os.path.islink(q):
                    os.chmod(q, 0o755)
        os.chmod(p, 0o755)


def _kind(p: Path) -> str:
    st = os.lstat(p)
    m = st.st_mode
    if stat.S_ISLNK(m):
        return "link->" + os.readlink(p)
    if stat.S_ISCHR(m):
        return f"chr{os.major(st.st_rdev)}:{os.minor(st.st_rdev)}"
    if stat.S_ISFIFO(m):
        return "fifo"
    if stat.S_ISDIR(m):
        return "dir"
    if stat.S_ISREG(m):
        return "file"
    return "other"


def _weighted(rng: random.Random, choices):
    total = sum(w for w, _ in choices)
    x = rng.uniform(0, total)
    for w, v in choices:
        x -= w
        if x <= 0:
            return v
    return choices[-1][1]


# ---------------------------------------------------------------------------------------------
# Values
# ---------------------------------------------------------------------------------------------
WRONG = ["", "abc", "1,5", "0x10", "1e3", "1.5", " 7", "7 ", "٣", "ω", "--", "-", "x" * 5000, "1_000", "+", "true"]


def boundary_integers(o: Opt) -> list[str]:
    vals = ["0", "-1", str(2**63), str(2**63 - 1), str(2**64), str(2**64 - 1), str(-2**63), str(-2**63 - 1),
            "9" * 40]
    if o.min is not None:
        vals += [str(int(o.min) - 1), str(int(o.min))]
    if o.max is not None:
        vals += [str(int(o.max) + 1)] + ([] if o.cost else [str(int(o.max))])
    return vals


def boundary_numbers(o: Opt) -> list[str]:
    vals = ["0", "-1", "nan", "NaN", "inf", "-inf", "1e400", "-1e400", "1e-400", "5e-324", "1.7976931348623157e308"]
    if o.min is not None:
        vals += [repr(o.min), repr(math.nextafter(o.min, -math.inf)), repr(math.nextafter(o.min, math.inf))]
    if o.max is not None:
        vals += [repr(math.nextafter(o.max, math.inf))] + ([] if o.cost else [repr(o.max),
                                                                               repr(math.nextafter(o.max, -math.inf))])
    return vals


def cheap_value(o: Opt) -> str | None:
    """The value of a cost option that keeps a run short (hil_bench: 10 ms, the shortest sweep)."""
    if o.name == "--duration":
        return "0.01"
    if o.kind == "integer" and o.min is not None:
        return str(int(o.min))
    if o.examples:
        return o.examples[0]
    return None


def valid_value(rng: random.Random, o: Opt, ctx: "Context") -> str | None:
    k = o.kind
    if k == "integer":
        lo = int(o.min) if o.min is not None else -1000
        hi = int(o.max) if o.max is not None else 1000
        if o.choices:
            return str(rng.choice(o.choices))
        if o.cost:
            hi = min(hi, lo + 256 if lo >= 100 else lo + 1)
        return str(rng.choice([lo, hi, rng.randint(lo, hi), rng.randint(lo, min(hi, lo + 10))]))
    if k == "number":
        lo = o.min if o.min is not None else -1e3
        hi = o.max if o.max is not None else 1e3
        if o.cost:
            return rng.choice(["0.01", "0.008", "0.015"])
        v = rng.uniform(lo, hi)
        if o.min_open and v == lo or o.max_open and v == hi:
            v = (lo + hi) / 2
        return repr(v)
    if k == "choice":
        return str(rng.choice(o.choices))
    if k == "string":
        if o.examples:
            return rng.choice(o.examples)
        return ctx.string_value(o, rng)
    if k == "url":
        return "memq://"
    if k == "path_out":
        return str(ctx.scratch.root / "out" / f"v{rng.randrange(10**6)}{'' if o.folder else '.out'}")
    if k == "path_in":
        return ctx.input_for(o)
    return None


def any_value(rng: random.Random, o: Opt, ctx: "Context") -> str:
    k = o.kind
    r = rng.random()
    if k == "integer":
        return rng.choice(boundary_integers(o) + WRONG) if r < 0.7 else valid_value(rng, o, ctx)
    if k == "number":
        return rng.choice(boundary_numbers(o) + WRONG) if r < 0.7 else valid_value(rng, o, ctx)
    if k == "choice":
        return rng.choice(["", "bogus", str(o.choices[0]).upper(), str(o.choices[0]) + " ", "ünï", "x" * 3000]
                          + [str(c) for c in o.choices])
    if k == "url":
        return rng.choice(["memq://", "bogus://x", "", "memq", "file://", "x" * 500])
    if k == "path_out":
        return ctx.scratch.out_paths(rng, rng.randrange(10**6), o.folder)
    if k == "path_in":
        return ctx.scratch.in_path(rng, o, ctx.input_for(o))
    return rng.choice(["", "x", "ünï-ω", "x" * 4000, "-1", "nan", "--x"] + (o.examples or []))


# ---------------------------------------------------------------------------------------------
# Command lines
# ---------------------------------------------------------------------------------------------
@dataclass
class Case:
    command: Command
    argv: list
    strategy: str


class Context:
    def __init__(self, scratch: Scratch, commands: dict, full_runs: int = 0):
        self.scratch = scratch
        self.commands = commands
        self.full_runs_left = {label: full_runs for label in SLOW}

    def input_for(self, o: Opt) -> str | None:
        s = self.scratch
        d = o.dest
        if d in ("--model", "model"):
            return str(s.model) if s.model else None
        if d in ("config_dir", "--config-dir"):
            return str(s.config)
        if d == "config":
            default = Path(str(o.default)) if o.default else None
            return str(s.config / default.name) if default and (s.config / default.name).exists() else None
        if d == "campaign":
            return str(s.campaign)
        if d == "hil_bench":
            return str(s.hil_bench) if s.hil_bench else None
        if d in ("out",):  # campaign status/plot: a campaign output folder (none made here: refused)
            return str(s.root / "out" / "nothing-here")
        if d == "report":
            return None
        return None

    def string_value(self, o: Opt, rng: random.Random) -> str:
        if o.dest == "variant":
            return rng.choice(["flexible_balanced", "rigid"])
        if o.dest == "scheduler":
            return "tcp://127.0.0.1:9"   # nothing listens there: refused (never another address)
        return "x"


def base_args(cmd: Command, ctx: Context, rng: random.Random) -> list[tuple[str | None, str | None]]:
    """A short valid command line of `cmd`, as (option, value) pairs (option None: a positional)."""
    s = ctx.scratch
    if cmd.tool == "hil_bench":
        scenario = rng.choice(next(o for o in cmd.options if o.name == "--scenario").choices)
        args = [("--model", str(s.model)), ("--scenario", scenario)]
        if scenario == "sweep":   # the sweep's cost options at their cheap values
            args += [(o.name, cheap_value(o)) for o in cmd.options if o.cost and o.scenarios == ["sweep"]]
        else:
            args += [("--duration", "0.01")]
        return args
    args = []
    for p in cmd.positionals:
        args.append((None, valid_value(rng, p, ctx) or "x"))
    for o in cmd.options:
        if o.required:
            args.append((o.name, valid_value(rng, o, ctx)))
        elif o.kind == "path_in" and o.dest in ("model", "config_dir", "config"):
            v = ctx.input_for(o)
            if v:
                args.append((o.name, v))
    if cmd.label == "campaign run":
        args += [("--workers", "1"), ("--no-plots", None), ("--stall-timeout", "30")]
        if s.hil_bench:
            args.append(("--hil-bench", str(s.hil_bench)))
        if s.model and not any(n == "--model" for n, _ in args):
            args.append(("--model", str(s.model)))
    return args


def applicable(o: Opt, args) -> bool:
    scenario = next((v for n, v in args if n == "--scenario"), None)
    if o.scenarios and scenario not in o.scenarios:
        return False
    if o.requires and not any(n == o.requires for n, _ in args):
        return False
    return True


def serialise(rng: random.Random, args) -> list[str]:
    argv = [v for n, v in args if n is None]
    for n, v in args:
        if n is None:
            continue
        if v is None:
            argv.append(n)
        elif rng.random() < 0.15 and n.startswith("--"):
            argv.append(f"{n}={v}")
        else:
            argv += [n, v]
    return argv


def make_case(cmd: Command, ctx: Context, rng: random.Random) -> Case:
    case = _make_case(cmd, ctx, rng)
    if cmd.label in SLOW:
        if ctx.full_runs_left[cmd.label] > 0:
            ctx.full_runs_left[cmd.label] -= 1
            return Case(cmd, serialise(rng, base_args(cmd, ctx, rng)), "valid (full run)")
        good, broken = str(ctx.scratch.config), str(ctx.scratch.broken_config)
        argv = [broken if a == good else a.replace("=" + good, "=" + broken) if a.endswith("=" + good) else a
                for a in case.argv]
        if not any(a == "--config-dir" or a.startswith("--config-dir=") for a in argv):
            argv += ["--config-dir", broken]
        case = Case(cmd, argv, case.strategy)
    return case


def _make_case(cmd: Command, ctx: Context, rng: random.Random) -> Case:
    strategy = _weighted(rng, [(3, "valid"), (3, "boundary"), (2, "wrong-type"), (1, "repeat"), (1, "foreign"),
                               (2, "random"), (1, "missing-value")])
    args = base_args(cmd, ctx, rng)
    names = {n for n, _ in args}
    opts = [o for o in cmd.options if o.name not in HELP_FLAGS]
    free = [o for o in opts if o.name not in names]
    if strategy == "valid":
        for o in rng.sample(free, k=min(len(free), rng.randint(0, 3))):
            if not applicable(o, args) and rng.random() < 0.8:
                continue
            v = valid_value(rng, o, ctx)
            if o.kind == "flag":
                args.append((o.negation if o.negation and rng.random() < 0.3 else o.name, None))
            elif v is not None:
                args.append((o.name, v))
    elif not opts or (cmd.positionals and rng.random() < 0.2):  # a positional's value changed
        if cmd.positionals:
            k = rng.randrange(len(cmd.positionals))
            pos = [i for i, (n, _) in enumerate(args) if n is None]
            if k < len(pos):
                args[pos[k]] = (None, any_value(rng, cmd.positionals[k], ctx))
            if rng.random() < 0.3:
                args.append((None, "extra-word"))
        else:
            args.append(("--no-such-option", None))
    elif strategy in ("boundary", "wrong-type"):
        candidates = [o for o in opts if o.kind != "flag"] or opts
        o = rng.choice(candidates)
        if o.kind == "integer":
            v = rng.choice(boundary_integers(o) if strategy == "boundary" else WRONG)
        elif o.kind == "number":
            v = rng.choice(boundary_numbers(o) if strategy == "boundary" else WRONG)
        elif o.kind == "flag":
            args.append((o.name + "=maybe", None))
            return Case(cmd, serialise(rng, args), strategy)
        else:
            v = any_value(rng, o, ctx)
        args = [(n, w) for n, w in args if n != o.name]
        args.append((o.name, v))
        if o.requires and not any(n == o.requires for n, _ in args):
            req = next((q for q in opts if q.name == o.requires), None)
            if req is not None and rng.random() < 0.7:
                args.append((req.name, valid_value(rng, req, ctx)))
    elif strategy == "repeat":
        o = rng.choice(opts)
        for _ in range(2):
            args.append((o.name, None if o.kind == "flag" else (valid_value(rng, o, ctx) or any_value(rng, o, ctx))))
    elif strategy == "foreign":
        others = [c for c in ctx.commands[cmd.tool] if c is not cmd]
        pool = [o for o in opts if o.scenarios] if cmd.tool == "hil_bench" else \
            [o for c in others for o in c.options if o.name not in {q.name for q in cmd.options}]
        if pool:
            o = rng.choice(pool)
            args.append((o.name, None if o.kind == "flag" else (valid_value(rng, o, ctx) or "x")))
        else:
            args.append(("--no-such-option", None))
    elif strategy == "random":
        for o in rng.sample(opts, k=min(len(opts), rng.randint(1, 6))):
            args.append((o.name, None if o.kind == "flag" else any_value(rng, o, ctx)))
        rng.shuffle(args)
        if cmd.tool != "hil_bench":  # positionals first for argparse; a few left out
            args = [a for a in args if a[0] is None] + [a for a in args if a[0] is not None]
    elif strategy == "missing-value":
        valued = [o for o in opts if o.kind != "flag"]
        if valued:
            o = rng.choice(valued)
            argv = serialise(rng, args) + [o.name]
            return Case(cmd, argv, strategy)
    return Case(cmd, serialise(rng, args), strategy)


# ---------------------------------------------------------------------------------------------
# Running and judging
# ---------------------------------------------------------------------------------------------
@dataclass
class Outcome:
    code: int | None
    stdout: str
    stderr: str
    seconds: float
    timed_out: bool
    fifo_data: dict


class FifoReaders:
    """Read ends of the FIFOs a command line names (opened before the run: the writer does not
    block), drained by a thread until the run ends."""

    def __init__(self, scratch: Scratch, argv: list):
        self.fds = {}
        special = scratch.root / "special"
        for a in argv:
            for part in (a, a.split("=", 1)[-1]):
                p = Path(part) if os.path.isabs(part) else scratch.cwd / part
                try:
                    real = Path(os.path.realpath(p))
                    if real.parent == special and stat.S_ISFIFO(os.stat(real).st_mode) and str(real) not in self.fds:
                        self.fds[str(real)] = os.open(real, os.O_RDONLY | os.O_NONBLOCK)
                except OSError:
                    pass
        self.data = {k: bytearray() for k in self.fds}
        self.stop = threading.Event()
        self.thread = None

    def start(self):
        if self.fds:
            self.thread = threading.Thread(target=self._drain, daemon=True)
            self.thread.start()

    def _drain(self):
        while True:
            stopping = self.stop.is_set()
            for name, fd in self.fds.items():
                while True:
                    try:
                        chunk = os.read(fd, 1 << 16)
                    except BlockingIOError:
                        break
                    if not chunk:
                        break
                    self.data[name] += chunk
            if stopping:
                return
            select.select(list(self.fds.values()), [], [], 0.05)
            time.sleep(0.005)

    def finish(self) -> dict:
        self.stop.set()
        if self.thread:
            self.thread.join(10)
        for fd in self.fds.values():
            os.close(fd)
        return {k: bytes(v) for k, v in self.data.items()}


def run_hil_bench(hil_bench: Path, argv: list, scratch: Scratch, timeout: float) -> Outcome:
    out_path, err_path = scratch.log / "stdout", scratch.log / "stderr"
    fifo = FifoReaders(scratch, argv)
    t0 = time.monotonic()
    with open(out_path, "wb") as out, open(err_path, "wb") as err:
        proc = subprocess.Popen([str(hil_bench), *argv], cwd=scratch.cwd, stdout=out, stderr=err,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        fifo.start()
        timed_out = False
        try:
            code = proc.wait(timeout)
        except subprocess.TimeoutExpired:
            timed_out = True
            os.killpg(proc.pid, signal.SIGKILL)
            code = proc.wait()
    data = fifo.finish()
    return Outcome(code, out_path.read_text(errors="replace"), err_path.read_text(errors="replace"),
                   time.monotonic() - t0, timed_out, data)


def run_forked(main, argv: list, scratch: Scratch, timeout: float) -> Outcome:
    out_path, err_path = scratch.log / "stdout", scratch.log / "stderr"
    fifo = FifoReaders(scratch, argv)
    sys.stdout.flush()
    sys.stderr.flush()
    t0 = time.monotonic()
    out_fd = os.open(out_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    err_fd = os.open(err_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    pid = os.fork()
    if pid == 0:  # the child: the tool's main() in the working folder
        code = 70
        try:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)   # not the fuzzer's handler (main)
            os.setpgid(0, 0)
            os.chdir(scratch.cwd)
            os.dup2(out_fd, 1)
            os.dup2(err_fd, 2)
            devnull = os.open(os.devnull, os.O_RDONLY)
            os.dup2(devnull, 0)
            sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), write_through=True)
            sys.stderr = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), write_through=True)
            try:
                code = main(argv)
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
                if isinstance(e.code, str):
                    print(e.code, file=sys.stderr)
            code = 0 if code is None else int(code)
        except BaseException:  # noqa: BLE001 - a traceback is what the fuzzer looks for
            traceback.print_exc()
            code = 70
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            except BaseException:  # noqa: BLE001
                pass
            os._exit(code & 0xFF)
    os.close(out_fd)
    os.close(err_fd)
    fifo.start()
    timed_out = False
    deadline = t0 + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() > deadline:
            timed_out = True
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            _, status = os.waitpid(pid, 0)
            break
        time.sleep(0.005)
    code = os.waitstatus_to_exitcode(status)
    # A forked run may leave a process group behind (Dask's LocalCluster): end it.
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    data = fifo.finish()
    return Outcome(code, out_path.read_text(errors="replace"), err_path.read_text(errors="replace"),
                   time.monotonic() - t0, timed_out, data)


def option_values(case: Case) -> list[tuple[str, str]]:
    """(option, value) pairs of the argv, positionals as (None, value)."""
    known = {o.name: o for o in case.command.options}
    pairs, argv, i = [], case.argv, 0
    positional = list(case.command.positionals)
    while i < len(argv):
        a = argv[i]
        if a.startswith("--") and "=" in a and a.split("=", 1)[0] in known:
            pairs.append(tuple(a.split("=", 1)))
        elif a in known and known[a].kind != "flag":
            pairs.append((a, argv[i + 1] if i + 1 < len(argv) else None))
            i += 1
        elif a in known or any(o.negation == a for o in known.values()):
            pairs.append((a, None))
        elif not a.startswith("-") and positional:
            pairs.append((positional.pop(0).dest, a))
        i += 1
    return pairs


def output_paths(case: Case, scratch: Scratch) -> list[tuple[str, Path, Opt]]:
    opts = {o.name: o for o in case.command.options}
    opts.update({o.dest: o for o in case.command.positionals})
    out = []
    for name, value in option_values(case):
        o = opts.get(name)
        if o is None or value is None:
            continue
        writes = o.kind == "path_out" or (case.command.label in ("campaign status", "campaign plot") and o.dest == "out")
        if writes and value:
            p = Path(value) if os.path.isabs(value) else scratch.cwd / value
            out.append((name, p, o))
    return out


def with_suffix(p: Path, label: str) -> Path:
    return p.parent / f"{p.stem}.{label}{p.suffix}"


def final_target(p: Path) -> Path:
    q = p
    for _ in range(40):
        if not os.path.islink(q):  # False also for a path that cannot be looked at
            return q
        t = os.readlink(q)
        q = Path(t) if os.path.isabs(t) else q.parent / t
    return q


def allowed_paths(case: Case, scratch: Scratch) -> list[Path]:
    allowed = []
    for _, p, _ in output_paths(case, scratch):
        for q in {p, final_target(p)}:
            q = Path(os.path.normpath(q))
            allowed.append(q)
            if case.command.tool == "hil_bench":
                for label in ("uncompensated", "float"):
                    allowed.append(with_suffix(q, label))
                allowed.append(with_suffix(with_suffix(q, "uncompensated"), "float"))
    return allowed


def is_allowed(path: str, allowed: list[Path]) -> bool:
    p = Path(os.path.normpath(path))
    return any(p == a or a in p.parents for a in allowed)


def names_the_option(line: str, case: Case) -> bool:
    words = set()
    for a in case.argv:
        if a.startswith("-") and len(a) > 1:
            name, _, value = a.partition("=")
            words.add(name)
            if len(value) >= 3:
                words.add(value if len(value) <= 60 else value[:40])
        elif len(a) >= 3:
            words.add(a if len(a) <= 60 else a[:40])
    words |= {o.name for o in case.command.options}
    words |= {o.dest for o in case.command.positionals}
    words |= set(case.command.words)
    return any(w and w in line for w in words)


def read_output(p: Path, fifo: dict) -> bytes | None:
    real = os.path.realpath(p)
    if real in fifo:
        return fifo[real]
    t = final_target(p)
    try:
        st = os.stat(t)
    except OSError:
        return None
    if stat.S_ISCHR(st.st_mode):
        return b""  # written through a device: nothing to read back
    if not stat.S_ISREG(st.st_mode):
        return None
    return t.read_bytes()


_INTEGER_TEXT = re.compile(r"[+-]?[0-9]+\Z")
_NUMBER_TEXT = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?\Z")


def outside_declaration(case: Case) -> str | None:
    """After exit 0: a value the declaration does not allow (the tool took it anyway: wrapped,
    clamped, rounded or guessed), else None."""
    opts = {o.name: o for o in case.command.options}
    last = {}
    for name, value in option_values(case):
        if name in opts and value is not None:
            last[name] = value
    for name, value in last.items():
        o = opts[name]
        if o.kind == "integer":
            if not _INTEGER_TEXT.match(value):
                return f"{name} {value!r} is not an integer, and the run went ahead"
            v = int(value)
        elif o.kind == "number":
            if not _NUMBER_TEXT.match(value):
                return f"{name} {value!r} is not a plain decimal number, and the run went ahead"
            v = float(value)
            if not math.isfinite(v):
                return f"{name} {value!r} is not finite, and the run went ahead"
        elif o.kind == "choice":
            if value not in [str(c) for c in o.choices]:
                return f"{name} {value!r} is not one of {o.choices}, and the run went ahead"
            continue
        else:
            if value == "" and o.kind in ("path_out", "path_in", "string", "url"):
                return f"{name} '' (empty), and the run went ahead"
            continue
        lo_bad = o.min is not None and (v <= o.min if o.min_open else v < o.min)
        hi_bad = o.max is not None and (v >= o.max if o.max_open else v > o.max)
        if lo_bad or hi_bad:
            return f"{name} {value} is outside its declared range [{o.min}, {o.max}], and the run went ahead"
    return None


def complete_outputs(case: Case, scratch: Scratch, outcome: Outcome) -> str | None:
    """None when every output asked for is present and complete, else what is wrong."""
    if any(a.split("=", 1)[0] in HELP_FLAGS for a in case.argv):
        return None
    wrong = outside_declaration(case)
    if wrong:
        return wrong
    outs = output_paths(case, scratch)
    last = {}
    for name, p, o in outs:
        last[name] = (p, o)
    tool = case.command.tool
    for name, (p, o) in last.items():
        data = read_output(p, outcome.fifo_data)
        device = data == b"" and os.path.exists(p) and stat.S_ISCHR(os.stat(final_target(p)).st_mode)
        if device and os.stat(final_target(p)).st_rdev == os.makedev(1, 7):
            return f"{name} {p} is a device that refuses every write (like /dev/full), yet exit 0"
        if tool == "hil_bench":
            if data is None:
                return f"{name} {p}: missing"
            if device:
                continue
            if name == "--report":
                try:
                    rep = json.loads(data)
                except ValueError:
                    return f"--report {p}: not complete JSON ({len(data)} bytes)"
                if rep.get("status") != "ok":
                    return f"--report {p}: status {rep.get('status')!r} after exit 0"
                rows = (rep.get("outputs") or {}).get("csv_rows")
                if "--csv" in last and rows is not None:
                    csv = read_output(last["--csv"][0], outcome.fifo_data)
                    lines = csv.count(b"\n") if csv else 0
                    if csv and lines != rows + 1:
                        return f"--csv: {lines} lines, the report says {rows} rows + header"
            elif name == "--csv":
                if not data.endswith(b"\n") or data.count(b"\n") < 2:
                    return f"--csv {p}: cut ({len(data)} bytes)"
            elif len(data) == 0:
                return f"{name} {p}: empty"
        elif case.command.label == "gen build":
            t = final_target(p)
            m = t / "manifest.json"
            if not m.exists():
                return f"--out {p}: no manifest.json"
            missing = [f for f in json.loads(m.read_text())["files"] if not (t / f).exists()]
            if missing:
                return f"--out {p}: {len(missing)} artefacts of the manifest missing ({missing[0]})"
        elif case.command.label == "gen contract":
            t = final_target(p)
            want = ["amb_pkg.sv"] + (["amb_contract.h", "amb_contract.cmake"] if name == "--out" else [])
            missing = [f for f in want if not (t / f).exists()]
            if missing:
                return f"{name} {p}: {missing[0]} missing"
        elif case.command.label == "gen sensitivity":
            if data is None:
                return f"{name} {p}: missing"
            if device:
                continue
            if name == "--json":
                try:
                    json.loads(data)
                except ValueError:
                    return f"--json {p}: not complete JSON"
            if name == "--plot" and not data.startswith(b"\x89PNG"):
                return f"--plot {p}: not a PNG"
        elif case.command.label == "campaign run":
            t = final_target(p)
            for f in ("plan.json", "table.csv", "summary.json"):
                if not (t / f).exists():
                    return f"--out {p}: {f} missing after exit 0"
    return None


def judge(case: Case, scratch: Scratch, before: dict, outcome: Outcome) -> str | None:
    """None: the run ended as it may; else the failure."""
    if outcome.timed_out:
        return f"no end within the timeout ({outcome.seconds:.0f} s)"
    lines = [line for line in outcome.stderr.splitlines() if line.strip()]
    if "Traceback (most recent call last)" in outcome.stderr:
        return "a traceback: " + (lines[-1] if lines else "")
    code = outcome.code
    if code == 0:
        problem = complete_outputs(case, scratch, outcome)
        if problem:
            return "exit 0, but " + problem
    elif code == 2:
        if len(lines) != 1:
            return f"exit 2 with {len(lines)} stderr lines: {' | '.join(lines[:3])[:300]}"
        if not names_the_option(lines[0], case):
            return f"exit 2, the line names no option: {lines[0][:200]}"
    else:
        return f"exit {code}: {' | '.join(lines[-3:])[:300]}"
    special = scratch.check_special()
    if special:
        return special
    after = scratch.snapshot()
    allowed = allowed_paths(case, scratch)
    for p in sorted(set(before) | set(after)):
        if before.get(p) != after.get(p) and not is_allowed(p, allowed):
            if before.get(p) and after.get(p) and before[p][0] == "dir" and after[p][0] == "dir":
                continue
            # A missing folder above a named output folder, made for it (mkdir -p; gen/cli_args.output_folder)
            new_parent = p not in before and after[p][0] == "dir" and any(Path(p) in a.parents for a in allowed)
            if new_parent:
                continue
            what = "new" if p not in before else "removed" if p not in after else "changed"
            return f"{what} file outside the named outputs: {os.path.relpath(p, scratch.root)}"
    return None


# ---------------------------------------------------------------------------------------------
# The driver
# ---------------------------------------------------------------------------------------------
@dataclass
class Tally:
    runs: int = 0
    exit0: int = 0
    exit2: int = 0
    failures: list = field(default_factory=list)


def placeholders(argv: list, scratch: Scratch) -> list:
    """A kept command line with the scratch folder's paths as {scratch} (and the reverse)."""
    return [a.replace(str(scratch.root), "{scratch}") for a in argv]


def expand(argv: list, scratch: Scratch) -> list:
    return [a.replace("{scratch}", str(scratch.root)) for a in argv]


def load_regressions(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return json.loads(path.read_text())["cases"]


def main(argv: list | None = None) -> int:
    sys.path.insert(0, str(ROOT))
    from gen.cli_args import Float, Int, OneLineParser, PathArg, Text, output_folder
    ap = OneLineParser(prog="cli_fuzz.py", description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Int(0, 10**7), default=300, help="command lines in all (split over the tools), "
                                                                    "after the regression cases")
    ap.add_argument("--seed", type=Int(0, 2**64 - 1), default=1,
                    help="the random generator's seed (same seed, same command lines)")
    ap.add_argument("--tools", type=Text("a comma list of tools"), default="hil_bench,gen,campaign",
                    help="comma list of hil_bench, gen, campaign")
    ap.add_argument("--hil-bench", type=PathArg("in"),
                    default=Path(os.environ.get("AMB_HIL_BENCH", ROOT / "build" / "hil_bench")))
    ap.add_argument("--model", type=PathArg("in", folder=True),
                    default=Path(os.environ.get("AMB_MODEL_DIR", ROOT / "build" / "model")))
    ap.add_argument("--timeout", type=Float(0, 3600, min_open=True, unit="s"), default=90.0,
                    help="seconds a command line may run")
    ap.add_argument("--full-runs", type=Int(0, 1000), default=0,
                    help=f"valid whole runs of each slow command ({', '.join(sorted(SLOW))}), timeout 900 s each")
    ap.add_argument("--scratch", type=PathArg("out", folder=True), default=None,
                    help="make the scratch folder in this folder (default: $TMPDIR)")
    ap.add_argument("--regressions", type=PathArg("in"), default=REGRESSIONS, help="kept command lines, run first")
    ap.add_argument("--no-regressions", action="store_true")
    ap.add_argument("--verbose", action="store_true", help="print every command line and how it ended")
    ap.add_argument("--keep", action="store_true", help="keep the scratch folder")
    args = ap.parse_args(argv)
    if args.scratch is not None and (problem := output_folder(args.scratch)):
        ap.error(f"argument --scratch: {args.scratch}: {problem}")
    tools = [t for t in args.tools.split(",") if t]
    if not tools:
        ap.error(f"argument --tools: {args.tools!r} names no tool (give a comma list of hil_bench, gen, campaign)")
    for t in tools:
        if t not in ("hil_bench", "gen", "campaign"):
            ap.error(f"argument --tools: unknown tool {t} (give a comma list of hil_bench, gen, campaign)")
    if "hil_bench" in tools and not args.hil_bench.exists():
        print(f"cli_fuzz: no hil_bench at {args.hil_bench} (build it: cmake --build build --target hil_bench)",
              file=sys.stderr)
        return 2

    # Stopped by SIGTERM (a timeout, ctest's TIMEOUT): the scratch folder, device nodes and all, is
    # still removed (the finally below), as on SIGINT.
    def stop(signum, frame):
        raise SystemExit(128 + signum)
    signal.signal(signal.SIGTERM, stop)
    scratch = Scratch(args.scratch, args.model, args.hil_bench)
    commands: dict = {}
    mains = {}
    if "hil_bench" in tools:
        commands["hil_bench"] = hil_bench_commands(args.hil_bench)
    if "gen" in tools:
        import gen.__main__ as gen_main
        parser, _ = gen_main.build_parser()
        commands["gen"] = argparse_commands("gen", parser)
        mains["gen"] = gen_main.main
        for module in ("gen.build", "gen.sensitivity", "gen.control_cli", "gen.statespace_cli"):
            __import__(module)
    if "campaign" in tools:
        import campaign.__main__ as campaign_main
        commands["campaign"] = argparse_commands("campaign", campaign_main._parser())
        mains["campaign"] = campaign_main.main
    ctx = Context(scratch, commands, args.full_runs)

    cases: list[Case] = []
    by_label = {c.label: c for cs in commands.values() for c in cs}
    if not args.no_regressions:
        for r in load_regressions(args.regressions):
            if r["command"] in by_label and (r["command"].split()[0] in tools):
                v = expand(r["argv"], scratch)
                if "{model}" in " ".join(v) and scratch.model is None:
                    continue
                v = [a.replace("{model}", str(scratch.model)) for a in v]
                cases.append(Case(by_label[r["command"]], v, "regression"))
    rng = random.Random(args.seed)
    per_tool = max(1, args.runs // max(1, len(tools))) if args.runs > 0 else 0
    for t in tools:
        for _ in range(per_tool):
            cmd = rng.choice(commands[t])
            cases.append(make_case(cmd, ctx, rng))

    tallies = {t: Tally() for t in tools}
    t_start = time.monotonic()
    try:
        for i, case in enumerate(cases):
            scratch.reset()
            before = scratch.snapshot()
            timeout = 900.0 if case.strategy == "valid (full run)" else args.timeout
            if case.command.tool == "hil_bench":
                outcome = run_hil_bench(scratch.hil_bench or args.hil_bench, case.argv, scratch, timeout)
            else:
                outcome = run_forked(mains[case.command.tool], [*case.command.words, *case.argv], scratch, timeout)
            failure = judge(case, scratch, before, outcome)
            t = tallies[case.command.tool]
            t.runs += 1
            t.exit0 += outcome.code == 0 and not failure
            t.exit2 += outcome.code == 2 and not failure
            if failure:
                t.failures.append((case, failure))
            if args.verbose or failure:
                shown = " ".join(repr(a) if (not a or " " in a) else a for a in placeholders(case.argv, scratch))
                print(f"[{i + 1}/{len(cases)}] {case.command.label} ({case.strategy}) {shown[:400]} -> "
                      f"exit {outcome.code} in {outcome.seconds:.2f} s" + (f": FAILURE: {failure}" if failure else ""),
                      flush=True)
    finally:
        if args.keep:
            print(f"cli_fuzz: scratch folder kept: {scratch.root}")
        else:
            scratch.cleanup()

    wall = time.monotonic() - t_start
    print(f"\ncli_fuzz: {len(cases)} command lines in {wall:.0f} s (seed {args.seed}, "
          f"{'device nodes' if scratch.can_mknod else 'no device nodes (mknod refused)'})")
    print("| tool | runs | exits 0 | exits 2 | failures |")
    print("|---|---|---|---|---|")
    for t in tools:
        y = tallies[t]
        print(f"| {t} | {y.runs} | {y.exit0} | {y.exit2} | {len(y.failures)} |")
    failed = [f for y in tallies.values() for f in y.failures]
    if failed:
        print(f"\n{len(failed)} failures; as regression cases (tests/fuzz/cli_regressions.json):")
        for case, why in failed:
            print("  " + json.dumps({"command": case.command.label, "argv": placeholders(case.argv, scratch),
                                     "found": why[:200]}, ensure_ascii=False))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
