"""The FMUs of host/fmi checked by FMPy, an independent FMI client (docs/fmi.md).

- FMPy's validation of both model descriptions; every variable described, every Real with a unit;
- fmpy.simulate_fmu of each FMU alone;
- the closed loop of the two FMUs (the script of docs/fmi.md, run as it stands there) against
  hil_bench --scenario disturbance: every ADC and DAC word identical sample by sample, sensor one
  within 1e-9 pu; and the same loop without the DAC write clocks is not the bench's loop;
- the controller FMU alone, fed the ADC words a hil_bench --csv --csv-words run recorded, gives the
  recorded DAC words exactly (pu inputs with 1 lane, metre inputs with 4 lanes);
- bad parameters and steps: fmi2Error with a one-line message; the plant's saved state restores.
"""
from __future__ import annotations

import csv
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
import bench_paths  # noqa: E402  (tests/bench_paths.py)

import fmpy  # noqa: E402
import fmpy.validation  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

AXES = ["a_x", "a_y", "b_x", "b_y"]
TS = 50e-6
LSB = 2.0 ** -22
SENSOR_TOLERANCE_PU = 1e-9
DOCS = ROOT / "docs" / "fmi.md"
MARKER = "<!-- fmi-closed-loop"


def gate(name: str, target: str, ours: str, margin: str) -> None:
    print(f"GATE {name}: target {target} | ours {ours} | margin {margin}")


def fmu_path(name: str) -> Path:
    path = Path(os.environ.get("AMB_FMU_DIR", ROOT / "build" / "fmu")) / f"{name}.fmu"
    if not path.is_file():
        pytest.fail(f"no {path}: cmake --build build --target fmu")
    return path


@pytest.fixture(scope="module")
def fmu_dir() -> Path:
    fmu_path("amb_controller")
    return fmu_path("amb_plant").parent


_UNZIPPED: dict[str, str] = {}


@pytest.fixture(scope="module", autouse=True)
def unzip_folder(tmp_path_factory):
    """Each FMU unzipped once into pytest's temporary folder (fmpy.extract alone leaves folders in /tmp)."""
    _UNZIPPED["folder"] = str(tmp_path_factory.mktemp("fmu"))
    yield
    _UNZIPPED.clear()


def unzipped(name: str) -> str:
    if name not in _UNZIPPED:
        _UNZIPPED[name] = extract(str(fmu_path(name)), f"{_UNZIPPED['folder']}/{name}")
    return _UNZIPPED[name]


def started(name: str, instance: str, init=None) -> tuple[FMU2Slave, dict[str, int]]:
    """An instance of FMU `name` initialised at t = 0, and its value references; init(fmu, vr) sets
    parameters in initialisation mode."""
    md = read_model_description(str(fmu_path(name)))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped(name), modelIdentifier=name, instanceName=instance)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    if init:
        init(fmu, vr)
    fmu.exitInitializationMode()
    return fmu, vr


def stopped(fmu: FMU2Slave) -> None:
    fmu.terminate()
    fmu.freeInstance()


def read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or len(rows) < 2:
        pytest.fail(f"{path}: no rows")
    return rows[0], rows[1:]


def run_bench(name: str, args: list[str]) -> tuple[dict, list[str], list[list[str]]]:
    """hil_bench ARGS with the word columns (--csv-words): report, CSV header and rows."""
    out = bench_paths.report_dir("fmi")
    report, table = out / f"{name}.json", out / f"{name}.csv"
    result = subprocess.run([str(bench_paths.hil_bench()), *args, "--report", str(report), "--csv", str(table),
                             "--csv-words"], capture_output=True, text=True, timeout=240)
    if result.returncode != 0:
        pytest.fail(f"hil_bench {' '.join(args)} failed ({result.returncode}): {result.stderr.strip()}")
    header, rows = read_csv(table)
    for column in ["sensor_position_pu[0]"] + [f"{n}[{j}]" for n in ("adc_word", "dac_word") for j in range(4)]:
        if column not in header:
            pytest.fail(f"{table}: no column {column} (hil_bench --csv-words)")
    return json.loads(report.read_text()), header, rows


