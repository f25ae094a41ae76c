"""gen/emit.py: the MAC-program compiler (instruction words, sparsity, row order, lane balance,
write-back scheduling, integer model) and its refusals of bad input."""
from __future__ import annotations

import doctest
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gen.emit
from gen.config import ConfigError
from gen.emit import (ACCUMULATE_DELAY, DEFAULT_LAYOUT, PIPELINE_OVERHEAD, WRITE_BACK_DELAY, EngineLayout, Instruction,
                      compile_state_space, read_program_image, round_saturate, write_artefacts)
from gen.fixedpoint import Q_COEFFICIENT, FormatError, write_memh

ROOT = Path(__file__).resolve().parents[2]
LSB = 2.0 ** -22


def random_system(rng, n=16, m=3, p=3, density=0.3, scale=0.5):
    def sp(shape):
        return rng.uniform(-scale, scale, shape) * (rng.random(shape) < density)
    return sp((n, n)), sp((n, m)), sp((p, n)), sp((p, m))


def q(a):
    return np.round(np.asarray(a) * 2 ** 22).astype(np.int64)


@pytest.mark.unit
def test_doctests():
    result = doctest.testmod(gen.emit)
    assert result.attempted >= 5 and result.failed == 0


@pytest.mark.unit
def test_instruction_word_layout_and_round_trip():
    lay = DEFAULT_LAYOUT
    assert lay.instruction_bits == 46
    ins = Instruction(coefficient=-1, source=0x85, destination=0xC3, row_end=True, stop=False)
    w = ins.word()
    assert w & ((1 << 28) - 1) == (1 << 28) - 1          # [27:0] coefficient, two's complement
    assert (w >> 28) & 0xFF == 0x85                        # [35:28] source
    assert (w >> 36) & 0xFF == 0xC3                        # [43:36] destination
    assert (w >> 44) & 1 == 1 and (w >> 45) & 1 == 0       # row_end, stop
    rng = np.random.default_rng(1)
    for word in rng.integers(0, 1 << 46, 200, dtype=np.int64):
        assert Instruction.decode(int(word)).word() == int(word)
    with pytest.raises(FormatError, match="does not fit 28 bits"):
        Instruction(coefficient=1 << 27, source=0, destination=0).word()


@pytest.mark.unit
def test_round_half_up_and_saturation_match_fixed_point_h():
    half = 1 << 21
    assert round_saturate(half) == (1, False)         # +0.5 LSB rounds up
    assert round_saturate(-half) == (0, False)        # -0.5 LSB rounds up, towards +inf
    assert round_saturate(half - 1) == (0, False)
    assert round_saturate(-half - 1) == (-1, False)
    assert round_saturate(((1 << 23) - 1) << 22) == ((1 << 23) - 1, False)
    assert round_saturate((1 << 23) << 22) == ((1 << 23) - 1, True)
    assert round_saturate(-(1 << 23) << 22) == (-(1 << 23), False)
    assert round_saturate((-(1 << 23) << 22) - half - 1) == (-(1 << 23), True)


