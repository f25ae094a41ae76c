"""Compiler of discrete state-space systems into mac_engine programs (section VI-B, Table IV).

A system ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]`` (float, per-unit) becomes one
sparse program a lane: coefficients quantised to 28-bit Q22 (FormatError when one does not fit),
only the non-zero ones run, output rows first (y is ready early), the rows balanced over the lanes,
and no two lanes writing back in the same clock. ``Program.write(dir)`` writes the block-RAM images
``prog_lane<n>.memh`` (one 46-bit instruction word a line, the full RAM depth) and
``program.json`` (rows, lanes, non-zeros, clocks predicted, address map).

The instruction word and variable map are those documented in hdl/mac_engine.sv::

    [27:0] coefficient  [35:28] source  [43:36] destination  [44] row_end  [45] stop
    logical address: 0iiiiiii state i, 10iiiiii input i, 11iiiiii output i

``Program.step`` is the compiler's own bit-exact integer model: it executes the instruction words
(not the matrices) the way the engine does; the C++ golden model (host/golden/mac_engine_model.h)
and the Verilated engine must agree with it.

>>> import numpy as np
>>> p = compile_state_space(np.array([[0.5]]), np.array([[1.0]]), np.array([[2.0]]),
...                         np.zeros((1, 1)), lanes=1, name="demo")
>>> p.nonzero_coefficients, p.lane_lengths, p.clocks_predicted
(3, [3], 13)
>>> x1, y, sat = p.step([quantise_variable(0.25)], [quantise_variable(0.125)])
>>> [v / 2**22 for v in x1], [v / 2**22 for v in y], sat
([0.25], [0.5], 0)

``write_artefacts(out_dir, config_dir)`` (called by ``python -m gen build``) compiles the plant
emulator from ``out_dir/plant.json`` (key ``emulator``) for 1, 2 and 4 lanes into
``out_dir/plant_emulator/lanes{1,2,4}/``; without plant.json it writes nothing.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from gen.config import ConfigError
from gen.contract import CONTRACT
from gen.fixedpoint import (Q_COEFFICIENT, Q_VARIABLE, FormatError, from_word, quantise,
                            read_memh, write_memh)

# Fixed by the HDL (hdl/mac_engine.sv, hdl/mac_lane.sv); the numbers are config/hardware.toml's.
COEFFICIENT_BITS = Q_COEFFICIENT.bits       # 28
VARIABLE_BITS = Q_VARIABLE.bits             # 24
FRACTION_BITS = Q_VARIABLE.frac             # 22
# The lane pipeline (hdl/mac_lane.sv): instruction n of a lane enters the accumulator at clock edge
# n + ACCUMULATE_DELAY after start and, on row_end, is written back at edge n + WRITE_BACK_DELAY.
ACCUMULATE_DELAY = CONTRACT.accumulate_delay      # 8
WRITE_BACK_DELAY = CONTRACT.write_back_delay      # 10
# Clocks of a run minus the length of its longest lane when that ends with a row_end.
PIPELINE_OVERHEAD = CONTRACT.pipeline_overhead    # WRITE_BACK_DELAY - 1 = 9
PLANT_LANES = (1, 2, 4)


@dataclass(frozen=True)
class EngineLayout:
    """The engine's parameters that a program depends on (PROG_DEPTH, INDEX_BITS of the HDL)."""

    prog_depth: int = CONTRACT.plant_program_depth   # 1024: the plant emulator's
    index_bits: int = CONTRACT.index_bits            # 7

    @property
    def address_bits(self) -> int:
        return self.index_bits + 1

    @property
    def instruction_bits(self) -> int:
        return COEFFICIENT_BITS + 2 * self.address_bits + 2

    @property
    def max_states(self) -> int:
        return 1 << self.index_bits

    @property
    def max_io(self) -> int:
        """Inputs (and, separately, outputs) the address map holds."""
        return 1 << (self.index_bits - 1)

    @property
    def accumulator_bits(self) -> int:
        return COEFFICIENT_BITS + VARIABLE_BITS + max(1, (self.prog_depth - 1).bit_length())

    def state_address(self, i: int) -> int:
        return i

    def input_address(self, i: int) -> int:
        return (0b10 << (self.index_bits - 1)) | i

    def output_address(self, i: int) -> int:
        return (0b11 << (self.index_bits - 1)) | i


DEFAULT_LAYOUT = EngineLayout()


