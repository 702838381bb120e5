"""The twin view's shared clock: B's instant at an instant of A, across each robot's resets."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from dcm_stepping.demo.compare.twin_rewind import TwinClock, TwinInstant


def _at(run: int, t_s: float):
    return SimpleNamespace(counters=SimpleNamespace(resets=run), t_s=t_s)


def test_b_instant_follows_the_boundaries_over_b_falling_and_restarting():
    clock = TwinClock(chunk_s=0.033)
    for k in range(100):  # A in run 2 from 0 s; B in run 5 until it fell at 1.65 s
        t = 0.033 * k
        clock.record(_at(2, t), _at(5, t) if t < 1.65 else _at(6, t - 1.65))
    between = clock.b_instant(TwinInstant(2, 0.033 * 10 + 0.012))  # mid-chunk, before the fall
    assert between == TwinInstant(5, pytest.approx(0.342))
    after = clock.b_instant(TwinInstant(2, 0.033 * 80))
    assert after.run == 6 and after.t_s == pytest.approx(0.033 * 80 - 1.65)
    assert clock.offset_s(2, 6) == pytest.approx(1.65)
    assert clock.offset_s(2, 5) == pytest.approx(0.0)
    assert clock.offset_s(3, 6) is None  # A's run 3 never ran beside B


def test_no_b_instant_where_b_was_not_running_beside_a():
    clock = TwinClock(chunk_s=0.033)
    clock.record(_at(1, 2.0), _at(4, 0.0))
    assert clock.b_instant(TwinInstant(1, 1.9)) is None  # before the first boundary
    assert clock.b_instant(TwinInstant(1, 2.5)) is None  # far past the last boundary
    assert clock.b_instant(TwinInstant(0, 2.0)) is None  # another run of A
    assert clock.b_instant(TwinInstant(1, 2.05)) == TwinInstant(4, pytest.approx(0.05))
