"""The hardware contract (config/hardware.toml): clock, sample, axes, word formats, MAC engine.

The one source of the facts the HDL, the generator, CMake and the C++ host share. The generator
imports ``CONTRACT``; ``python -m gen contract --out DIR`` (CMake runs it at configure time) writes

    DIR/amb_contract.h       the C++ header (namespace amb::contract), included as "amb_contract.h"
    DIR/amb_contract.cmake   the CMake variables AMB_CONTRACT_<NAME>
    DIR/amb_pkg.sv           the SystemVerilog package amb_pkg

The HDL takes its parameter defaults and widths from ``amb_pkg``. Its copy in the repository,
hdl/amb_pkg.sv, is this generator's output, kept there so that hdl/ stands alone for any HDL tool;
configure fails when it is not what config/hardware.toml gives (``python -m gen contract --hdl hdl``
writes it again).

>>> CONTRACT.instruction_bits, CONTRACT.pipeline_overhead, CONTRACT.ts_s
(46, 10, 5e-05)
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from gen.cli_args import PathArg, output_folder

from gen.config import CONFIG_DIR, ConfigError, Table, load_toml

CONTRACT_PATH = CONFIG_DIR / "hardware.toml"


@dataclass(frozen=True)
class Contract:
    clock_hz: int
    sample_clocks: int
    axes: int
    variable_bits: int
    coefficient_bits: int
    fraction_bits: int
    index_bits: int
    controller_program_depth: int
    plant_program_depth: int
    operand_read_delay: int
    accumulate_delay: int
    write_back_delay: int

    @property
    def ts_s(self) -> float:
        """The sample period Ts in s."""
        return self.sample_clocks / self.clock_hz

    @property
    def address_bits(self) -> int:
        """A logical variable address: one bank bit over the index."""
        return self.index_bits + 1

    @property
    def instruction_bits(self) -> int:
        """coefficient, source and destination address, row_end, stop (hdl/mac_engine.sv)."""
        return self.coefficient_bits + 2 * self.address_bits + 2

    def controller_lane_depth(self, lanes: int) -> int:
        """Words of one controller program bank in each lane: the bank's words are shared by the lanes.

        >>> CONTRACT.controller_lane_depth(1), CONTRACT.controller_lane_depth(4)
        (4096, 1024)
        """
        if lanes < 1 or self.controller_program_depth % lanes:
            raise ValueError(f"{lanes} lanes do not share a program bank of {self.controller_program_depth} words")
        return self.controller_program_depth // lanes

    @property
    def pipeline_overhead(self) -> int:
        """Clocks of an engine run minus the length of its longest lane when that ends with a row_end."""
        return self.write_back_delay - 1

    @property
    def load_clocks(self) -> int:
        """Clocks from the tick to the engine's start: one input word (x_m, then x_ref) a clock."""
        return 2 * self.axes


def _power_of_two(t: Table, key: str, lo: int, hi: int) -> int:
    value = t.integer(key, lo=lo, hi=hi)
    if value & (value - 1):
        raise ConfigError(t.path, t.field(key), f"must be a power of two (a block-RAM depth), got {value}")
    return value


def load_contract(path: Path | str = CONTRACT_PATH) -> Contract:
    """Read config/hardware.toml; ConfigError (one line, naming the field) on bad input."""
    root = Table(load_toml(path), path).only_known(("time_base", "axes", "formats", "mac_engine"))
    tb = root.table("time_base").only_known(("clock_hz", "sample_clocks"))
    ax = root.table("axes").only_known(("axes",))
    fm = root.table("formats").only_known(("variable_bits", "coefficient_bits", "fraction_bits"))
    me = root.table("mac_engine").only_known(("index_bits", "controller_program_depth", "plant_program_depth",
                                              "operand_read_delay", "accumulate_delay", "write_back_delay"))
    c = Contract(
        clock_hz=tb.integer("clock_hz", lo=1, hi=10**10),
        sample_clocks=tb.integer("sample_clocks", lo=1, hi=1 << 24),
        axes=ax.integer("axes", lo=1, hi=16),
        variable_bits=fm.integer("variable_bits", lo=2, hi=32),
        coefficient_bits=fm.integer("coefficient_bits", lo=2, hi=32),
        fraction_bits=fm.integer("fraction_bits", lo=0, hi=31),
        index_bits=me.integer("index_bits", lo=4, hi=12),
        controller_program_depth=_power_of_two(me, "controller_program_depth", 64, 65536),
        plant_program_depth=_power_of_two(me, "plant_program_depth", 16, 65536),
        operand_read_delay=me.integer("operand_read_delay", lo=0, hi=64),
        accumulate_delay=me.integer("accumulate_delay", lo=0, hi=64),
        write_back_delay=me.integer("write_back_delay", lo=1, hi=64))
    if c.fraction_bits >= c.variable_bits:
        raise ConfigError(path, "formats.fraction_bits", f"{c.fraction_bits} leaves no integer bit of the "
                          f"{c.variable_bits}-bit variable")
    if not c.operand_read_delay < c.accumulate_delay < c.write_back_delay:
        raise ConfigError(path, "mac_engine", "the lane pipeline reads, accumulates, then writes back: "
                          "operand_read_delay < accumulate_delay < write_back_delay")
    if c.instruction_bits > 64:
        raise ConfigError(path, "mac_engine.index_bits", f"instructions of {c.instruction_bits} bits do not "
                          f"fit the host's 64-bit words")
    return c