@dataclass(frozen=True)
class Instruction:
    """One MAC instruction: ``acc += coefficient * variable[source]``; on row_end write acc."""

    coefficient: int          # signed, 28-bit Q22
    source: int               # logical address
    destination: int          # logical address (used on row_end)
    row_end: bool = False
    stop: bool = False

    def word(self, layout: EngineLayout = DEFAULT_LAYOUT) -> int:
        a = layout.address_bits
        c = COEFFICIENT_BITS
        if not -(1 << (c - 1)) <= self.coefficient < (1 << (c - 1)):
            raise FormatError(f"coefficient {self.coefficient} does not fit {c} bits")
        for what, v in (("source", self.source), ("destination", self.destination)):
            if not 0 <= v < (1 << a):
                raise FormatError(f"{what} address {v} does not fit {a} bits")
        return ((int(self.stop) << (c + 2 * a + 1)) | (int(self.row_end) << (c + 2 * a))
                | (self.destination << (c + a)) | (self.source << c)
                | (self.coefficient & ((1 << c) - 1)))

    @staticmethod
    def decode(word: int, layout: EngineLayout = DEFAULT_LAYOUT) -> "Instruction":
        a = layout.address_bits
        c = COEFFICIENT_BITS
        return Instruction(coefficient=from_word(word & ((1 << c) - 1), c),
                           source=(word >> c) & ((1 << a) - 1),
                           destination=(word >> (c + a)) & ((1 << a) - 1),
                           row_end=bool((word >> (c + 2 * a)) & 1),
                           stop=bool((word >> (c + 2 * a + 1)) & 1))


def quantise_variable(value: float) -> int:
    """A per-unit value as the engine's 24-bit Q22 integer (FormatError outside [-2, 2))."""
    return int(quantise([value], Q_VARIABLE, "variable")[0])


def round_saturate(total: int) -> tuple[int, bool]:
    """Write-back of an exact sum of products: round half up by 22 bits, saturate to 24 bits.

    >>> round_saturate(3 << 21), round_saturate(-(3 << 21)), round_saturate(1 << 60)
    ((2, False), (-1, False), (8388607, True))
    """
    value = (total + (1 << (FRACTION_BITS - 1))) >> FRACTION_BITS
    hi, lo = (1 << (VARIABLE_BITS - 1)) - 1, -(1 << (VARIABLE_BITS - 1))
    if value > hi:
        return hi, True
    if value < lo:
        return lo, True
    return value, False


@dataclass
class _Row:
    destination: int                       # logical address
    terms: list[tuple[int, int]]           # (source address, coefficient)
    is_output: bool
    label: str