@pytest.fixture(scope="module")
def bench_run() -> tuple[dict, list[str], list[list[str]]]:
    """hil_bench --scenario disturbance: the reference run."""
    return run_bench("disturbance", ["--scenario", "disturbance"])


@pytest.fixture(scope="module")
def compensated_run() -> tuple[dict, list[str], list[list[str]]]:
    """The same step force under the compensated controller with the quadratic interpolator, 30 ms."""
    return run_bench("compensated_quadratic", ["--scenario", "disturbance", "--controller", "flexible_compensated",
                                               "--compensation", "on", "--interpolator", "quadratic",
                                               "--duration", "0.03"])


def docs_script() -> str:
    text = DOCS.read_text()
    at = text.find(MARKER)
    if at < 0:
        pytest.fail(f"{DOCS}: no {MARKER} marker before the closed-loop script")
    m = re.search(r"```python\n(.*?)```", text[at:], re.S)
    if not m:
        pytest.fail(f"{DOCS}: no python block after the {MARKER} marker")
    return m.group(1)


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    """docs/fmi.md's script, imported as a module."""
    path = tmp_path_factory.mktemp("docs") / "closed_loop.py"
    path.write_text(docs_script())
    spec = importlib.util.spec_from_file_location("fmi_closed_loop", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def columns(header: list[str], rows: list[list[str]], names: list[str], kind=int) -> np.ndarray:
    index = [header.index(n) for n in names]
    return np.array([[kind(r[i]) for i in index] for r in rows])


# ---- the model descriptions --------------------------------------------------------------------

@pytest.mark.parametrize("name", ["amb_controller", "amb_plant"])
def test_fmpy_validates_the_model_description(name):
    path = fmu_path(name)
    problems = fmpy.validation.validate_fmu(str(path))
    md = read_model_description(str(path))
    undescribed = [v.name for v in md.modelVariables if not v.description]
    unitless = [v.name for v in md.modelVariables if v.type == "Real" and not v.unit]
    gate(f"{name} FMPy validation", "no problem", f"{len(problems)} problems, {len(md.modelVariables)} variables, "
         f"{len(undescribed)} undescribed, {len(unitless)} Reals without a unit", "exact")
    assert problems == [], problems
    assert md.fmiVersion == "2.0" and md.coSimulation is not None and md.modelExchange is None
    assert md.coSimulation.modelIdentifier == name
    assert not undescribed and not unitless
    assert md.coSimulation.canGetAndSetFMUstate == (name == "amb_plant")


def test_simulate_fmu_runs_each_alone():
    # The controller alone: centred sensors, no reference: 100 samples, every register written each sample.
    ctrl = fmpy.simulate_fmu(str(fmu_path("amb_controller")), stop_time=0.005, output_interval=TS,
                             output=["samples", "overruns", "dac_missing", "adc_to_dac_clocks", "current_a_x_pu"])
    assert ctrl["samples"][-1] == 100 and ctrl["overruns"][-1] == 0 and ctrl["dac_missing"][-1] == 0
    latency = int(ctrl["adc_to_dac_clocks"][-1])
    assert 0 < latency < 5000
    # The plant alone: at rest, with the bench's noise, no current command.
    plant = fmpy.simulate_fmu(str(fmu_path("amb_plant")), stop_time=0.005, output_interval=TS,
                              output=["sensor_a_x_pu", "sensor_a_x_filtered_pu", "bearing_a_x_m", "coil_current_a_x_a"])
    assert len(plant) == 101 and all(np.all(np.isfinite(plant[n])) for n in plant.dtype.names)
    # The full plant (every FE bending mode below 10 kHz), chosen by its parameter.
    full = fmpy.simulate_fmu(str(fmu_path("amb_plant")), stop_time=0.001, output_interval=TS,
                             start_values={"plant_model": "full"}, output=["sensor_a_x_filtered_pu"])
    assert len(full) == 21 and np.all(np.isfinite(full["sensor_a_x_filtered_pu"]))
    assert not np.array_equal(full["sensor_a_x_filtered_pu"], plant["sensor_a_x_filtered_pu"][:21]), \
        "the full plant has more modes: the same noise moves it otherwise"
    gate("fmpy.simulate_fmu", "both run", f"controller {ctrl['samples'][-1]} samples (ADC-to-DAC {latency} clocks), "
         f"plant {len(plant)} rows", "exact")


# ---- the closed loop against hil_bench ----------------------------------------------------------

def test_closed_loop_of_the_two_fmus_is_hil_bench(loop, fmu_dir, bench_run):
    report, header, rows = bench_run
    ours = np.array(loop.closed_loop(str(fmu_dir), stop_time=report["duration_s"]), dtype=float)
    assert len(ours) == len(rows) == 3001, (len(ours), len(rows))
    names_adc = [f"adc_word[{j}]" for j in range(4)]
    names_dac = [f"dac_word[{j}]" for j in range(4)]
    bench_adc, bench_dac = columns(header, rows, names_adc), columns(header, rows, names_dac)
    bench_s1 = columns(header, rows, ["sensor_position_pu[0]"], float)[:, 0]
    adc_diff = int(np.sum(np.any(ours[:, 2:6].astype(np.int64) != bench_adc, axis=1)))
    dac_diff = int(np.sum(np.any(ours[:, 6:10].astype(np.int64) != bench_dac, axis=1)))
    s1_err = float(np.max(np.abs(ours[:, 1] - bench_s1)))
    peak = float(np.max(np.abs(ours[:, 1])))
    gate("FMU closed loop vs hil_bench --scenario disturbance, DAC words", "identical in every sample",
         f"{dac_diff} of {len(rows)} samples differ", "exact")
    gate("FMU closed loop vs hil_bench, ADC words", "identical in every sample",
         f"{adc_diff} of {len(rows)} samples differ", "exact")
    gate("FMU closed loop vs hil_bench, sensor one", f"<= {SENSOR_TOLERANCE_PU:g} pu", f"{s1_err:.3g} pu "
         f"(peak {peak:.6f} pu at the samples; report's {report['sensor1_peak_pu']:.6f} pu over the plant steps)",
         f"{SENSOR_TOLERANCE_PU - s1_err:.3g} pu")
    assert np.any(bench_dac != 0) and np.any(bench_adc != 0), "an empty run proves nothing"
    assert dac_diff == 0 and adc_diff == 0
    assert s1_err <= SENSOR_TOLERANCE_PU
    assert peak <= report["sensor1_peak_pu"] + SENSOR_TOLERANCE_PU


def test_without_the_write_clocks_it_is_another_loop(loop, fmu_dir, bench_run):
    # The same FMUs with every command applied from the step's start: the words reach the plant
    # 5 us early (the next 5 us boundary after the writes is where the bench applies them): another loop.
    _, header, rows = bench_run
    ours = np.array(loop.closed_loop(str(fmu_dir), stop_time=0.02, write_clocks=False), dtype=float)
    bench_dac = columns(header, rows[:len(ours)], [f"dac_word[{j}]" for j in range(4)])
    differ = np.flatnonzero(np.any(ours[:, 6:10].astype(np.int64) != bench_dac, axis=1))
    gate("FMU loop without write clocks", "differs from hil_bench", f"{len(differ)} of {len(ours)} samples differ, "
         f"first at sample {differ[0] if len(differ) else None}", "exact")
    assert len(differ) > 0


def opened_paths(trace: Path) -> set[str]:
    """The absolute paths in an strace -e trace=%file log (opened, probed or executed)."""
    paths = set()
    for line in trace.read_text(errors="replace").splitlines():
        for m in re.finditer(r'"((?:[^"\\]|\\.)*)"', line):
            if m.group(1).startswith("/"):
                paths.add(m.group(1))
    return paths


def test_docs_script_runs_copied_fmus_and_opens_nothing_outside_them(fmu_dir, bench_run, tmp_path):
    # An FMU must carry all it reads: both copied to a folder of their own, the docs' script run
    # there as a script under strace; no file of the checkout or the build may be touched (the
    # venv's Python and FMPy aside), and the rows are the bench's.
    strace = shutil.which("strace")
    if strace is None:
        pytest.fail("no strace (scripts/setup.sh installs it): it shows what the FMUs open")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for name in ("amb_controller", "amb_plant"):
        shutil.copy(fmu_path(name), elsewhere)
    script, out, trace = elsewhere / "closed_loop.py", elsewhere / "loop.csv", tmp_path / "strace.log"
    script.write_text(docs_script())
    result = subprocess.run([strace, "-f", "-qq", "-s", "4096", "-e", "trace=%file", "-o", str(trace),
                             sys.executable, str(script), str(elsewhere), str(out), "0.01"],
                            capture_output=True, text=True, timeout=120, cwd=elsewhere)
    assert result.returncode == 0, result.stderr
    allowed = [Path(sys.prefix).resolve()]
    forbidden = [ROOT.resolve(), fmu_dir.resolve().parent]
    outside = sorted(p for p in opened_paths(trace)
                     if any(Path(p).is_relative_to(f) for f in forbidden)
                     and not any(Path(p).is_relative_to(a) for a in allowed))
    unzipped = sorted(p for p in opened_paths(trace) if p.endswith("/resources/model/plant.json"))
    gate("copied FMUs: paths of the checkout or the build touched", "none", f"{len(outside)} "
         f"({outside[:3]}); the FMUs read {unzipped}", "exact")
    assert unzipped and not outside, outside
    header, rows = read_csv(out)
    _, bench_header, bench_rows = bench_run
    names = [f"{n}[{j}]" for n in ("adc_word", "dac_word") for j in range(4)]
    assert header[:2] == ["sample", "sensor_position_pu[0]"] and len(rows) == 201
    assert np.array_equal(columns(header, rows, names), columns(bench_header, bench_rows[:201], names))


# ---- the controller alone on a recorded trace ---------------------------------------------------

@pytest.mark.parametrize("run,lanes,unit,variant,interpolator", [
    ("bench_run", 1, "pu", "flexible_balanced", "sum_of_areas"),
    ("bench_run", 4, "m", "flexible_balanced", "sum_of_areas"),
    ("compensated_run", 1, "pu", "flexible_compensated", "quadratic"),
])
def test_controller_on_a_recorded_trace_gives_the_recorded_words(request, run, lanes, unit, variant, interpolator):
    _, header, rows = request.getfixturevalue(run)
    adc = columns(header, rows, [f"adc_word[{j}]" for j in range(4)])
    dac = columns(header, rows, [f"dac_word[{j}]" for j in range(4)])
    md = read_model_description(str(fmu_path("amb_controller")))
    base_m = float(re.search(r"1 pu = ([0-9.]+) um", next(v.description for v in md.modelVariables
                                                          if v.name == "sensor_a_x_pu")).group(1)) * 1e-6
    plant_md = read_model_description(str(fmu_path("amb_plant")))
    assert next(v.description for v in plant_md.modelVariables if v.name == "sensor_a_x_pu").count(
        f"{base_m * 1e6:.3f} um"), "both FMUs state the same air gap"

    def init(fmu, vr):
        fmu.setInteger([vr["lanes"]], [lanes])
        fmu.setString([vr["sensor_unit"], vr["variant"], vr["interpolator"]], [unit, variant, interpolator])
        fmu.setBoolean([vr["compensation"]], [variant == "flexible_compensated"])

    fmu, vr = started("amb_controller", "recorded", init)
    # The metre inputs: the plant FMU's own scaling (word x 2^-22 x the air gap); the controller
    # divides by the air gap it knows exactly, so the words come back.
    plant_base = None
    if unit == "m":
        p, pvr = started("amb_plant", "scale")
        m, pu = p.getReal([pvr["sensor_a_x_m"], pvr["sensor_a_x_pu"]])
        plant_base = m / pu if pu != 0 else None
        stopped(p)
        assert plant_base is not None, "the plant at rest should read a noisy, nonzero ADC value"
    inputs = [vr[f"sensor_{a}_{unit}"] for a in AXES]
    words = [vr[f"dac_word_{a}"] for a in AXES]
    mismatches, first = 0, None
    for k in range(len(rows) - 1):
        values = adc[k] * LSB
        fmu.setReal(inputs, list(values * plant_base) if unit == "m" else list(values))
        fmu.doStep(k * TS, TS)
        got = fmu.getInteger(words)
        if list(got) != list(dac[k + 1]):
            mismatches += 1
            first = k if first is None else first
    stopped(fmu)
    gate(f"controller FMU on the recorded trace ({variant}, {interpolator}, {lanes} lane(s), {unit})",
         "the recorded DAC words, every sample",
         f"{mismatches} of {len(rows) - 1} samples differ (first {first})", "exact")
    assert np.any(dac != 0) and mismatches == 0


# ---- bad input and the saved state ----------------------------------------------------------------

BAD_INPUT = textwrap.dedent("""
    import sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path, what, name, value, step, folder = sys.argv[1:5] + [float(sys.argv[5]), sys.argv[6]]
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path, folder),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bad")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    try:
        if what == "string":
            fmu.setString([vr[name]], [value])
        elif what == "integer":
            fmu.setInteger([vr[name]], [int(value)])
        elif what == "parameter":
            fmu.setReal([vr[name]], [float(value)])
        fmu.exitInitializationMode()
        if what == "real":
            fmu.setReal([vr[name]], [float(value)])
        elif what == "integer input":
            fmu.setInteger([vr[name]], [int(value)])
        fmu.doStep(float(value) if what == "at" else 0.0, step)
    except Exception as e:
        print("RAISED", type(e).__name__, flush=True)
        sys.exit(3)
    print("NO ERROR", flush=True)
""")


# Each: an FMU, how the value is set (string / integer / parameter: a Real parameter, all before
# fmi2ExitInitializationMode; real / integer input: an input after it; at: the value is the
# communication point of the step; none), the variable, the
# value, the step size and what the one error line must say. Empty, negative, huge, non-finite and
# wrong-typed values among them.
@pytest.mark.parametrize("fmu,what,name,value,step,expect", [
    ("amb_controller", "string", "variant", "nope", TS, "variant nope: no such controller"),
    ("amb_controller", "string", "variant", "", TS, "no such controller (choose one of rigid, flexible_balanced"),
    ("amb_controller", "integer", "lanes", "3", TS, "lanes 3: must be 1 or 4"),
    ("amb_controller", "integer", "lanes", "-1", TS, "lanes -1: must be 1 or 4"),
    ("amb_controller", "parameter", "lanes", "4", TS, "lanes is not of the type set"),
    ("amb_controller", "parameter", "design_speed", "4500", TS, "design_speed 4500 rpm"),
    ("amb_controller", "parameter", "design_speed", "nan", TS, "design_speed: must be finite"),
    ("amb_controller", "string", "sensor_unit", "mm", TS, "sensor_unit mm: must be pu or m"),
    ("amb_controller", "string", "interpolator", "cubic", TS, "interpolator cubic: must be sum_of_areas or quadratic"),
    ("amb_controller", "none", "", "", 3e-5, "step size 3e-05 s: must be a whole number of samples"),
    ("amb_controller", "none", "", "", -TS, "step size -5e-05 s: must be finite and >= 0"),
    ("amb_controller", "none", "", "", 1e12, "beyond the 2^62 clocks"),
    ("amb_controller", "at", "", "0.001", TS, "communication point 0.001 s: the controller is at 0 s"),
    ("amb_controller", "real", "sensor_a_x_pu", "2.5", TS, "sensor_a_x_pu: 2.500000 pu is outside the 24-bit Q1.22"),
    ("amb_controller", "real", "reference_b_y_pu", "nan", TS, "reference_b_y_pu: nan pu is outside"),
    ("amb_controller", "string", "variant", "flexible_compensated", TS, "compensation"),
    ("amb_plant", "integer", "step_clocks", "333", TS, "step_clocks 333: must be > 0 and divide"),
    ("amb_plant", "integer", "step_clocks", "0", TS, "step_clocks 0: must be > 0"),
    ("amb_plant", "string", "plant_model", "medium", TS, "plant_model medium: must be reduced or full"),
    ("amb_plant", "string", "step_method", "", TS, "step_method : must be rk4 or transition"),
    ("amb_plant", "parameter", "speed", "inf", TS, "speed: must be finite"),
    ("amb_plant", "none", "", "", 7e-6, "whole number of the plant's 500-clock integration steps"),
    ("amb_plant", "at", "", "-1e-4", TS, "communication point -0.0001 s: must be finite and >= 0"),
    ("amb_plant", "integer", "seed", "-1", TS, "seed -1: must be >= 0"),
    ("amb_plant", "integer input", "current_command_clock_a_x", "5001", TS,
     "current_command_clock_a_x 5001: must be -1 (not written) or 0 .. the step's 5000 clocks"),
    ("amb_plant", "integer input", "current_command_clock_b_x", "-2", TS, "current_command_clock_b_x -2: must be -1"),
    ("amb_plant", "real", "current_command_b_y_pu", "nan", TS, "current_command_b_y_pu"),
    ("amb_plant", "real", "disturbance_x_n", "inf", TS, "disturbance_x_n / _pu: the disturbance force must be finite"),
])
def test_bad_input_is_an_fmi_error_with_one_line(tmp_path, fmu, what, name, value, step, expect):
    script = tmp_path / "bad.py"
    script.write_text(BAD_INPUT)
    result = subprocess.run([sys.executable, str(script), str(fmu_path(fmu)), what, name, value, str(step),
                             str(tmp_path / "unzipped")],
                            capture_output=True, text=True, timeout=60)
    errors = [line for line in result.stdout.splitlines() if line.startswith("[ERROR]")]
    print(f"{fmu} {name or 'step'} {value or step}: {errors}")
    assert result.returncode == 3, result.stdout + result.stderr
    assert len(errors) == 1 and expect in errors[0], errors


def test_compensated_variant_runs_with_compensation_on():
    # The counterpart of the error above: flexible_compensated with the switch on runs.
    res = fmpy.simulate_fmu(str(fmu_path("amb_controller")), stop_time=0.001, output_interval=TS,
                            start_values={"variant": "flexible_compensated", "compensation": True},
                            output=["samples", "dac_missing"])
    assert res["samples"][-1] == 20 and res["dac_missing"][-1] == 0
    # 4 lanes exist with the sum of areas only (as hil_bench --lanes 4): the quadratic one is refused.
    with pytest.raises(fmpy.fmi1.FMICallException, match="fmi2ExitInitializationMode"):
        fmpy.simulate_fmu(str(fmu_path("amb_controller")), stop_time=0.001, output_interval=TS,
                          start_values={"lanes": 4, "interpolator": "quadratic"})


def test_plant_state_restores_the_same_run():
    fmu, vr = started("amb_plant", "s")
    out = [vr[f"sensor_{a}_filtered_pu"] for a in AXES] + [vr[f"bearing_{a}_m"] for a in AXES]
    fmu.setReal([vr["disturbance_x_pu"], vr["current_command_a_x_pu"]], [0.3, 0.05])
    t = 0.0
    for _ in range(20):
        fmu.doStep(t, TS)
        t += TS
    state = fmu.getFMUstate()
    saved_t = t

    def run(t):
        trace = []
        for _ in range(20):
            fmu.doStep(t, TS)
            t += TS
            trace.append(fmu.getReal(out))
        return trace

    first = run(saved_t)
    fmu.setFMUstate(state)
    again = run(saved_t)
    fmu.freeFMUstate(state)
    stopped(fmu)
    assert first == again and first[0] != first[-1]


def test_bench_csv_words_needs_a_csv(tmp_path):
    result = subprocess.run([str(bench_paths.hil_bench()), "--csv-words", "--duration", "0.01"],
                            capture_output=True, text=True, timeout=60)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2 and len(lines) == 1 and "--csv-words" in lines[0] and "--csv FILE" in lines[0], lines
