"""MAC programs of the controller variants for ``hdl/amb_controller.sv`` (sections V-VI).

``write_artefacts(out_dir, config_dir)`` (the last step of ``python -m gen build``) reads
``out_dir/controller.json`` -- one discrete per-unit system per variant, {states, inputs, outputs,
A, B, C, D, ts_s}, inputs ``[x_m (4), x_ref (4)]``, outputs ``i_c (4)`` or, for a compensated
variant, ``[F_r (4), x_b (4)]`` -- compiles each with :func:`gen.emit.compile_state_space` and
writes::

    controller/<variant>/lanes<N>/prog_lane<n>.memh   program RAM images (PROG_DEPTH = depth / N words each)
    controller/<variant>/lanes<N>/program.json        gen.emit's description + the keys below
    controller/programs.json                          every variant and lane count, one line each

``N`` is ``budget.lanes`` of config/controller.toml (the controller the HDL is built for) and, for
the record, the other lane counts 1, 2 and 4 that fit. A program bank holds the hardware
contract's words (config/hardware.toml ``mac_engine.controller_program_depth``, 4096), unless
``budget.program_depth`` overrides it (images of another depth are refused by the bench); the lanes
share them, so the image of each of N lanes has PROG_DEPTH = depth / N words (1024 with 4 lanes).

Budget (refused with a one-line ConfigError that names the budget): a lane's program must fit the
program RAM, the system the engine's address map (128 states, 64 inputs / outputs), its
coefficients Q5.22, and the sample's work must fit the sample period, ``SAMPLE_CLOCKS`` = Ts x
100 MHz = 5000 clocks. The work is predicted as the sum (an upper bound: the HDL overlaps the
interpolation with the state rows)::

    predicted_compute_cycles = LOAD_CLOCKS (8 input words) + cycles_predicted (the engine's run)
                               + 1 (done seen) + interpolation_cycles (compensated only)

``interpolation_cycles`` is one batch of 4 interpolations and the DAC write after it: 4 requests
every 2 clocks into the 9-clock sum-of-areas pipeline (9 + 3 x 2 + 1 = 16) or every 8 clocks
into the 10-clock quadratic one (10 + 3 x 8 + 1 = 35): the slower of the two, so either HDL build
fits.

Extra program.json keys: ``variant``, ``compensated``, ``ts_s``, ``sample_clocks``,
``load_clocks``, ``interpolation_cycles``, ``predicted_compute_cycles``,
``predicted_adc_to_dac_cycles`` (compensation off: load + the last output row + 1),
``budget_margin_cycles``.

>>> import numpy as np
>>> sys = {"states": ["s"], "inputs": [f"x_m.{i}" for i in range(4)] + [f"x_ref.{i}" for i in range(4)],
...        "outputs": [f"i_c.{i}" for i in range(4)], "A": [[0.5]], "B": [[0.1] * 8],
...        "C": [[1.0]] * 4, "D": [[0.0] * 8] * 4, "ts_s": 5e-5}
>>> p, info = compile_variant("demo", sys, lanes=1, bank_depth=64, path="controller.json")
>>> info["predicted_compute_cycles"], info["compensated"], p.nonzero_coefficients
(32, False, 13)
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gen.config import ConfigError, Table, load_toml
from gen.contract import CONTRACT
from gen.emit import EngineLayout, compile_state_space
from gen.fixedpoint import FormatError

# config/hardware.toml (gen/contract.py)
CLOCK_HZ = float(CONTRACT.clock_hz)       # the FPGA clock (section VI), 100 MHz
SAMPLE_CLOCKS = CONTRACT.sample_clocks    # hdl/amb_controller.sv SAMPLE_CLOCKS: Ts = 50 us
LOAD_CLOCKS = CONTRACT.load_clocks        # input words written before the engine starts (x_m, x_ref): 8
INDEX_BITS = CONTRACT.index_bits          # the controller's engine: 128 states, 64 inputs and outputs
AXES = CONTRACT.axes
LANE_CHOICES = (1, 2, 4)
# One batch of 4 interpolations plus the DAC write (hdl/interp_bilinear.sv, interp_quadratic.sv),
# behind amb_compensation's request stage (1 clock).
REQUEST_STAGE_CLOCKS = 1
INTERPOLATION_CLOCKS = {"sum_of_areas": REQUEST_STAGE_CLOCKS + 9 + 3 * 2 + 1,
                        "quadratic": REQUEST_STAGE_CLOCKS + 10 + 3 * 8 + 1}
SYSTEM_KEYS = ("states", "inputs", "outputs", "A", "B", "C", "D", "ts_s")


def read_budget(budget: Table) -> tuple[int, int]:
    """(lanes, program_depth) of controller.toml's [budget] table: the lanes, and the words of one
    program bank they share (optional: the hardware's, config/hardware.toml; another value makes
    images the bench refuses)."""
    lanes = budget.integer("lanes", lo=1, hi=4)
    if lanes not in LANE_CHOICES:
        raise ConfigError(budget.path, "budget.lanes", f"must be 1, 2 or 4 (the MAC engine's LANES), got {lanes}")
    depth = budget.integer("program_depth", CONTRACT.controller_program_depth, lo=64, hi=65536)
    if depth & (depth - 1):
        raise ConfigError(budget.path, "budget.program_depth", f"must be a power of two (a block-RAM depth), got {depth}")
    return lanes, depth


def load_budget(config_dir: Path) -> tuple[int, int]:
    """(lanes, program_depth) from the [budget] table of config_dir/controller.toml."""
    path = Path(config_dir) / "controller.toml"
    return read_budget(Table(load_toml(path), path).table("budget"))


def _matrix(system: dict, key: str, variant: str, path: str) -> np.ndarray:
    value = system[key]
    if not isinstance(value, list) or not all(isinstance(r, list) for r in value):
        raise ConfigError(path, f"{variant}.{key}", "must be a list of rows")
    if len({len(r) for r in value}) > 1:
        raise ConfigError(path, f"{variant}.{key}", "rows of different lengths")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(path, f"{variant}.{key}", "entries must be numbers") from None
    if arr.size == 0:
        arr = arr.reshape(len(value), 0)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(path, f"{variant}.{key}", "entries must be finite")
    return arr


def _names(system: dict, key: str, variant: str, path: str) -> list[str]:
    names = system[key]
    if not isinstance(names, list) or not all(isinstance(s, str) for s in names):
        raise ConfigError(path, f"{variant}.{key}", "must be a list of names")
    return names


def is_compensated(outputs: list[str]) -> bool:
    """Outputs ``[F_r (4), x_b (4)]`` (inverse nonlinearity compensation) rather than ``i_c (4)``.

    >>> is_compensated(["F_r.a", "F_r.b", "F_r.c", "F_r.d", "x_b.a", "x_b.b", "x_b.c", "x_b.d"])
    True
    """
    return len(outputs) == 2 * AXES and all(o.startswith("F_r") for o in outputs[:AXES]) \
        and all(o.startswith("x_b") for o in outputs[AXES:])


def compile_variant(variant: str, system: dict, lanes: int, bank_depth: int, path: str = "controller.json"):
    """Check one controller system against the HDL's interface and budget and compile it, for
    ``lanes`` lanes that share a program bank of ``bank_depth`` words (bank_depth / lanes a lane).

    Returns ``(program, extra)``: the gen.emit Program and the extra program.json keys. Raises
    ConfigError (one line, naming ``path``, the variant and the budget) when it does not fit.
    """
    if not isinstance(system, dict):
        raise ConfigError(path, variant, "must be an object {states, inputs, outputs, A, B, C, D, ts_s}")
    for key in SYSTEM_KEYS:
        if key not in system:
            raise ConfigError(path, f"{variant}.{key}", "missing (gen control writes it)")
    states, inputs, outputs = (_names(system, k, variant, path) for k in ("states", "inputs", "outputs"))
    A, B, C, D = (_matrix(system, k, variant, path) for k in "ABCD")
    n, m, p = len(states), len(inputs), len(outputs)
    for key, mat, shape in (("A", A, (n, n)), ("B", B, (n, m)), ("C", C, (p, n)), ("D", D, (p, m))):
        if mat.shape != shape:
            raise ConfigError(path, f"{variant}.{key}", f"is {mat.shape[0]}x{mat.shape[1]}, expected "
                              f"{shape[0]}x{shape[1]} ({n} states, {m} inputs, {p} outputs)")
    ts = system["ts_s"]
    if isinstance(ts, bool) or not isinstance(ts, (int, float)) or not ts > 0:
        raise ConfigError(path, f"{variant}.ts_s", f"must be a positive sample time in s, got {ts!r}")
    clocks = round(ts * CLOCK_HZ)
    if clocks != SAMPLE_CLOCKS:
        raise ConfigError(path, f"{variant}.ts_s", f"{ts:g} s is {clocks} clocks at 100 MHz; amb_controller "
                          f"is built for SAMPLE_CLOCKS = {SAMPLE_CLOCKS} (Ts = 50 us)")
    if len(inputs) != 2 * AXES or not all(n.startswith("x_m") for n in inputs[:AXES]) \
            or not all(n.startswith("x_ref") for n in inputs[AXES:]):
        raise ConfigError(path, f"{variant}.inputs", f"must be x_m (4) then x_ref (4), the controller's "
                          f"input registers; got {inputs}")
    compensated = is_compensated(outputs)
    if not compensated and (len(outputs) != AXES or not all(o.startswith("i_c") for o in outputs)):
        raise ConfigError(path, f"{variant}.outputs", f"must be i_c (4), or F_r (4) then x_b (4) with the "
                          f"compensation; got {outputs}")
    layout = EngineLayout(prog_depth=bank_depth // lanes, index_bits=INDEX_BITS)
    try:
        program = compile_state_space(A, B, C, D, lanes, variant, layout=layout, state_names=states,
                                      input_names=inputs, output_names=outputs)
    except FormatError as exc:
        raise ConfigError(path, variant, f"{str(exc).removeprefix(variant + ': ')} (budget: {lanes} lane(s), budget.program_depth = "
                          f"{bank_depth} in config/controller.toml)") from None
    interp = max(INTERPOLATION_CLOCKS.values()) if compensated else 0
    predicted = LOAD_CLOCKS + program.clocks_predicted + 1 + interp
    if predicted > SAMPLE_CLOCKS:
        raise ConfigError(path, variant, f"{program.nonzero_coefficients} MACs on {lanes} lane(s) need "
                          f"{predicted} clocks a sample (load {LOAD_CLOCKS} + MAC {program.clocks_predicted} "
                          f"+ 1 + interpolation {interp}), over the sample period budget of {SAMPLE_CLOCKS} "
                          f"clocks (Ts = 50 us at 100 MHz); use more lanes (budget.lanes) or a smaller controller")
    extra = {
        "variant": variant,
        "compensated": compensated,
        "ts_s": float(ts),
        "sample_clocks": SAMPLE_CLOCKS,
        "load_clocks": LOAD_CLOCKS,
        "interpolation_cycles": interp,
        "predicted_compute_cycles": predicted,
        "predicted_adc_to_dac_cycles": (LOAD_CLOCKS + program.outputs_ready_clock + 1) if not compensated else None,
        "budget_margin_cycles": SAMPLE_CLOCKS - predicted,
    }
    return program, extra


def load_controllers(path: Path) -> dict:
    """The variant systems of controller.json: those its ``variants`` list names (else every
    top-level object that has matrices A..D), in that order."""
    try:
        data = json.loads(Path(path).read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(path, "<syntax>", f"not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(path, "<root>", "must be an object of controller variants")
    listed = data.get("variants")
    if isinstance(listed, list):      # gen control's order; every listed key must be there
        for k in listed:
            if not isinstance(data.get(k), dict):
                raise ConfigError(path, str(k), "listed in variants but missing (run gen control)")
        variants = {k: data[k] for k in listed}
    else:
        variants = {k: v for k, v in data.items() if isinstance(v, dict) and all(m in v for m in "ABCD")}
    if not variants:
        raise ConfigError(path, "<root>", "no controller variant (objects with A, B, C, D); run gen control")
    return variants


def write_artefacts(out_dir: Path, config_dir: Path) -> list[Path]:
    """Program images of every variant of out_dir/controller.json ([] without it), and of every
    scheduled design, out_dir/controller_schedule/<rpm>/controller.json, into
    controller_schedule/<rpm>/controller/<variant>/lanes<N>/ in the same format (the folders
    gen.control_cli.write_artefacts wrote; their list is controller_schedule/schedule.json)."""
    out_dir = Path(out_dir)
    if not (out_dir / "controller.json").is_file():
        return []
    lanes, depth = load_budget(Path(config_dir))
    written = _write_programs(out_dir, lanes, depth)
    schedule = out_dir / "controller_schedule" / "schedule.json"
    if schedule.is_file():
        for design in json.loads(schedule.read_text())["designs"]:
            if design["dir"] != ".":
                written += _write_programs(out_dir / design["dir"], lanes, depth)
    return written


def _write_programs(model_dir: Path, lanes: int, depth: int) -> list[Path]:
    """model_dir/controller.json -> model_dir/controller/<variant>/lanes<N>/ and programs.json."""
    source = model_dir / "controller.json"
    out_dir = model_dir
    written: list[Path] = []
    summary = {}
    for variant, system in load_controllers(source).items():
        summary[variant] = {}
        for n in sorted({lanes, *LANE_CHOICES}):
            try:
                program, extra = compile_variant(variant, system, n, depth, str(source))
            except ConfigError:
                if n == lanes:
                    raise       # the budget the HDL is built for
                continue        # other lane counts are for the record only
            folder = out_dir / "controller" / variant / f"lanes{n}"
            written += program.write(folder)
            desc = {**program.describe(), **extra}
            (folder / "program.json").write_text(json.dumps(desc, indent=1) + "\n")
            summary[variant][f"lanes{n}"] = {k: desc[k] for k in (
                "nonzero_coefficients", "cycles_predicted", "predicted_compute_cycles", "outputs_ready_cycle",
                "budget_margin_cycles", "compensated")}
    index = out_dir / "controller" / "programs.json"
    index.write_text(json.dumps({"budget": {"lanes": lanes, "program_depth": depth,
                                            "sample_clocks": SAMPLE_CLOCKS},
                                 "variants": summary}, indent=1) + "\n")
    written.append(index)
    return written
