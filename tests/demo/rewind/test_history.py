"""The page's snapshot history: kept in order over runs, the last push found, a scrub past the
kept window refused with what is kept."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from dcm_stepping.demo.rewind.history import SnapshotHistory
from dcm_stepping.demo.sim.snapshot import Counters
from dcm_stepping.demo.sim.thread import SimThread


@pytest.fixture(scope="module")
def first():
    sim = SimThread("active", preset="walk")  # not started: its first snapshot only
    return sim.latest()


def _at(first, seq: int, t_s: float, run: int = 0, push: float = 0.0):
    return replace(
        first,
        seq=seq,
        t_s=t_s,
        counters=Counters(resets=run),
        push_force_world=np.array([0.0, push, 0.0]),
    )


def test_history_keeps_in_order_finds_the_push_and_refuses_past_the_window(first):
    history = SnapshotHistory(keep_s=1.0, publish_hz=10.0)  # 11 instants
    for k in range(8):
        history.add(_at(first, k, 0.1 * k, push=50.0 if 3 <= k <= 5 else 0.0))
    assert not history.add(_at(first, 7, 0.7))  # the same snapshot again (paused)
    for k in range(6):  # a fall's reset: the clock starts again, the old run stays kept
        history.add(_at(first, 10 + k, 0.1 * k, run=1))
    assert len(history) == 11
    assert history.instant(0).t_s == pytest.approx(0.3) and history.instant(0).run == 0
    assert history.last_push_start() == 0  # the push of run 0 began at 0.3 s
    assert history.span_s() == pytest.approx(0.4 + 0.5)
    assert history.index_before(0.3) == 7  # 0.3 s before the newest, in its own run
    with pytest.raises(IndexError, match="past the kept window: 11 instants are kept"):
        history.at(11)
    assert history.bytes_per_snapshot() > 1000
    assert len(history.at(0).series) == 0  # the plot window is kept once, not per snapshot
