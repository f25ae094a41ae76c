"""Special files for the tests of output paths, made in a test's own temporary folder (never under
/dev, /proc or the repository)."""
from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest


def device(folder: Path, name: str, minor: int) -> Path:
    """A character device made in `folder`: minor 3 like /dev/null, 7 like /dev/full (mknod needs
    root: the test is skipped without it)."""
    p = folder / name
    try:
        os.mknod(p, 0o666 | stat.S_IFCHR, os.makedev(1, minor))
    except PermissionError:
        pytest.skip("mknod needs root")
    return p
