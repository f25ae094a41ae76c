"""gen/cli_args.py, the typed values and the output writer of the Python command lines
(docs/guarantees.md, "Bad command lines"): integers and numbers with their type and range, empty
paths refused, and write_output's rules -- whole or not at all, a link followed, a device or FIFO
written through, nothing that is not a regular file replaced. Device nodes, FIFOs and links are
made in pytest's temporary folder (mknod needs root: skipped without it)."""
from __future__ import annotations

import argparse
import os
import stat
import sys
import threading
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from special_files import device  # noqa: E402

from gen.cli_args import Float, Int, PathArg, Workers, usable_cores, write_output

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("text", ["", "1.5", "1e3", "0x10", " 7", "1_000", "\u0663", "-1", str(2**64), "nan"])
def test_integer_refuses_what_is_not_one_in_range(text):
    with pytest.raises(argparse.ArgumentTypeError):
        Int(0, 2**64 - 1)(text)


def test_integer_at_its_bounds_unchanged():
    assert Int(0, 2**64 - 1)(str(2**64 - 1)) == 2**64 - 1
    assert Int(0, 10)("010") == 10   # decimal, not octal


@pytest.mark.parametrize("text", ["nan", "inf", "-inf", "1e400", "", " 1", "1_0", "abc"])
def test_number_refuses_what_is_not_finite(text):
    with pytest.raises(argparse.ArgumentTypeError):
        Float(None, None)(text)


def test_number_open_bounds():
    f = Float(0.0, 1.0, min_open=True)
    with pytest.raises(argparse.ArgumentTypeError):
        f("0")
    assert f("1") == 1.0 and f("5e-324") == 5e-324


def test_empty_path_refused_and_workers_bounded():
    with pytest.raises(argparse.ArgumentTypeError, match="empty"):
        PathArg("out", folder=True)("")
    with pytest.raises(argparse.ArgumentTypeError, match="usable core"):
        Workers()(str(usable_cores() + 1))
    with pytest.raises(argparse.ArgumentTypeError):
        Workers()("0")


def test_input_that_is_a_fifo_refused(tmp_path):
    os.mkfifo(tmp_path / "fifo")
    with pytest.raises(argparse.ArgumentTypeError, match="not a regular file"):
        PathArg("in")(str(tmp_path / "fifo"))


def temporary_files(folder):
    return [p.name for p in folder.iterdir() if ".tmp." in p.name]


def test_regular_file_replaced_whole_with_its_mode(tmp_path):
    p = tmp_path / "out.json"
    p.write_text("old")
    os.chmod(p, 0o640)
    write_output(p, "new\n")
    assert p.read_text() == "new\n" and stat.S_IMODE(p.stat().st_mode) == 0o640
    assert not temporary_files(tmp_path)


def test_link_followed_and_kept(tmp_path):
    (tmp_path / "results").mkdir()
    link = tmp_path / "link"
    os.symlink("results/out.json", link)
    write_output(link, "x\n")
    assert os.readlink(link) == "results/out.json"
    assert (tmp_path / "results" / "out.json").read_text() == "x\n"
    assert not temporary_files(tmp_path / "results")


def test_device_written_through_and_a_failed_write_raises(tmp_path):
    null = device(tmp_path, "null", 3)
    write_output(null, b"x" * 100000)
    assert stat.S_ISCHR(os.lstat(null).st_mode)
    full = device(tmp_path, "full", 7)
    with pytest.raises(OSError):
        write_output(full, "x")
    assert stat.S_ISCHR(os.lstat(full).st_mode)


def test_fifo_written_through(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = bytearray()

    def drain():
        with open(fifo, "rb") as f:
            got.extend(f.read())
    t = threading.Thread(target=drain, daemon=True)
    t.start()
    write_output(fifo, b"abc" * 50000)
    t.join(30)
    assert bytes(got) == b"abc" * 50000 and stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_refused_paths_leave_everything_as_it_was(tmp_path):
    (tmp_path / "dir").mkdir()
    (tmp_path / "file").write_text("x")
    os.symlink("loop2", tmp_path / "loop1")
    os.symlink("loop1", tmp_path / "loop2")
    for bad in ("dir", "file/x", "missing/x", "loop1"):
        with pytest.raises(OSError):
            write_output(tmp_path / bad, "y")
    assert (tmp_path / "file").read_text() == "x"
    assert os.path.islink(tmp_path / "loop1") and not temporary_files(tmp_path)
