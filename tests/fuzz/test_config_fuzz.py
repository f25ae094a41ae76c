"""Bad input to the generator's TOML loaders, tried systematically (docs/guarantees.md).

Each test takes one real config of config/ and mutates it with hypothesis (tests/fuzz/
toml_mutations.py): delete a key or table, misspell a key, change a value's type, NaN / inf, huge
and tiny magnitudes, negative values, and text damage (empty file, cut at a random byte, random
bytes, one byte changed). The property, for every input:

* it is rejected with ``ConfigError`` (or ``FormatError``) whose message is one line and names the
  file and a field (``<syntax>`` for text that is not TOML), or
* it loads to a physically valid model (see the ``valid_*`` checks: finite, positive where physics
  says so, a mass matrix that is positive definite, a force law that increases with current, ...),

never another exception and never a hang (hypothesis ``deadline`` per example, and a SIGALRM
watchdog that turns a hang into a failure). ``derandomize=True``: the same inputs every run.

"Loading" is what the command line does with the file before it writes anything: rotor.toml ->
``load_rotor`` (validation, calibration, FE model); actuator.toml -> ``load_actuator``; plant.toml
-> ``load_plant_config`` and the overall model (9)-(11) with its ZOH per-unit emulator;
controller.toml -> ``load_controller_config`` and ``gen control``'s design, quantisation, program
and budget check of the variant the mutation touched; bench_plant.toml -> ``load_bench_plant``.

A sample also goes through the command line (``python -m gen rotor --config ...`` etc.): exit
code 2 and exactly one line on stderr that names the file.

The number of inputs tried is printed per config and family, and in total.
"""
from __future__ import annotations

import collections
import contextlib
import copy
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from datetime import timedelta
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import toml_mutations as tm
from gen.config import CONFIG_DIR, ConfigError
from gen.fixedpoint import FormatError

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ("rotor.toml", "actuator.toml", "plant.toml", "controller.toml", "bench_plant.toml", "hardware.toml")
FAMILIES = ("delete", "rename", "retype", "nonfinite", "magnitude", "negative", "text")
# Examples per (config, family): 25 x 35 = 875 inputs in about 35 s on this machine (the rotor's
# calibration, ~0.3 s, and the controller design, ~0.3 s, run for every input that loads).
# AMB_FUZZ_SCALE multiplies it for a longer soak (e.g. AMB_FUZZ_SCALE=10).
MAX_EXAMPLES = max(1, int(25 * float(os.environ.get("AMB_FUZZ_SCALE", "1"))))
# Per example: hypothesis's deadline (checked when an example returns; generous, the machine is
# shared) and a SIGALRM watchdog that stops an example that never returns.
DEADLINE = timedelta(seconds=60)
WATCHDOG_S = 120

TRIED: collections.Counter = collections.Counter()      # (config, family, outcome) -> count
OTHER_FIELD: dict = collections.defaultdict(list)       # (config, family) -> examples
SEEN: dict = {}                                          # (config, parsed document) -> outcome
SLOWEST: dict = collections.defaultdict(lambda: (0.0, ""))  # config -> (seconds, input)


class Hang(Exception):
    """An example that ran longer than WATCHDOG_S."""


@contextlib.contextmanager
def watchdog(seconds: int):
    def fire(signum, frame):
        raise Hang(f"no result after {seconds} s: the loader hangs")
    previous = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


# ------------------------------------------------------------------------------ what "valid" is

@lru_cache(maxsize=None)
def real_parts():
    """Rotor, actuator, plant config and evaluation plant of the real configs (loaded once)."""
    from gen.control import load_parts
    return load_parts(CONFIG_DIR)


def _finite(a, what: str) -> None:
    a = np.asarray(a, dtype=float)
    assert np.all(np.isfinite(a)), f"{what} is not finite"