CONTRACT = load_contract()



# (name, value, what): every fact the C++ header and the CMake variables carry, the derived ones
# included so that no user computes them again.
def facts(c: Contract = CONTRACT) -> list[tuple[str, int, str]]:
    return [
        ("CLOCK_HZ", c.clock_hz, "the FPGA clock, Hz"),
        ("SAMPLE_CLOCKS", c.sample_clocks, "clocks of one sample: Ts = SAMPLE_CLOCKS / CLOCK_HZ"),
        ("AXES", c.axes, "bearing axes = sensor axes = DAC and ADC channels"),
        ("VARIABLE_BITS", c.variable_bits, "variables (ADC, DAC, references, states), Table IV"),
        ("COEFFICIENT_BITS", c.coefficient_bits, "MAC coefficients, Table IV"),
        ("FRACTION_BITS", c.fraction_bits, "fractional bits of variables and coefficients"),
        ("INDEX_BITS", c.index_bits, "variable index of the MAC engine"),
        ("ADDRESS_BITS", c.address_bits, "logical variable address: bank bit + index"),
        ("INSTRUCTION_BITS", c.instruction_bits, "one MAC instruction word"),
        ("CONTROLLER_PROGRAM_DEPTH", c.controller_program_depth, "words of one controller program bank, shared by the lanes"),
        ("PLANT_PROGRAM_DEPTH", c.plant_program_depth, "words of the plant emulator's program a lane"),
        ("OPERAND_READ_DELAY", c.operand_read_delay, "instruction n reads its operand at edge n + this"),
        ("ACCUMULATE_DELAY", c.accumulate_delay, "instruction n enters the accumulator at edge n + this"),
        ("WRITE_BACK_DELAY", c.write_back_delay, "a row_end instruction n is written back at edge n + this"),
        ("PIPELINE_OVERHEAD", c.pipeline_overhead, "run clocks minus the longest lane (ending in a row_end)"),
        ("LOAD_CLOCKS", c.load_clocks, "clocks from the tick to the engine's start (input words)"),
    ]


HEADER = "generated by `python -m gen contract` from config/hardware.toml: edit that file, not this one"


def _camel(name: str) -> str:
    return "k" + "".join(part.capitalize() for part in name.lower().split("_"))


def cpp_header(c: Contract = CONTRACT) -> str:
    lines = [f"// {HEADER}.", "#pragma once", "#include <cstdint>", "", "namespace amb::contract {", ""]
    for name, value, what in facts(c):
        kind = "uint64_t" if name in ("CLOCK_HZ", "SAMPLE_CLOCKS") else "int"
        lines.append(f"inline constexpr {kind} {_camel(name)} = {value};  // {what}")
    lines += ["", "// Words of one controller program bank in each of `lanes` lanes (PROG_DEPTH of amb_controller).",
              "constexpr int controller_lane_depth(int lanes) { return kControllerProgramDepth / lanes; }",
              "", "}  // namespace amb::contract", ""]
    return "\n".join(lines)


# The HDL has no use for the clock in Hz (it counts clocks); every other fact goes into the package.
SV_FACTS_LEFT_OUT = ("CLOCK_HZ",)


def sv_package(c: Contract = CONTRACT) -> str:
    """hdl/amb_pkg.sv: the contract as SystemVerilog constants (lowRISC style: UpperCamelCase)."""
    lines = [f"// {HEADER}.", "// The hardware contract (docs/architecture.md): every HDL block takes these numbers from here.",
             "package amb_pkg;", ""]
    for name, value, what in facts(c):
        if name not in SV_FACTS_LEFT_OUT:
            lines.append(f"  localparam int {_camel(name)[1:]} = {value};  // {what}")
    lines += ["", "endpackage", ""]
    return "\n".join(lines)


def cmake_variables(c: Contract = CONTRACT) -> str:
    lines = [f"# {HEADER}."]
    lines += [f"set(AMB_CONTRACT_{name} {value})  # {what}" for name, value, what in facts(c)]
    return "\n".join(lines) + "\n"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=PathArg("in"), default=CONTRACT_PATH,
                   help="the contract to read (default: config/hardware.toml)")
    p.add_argument("--out", type=PathArg("out", folder=True), help="write amb_contract.h, amb_contract.cmake and amb_pkg.sv here")
    p.add_argument("--hdl", type=PathArg("out", folder=True), help="write the HDL's copy of the package, amb_pkg.sv, into this folder "
                   "(the repository's is hdl/)")


def _write_if_changed(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def run(args) -> int:
    c = load_contract(args.config)
    if args.out:
        problem = output_folder(args.out)
        if problem:
            raise ConfigError(args.out, "--out", problem)
        _write_if_changed(args.out / "amb_contract.h", cpp_header(c))     # unchanged: nothing recompiles
        _write_if_changed(args.out / "amb_contract.cmake", cmake_variables(c))
        _write_if_changed(args.out / "amb_pkg.sv", sv_package(c))
    if args.hdl:
        if not args.hdl.is_dir():
            raise ConfigError(args.hdl, "<folder>", "is not a folder (give the HDL folder, e.g. --hdl hdl)")
        _write_if_changed(args.hdl / "amb_pkg.sv", sv_package(c))
    if not (args.out or args.hdl):
        for name, value, what in facts(c):
            print(f"{name:26s} {value:>10d}  {what}")
    return 0
