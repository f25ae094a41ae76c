"""hil_bench's output files and number parsing (docs/guarantees.md, "Outputs" and "Bad input"):
an output path that is a device node, a FIFO or a symbolic link is never replaced (a link is
followed, its target gets the output; a device or FIFO is written through); an empty path, a
folder, a missing folder, the same file twice are refused with one line and exit 2; a write that
fails (a device that is always full) ends the run with exit 2 and one line, and leaves no
temporary file and the old file as it was; integers are parsed as integers with their range.

Every device node, FIFO and link is made in pytest's temporary folder (mknod needs root, as CI
runs; without it those cases are skipped), never under /dev, /proc or the repository. Each run's
working folder is an empty folder of its own, checked to be empty afterwards.
"""
from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
from bench_paths import hil_bench  # noqa: E402
from special_files import device  # noqa: E402

pytestmark = pytest.mark.unit


def run(tmp_path: Path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """hil_bench in an empty working folder of its own (left empty: checked)."""
    cwd = tmp_path / "cwd"
    cwd.mkdir(exist_ok=True)
    before = sorted(os.listdir(cwd))
    r = subprocess.run([str(hil_bench()), *args], capture_output=True, text=True, timeout=timeout, cwd=cwd,
                       env={**os.environ, "LCM_DEFAULT_URL": "memq://"})
    print(f"hil_bench {' '.join(args)} -> exit {r.returncode}: {r.stderr.strip()}")
    assert sorted(os.listdir(cwd)) == before, f"the working folder changed: {os.listdir(cwd)}"
    return r


def one_line(r: subprocess.CompletedProcess, *fragments: str) -> str:
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and lines[0].startswith("hil_bench: error:"), r.stderr
    for f in fragments:
        assert f in lines[0], lines[0]
    return lines[0]


def no_temporary_files(folder: Path) -> None:
    left = [p.name for p in folder.iterdir() if ".tmp" in p.name]
    assert not left, f"temporary files left: {left}"


def is_chr(p: Path) -> bool:
    return stat.S_ISCHR(os.lstat(p).st_mode)


SHORT = ["--duration", "0.01"]


def test_device_node_is_written_through_not_replaced(tmp_path):
    null = device(tmp_path, "null", 3)
    report = tmp_path / "r.json"
    r = run(tmp_path, *SHORT, "--report", str(null), "--csv", str(tmp_path / "c.csv"))
    assert r.returncode == 0, r.stderr
    assert is_chr(null), "the device node became something else"
    r = run(tmp_path, *SHORT, "--csv", str(null), "--report", str(report))
    assert r.returncode == 0 and is_chr(null)
    assert json.loads(report.read_text())["outputs"]["csv_rows"] > 0
    no_temporary_files(tmp_path)


@pytest.mark.parametrize("option", ["--report", "--csv", "--lcm-log"])
def test_failed_write_is_exit_2_and_one_line(tmp_path, option):
    full = device(tmp_path, "full", 7)
    other = ["--report", str(tmp_path / "r.json")] if option != "--report" else []
    r = run(tmp_path, *SHORT, option, str(full), *other)
    line = one_line(r, option)
    assert "No space left" in line or "failed" in line, line
    assert is_chr(full)
    if other:
        rep = json.loads((tmp_path / "r.json").read_text())
        assert rep["status"] == "error" and option in rep["error"]
    no_temporary_files(tmp_path)


def test_failed_run_leaves_the_old_csv_as_it_was(tmp_path):
    """The CSV is opened, then the run fails (an LCM URL that cannot be opened): the old CSV stays
    as it was, and no temporary file is left."""
    old = tmp_path / "old.csv"
    old.write_text("the previous run's CSV\n")
    r = run(tmp_path, *SHORT, "--csv", str(old), "--lcm", "bogus://x")
    one_line(r, "bogus://x")
    assert old.read_text() == "the previous run's CSV\n"
    no_temporary_files(tmp_path)


def read_fifo(path: Path, into: bytearray) -> threading.Thread:
    def drain():
        with open(path, "rb") as f:
            while chunk := f.read(1 << 16):
                into.extend(chunk)
    t = threading.Thread(target=drain, daemon=True)
    t.start()
    return t


@pytest.mark.parametrize("option", ["--report", "--csv", "--lcm-log"])
def test_fifo_is_written_through(tmp_path, option):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    data = bytearray()
    reader = read_fifo(fifo, data)
    report = tmp_path / "r.json"
    other = ["--report", str(report)] if option != "--report" else []
    r = run(tmp_path, *SHORT, option, str(fifo), *other)
    assert r.returncode == 0, r.stderr
    reader.join(30)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode), "the FIFO became something else"
    if option == "--report":
        assert json.loads(data)["status"] == "ok", "one complete report through the FIFO"
    elif option == "--csv":
        rows = json.loads(report.read_text())["outputs"]["csv_rows"]
        assert data.count(b"\n") == rows + 1 and data.endswith(b"\n")
    else:
        assert len(data) > 0
    no_temporary_files(tmp_path)


