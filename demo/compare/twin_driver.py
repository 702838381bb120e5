"""The twin view's one clock: both robots stepped by the same chunk, each waiting for the other.

Both robots stay paused; the driver thread sends each `SingleStep(CHUNK_TICKS)`, waits until
both have done them (or a fall's reset ended a run), reports the boundary where both stand at
the same instant, and sleeps to hold real time. Stopping waits for the chunk under way, so the
two clocks never stand apart.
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
CHUNK_WAIT_S = 5.0  # a robot slower than this for one chunk: the driver goes on without it
RTF_WINDOW_S = 2.0  # the real-time factor is that of the last ~2 simulated seconds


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

    def start(self) -> None:
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._drive, name="dcm-twin", daemon=True)
            self._thread.start()
        self._driving.set()

    def stop(self) -> None:
        """Stop stepping (both robots stay paused) and wait for the chunk under way."""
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
        wall_start, simulated_s = time.perf_counter(), 0.0
        while self._sims() is not None:
            if not self._driving.wait(0.1):
                self._idle.set()
                wall_start, simulated_s = time.perf_counter(), 0.0
                continue
            self._idle.clear()
            sims = self._sims()
            if sims is None:
                break
            before = [sim.latest() for sim in sims]
            for sim in sims:
                sim.submit(cmd.SingleStep(CHUNK_TICKS))
            after = [
                sim.wait_for(lambda s, b=b: advanced(s, b), CHUNK_WAIT_S)
                for sim, b in zip(sims, before, strict=True)
            ]
            if all(s is not None and s.paused for s in after):  # both at the same instant
                self._on_boundary(*after)
            simulated_s += CHUNK_TICKS * 1e-3
            elapsed = time.perf_counter() - wall_start
            if simulated_s > elapsed:
                time.sleep(simulated_s - elapsed)
            self.real_time_factor = simulated_s / max(time.perf_counter() - wall_start, 1e-9)
            if simulated_s >= RTF_WINDOW_S:
                wall_start, simulated_s = time.perf_counter(), 0.0
        self._idle.set()


def advanced(snapshot: Snapshot, before: Snapshot) -> bool:
    """Whether `snapshot` is `CHUNK_TICKS` past `before`, or its run ended (a fall's reset)."""
    if snapshot.counters.resets != before.counters.resets:
        return True
    return snapshot.t_s >= before.t_s + (CHUNK_TICKS - 0.5) * 1e-3