def valid_rotor(path: Path, work: Path):
    """Loads, and the FE model is one: masses positive, M positive definite, K and M symmetric,
    G skew, bending frequencies finite, positive and ascending, the plant's modal reduction finite."""
    from gen.rotor import load_rotor
    rotor = load_rotor(path)
    s = rotor.summary(4)
    assert math.isfinite(s["mass_kg"]) and s["mass_kg"] > 0, f"mass {s['mass_kg']}"
    for name in ("M", "K", "G"):
        _finite(getattr(rotor, name), name)
    scale = np.abs(rotor.K).max()
    assert np.abs(rotor.K - rotor.K.T).max() <= 1e-9 * scale, "K not symmetric"
    assert np.abs(rotor.M - rotor.M.T).max() <= 1e-9 * np.abs(rotor.M).max(), "M not symmetric"
    assert np.abs(rotor.G + rotor.G.T).max() <= 1e-9 * max(np.abs(rotor.G).max(), 1e-300), "G not skew"
    np.linalg.cholesky(rotor.M)   # LinAlgError (a failure here) unless positive definite
    f = np.asarray(s["free_free_hz"])
    _finite(f, "free-free frequencies")
    assert np.all(f > 0) and np.all(np.diff(f) >= 0), f"free-free frequencies {f}"
    red = rotor.modal_reduction(n_flexible_per_plane=6)
    _finite(red.phi, "mode shapes")
    _finite(red.frequency_hz, "modal frequencies")


def valid_actuator(path: Path, work: Path):
    """Loads; 1 pu force, k_i, k_x finite and positive; the force law finite and not decreasing in
    the control current over the air gap; the current loop (3) finite."""
    from gen.actuator import load_actuator
    act = load_actuator(path)
    for what in ("force_1pu_n", "current_stiffness", "position_stiffness"):
        v = getattr(act, what)
        assert math.isfinite(v) and v > 0, f"{what} = {v}"
    x = np.linspace(-0.9, 0.9, 7) * act.base_position_m
    i = np.linspace(-1.0, 1.0, 9) * act.base_current_a
    force = act.force(i[:, None], x[None, :])
    _finite(force, "force law")
    assert np.all(np.diff(force, axis=0) >= 0), "force decreases with the control current"
    for m in act.current_loop(True) + act.current_loop(False):
        _finite(m, "current loop")


def valid_plant(path: Path, work: Path):
    """Loads; at least one clock per sample; ``gen statespace``'s plant.json document (the overall
    model (9)-(11) and its ZOH per-unit emulator, with the real rotor and actuator) finite, so
    that it is strict JSON for the C++ plant."""
    from gen.statespace import load_plant_config
    from gen.statespace_cli import build_plant
    cfg = load_plant_config(path)
    assert cfg.clocks_per_sample >= 1, f"{cfg.clocks_per_sample} clocks per sample"
    doc = build_plant(path.parent)
    json.dumps(doc, allow_nan=False)   # ValueError (a failure here) on NaN or inf
    for key in ("A", "B", "C", "D"):
        _finite(doc["emulator"][key], f"emulator.{key}")


def valid_controller(path: Path, work: Path, variant: str | None = None):
    """Loads; ``gen control``'s design, quantisation, program and budget check of ``variant`` (the
    one the mutation touched, else the first) pass or stop with one ConfigError line, and the
    controller.json document is strict JSON. The closed-loop analysis (figures for the report,
    3-9 s a variant) is left out: it reads the designed controller, not the config."""
    from unittest import mock

    from gen import control, control_cli
    from gen.control import load_controller_config
    from gen.control_cli import build_controllers
    cc = load_controller_config(path)
    names = list(cc.variants)
    only = variant if variant in cc.variants else names[0]
    # the acceptance check (stable, quantised stable, states in Q1.22) reads that analysis: out too
    with mock.patch.object(control, "analyse_controller", lambda ctrl, parts: {}), \
            mock.patch.object(control_cli, "_check_accepted", lambda *args: None):
        doc = build_controllers(path.parent, only=only)
    json.dumps(doc, allow_nan=False)   # controller.json must be strict JSON for the C++ loaders
    entry = doc[only]
    for key in ("A", "B", "C", "D"):
        _finite(entry[key], f"{only}.{key}")


def valid_bench_plant(path: Path, work: Path):
    """Loads; every number finite, the integration step and converters whole and positive."""
    from gen.force_field import load_bench_plant
    parts = real_parts()
    d = load_bench_plant(path, parts.actuator, parts.cfg.clock_hz)

    def walk(x):
        if isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)
        elif isinstance(x, float):
            assert math.isfinite(x), f"{x} in bench_plant.json"
    walk(d)
    json.dumps(d, allow_nan=False)
    assert d["integration"]["step_clocks"] >= 1
    assert d["adc"]["bits"] >= 2 and d["dac"]["bits"] >= 2


