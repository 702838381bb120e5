"""The twin view's one clock: both robots stepped by the same chunk, each waiting for the other.

Both robots stay paused; the driver thread sends each `SingleStep(chunk_ticks)`, waits until
both have done them (or a fall's reset ended a run), reports the boundary where both stand at
the same instant, and sleeps to hold real time. Stopping waits for the chunk under way, so the
two clocks never stand apart.

Each chunk costs a fixed hand-over (the command to each robot, B's snapshot back through its
pipe, each a thread wake-up), which a loaded machine makes long: while the two fall behind real
time the chunk grows, up to `MAX_CHUNK_TICKS`, and it shrinks again while the driver sleeps
(docs/compare-and-rewind.md has the numbers).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.snapshot import Snapshot

log = logging.getLogger(__name__)
CHUNK_TICKS = 33  # both robots advance by this many 1 ms ticks, then wait for each other
MAX_CHUNK_TICKS = 132  # the most a chunk grows to when the two fall behind real time
CHUNK_WAIT_S = 30.0  # a robot slower than this for one chunk: the driver goes on without it
RTF_WINDOW_S = 2.0  # the real-time factor is that of the last ~2 s (simulated or wall)


class OneClockDriver:
    """`sims()`: the two robots (None once B is gone: the thread ends); `on_boundary(a, b)`:
    both snapshots at a chunk boundary."""

    def __init__(
        self, sims: Callable[[], tuple | None], on_boundary: Callable[[Snapshot, Snapshot], None]
    ) -> None:
        self._sims, self._on_boundary = sims, on_boundary
        self._driving = threading.Event()  # the driver steps both robots while set
        self._idle = threading.Event()  # the driver is between chunks, not stepping
        self._idle.set()
        self._thread: threading.Thread | None = None
        self.real_time_factor = float("nan")
        self.chunk_ticks = CHUNK_TICKS

    def start(self) -> None:
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._drive, name="dcm-twin", daemon=True)
            self._thread.start()
        self._driving.set()

    @property
    def stepping(self) -> bool:
        """Whether a chunk is under way (False: both robots stand still)."""
        return not self._idle.is_set()

    def stop(self) -> None:
        """Stop stepping and wait for the chunk under way: both robots then stand paused at
        one instant."""
        self._driving.clear()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._idle.wait(2 * CHUNK_WAIT_S + 2.0)

    def _drive(self) -> None:
        try:
            self._drive_chunks()
        except Exception:  # the page's other robot goes on; say why this one stopped
            log.exception("twin view: the driver stopped")
            self._driving.clear()
            self._idle.set()

    def _drive_chunks(self) -> None:
        wall_start, simulated_s, slept_s = time.perf_counter(), 0.0, 0.0
        while self._sims() is not None:
            if not self._driving.wait(0.1):
                self._idle.set()
                wall_start, simulated_s, slept_s = time.perf_counter(), 0.0, 0.0
                continue
            self._idle.clear()
            sims = self._sims()
            if sims is None:
                break
            before = [sim.latest() for sim in sims]
            ticks = self.chunk_ticks
            for sim in sims:
                sim.submit(cmd.SingleStep(ticks))
            after = [
                sim.wait_for(lambda s, b=b, n=ticks: advanced(s, b, n), CHUNK_WAIT_S)
                for sim, b in zip(sims, before, strict=True)
            ]
            if all(s is not None and s.paused for s in after):  # both at the same instant
                self._on_boundary(*after)
            simulated_s += ticks * 1e-3
            elapsed = time.perf_counter() - wall_start
            if simulated_s > elapsed:
                time.sleep(simulated_s - elapsed)
                slept_s += simulated_s - elapsed
            self.real_time_factor = simulated_s / max(time.perf_counter() - wall_start, 1e-9)
            if simulated_s >= RTF_WINDOW_S or time.perf_counter() - wall_start >= RTF_WINDOW_S:
                self._resize(self.real_time_factor, slept_s / simulated_s)
                wall_start, simulated_s, slept_s = time.perf_counter(), 0.0, 0.0
        self._idle.set()

    def _resize(self, real_time_factor: float, slept_fraction: float) -> None:
        """A longer chunk while behind real time, a shorter one while sleeping a third of it."""
        if real_time_factor < 0.95:
            self.chunk_ticks = min(2 * self.chunk_ticks, MAX_CHUNK_TICKS)
        elif slept_fraction > 1.0 / 3.0:
            self.chunk_ticks = max(self.chunk_ticks // 2, CHUNK_TICKS)


def advanced(snapshot: Snapshot, before: Snapshot, ticks: int) -> bool:
    """Whether `snapshot` is `ticks` past `before`, or its run ended (a fall's reset)."""
    if snapshot.counters.resets != before.counters.resets:
        return True
    return snapshot.t_s >= before.t_s + (ticks - 0.5) * 1e-3
