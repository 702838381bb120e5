"""A small text progress bar for long headless runs: done/total, elapsed time and an estimate
of the time left. Redraws in place on a terminal; elsewhere (CI logs, pipes) it prints a line
every 5 % or every minute, whichever comes first."""

from __future__ import annotations

import sys
import time
from typing import TextIO


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:d}:{s:02d}"


class ProgressBar:
    def __init__(self, total: int, label: str = "", stream: TextIO | None = None, width: int = 30):
        self.total = max(int(total), 0)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.done = 0
        self._start = time.perf_counter()
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_line_s = self._start
        self._last_line_step = -1

    def line(self) -> str:
        elapsed = time.perf_counter() - self._start
        fraction = self.done / self.total if self.total else 1.0
        filled = int(self.width * fraction)
        bar = "#" * filled + "." * (self.width - filled)
        eta = (
            f", {_clock(elapsed / self.done * (self.total - self.done))} left" if self.done else ""
        )
        prefix = f"{self.label} " if self.label else ""
        return (
            f"{prefix}[{bar}] {self.done}/{self.total} {100 * fraction:3.0f}% "
            f"elapsed {_clock(elapsed)}{eta}"
        )

    def update(self, n: int = 1) -> None:
        self.done = min(self.done + n, self.total)
        if self._tty:
            self.stream.write("\r" + self.line())
            self.stream.flush()
            return
        step = int(20 * self.done / self.total) if self.total else 20
        now = time.perf_counter()
        if step != self._last_line_step or now - self._last_line_s > 60 or self.done == self.total:
            self._last_line_step, self._last_line_s = step, now
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self._tty:
            self.stream.write("\n")
            self.stream.flush()
