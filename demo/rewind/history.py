"""The page's memory of what it was shown: the last `KEEP_S` of snapshots, to scrub and replay.

A kept snapshot holds the robot's body poses, markers and the tick's equations, so it redraws
that instant (3D scene, equation panel); its plot window is not kept with it (each snapshot's
window repeats the last 10 s) but rebuilt from the plot rows kept once (`series_at`).
Snapshots are kept in the order they arrived, over runs (a fall and its reset stay in it).
"""

from __future__ import annotations

import pickle
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from dcm_stepping.demo.sim.snapshot import PLOT_COLUMNS, PLOT_WINDOW_S, PlotSeries, Snapshot, frozen

KEEP_S = 25.0  # at least the last 20 s (the issue), in simulated time at 30 snapshots a second
PUBLISH_HZ = 30.0


@dataclass(frozen=True)
class KeptInstant:
    """Where a kept snapshot sits: its index, run (`counters.resets`) and simulated time."""

    index: int
    run: int
    t_s: float


class SnapshotHistory:
    def __init__(self, keep_s: float = KEEP_S, publish_hz: float = PUBLISH_HZ) -> None:
        self._kept: deque[Snapshot] = deque(maxlen=int(keep_s * publish_hz) + 1)
        self._last_seq = None
        self._keep_s = keep_s
        self._rows: dict[int, np.ndarray] = {}  # run -> plot rows (t ascending)

    def __len__(self) -> int:
        return len(self._kept)

    def add(self, snapshot: Snapshot) -> bool:
        """Keep `snapshot` unless it is the last one again (a paused robot republishes)."""
        last = self._kept[-1] if self._kept else None
        same = last is not None and last.t_s == snapshot.t_s and _run(last) == _run(snapshot)
        if snapshot.seq == self._last_seq or same:
            self._last_seq = snapshot.seq
            return False
        self._last_seq = snapshot.seq
        self._keep_rows(snapshot)
        self._kept.append(replace(snapshot, series=EMPTY_SERIES))
        return True

    def _keep_rows(self, snapshot: Snapshot) -> None:
        run, series = _run(snapshot), snapshot.series
        if not len(series):
            return
        new = np.column_stack([series[c] for c in PLOT_COLUMNS])
        kept = self._rows.get(run)
        if kept is not None and len(kept):
            new = new[new[:, 0] > kept[-1, 0]]
            new = np.concatenate([kept, new])
        self._rows[run] = new[new[:, 0] >= new[-1, 0] - self._keep_s - PLOT_WINDOW_S]
        runs = {_run(s) for s in tuple(self._kept)} | {run}
        for old in set(self._rows) - runs:  # a run no kept snapshot belongs to
            del self._rows[old]

    def series_at(self, snapshot: Snapshot) -> PlotSeries:
        """The plot window of a kept `snapshot`: its run's rows of the 10 s up to it."""
        rows = self._rows.get(_run(snapshot), np.zeros((0, len(PLOT_COLUMNS))))
        t = rows[:, 0]
        window = rows[(t <= snapshot.t_s + 1e-9) & (t > snapshot.t_s - PLOT_WINDOW_S)]
        return PlotSeries({c: frozen(window[:, k]) for k, c in enumerate(PLOT_COLUMNS)})

    def at(self, index: int) -> Snapshot:
        """The kept snapshot `index` (0: the oldest); an index outside says what is kept."""
        if not 0 <= index < len(self._kept):
            raise IndexError(
                f"instant {index} is past the kept window: {len(self._kept)} instants are kept "
                f"({self.span_s():.1f} s)"
            )
        return self._kept[index]

    def instant(self, index: int) -> KeptInstant:
        s = self.at(index)
        return KeptInstant(index, _run(s), s.t_s)

    def span_s(self) -> float:
        """Simulated seconds between the oldest and the newest kept snapshot of the same run,
        summed over runs."""
        total, previous = 0.0, None
        for s in tuple(self._kept):  # a copy: the page's update thread appends meanwhile
            if previous is not None and _run(previous) == _run(s):
                total += s.t_s - previous.t_s
            previous = s
        return total

    def last_push_start(self) -> int | None:
        """The index of the first snapshot of the last push kept (None: no push kept)."""
        pushed = [np.linalg.norm(s.push_force_world) > 1e-6 for s in tuple(self._kept)]
        last = None
        for k in range(len(pushed) - 1, -1, -1):
            if pushed[k]:
                last = k
            elif last is not None:
                break
        return last

    def index_before(self, seconds_back: float) -> int:
        """The index `seconds_back` of simulated time before the newest (clamped to the oldest)."""
        kept = tuple(self._kept)
        if not kept:
            raise IndexError("nothing kept yet")
        newest = kept[-1]
        for k in range(len(kept) - 1, -1, -1):
            s = kept[k]
            if _run(s) != _run(newest) or newest.t_s - s.t_s >= seconds_back:
                return k
        return 0

    def nearest(self, run: int, t_s: float, within_s: float = 0.1) -> int | None:
        """The index of the kept snapshot of `run` nearest `t_s` (None: none within
        `within_s`)."""
        best, best_dt = None, within_s
        for k, s in enumerate(tuple(self._kept)):
            if _run(s) == run and abs(s.t_s - t_s) <= best_dt:
                best, best_dt = k, abs(s.t_s - t_s)
        return best

    def bytes_per_snapshot(self) -> int:
        """The pickled size of the newest kept snapshot (what a kept instant costs the page)."""
        return len(pickle.dumps(self._kept[-1])) if self._kept else 0

    def plot_bytes(self) -> int:
        """The memory of the kept plot rows (all runs)."""
        return sum(rows.nbytes for rows in self._rows.values())


EMPTY_SERIES = PlotSeries({c: frozen(np.zeros(0)) for c in PLOT_COLUMNS})


def _run(snapshot: Snapshot) -> int:
    return snapshot.counters.resets
