"""The keys of a hil_bench report that time the run rather than result from it (host/bench/report.cpp,
``wall_clock_keys()``): two runs of the same job and seed agree in everything else, bit for bit."""
from __future__ import annotations

WALL_CLOCK_KEYS = frozenset({"wall_s", "real_time_factor", "clocks_per_s", "peak_rss_kb_start", "peak_rss_kb_end"})


def strip_wall_clock(value):
    """``value`` (a parsed report, or a part of one) without the wall-clock keys, at every depth."""
    if isinstance(value, dict):
        return {k: strip_wall_clock(v) for k, v in value.items() if k not in WALL_CLOCK_KEYS}
    if isinstance(value, list):
        return [strip_wall_clock(v) for v in value]
    return value
