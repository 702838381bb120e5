"""Rewind under the twin view: B's kept snapshots, and B's instant at each instant of A.

A and B share one simulated clock, but each restarts its own clock at its own falls, so the
same instant has a different (run, t) on each. The twin driver records both robots' (run, t)
at every chunk boundary (`TwinClock.record`), where both stand at the same instant; B's
instant at any instant of A is then the last boundary of A's run before it, moved on by the
time since (`b_instant`). The page keeps B's snapshots as it keeps A's (`SnapshotHistory`), so
scrubbing shows B at A's instant and "try again from here" restores both at that instant.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass

from dcm_stepping.demo.rewind.checkpoints import KEEP_WINDOW_S
from dcm_stepping.demo.rewind.history import SnapshotHistory
from dcm_stepping.demo.sim.snapshot import Snapshot

BOUNDARY_MAX_S = 0.2  # B's instant is given only this near a recorded boundary (a chunk: <0.14 s)


@dataclass(frozen=True)
class TwinInstant:
    """One robot's instant: its run (`counters.resets`) and simulated time."""

    run: int
    t_s: float


@dataclass(frozen=True)
class ChunkBoundary:
    a: TwinInstant
    b: TwinInstant


def instant_of(snapshot: Snapshot) -> TwinInstant:
    return TwinInstant(snapshot.counters.resets, snapshot.t_s)


class TwinClock:
    """The chunk boundaries of the last `KEEP_WINDOW_S` of the shared clock."""

    def __init__(self, chunk_s: float, keep_s: float = KEEP_WINDOW_S) -> None:
        self._boundaries: deque[ChunkBoundary] = deque(maxlen=int(keep_s / chunk_s) + 2)
        self._lock = threading.Lock()  # the driver records, the page's callbacks read

    def record(self, a: Snapshot, b: Snapshot) -> None:
        """Both robots at one chunk boundary (the driver has waited for both)."""
        with self._lock:
            self._boundaries.append(ChunkBoundary(instant_of(a), instant_of(b)))

    def clear(self) -> None:
        with self._lock:
            self._boundaries.clear()

    def b_instant(self, a: TwinInstant) -> TwinInstant | None:
        """B's instant at A's instant `a`, or None when no boundary of A's run lies within
        `BOUNDARY_MAX_S` before it (B was not running beside A then)."""
        with self._lock:
            boundaries = tuple(self._boundaries)
        best = None
        for boundary in boundaries:
            if boundary.a.run == a.run and boundary.a.t_s <= a.t_s + 1e-9:
                if best is None or boundary.a.t_s > best.a.t_s:
                    best = boundary
        if best is None or a.t_s - best.a.t_s > BOUNDARY_MAX_S:
            return None
        return TwinInstant(best.b.run, best.b.t_s + (a.t_s - best.a.t_s))

    def offset_s(self, a_run: int, b_run: int) -> float | None:
        """A's clock minus B's over their runs `a_run` and `b_run` (None: never side by side)."""
        with self._lock:
            boundaries = tuple(self._boundaries)
        for boundary in reversed(boundaries):
            if boundary.a.run == a_run and boundary.b.run == b_run:
                return boundary.a.t_s - boundary.b.t_s
        return None


class TwinHistory:
    """What the page keeps of B: its snapshots (as A's) and the shared clock's boundaries."""

    def __init__(self, chunk_s: float) -> None:
        self.snapshots = SnapshotHistory()
        self.clock = TwinClock(chunk_s)

    def clear(self) -> None:
        self.snapshots = SnapshotHistory()
        self.clock.clear()

    def b_at(self, a: Snapshot) -> Snapshot | None:
        """B's kept snapshot nearest B's instant at A's kept snapshot `a` (None: none kept)."""
        instant = self.clock.b_instant(instant_of(a))
        if instant is None:
            return None
        index = self.snapshots.nearest(instant.run, instant.t_s, BOUNDARY_MAX_S)
        return None if index is None else self.snapshots.at(index)