@dataclass
class Program:
    """A compiled system: one instruction list a lane plus what the engine needs to know."""

    name: str
    layout: EngineLayout
    lanes: int
    state_names: list[str]
    input_names: list[str]
    output_names: list[str]
    instructions: list[list[Instruction]]          # per lane, in execution order
    nonzero_coefficients: int                      # MACs with a non-zero coefficient
    zero_rows: int                                 # rows with no non-zero term (one write of 0 each)
    padding: int                                   # no-ops inserted against write-back collisions
    dropped_small: int                             # non-zero floats that quantise to 0
    coefficients: dict[str, np.ndarray] = field(repr=False, default_factory=dict)  # quantised A, B, C, D

    # -- sizes and timing ------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    @property
    def n_outputs(self) -> int:
        return len(self.output_names)

    @property
    def lane_lengths(self) -> list[int]:
        return [len(ins) for ins in self.instructions]

    def lane_words(self, lane: int) -> list[int]:
        return [ins.word(self.layout) for ins in self.instructions[lane]]

    def _write_edges(self) -> list[tuple[int, int, Instruction]]:
        """(clock edge after start, lane, instruction) of every write-back, in time order."""
        edges = []
        for lane, ins in enumerate(self.instructions):
            for n, i in enumerate(ins):
                if i.row_end:
                    edges.append((n + WRITE_BACK_DELAY, lane, i))
        return sorted(edges, key=lambda e: (e[0], e[1]))

    @property
    def clocks_predicted(self) -> int:
        """Clocks of one run as the engine's clock counter reports them (start to last write)."""
        ends = []
        for ins in self.instructions:
            # the lane is busy up to the accumulate edge of its last instruction and the write-back
            # of its last row_end, whichever comes later
            row_ends = [n for n, i in enumerate(ins) if i.row_end]
            ends.append(max(len(ins) - 1 + ACCUMULATE_DELAY,
                            (row_ends[-1] + WRITE_BACK_DELAY) if row_ends else 0))
        return max(ends)

    @property
    def outputs_ready_clock(self) -> int:
        """Clock edge (after start) of the last output write, 0 without outputs."""
        out_edges = [e for e, _, i in self._write_edges() if self._is_output(i.destination)]
        return max(out_edges, default=0)

    def _is_output(self, address: int) -> bool:
        return (address >> (self.layout.index_bits - 1)) == 0b11

    # -- the compiler's integer model ------------------------------------------------------------
    def step(self, x: Sequence[int], u: Sequence[int]) -> tuple[list[int], list[int], int]:
        """One update on integers (Q22): returns (x[k+1], y[k], saturations).

        Executes the instruction words the way mac_engine does (exact products and sums, round
        half up, saturate on write-back); sources are x[k] and u[k], which a run never writes.
        """
        x = [int(v) for v in x]
        u = [int(v) for v in u]
        if len(x) != self.n_states or len(u) != self.n_inputs:
            raise ValueError(f"{self.name}: step needs {self.n_states} states and {self.n_inputs} inputs, "
                             f"got {len(x)} and {len(u)}")
        lay = self.layout
        x_next = list(x)          # a state row that is missing would leave the other bank: never here
        y = [0] * self.n_outputs
        saturations = 0
        for ins in self.instructions:
            total, open_row = 0, False
            for i in ins:
                if not open_row:
                    total, open_row = 0, True
                src = i.source
                top = src >> (lay.index_bits - 1)
                if src < lay.max_states:
                    value = x[src]
                elif top == 0b10:
                    value = u[src & (lay.max_io - 1)]
                else:
                    raise ValueError(f"{self.name}: source {src:#x} is not a state or an input")
                total += i.coefficient * value
                if i.row_end:
                    word, sat = round_saturate(total)
                    saturations += sat
                    d = i.destination
                    if d < lay.max_states:
                        x_next[d] = word
                    else:
                        y[d & (lay.max_io - 1)] = word
                    open_row = False
        return x_next, y, saturations

    # -- files -------------------------------------------------------------------------------------
    def describe(self) -> dict:
        lay = self.layout
        return {
            "name": self.name,
            "lanes": self.lanes,
            "prog_depth": lay.prog_depth,
            "index_bits": lay.index_bits,
            "instruction_bits": lay.instruction_bits,
            "accumulator_bits": lay.accumulator_bits,
            "formats": {"variable": {"bits": VARIABLE_BITS, "frac": FRACTION_BITS},
                        "coefficient": {"bits": COEFFICIENT_BITS, "frac": FRACTION_BITS}},
            "states": self.state_names,
            "inputs": self.input_names,
            "outputs": self.output_names,
            "address_map": {"state": 0, "input": lay.input_address(0), "output": lay.output_address(0)},
            "rows": {"outputs": self.n_outputs, "states": self.n_states,
                     "total": self.n_outputs + self.n_states, "zero_rows": self.zero_rows},
            "nonzero_coefficients": self.nonzero_coefficients,
            "dropped_small_coefficients": self.dropped_small,
            "padding": self.padding,
            "lane_lengths": self.lane_lengths,
            "pipeline_overhead": PIPELINE_OVERHEAD,
            "cycles_predicted": self.clocks_predicted,
            "outputs_ready_cycle": self.outputs_ready_clock,
            "lane_files": [f"prog_lane{n}.memh" for n in range(self.lanes)],
        }

    def write(self, out_dir: Path | str) -> list[Path]:
        """Write ``prog_lane<n>.memh`` (full depth) and ``program.json`` into out_dir."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        written = []
        for lane in range(self.lanes):
            path = out_dir / f"prog_lane{lane}.memh"
            write_memh(path, self.lane_words(lane), self.layout.instruction_bits,
                       self.layout.prog_depth, f"{self.name}: program of lane {lane}")
            written.append(path)
        desc = out_dir / "program.json"
        desc.write_text(json.dumps(self.describe(), indent=1) + "\n")
        written.append(desc)
        return written


def read_program_image(path: Path | str, layout: EngineLayout = DEFAULT_LAYOUT) -> list[Instruction]:
    """Read one lane image back (FormatError unless it is exactly prog_depth words of the width)."""
    words = read_memh(path, layout.instruction_bits, layout.prog_depth, f"program image {path}")
    out = []
    for w in words:
        ins = Instruction.decode(w & ((1 << layout.instruction_bits) - 1), layout)
        out.append(ins)
        if ins.stop:
            break
    return out


def _names(names: Sequence[str] | None, n: int, prefix: str) -> list[str]:
    if names is None:
        return [f"{prefix}{i}" for i in range(n)]
    names = [str(s) for s in names]
    if len(names) != n:
        raise FormatError(f"{len(names)} {prefix} names given for {n} {prefix}s")
    return names


def _check_shapes(A, B, C, D, name: str) -> tuple[np.ndarray, ...]:
    mats = []
    for label, m in (("A", A), ("B", B), ("C", C), ("D", D)):
        arr = np.asarray(m, dtype=float)
        if arr.ndim != 2:
            raise FormatError(f"{name}: {label} must be a 2-D matrix, got shape {arr.shape}")
        mats.append(arr)
    A, B, C, D = mats
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    want = {"A": (n, n), "B": (n, m), "C": (p, n), "D": (p, m)}
    for label, arr in zip("ABCD", mats):
        if arr.shape != want[label]:
            raise FormatError(f"{name}: {label} is {arr.shape[0]}x{arr.shape[1]}, expected "
                              f"{want[label][0]}x{want[label][1]} (A n x n, B n x m, C p x n, D p x m)")
    return A, B, C, D


def _assign_lanes(rows: list[_Row], lanes: int) -> list[list[_Row]]:
    """Longest-first onto the least loaded lane: outputs first, then states (each lane keeps
    its output rows before its state rows)."""
    loads = [0] * lanes
    out: list[list[_Row]] = [[] for _ in range(lanes)]
    for group in ([r for r in rows if r.is_output], [r for r in rows if not r.is_output]):
        # stable: equal lengths keep their row order, so the result is deterministic
        for r in sorted(group, key=lambda r: -len(r.terms)):
            lane = min(range(lanes), key=lambda n: (loads[n], n))
            out[lane].append(r)
            loads[lane] += len(r.terms)
    return out


def _instructions(rows: list[_Row]) -> list[Instruction]:
    ins = []
    for r in rows:
        for n, (src, coef) in enumerate(r.terms):
            ins.append(Instruction(coef, src, r.destination, row_end=(n == len(r.terms) - 1)))
    return ins


def _pad_collisions(lanes: list[list[Instruction]]) -> int:
    """Delay row ends so that no two lanes write back in the same clock; returns no-ops added.

    At each clock where several lanes end a row, the lane with the most instructions left keeps
    it (padding it would lengthen the run most), the others get a no-op before that row end.
    """
    padding = 0
    t = 0
    while True:
        ending = [n for n, ins in enumerate(lanes) if t < len(ins) and ins[t].row_end]
        if not any(t < len(ins) for ins in lanes):
            return padding
        if len(ending) > 1:
            keep = max(ending, key=lambda n: (len(lanes[n]) - t, -n))
            for n in ending:
                if n != keep:
                    d = lanes[n][t].destination
                    lanes[n].insert(t, Instruction(0, 0, d, row_end=False))
                    padding += 1
        t += 1


def compile_state_space(A, B, C, D, lanes: int, name: str, *,
                        layout: EngineLayout = DEFAULT_LAYOUT,
                        state_names: Sequence[str] | None = None,
                        input_names: Sequence[str] | None = None,
                        output_names: Sequence[str] | None = None) -> Program:
    """Compile ``x[k+1] = A x + B u, y = C x + D u`` (float, per-unit) for ``lanes`` MAC lanes.

    Raises FormatError when a coefficient is outside Q5.22 (28-bit), when the system does not fit
    the address map (states <= 2**index_bits, inputs and outputs <= 2**(index_bits-1) each) or a
    lane's program does not fit the program RAM (prog_depth words).
    """
    if lanes not in (1, 2, 4):
        raise FormatError(f"{name}: lanes must be 1, 2 or 4, got {lanes}")
    A, B, C, D = _check_shapes(A, B, C, D, name)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if n > layout.max_states:
        raise FormatError(f"{name}: {n} states exceed the engine's {layout.max_states} "
                          f"(raise INDEX_BITS of mac_engine and the layout)")
    if m > layout.max_io or p > layout.max_io:
        raise FormatError(f"{name}: {m} inputs / {p} outputs exceed the engine's {layout.max_io} each "
                          f"(raise INDEX_BITS of mac_engine and the layout)")
    q = {label: quantise(mat, Q_COEFFICIENT, f"{name}: coefficient {label}")
         for label, mat in zip("ABCD", (A, B, C, D))}
    dropped = int(sum(np.count_nonzero((mat != 0) & (q[label] == 0))
                      for label, mat in zip("ABCD", (A, B, C, D))))
    s_names = _names(state_names, n, "state")
    i_names = _names(input_names, m, "input")
    o_names = _names(output_names, p, "output")

    def row(dest: int, left: np.ndarray, right: np.ndarray, is_output: bool, label: str) -> _Row:
        terms = [(layout.state_address(int(j)), int(left[j])) for j in np.flatnonzero(left)]
        terms += [(layout.input_address(int(j)), int(right[j])) for j in np.flatnonzero(right)]
        return _Row(dest, terms, is_output, label)

    rows = [row(layout.output_address(i), q["C"][i], q["D"][i], True, o_names[i]) for i in range(p)]
    rows += [row(layout.state_address(i), q["A"][i], q["B"][i], False, s_names[i]) for i in range(n)]
    nonzeros = sum(len(r.terms) for r in rows)
    zero_rows = 0
    for r in rows:
        if not r.terms:   # the destination must still be written (with 0): one coefficient-0 term
            r.terms = [(0, 0)]
            zero_rows += 1

    per_lane = [_instructions(rs) for rs in _assign_lanes(rows, lanes)]
    padding = _pad_collisions(per_lane) if lanes > 1 else 0
    for ins in per_lane:
        if not ins:
            ins.append(Instruction(0, 0, 0, row_end=False))   # an empty lane: one no-op
    per_lane = [ins[:-1] + [Instruction(ins[-1].coefficient, ins[-1].source, ins[-1].destination,
                                        ins[-1].row_end, stop=True)] for ins in per_lane]
    for lane, ins in enumerate(per_lane):
        if len(ins) > layout.prog_depth:
            raise FormatError(f"{name}: lane {lane} needs {len(ins)} instructions but its program RAM "
                              f"holds {layout.prog_depth}; use more lanes or a deeper PROG_DEPTH")
    return Program(name=name, layout=layout, lanes=lanes, state_names=s_names, input_names=i_names,
                   output_names=o_names, instructions=per_lane, nonzero_coefficients=nonzeros,
                   zero_rows=zero_rows, padding=padding, dropped_small=dropped, coefficients=q)


# ---- the plant emulator (python -m gen build) ----------------------------------------------------

def _matrix(emu: dict, key: str, path: Path) -> np.ndarray:
    if key not in emu:
        raise ConfigError(path, f"emulator.{key}", "missing matrix (gen statespace writes it)")
    value = emu[key]
    if not isinstance(value, list) or not all(isinstance(r, list) for r in value):
        raise ConfigError(path, f"emulator.{key}", "must be a list of rows")
    lengths = {len(r) for r in value}
    if len(lengths) > 1:
        raise ConfigError(path, f"emulator.{key}", f"rows of different lengths {sorted(lengths)}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(path, f"emulator.{key}", "entries must be numbers") from None
    if arr.size == 0:
        arr = arr.reshape(len(value), 0)
    return arr


def load_emulator(plant_json: Path) -> tuple[dict, float]:
    """The ``emulator`` system of plant.json (discrete, per-unit) and its sample time ``ts_s``."""
    try:
        data = json.loads(Path(plant_json).read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(plant_json, "<syntax>", f"not valid JSON: {exc}") from None
    if "emulator" not in data or not isinstance(data["emulator"], dict):
        raise ConfigError(plant_json, "emulator", "missing object (gen statespace writes it)")
    emu = data["emulator"]
    out = {k: _matrix(emu, k, plant_json) for k in "ABCD"}
    for key in ("states", "inputs", "outputs"):
        names = emu.get(key)
        if not isinstance(names, list) or not all(isinstance(s, str) for s in names):
            raise ConfigError(plant_json, f"emulator.{key}", "must be a list of names")
        out[key] = names
    ts = data.get("ts_s")
    if isinstance(ts, bool) or not isinstance(ts, (int, float)) or not ts > 0:
        raise ConfigError(plant_json, "ts_s", f"must be a positive sample time in s, got {ts!r}")
    return out, float(ts)


def compile_plant_emulator(plant_json: Path, lanes: int,
                           layout: EngineLayout = DEFAULT_LAYOUT) -> Program:
    emu, _ = load_emulator(plant_json)
    try:
        return compile_state_space(emu["A"], emu["B"], emu["C"], emu["D"], lanes, "plant_emulator",
                                   layout=layout, state_names=emu["states"],
                                   input_names=emu["inputs"], output_names=emu["outputs"])
    except FormatError as exc:
        # one line from `python -m gen build`, naming the file that holds the bad system
        raise ConfigError(plant_json, "emulator", str(exc)) from None


def write_artefacts(out_dir: Path, config_dir: Path) -> list[Path]:
    """Plant-emulator programs for 1, 2 and 4 lanes from out_dir/plant.json ([] without it)."""
    del config_dir  # the plant emulator is compiled from the generated model, not from a config
    plant_json = Path(out_dir) / "plant.json"
    if not plant_json.is_file():
        return []
    written: list[Path] = []
    for lanes in PLANT_LANES:
        program = compile_plant_emulator(plant_json, lanes)
        written += program.write(Path(out_dir) / "plant_emulator" / f"lanes{lanes}")
    return written