@pytest.mark.unit
@pytest.mark.parametrize("lanes", [1, 2, 4])
def test_program_is_sparse_outputs_first_balanced_and_collision_free(lanes):
    rng = np.random.default_rng(10 + lanes)
    A, B, C, D = random_system(rng, n=30, m=4, p=5)
    prog = compile_state_space(A, B, C, D, lanes, "t")
    nnz = sum(int(np.count_nonzero(q(M))) for M in (A, B, C, D))
    assert prog.nonzero_coefficients == nnz
    macs = [i for ins in prog.instructions for i in ins if i.coefficient != 0]
    assert len(macs) == nnz                                  # every non-zero runs once, no zero runs
    total = sum(prog.lane_lengths)
    assert total == nnz + prog.padding + prog.zero_rows + sum(1 for ins in prog.instructions
                                                               if len(ins) == 1 and not ins[0].row_end)
    # each lane: output rows before state rows
    for ins in prog.instructions:
        kinds = [i.destination >= 0xC0 for i in ins if i.row_end]
        assert kinds == sorted(kinds, reverse=True)
    # balanced: no lane longer than the ideal share plus the longest row (row granularity) and padding
    longest_row = max(int(np.count_nonzero(q(np.hstack([M, N]))[r])) for M, N in ((A, B), (C, D))
                      for r in range(M.shape[0]))
    assert max(prog.lane_lengths) <= math.ceil(total / lanes) + longest_row
    # one write-back per clock: the engine has one write port
    edges = [n for ins in prog.instructions for n, i in enumerate(ins) if i.row_end]
    assert len(edges) == len(set(edges))
    # every lane ends with stop, and nothing else has it
    for ins in prog.instructions:
        assert ins[-1].stop and not any(i.stop for i in ins[:-1])
    # timing: the longest lane + pipeline overhead
    ends = [max([len(ins) - 1 + ACCUMULATE_DELAY] +
                [n + WRITE_BACK_DELAY for n, i in enumerate(ins) if i.row_end])
            for ins in prog.instructions]
    assert prog.clocks_predicted == max(ends)
    out_edges = [n + WRITE_BACK_DELAY for ins in prog.instructions for n, i in enumerate(ins)
                 if i.row_end and i.destination >= 0xC0]
    assert prog.outputs_ready_clock == max(out_edges)
    assert prog.outputs_ready_clock < prog.clocks_predicted


@pytest.mark.unit
def test_one_lane_takes_nonzeros_plus_overhead():
    rng = np.random.default_rng(3)
    A, B, C, D = random_system(rng, n=20)
    prog = compile_state_space(A, B, C, D, 1, "t")
    assert prog.padding == 0
    assert prog.clocks_predicted == prog.nonzero_coefficients + PIPELINE_OVERHEAD


@pytest.mark.unit
@pytest.mark.parametrize("lanes", [1, 2, 4])
def test_integer_model_is_the_quantised_matrices_rounded_and_saturated(lanes):
    rng = np.random.default_rng(20 + lanes)
    A, B, C, D = random_system(rng, n=12, m=3, p=4, density=0.5, scale=1.5)
    prog = compile_state_space(A, B, C, D, lanes, "t")
    Aq, Bq, Cq, Dq = (q(M) for M in (A, B, C, D))
    sat_seen = 0
    for _ in range(30):
        x = rng.integers(-(1 << 23), 1 << 23, 12)
        u = rng.integers(-(1 << 23), 1 << 23, 3)
        x1, y, sat = prog.step(x.tolist(), u.tolist())
        exact_x = [int(v) for v in (Aq.astype(object) @ x.astype(object) + Bq.astype(object) @ u.astype(object))]
        exact_y = [int(v) for v in (Cq.astype(object) @ x.astype(object) + Dq.astype(object) @ u.astype(object))]
        want = [round_saturate(v) for v in exact_y + exact_x]
        assert y + x1 == [w for w, _ in want]
        assert sat == sum(s for _, s in want)
        sat_seen += sat
    assert sat_seen > 0   # the scale makes some rows saturate: both paths are exercised


@pytest.mark.unit
def test_fixed_point_step_is_close_to_float():
    rng = np.random.default_rng(5)
    A, B, C, D = random_system(rng, n=20, m=4, p=4, scale=0.2)
    prog = compile_state_space(A, B, C, D, 2, "t")
    x = rng.uniform(-1, 1, 20)
    u = rng.uniform(-1, 1, 4)
    x1, y, sat = prog.step(q(x).tolist(), q(u).tolist())
    assert sat == 0
    # bound: 0.5 LSB rounding + 0.5 LSB per coefficient * |variable| + variable quantisation
    bound_x = LSB * (0.5 + 0.5 * (np.abs(x).sum() + np.abs(u).sum()) + 0.5 * (np.abs(A).sum(1) + np.abs(B).sum(1)))
    assert np.all(np.abs(np.array(x1) * LSB - (A @ x + B @ u)) <= bound_x + 1e-15)
    bound_y = LSB * (0.5 + 0.5 * (np.abs(x).sum() + np.abs(u).sum()) + 0.5 * (np.abs(C).sum(1) + np.abs(D).sum(1)))
    assert np.all(np.abs(np.array(y) * LSB - (C @ x + D @ u)) <= bound_y + 1e-15)