def valid_hardware(path: Path, work: Path):
    """The contract loads to numbers the HDL can be built with: positive, block-RAM depths powers of
    two, an integer bit left in a variable, the lane's pipeline in order, instructions in 64 bits."""
    from gen.contract import load_contract
    c = load_contract(path)
    assert all(isinstance(v, int) and v >= 0 for v in vars(c).values()), c
    assert c.clock_hz >= 1 and c.sample_clocks >= 1 and c.axes >= 1
    for depth in (c.controller_program_depth, c.plant_program_depth):
        assert depth >= 1 and depth & (depth - 1) == 0, depth
    assert 0 <= c.fraction_bits < c.variable_bits
    assert c.operand_read_delay < c.accumulate_delay < c.write_back_delay
    assert c.instruction_bits <= 64


VALIDATORS = {"rotor.toml": valid_rotor, "actuator.toml": valid_actuator, "plant.toml": valid_plant,
              "controller.toml": valid_controller, "bench_plant.toml": valid_bench_plant,
              "hardware.toml": valid_hardware}


# ------------------------------------------------------------------------------------ the property

@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A config folder with copies of all real configs (plant.toml and controller.toml are read
    from their folder together with the others)."""
    d = tmp_path_factory.mktemp("fuzz_config")
    for f in CONFIGS:
        shutil.copy(CONFIG_DIR / f, d / f)
    return d


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    total = sum(TRIED.values())
    print(f"\nconfig fuzz: {total} inputs tried")
    for config in CONFIGS:
        for family in FAMILIES + ("every key", "command line",):
            outcomes = {o: n for (c, f, o), n in TRIED.items() if c == config and f == family}
            if outcomes:
                print(f"  {config:17s} {family:10s} {sum(outcomes.values()):4d}: "
                      + ", ".join(f"{n} {o}" for o, n in sorted(outcomes.items())))
    named = sum(n for (c, f, o), n in TRIED.items() if o == "rejected")
    others = sum(len(v) for v in OTHER_FIELD.values())
    print(f"  rejections naming the mutated field (or a field inside it): {named - others} of {named}; "
          f"naming a field that follows from it: {others}")
    for config, (seconds, desc) in SLOWEST.items():
        print(f"  slowest input of {config}: {seconds:.2f} s ({desc})")
    for (config, family), examples in sorted(OTHER_FIELD.items()):
        for desc, field in examples[:2]:
            print(f"    e.g. {config} {desc} -> {field}")


def _related(field: str, mutated: str, key: object, message: str) -> bool:
    """Whether an error's field is the mutated one, inside it or its parent table."""
    if not mutated:
        return True
    return (field.startswith(mutated) or mutated.startswith(field.split("[")[0])
            or (isinstance(key, str) and key in message))


def check_input(config: str, family: str, data: bytes, desc: str, work: Path,
                mutated_path: tuple | None = None, doc: dict | None = None) -> str:
    """Loads ``data`` as ``config``; returns the outcome or fails the test."""
    path = work / config
    try:   # the loaders see only the parsed document: an input that parses to a document tried before
        key = (config, repr(tomllib.loads(data.decode())))   # (a changed comment) has its outcome
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        key = None
    if key in SEEN:
        TRIED[(config, family, SEEN[key] + " (same document as an earlier input)")] += 1
        return SEEN[key]
    path.write_bytes(data)
    start = time.perf_counter()
    variant = mutated_path[0] if mutated_path and config == "controller.toml" else None
    try:
        with watchdog(WATCHDOG_S):
            if config == "controller.toml":
                valid_controller(path, work, variant if isinstance(variant, str) else None)
            else:
                VALIDATORS[config](path, work)
        # a renamed key that still loads: an optional key misspelt took its default, silently
        assert family != "rename", f"{desc}: a misspelt key loaded (it must be refused as an unknown key)"
        outcome = "loaded valid"
    except ConfigError as exc:
        msg = str(exc)
        assert "\n" not in msg, f"{desc}: the message is not one line: {msg!r}"
        assert exc.path == str(path), f"{desc}: the error names {exc.path!r}, not the file: {msg}"
        assert msg.startswith(exc.path + ": "), f"{desc}: {msg}"
        assert exc.field and exc.field.strip(), f"{desc}: no field in {msg!r}"
        if family == "text":
            pass   # "<syntax>" or the field the damage reached
        elif mutated_path is not None and not _related(exc.field, tm.field_name(mutated_path, doc),
                                                       mutated_path[-1], msg):
            # a misspelt key is refused by its own name; other families may be refused by a field
            # that follows from the mutated one (a deleted parameter named where it is used)
            assert family != "rename", f"{desc}: refused, but the error names {exc.field!r}: {msg}"
            OTHER_FIELD[(config, family)].append((desc, exc.field))
        outcome = "rejected"
    except FormatError as exc:
        msg = str(exc)
        assert "\n" not in msg and str(path) in msg, f"{desc}: FormatError that does not name the file: {msg}"
        outcome = "rejected"
    finally:
        path.write_bytes((CONFIG_DIR / config).read_bytes())
    TRIED[(config, family, outcome)] += 1
    SLOWEST[config] = max(SLOWEST[config], (time.perf_counter() - start, desc))
    if key is not None:
        SEEN[key] = outcome
    return outcome


