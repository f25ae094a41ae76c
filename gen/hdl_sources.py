"""The HDL source list of each top (hdl/sources.json), for the Python tools.

CMake reads the same file (cmake/HdlSources.cmake); the lint and Icarus tests, the FPGA flow and the
speed benchmark's Icarus replay take their lists from here. ``python -m gen.hdl_sources TOP`` prints
one top's files, one path a line (for shell scripts).

>>> [p.name for p in hdl_sources("mac_lane")]
['amb_pkg.sv', 'mac_lane.sv', 'dp_bram.sv']
"""
from __future__ import annotations

import json
import sys
from functools import lru_cache
from pathlib import Path

HDL_DIR = Path(__file__).resolve().parent.parent / "hdl"
SOURCES_JSON = HDL_DIR / "sources.json"


@lru_cache(maxsize=None)
def _tops() -> dict[str, tuple[str, ...]]:
    with open(SOURCES_JSON) as f:
        return {top: tuple(files) for top, files in json.load(f)["tops"].items()}


def hdl_files(top: str) -> list[str]:
    """The file names (relative to hdl/) of one top or block, in the order tools read them."""
    tops = _tops()
    if top not in tops:
        raise KeyError(f"hdl/sources.json: no top {top!r} (known: {', '.join(sorted(tops))})")
    return list(tops[top])


def hdl_sources(top: str, hdl_dir: Path | str = HDL_DIR) -> list[Path]:
    """The files of one top as paths under hdl_dir (default: the repository's hdl/)."""
    return [Path(hdl_dir) / f for f in hdl_files(top)]


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: python -m gen.hdl_sources TOP", file=sys.stderr)
        sys.exit(2)
    try:
        print("\n".join(str(p) for p in hdl_sources(sys.argv[1])))
    except KeyError as exc:
        print(f"error: {exc.args[0]}", file=sys.stderr)
        sys.exit(2)