@pytest.mark.unit
def test_zero_rows_small_systems_and_empty_lanes():
    prog = compile_state_space(np.zeros((2, 2)), np.zeros((2, 0)), np.zeros((1, 2)), np.zeros((1, 0)), 4, "z")
    assert prog.nonzero_coefficients == 0 and prog.zero_rows == 3
    x1, y, sat = prog.step([5, -7], [])
    assert x1 == [0, 0] and y == [0] and sat == 0      # zero rows still write their 0
    # three one-term rows on three lanes would all write at clock 5: two are delayed (one write port)
    assert sorted(prog.lane_lengths) == [1, 1, 2, 3] and prog.padding == 3
    empty = [ins for ins in prog.instructions if not any(i.row_end for i in ins)]
    assert len(empty) == 1 and all(len(ins) == 1 and ins[0].stop and ins[0].coefficient == 0 for ins in empty)


@pytest.mark.unit
def test_quantised_to_zero_is_dropped_and_counted():
    A = np.array([[1.0, 0.4 * LSB], [0.0, 0.6 * LSB]])
    prog = compile_state_space(A, np.zeros((2, 1)), np.zeros((0, 2)), np.zeros((0, 1)), 1, "d")
    assert prog.dropped_small == 1 and prog.nonzero_coefficients == 2


@pytest.mark.unit
def test_write_files_full_depth_and_description(tmp_path):
    rng = np.random.default_rng(4)
    A, B, C, D = random_system(rng)
    prog = compile_state_space(A, B, C, D, 2, "demo", state_names=[f"s{i}" for i in range(16)])
    files = prog.write(tmp_path)
    assert sorted(f.name for f in files) == ["prog_lane0.memh", "prog_lane1.memh", "program.json"]
    lines = (tmp_path / "prog_lane0.memh").read_text().splitlines()
    assert len(lines) == DEFAULT_LAYOUT.prog_depth and all(len(s) == 12 for s in lines)
    assert read_program_image(tmp_path / "prog_lane1.memh") == prog.instructions[1]
    desc = json.loads((tmp_path / "program.json").read_text())
    for key in ("rows", "lanes", "cycles_predicted", "nonzero_coefficients", "lane_lengths",
                "pipeline_overhead", "outputs_ready_cycle", "padding", "states", "inputs", "outputs"):
        assert key in desc
    assert desc["states"][3] == "s3" and desc["lanes"] == 2
    assert desc["cycles_predicted"] == prog.clocks_predicted


# ---- bad input ---------------------------------------------------------------------------------

@pytest.mark.unit
def test_coefficient_out_of_format_is_refused_with_its_place():
    A = np.eye(3)
    A[1, 2] = Q_COEFFICIENT.max_value + LSB      # 32.0: one LSB over Q5.22
    with pytest.raises(FormatError) as err:
        compile_state_space(A, np.zeros((3, 1)), np.zeros((1, 3)), np.zeros((1, 1)), 1, "bad")
    msg = str(err.value)
    assert "coefficient A" in msg and "(1, 2)" in msg and "rescale" in msg and "\n" not in msg
    with pytest.raises(FormatError, match="not finite"):
        compile_state_space(np.array([[np.nan]]), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), 1, "nan")


@pytest.mark.unit
def test_program_too_long_for_the_ram_is_refused():
    lay = EngineLayout(prog_depth=64)
    A = np.full((10, 10), 0.01)                 # 100 non-zeros
    with pytest.raises(FormatError, match=r"lane 0 needs 100 instructions but its program RAM holds 64"):
        compile_state_space(A, np.zeros((10, 1)), np.zeros((0, 10)), np.zeros((0, 1)), 1, "long", layout=lay)
    assert max(compile_state_space(A, np.zeros((10, 1)), np.zeros((0, 10)), np.zeros((0, 1)), 2, "ok",
                                   layout=lay).lane_lengths) <= 64