def test_fifo_refused_where_two_csvs_are_written_or_seeks_needed(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    one_line(run(tmp_path, *SHORT, "--scenario", "compensation", "--csv", str(fifo)), "--csv", "device or FIFO")
    one_line(run(tmp_path, *SHORT, "--trace", str(fifo)), "--trace", "regular file")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


@pytest.mark.parametrize("option", ["--report", "--csv", "--trace"])
def test_link_is_followed_and_kept(tmp_path, option):
    results = tmp_path / "results"
    results.mkdir()
    target = results / "out.file"
    link = tmp_path / "link"
    os.symlink("results/out.file", link)  # relative: resolved from the link's folder, not the cwd
    r = run(tmp_path, *SHORT, option, str(link))
    assert r.returncode == 0, r.stderr
    assert os.path.islink(link) and os.readlink(link) == "results/out.file", "the link was replaced"
    assert target.stat().st_size > 0, "the link's target holds the output"
    if option == "--report":
        assert json.loads(target.read_text())["status"] == "ok"
    no_temporary_files(tmp_path)
    no_temporary_files(results)
    # a link into a folder that does not exist: one line, the link untouched
    os.symlink("nowhere/out.file", tmp_path / "dangling")
    one_line(run(tmp_path, *SHORT, option, str(tmp_path / "dangling")), option, "does not exist")
    assert os.path.islink(tmp_path / "dangling")


def test_existing_regular_file_is_replaced_whole(tmp_path):
    report = tmp_path / "r.json"
    report.write_text("old")
    os.chmod(report, 0o640)
    r = run(tmp_path, *SHORT, "--report", str(report))
    assert r.returncode == 0
    assert json.loads(report.read_text())["status"] == "ok"
    assert stat.S_IMODE(report.stat().st_mode) == 0o640, "the file keeps its mode"


@pytest.mark.parametrize("option", ["--report", "--csv", "--trace", "--lcm-log", "--model", "--scenario",
                                    "--controller", "--design-speed", "--sweep-axes", "--lcm"])
def test_empty_value_is_refused(tmp_path, option):
    line = one_line(run(tmp_path, *SHORT, option, ""), option, "empty")
    assert "see hil_bench --help" in line
    one_line(run(tmp_path, *SHORT, f"{option}="), option)  # CLI11: "1 required ... missing"


def test_unusable_output_paths(tmp_path):
    (tmp_path / "file").write_text("x")
    (tmp_path / "dir").mkdir()
    os.symlink("loop2", tmp_path / "loop1")
    os.symlink("loop1", tmp_path / "loop2")
    cases = [(str(tmp_path / "dir"), "folder"), (str(tmp_path / "dir") + "/", "folder"),
             (str(tmp_path / "missing" / "r.json"), "does not exist"), (str(tmp_path / "file" / "r.json"), "in the way"),
             (str(tmp_path / "loop1"), "links"), (str(tmp_path / ("n" * 300)), "too long")]
    for path, fragment in cases:
        one_line(run(tmp_path, *SHORT, "--report", path), "--report", fragment)
    assert (tmp_path / "file").read_text() == "x"
    no_temporary_files(tmp_path)


def test_two_outputs_on_one_file(tmp_path):
    same = tmp_path / "same"
    os.symlink("x.json", tmp_path / "alias")
    one_line(run(tmp_path, *SHORT, "--report", str(same), "--csv", str(same)), "same file")
    one_line(run(tmp_path, *SHORT, "--report", str(tmp_path / "x.json"), "--csv", str(tmp_path / "alias")),
             "same file")
    one_line(run(tmp_path, *SHORT, "--csv", str(tmp_path / "a.csv"), "--compare-float",
                 "--lcm-log", str(tmp_path / "a.float.csv")), "same file")


def test_listing_writes_no_output_so_refuses_one(tmp_path):
    for flag in ("--list-scenarios", "--help-json"):
        one_line(run(tmp_path, flag, "--report", str(tmp_path / "r.json")), flag, "--report")
    assert not (tmp_path / "r.json").exists()


INTEGERS = {
    "--seed -1": (["--seed", "-1"], "out of range"),
    "--seed 2^64": (["--seed", str(2**64)], "out of range"),
    "--seed 1.5": (["--seed", "1.5"], "not an integer"),
    "--seed 1e3": (["--seed", "1e3"], "not an integer"),
    "--seed 0x10": (["--seed", "0x10"], "not an integer"),
    "--seed ' 5'": (["--seed", " 5"], "not an integer"),
    "--lanes 2": (["--lanes", "2"], "one of"),
    "--lanes 4.0": (["--lanes", "4.0"], "not an integer"),
    "--plant-step -500": (["--plant-step", "-500"], "out of range"),
    "--plant-step 2^32+500": (["--plant-step", str(2**32 + 500)], "out of range"),
    "--fault-axis 4": (["--fault", "sensor-stuck", "--fault-axis", "4"], "out of range"),
    "--sweep-periods 2.5": (["--scenario", "sweep", "--sweep-periods", "2.5"], "not an integer"),
    "--duration nan": (["--duration", "nan"], "not a finite number"),
    "--speed 1e400": (["--speed", "1e400"], "not a finite number"),
    "--force inf": (["--force", "inf"], "not a finite number"),
    "--speed 0x1p3": (["--speed", "0x1p3"], "not a number"),
    "--seed 41 digits": (["--seed", "9" * 41], "out of range"),
    "--lanes twice": (["--lanes", "4", "--lanes", "4"], "given 2 times"),
    "--lcm-rate 0": (["--lcm-rate", "0"], "out of range"),
}


@pytest.mark.parametrize("case", sorted(INTEGERS))
def test_numbers_are_parsed_with_their_type_and_range(tmp_path, case):
    args, fragment = INTEGERS[case]
    report = tmp_path / "r.json"
    one_line(run(tmp_path, *args, "--report", str(report)), args[-2], fragment)
    assert json.loads(report.read_text())["status"] == "error"


def test_integers_at_their_bounds_run_unchanged(tmp_path):
    report = tmp_path / "r.json"
    top = str(2**64 - 1)
    r = run(tmp_path, *SHORT, "--seed", top, "--report", str(report))
    assert r.returncode == 0, r.stderr
    assert json.loads(report.read_text())["seed"] == 2**64 - 1, "no wrap, no clamp"
    r = run(tmp_path, *SHORT, "--seed", "010", "--report", str(report))
    assert r.returncode == 0 and json.loads(report.read_text())["seed"] == 10, "decimal, not octal"


def test_help_json_declares_every_option(tmp_path):
    r = run(tmp_path, "--help-json")
    assert r.returncode == 0
    decl = json.loads(r.stdout)
    names = {d["name"] for d in decl["options"]}
    help_text = run(tmp_path, "--help").stdout
    for name in names:
        assert name in help_text, f"{name} declared but not in --help"
    seed = next(d for d in decl["options"] if d["name"] == "--seed")
    assert seed["type"] == "integer" and seed["min"] == 0 and seed["max"] == 2**64 - 1
    duration = next(d for d in decl["options"] if d["name"] == "--duration")
    assert duration["type"] == "number" and duration["min_open"] and duration["max"] == 60
    for d in decl["options"]:
        assert d["type"] in ("integer", "number", "choice", "string", "path_out", "path_in", "url", "flag"), d
        assert d["help"], d


def test_link_to_own_stdout(tmp_path):
    """A link like /dev/stdout (made here: -> /proc/self/fd/1): written through to whatever stdout
    is, a pipe here; stdout redirected into a file is refused (the file replaced whole would cut
    stdout off from it, and a second write would find the old file's name gone), the link and the
    file left as they are."""
    link = tmp_path / "stdout"
    os.symlink("/proc/self/fd/1", link)
    r = run(tmp_path, *SHORT, "--report", str(link))
    assert r.returncode == 0, r.stderr
    assert '"status": "ok"' in r.stdout, "the report went through the pipe"
    assert os.readlink(link) == "/proc/self/fd/1"
    redirected = tmp_path / "redirected.txt"
    for path in (link, redirected):
        with open(redirected, "w") as out:
            r = subprocess.run([str(hil_bench()), *SHORT, "--report", str(path)], stdout=out, stderr=subprocess.PIPE,
                               text=True, timeout=120, cwd=tmp_path, env={**os.environ, "LCM_DEFAULT_URL": "memq://"})
        one_line(r, "--report", "stdout is redirected")
        assert os.readlink(link) == "/proc/self/fd/1" and redirected.read_text() == ""
    no_temporary_files(tmp_path)


def run_on_full_disk(tmp_path: Path, size: str, old: dict[str, str], *args: str) -> tuple[subprocess.CompletedProcess, dict]:
    """hil_bench with its outputs on a file system of `size` (a tmpfs mounted in a mount namespace
    of its own, gone with it; `{disk}` in args names it), holding the files `old` before the run.
    Returns the run and the files the disk held after it (name -> bytes)."""
    disk, after = tmp_path / "disk", tmp_path / "after"
    disk.mkdir()
    after.mkdir()
    script = ('mount -t tmpfs -o size="$1" tmpfs "$2" || exit 97; cd "$2"; '
              'for f in $4; do printf old > "$f"; done; '
              'cd "$5"; shift 5; "$@"; rc=$?; cp -a "$OLDPWD/." "$AFTER/"; exit $rc')
    cmd = ["unshare", "-m", "sh", "-c", script, "sh", size, str(disk), "", " ".join(old), str(tmp_path),
           str(hil_bench()), *[a.replace("{disk}", str(disk)) for a in args]]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=240,
                           env={**os.environ, "LCM_DEFAULT_URL": "memq://", "AFTER": str(after)})
    except FileNotFoundError:
        pytest.skip("no unshare")
    if r.returncode == 97 or "unshare failed" in r.stderr or "Operation not permitted" in r.stderr:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    print(f"on a {size} disk: hil_bench {' '.join(args)} -> exit {r.returncode}: {r.stderr.strip()}")
    return r, {p.name: p.read_bytes() for p in after.iterdir()}


@pytest.mark.parametrize("option,size,duration", [("--report", "4k", "0.01"), ("--csv", "64k", "0.2"),
                                                  ("--lcm-log", "64k", "0.2"), ("--trace", "256k", "0.006")])
def test_full_disk_is_exit_2_and_leaves_the_old_file(tmp_path, option, size, duration):
    """A real full disk (not a device): every write, flush and close of a regular output checked;
    the old file stays as it was and no temporary file is left (the FST trace, whose writer reports
    no failed write, is checked block by block)."""
    r, files = run_on_full_disk(tmp_path, size, {"out": "old"}, "--duration", duration, option, "{disk}/out")
    one_line(r, option, "free some space")
    assert files == {"out": b"old"}, f"the disk after the run: {sorted(files)}"
