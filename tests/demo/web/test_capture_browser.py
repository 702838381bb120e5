"""The capture region on the page: a push the controller cannot recover shows "a fall is
expected" on the status line before the robot falls; the paper's push, which it recovers, never
does (headless Chromium; skipped without it)."""

from __future__ import annotations

import pytest
from browser_page import UI_TIMEOUT_MS, Page, chromium
from pushes import push_in_step

from dcm_stepping.controllers.capture.capture_check import FALL_EXPECTED
from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.web.view import status_html

PUSH_DIRECTION_DEG = 90.0  # to the robot's left
PUSH_S = 0.3


DEMO_APP = {"host": "127.0.0.1", "robot": "active", "preset": "walk"}  # conftest's `app`


@pytest.fixture(scope="module")
def page(app):
    for browser in chromium():
        p = Page(browser, app.url)
        yield p
        p.page.close()


def wait(app, predicate, timeout_s: float = 240.0):  # a busy machine runs it slowly
    snapshot = app.sim.wait_for(predicate, timeout_s)
    assert snapshot is not None, "the expected state was not published in time"
    return snapshot


def push_as_a_step_begins(app, swing_side: str, force_fraction: float):
    """A fresh walk, pushed to the left as a step with `swing_side` swinging begins (5 % into
    it, after four steps of walking); the snapshot the push was scheduled from."""
    resets = app.sim.latest().counters.resets
    assert app.sim.submit(cmd.LoadScenario("walk")).accepted
    fresh = wait(app, lambda s: s.counters.resets > resets and s.scenario == "walk")
    force_n = force_fraction * fresh.body_weight_n
    start, _ = push_in_step(app.sim, swing_side, 0.05, force_n, PUSH_DIRECTION_DEG, PUSH_S, 4)
    return start


def test_a_push_that_cannot_be_recovered_shows_fall_expected_before_the_fall(app, page):
    # on the left foot, pushed to the left: the right foot would have to cross the left one.
    # The warning comes about 0.8 s before the fall; paused as it comes (a student may do the
    # same), so that a busy page, whose status updates viser coalesces, still gets to show it.
    assert app.sim.submit(cmd.SetSpeed(0.25)).accepted
    try:
        start = push_as_a_step_begins(app, "right", 0.15)
        warned = wait(app, lambda s: s.fall_expected or s.counters.falls > start.counters.falls)
        assert warned.fall_expected, "the robot fell without a warning"
        assert FALL_EXPECTED in status_html(warned)
        assert app.sim.submit(cmd.SetPaused(True)).accepted
        shown = wait(app, lambda s: s.paused)
        assert shown.fall_expected and shown.counters.falls == start.counters.falls
        page.page.get_by_text(FALL_EXPECTED).first.wait_for(timeout=UI_TIMEOUT_MS)
        assert app.sim.submit(cmd.SetPaused(False)).accepted
        fell = wait(app, lambda s: s.counters.falls > start.counters.falls)
        fall = [e for e in fell.events if e.kind == "fall"][-1]  # the robot is reset after it
        assert fall.t_s > shown.t_s >= warned.t_s > start.t_s
    finally:
        assert app.sim.submit(cmd.SetPaused(False)).accepted
        assert app.sim.submit(cmd.SetSpeed(1.0)).accepted


def test_the_papers_push_recovered_never_shows_fall_expected(app, page):
    # on the right foot, pushed to the left, early in the step: the paper's experiment A
    start = push_as_a_step_begins(app, "left", 0.1)
    expected = []

    def recovered_or_fell(s) -> bool:
        expected.append(s.fall_expected)
        return s.t_s > start.t_s + 3.0 or s.counters.falls > start.counters.falls

    end = wait(app, recovered_or_fell)
    assert end.counters.falls == start.counters.falls, [e.message for e in end.events]
    assert not any(expected), f"{sum(expected)} of {len(expected)} snapshots expected a fall"
    assert page.page.get_by_text(FALL_EXPECTED).count() == 0