def _settings(config: str):
    return settings(max_examples=MAX_EXAMPLES, deadline=DEADLINE, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                           HealthCheck.data_too_large])


def _document(config: str) -> dict:
    return tomllib.loads((CONFIG_DIR / config).read_text())


def _make_test(config: str, family: str):
    doc = _document(config)
    if family == "text":
        strategy = tm.text_mutations((CONFIG_DIR / config).read_bytes()).map(lambda t: (t[0], t[1], None))
    else:
        strategy = tm.mutations(doc, family)

    @pytest.mark.unit
    @_settings(config)
    @given(case=strategy)
    def test(case, workdir):
        data, desc, path = case
        check_input(config, family, data, desc, workdir, path, doc)

    test.__name__ = f"test_{config.split('.')[0]}_{family}"
    return test


for _config in CONFIGS:
    for _family in FAMILIES:
        _t = _make_test(_config, _family)
        globals()[_t.__name__] = _t
del _config, _family, _t


# ------------------------------------------------------------------ every key misspelt, every table

def _parse_only(config: str):
    """The loader's reading and validation of ``config`` without the models built from it (the
    rotor's calibration, the controller design): where unknown keys are refused."""
    from gen.actuator import load_actuator
    from gen.control import load_controller_config
    from gen.force_field import load_bench_plant
    from gen.rotor import parse_rotor_config
    from gen.statespace import load_plant_config
    from gen.config import load_toml
    from gen.contract import load_contract
    parts = real_parts()
    return {"rotor.toml": lambda p: parse_rotor_config(load_toml(p), p),
            "actuator.toml": load_actuator, "plant.toml": load_plant_config,
            "controller.toml": load_controller_config,
            "bench_plant.toml": lambda p: load_bench_plant(p, parts.actuator, parts.cfg.clock_hz),
            "hardware.toml": load_contract}[config]


# At least this many keys per config (the real configs have 146, 32, 9, 77, 37, 16; Ts and the clock left
# plant.toml for config/hardware.toml): a walk that finds fewer has lost the document and would
# pass on nothing.
MIN_KEYS = {"rotor.toml": 100, "actuator.toml": 25, "plant.toml": 8, "controller.toml": 50, "bench_plant.toml": 25,
            "hardware.toml": 12}


@pytest.mark.unit
@pytest.mark.parametrize("config", CONFIGS)
def test_every_key_misspelt_and_every_unknown_key_refused(config, workdir):
    """Every key of the real config renamed (``key_typo``), one at a time, and an unknown key added
    to every table: each input is refused with a ConfigError naming the misspelt or added key (or,
    for a name other entries refer to, a parameter or material, the message names it)."""
    doc = _document(config)
    load = _parse_only(config)
    path = workdir / config
    cases = []
    for node, _ in tm.walk(doc):
        if isinstance(node[-1], str):
            out = copy.deepcopy(doc)
            parent = tm.get(out, node[:-1])
            typo = node[-1] + "_typo"
            parent[typo] = parent.pop(node[-1])
            cases.append((f"rename {tm.field_name(node, doc)} -> {typo}", out, node[:-1] + (typo,), node[-1]))
    tables = [()] + [p for p, v in tm.walk(doc) if isinstance(v, dict)]
    for node in tables:
        out = copy.deepcopy(doc)
        tm.get(out, node)["unknown_key_typo"] = 1.0
        cases.append((f"add {tm.field_name(node + ('unknown_key_typo',), out)}", out,
                      node + ("unknown_key_typo",), "unknown_key_typo"))
    renamed = sum(1 for c in cases if c[0].startswith("rename"))
    try:
        for desc, out, new_path, key in cases:
            path.write_text(tm.dumps(out))
            try:
                load(path)
            except ConfigError as e:
                exc = e
            else:
                pytest.fail(f"{config}: {desc}: loaded (an unknown key must be refused)")
            want = tm.field_name(new_path, out)
            assert "\n" not in str(exc) and exc.path == str(path), f"{desc}: {exc}"
            assert exc.field.startswith(want) or (key.removesuffix("_typo") in exc.problem), \
                f"{desc}: refused, but the error names {exc.field!r}, not {want!r}: {exc}"
            TRIED[(config, "every key", "rejected")] += 1
    finally:
        path.write_bytes((CONFIG_DIR / config).read_bytes())
    print(f"\n  {config}: {renamed} keys misspelt and {len(tables)} tables given an unknown key: "
          f"{len(cases)} refused, each naming the key")
    assert renamed >= MIN_KEYS[config], f"{config}: only {renamed} keys found (at least {MIN_KEYS[config]})"


