"""Where the Python tests find what the build made: hil_bench, the model folder, the report folder.

Each honours an environment override (AMB_HIL_BENCH, AMB_MODEL_DIR, AMB_REPORT_DIR: ctest passes
the build's paths; the mutation runner wraps hil_bench) and fails the test, naming the target that
builds it, when the thing is missing.
"""
from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def hil_bench() -> Path:
    path = Path(os.environ.get("AMB_HIL_BENCH", ROOT / "build" / "hil_bench"))
    if not path.is_file():
        pytest.fail(f"no hil_bench at {path}: cmake --build build --target hil_bench")
    return path


def model_dir(probe: str = "plant.json") -> Path:
    """The model folder; `probe` is the file a test needs in it."""
    path = Path(os.environ.get("AMB_MODEL_DIR", ROOT / "build" / "model"))
    if not (path / probe).is_file():
        pytest.fail(f"no {probe} in {path}: cmake --build build --target model")
    return path


def report_dir(sub: str) -> Path:
    """<report folder>/<sub>, made if missing."""
    d = Path(os.environ.get("AMB_REPORT_DIR", ROOT / "build" / "reports")) / sub
    d.mkdir(parents=True, exist_ok=True)
    return d