@pytest.mark.unit
def test_wrong_shapes_sizes_and_lanes_are_refused():
    with pytest.raises(FormatError, match="B is 3x1, expected 2x1"):
        compile_state_space(np.eye(2), np.zeros((3, 1)), np.zeros((1, 2)), np.zeros((1, 1)), 1, "s")
    with pytest.raises(FormatError, match="lanes must be 1, 2 or 4"):
        compile_state_space(np.eye(2), np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((1, 1)), 3, "s")
    with pytest.raises(FormatError, match="129 states exceed"):
        compile_state_space(np.eye(129), np.zeros((129, 1)), np.zeros((1, 129)), np.zeros((1, 1)), 1, "s")
    with pytest.raises(FormatError, match="65 inputs"):
        compile_state_space(np.eye(2), np.zeros((2, 65)), np.zeros((1, 2)), np.zeros((1, 65)), 1, "s")


@pytest.mark.unit
def test_program_image_of_the_wrong_size_is_refused(tmp_path):
    bad = tmp_path / "prog_lane0.memh"
    write_memh(bad, [0] * 10, 46, 10, "short image")
    with pytest.raises(FormatError, match="10 words, expected 1024"):
        read_program_image(bad)
    with pytest.raises(FormatError, match="do not fit a RAM of depth 1024"):
        write_memh(tmp_path / "x.memh", [0] * 1025, 46, 1024, "long image")
    wide = tmp_path / "wide.memh"
    wide.write_text("\n".join(["400000000000"] + ["0"] * 1023) + "\n")    # bit 46 set
    with pytest.raises(FormatError, match="does not fit 46 bits"):
        read_program_image(wide)


def plant_json(path: Path, A, B, C, D, replace: dict | None = None):
    emu = {"states": [f"x{i}" for i in range(len(A))], "inputs": [f"u{i}" for i in range(np.shape(B)[1])],
           "outputs": [f"y{i}" for i in range(len(C))],
           "A": np.asarray(A).tolist(), "B": np.asarray(B).tolist(), "C": np.asarray(C).tolist(),
           "D": np.asarray(D).tolist()}
    emu.update(replace or {})
    path.write_text(json.dumps({"ts_s": 5e-5, "emulator": emu}))


@pytest.mark.unit
def test_write_artefacts_compiles_the_plant_for_1_2_4_lanes(tmp_path):
    assert write_artefacts(tmp_path, ROOT / "config") == []      # no plant.json: nothing
    rng = np.random.default_rng(8)
    A, B, C, D = random_system(rng, n=8, m=2, p=2)
    plant_json(tmp_path / "plant.json", A, B, C, D)
    files = write_artefacts(tmp_path, ROOT / "config")
    names = sorted(str(f.relative_to(tmp_path)) for f in files)
    assert "plant_emulator/lanes1/prog_lane0.memh" in names
    assert "plant_emulator/lanes4/prog_lane3.memh" in names
    assert len(names) == 2 + 3 + 5      # memh per lane + program.json, for 1, 2, 4 lanes
    for lanes in (1, 2, 4):
        desc = json.loads((tmp_path / f"plant_emulator/lanes{lanes}/program.json").read_text())
        assert desc["lanes"] == lanes and desc["states"] == [f"x{i}" for i in range(8)]


@pytest.mark.unit
def test_bad_plant_json_stops_gen_build_with_one_line(tmp_path):
    A = np.eye(2) * 40.0                          # outside Q5.22
    plant_json(tmp_path / "plant.json", A, np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((1, 1)))
    with pytest.raises(ConfigError) as err:
        write_artefacts(tmp_path, ROOT / "config")
    assert "plant.json: emulator:" in str(err.value) and "\n" not in str(err.value)
    plant_json(tmp_path / "plant.json", np.eye(2), np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((1, 1)),
               replace={"A": [[1.0, 0.0], [0.0]]})
    with pytest.raises(ConfigError, match="emulator.A: rows of different lengths"):
        write_artefacts(tmp_path, ROOT / "config")
    # through the command line of the generator: one line on stderr, exit code 2
    plant_json(tmp_path / "plant.json", A, np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((1, 1)))
    code = ("import sys; from pathlib import Path; from gen.config import ConfigError; import gen.emit as e\n"
            "try:\n    e.write_artefacts(Path(sys.argv[1]), Path('config'))\n"
            "except ConfigError as exc:\n    print(f'error: {exc}', file=sys.stderr); sys.exit(2)\n")
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path)], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "outside coefficient Q5.22" in proc.stderr