@pytest.mark.unit
def test_mutations_round_trip():
    """The TOML writer reproduces every real config exactly (so a mutation changes one thing)."""
    for config in CONFIGS:
        doc = _document(config)
        assert tomllib.loads(tm.dumps(doc)) == doc, config


@pytest.mark.unit
def test_the_real_configs_load_valid(workdir):
    """The property holds for the unmutated files, and they load (not rejected)."""
    for config in CONFIGS:
        data = (CONFIG_DIR / config).read_bytes()
        assert check_input(config, "unmutated", data, "unmutated", workdir) == "loaded valid", config


# ------------------------------------------------------------------------------------ command line

def _cli(config: str, folder: Path, out: Path) -> list[str]:
    gen = [sys.executable, "-m", "gen"]
    return {"rotor.toml": gen + ["rotor", "--config", str(folder / config)],
            "actuator.toml": gen + ["actuator", "--config", str(folder / config)],
            "plant.toml": gen + ["statespace", "--config-dir", str(folder)],
            "controller.toml": gen + ["control", "--config-dir", str(folder)],
            "bench_plant.toml": gen + ["build", "--config-dir", str(folder), "--out", str(out)],
            "hardware.toml": gen + ["contract", "--config", str(folder / config)]}[config]


def _cli_samples(config: str) -> list[tuple[str, bytes]]:
    """Three bad inputs per config: a required key deleted, a NaN, the file cut in half."""
    doc = _document(config)
    nodes = list(tm.walk(doc))
    numbers = [p for p, v in nodes if tm.is_number(v)]
    first_number = next((p for p, v in nodes if tm.is_number(v) and not isinstance(v, int)), numbers[0])
    deep_key = next(p for p, v in nodes if len(p) == 2 and isinstance(p[-1], str) and tm.is_number(v))
    text = (CONFIG_DIR / config).read_bytes()
    return [(f"delete {tm.field_name(deep_key, doc)}", tm.dumps(tm.deleted(doc, deep_key)).encode()),
            (f"nan {tm.field_name(first_number, doc)}", tm.dumps(tm.replaced(doc, first_number, math.nan)).encode()),
            ("cut in half", text[:len(text) // 2])]


@pytest.mark.unit
@pytest.mark.parametrize("config", CONFIGS)
def test_command_line_one_line_exit_2(config, tmp_path):
    """``python -m gen ...`` on a bad config: exit 2 and one stderr line naming the file. The first
    sample runs as a process (``python -m gen``); the others through ``gen.__main__.main`` in this
    process (the same argument parsing and error handling, without 1.5 s of interpreter start-up)."""
    import io

    from gen.__main__ import main
    folder = tmp_path / "config"
    folder.mkdir()
    for f in CONFIGS:
        shutil.copy(CONFIG_DIR / f, folder / f)
    samples = _cli_samples(config)
    if config == "bench_plant.toml":
        samples = samples[1:2]   # `gen build` writes the rotor and actuator artefacts first (~6 s)
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    for n, (desc, data) in enumerate(samples):
        (folder / config).write_bytes(data)
        argv = _cli(config, folder, tmp_path / "out")
        if n == 0:
            proc = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
            code, stderr, how = proc.returncode, proc.stderr, "process"
        else:
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = main(argv[3:])
            stderr, how = err.getvalue(), "in-process main()"
        lines = stderr.strip().splitlines()
        print(f"  CLI ({how}) {config} ({desc}): exit {code}, stderr {lines}")
        assert code == 2, f"{desc}: exit {code}, stderr {stderr[-2000:]}"
        assert len(lines) == 1 and lines[0].startswith("error: "), f"{desc}: stderr {stderr!r}"
        assert str(folder / config) in lines[0], f"{desc}: the error does not name the file: {lines[0]}"
        TRIED[(config, "command line", "rejected, exit 2")] += 1
