"""Progress of a campaign on stderr: a bar redrawn in place on a terminal, a plain line every N
points otherwise (logs, CI).

>>> import io
>>> out = io.StringIO()
>>> p = Progress(total=4, already=1, stream=out, every=2, clock=iter([0.0, 10.0, 20.0, 30.0]).__next__)
>>> p.update("ok"); p.update("failed"); p.update("ok")
>>> print(out.getvalue(), end="")
campaign: 3/4 points done (2 this run), 1 failed, 5.0 s/point, about 5 s left
campaign: 4/4 points done (3 this run), 1 failed, 6.7 s/point, about 0 s left
"""
from __future__ import annotations

import sys
import time
from typing import Callable, TextIO


def format_duration(seconds: float) -> str:
    """Seconds for people.

    >>> format_duration(42), format_duration(125), format_duration(7300)
    ('42 s', '2 min 5 s', '2 h 1 min')
    """
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60} s"
    return f"{s // 3600} h {(s % 3600) // 60} min"


class Progress:
    """Counts finished points; ``already`` were finished by an earlier run (they do not count for
    the rate). ETA = points left x wall time per point of this run (with all workers busy)."""

    def __init__(self, total: int, already: int = 0, failed_already: int = 0, stream: TextIO | None = None,
                 every: int = 10, tty: bool | None = None, label: str = "campaign",
                 clock: Callable[[], float] = time.monotonic):
        self.total, self.already = total, already
        self.failed = failed_already
        self.done_now = 0
        self.interrupted = 0
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.every = max(1, every)
        self.label = label
        self.clock = clock
        self.t0 = clock()
        self._width = 0

    @property
    def done(self) -> int:
        return self.already + self.done_now

    def update(self, status: str) -> None:
        if status == "interrupted":
            self.interrupted += 1
        else:
            self.done_now += 1
            if status != "ok":
                self.failed += 1
        if self.tty:
            self._draw()
        elif status != "interrupted" and (self.done_now % self.every == 0 or self.done == self.total):
            print(self.line(), file=self.stream, flush=True)

    def line(self) -> str:
        elapsed = self.clock() - self.t0
        text = f"{self.label}: {self.done}/{self.total} points done ({self.done_now} this run), {self.failed} failed"
        if self.done_now:
            per = elapsed / self.done_now
            text += f", {per:.1f} s/point, about {format_duration(per * (self.total - self.done))} left"
        if self.interrupted:
            text += f", {self.interrupted} interrupted"
        return text

    def _draw(self) -> None:
        width = 24
        filled = int(width * self.done / self.total) if self.total else width
        bar = "#" * filled + "-" * (width - filled)
        text = f"[{bar}] " + self.line()
        pad = max(0, self._width - len(text))
        self._width = len(text)
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
