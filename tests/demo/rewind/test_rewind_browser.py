"""Rewind and the equation panel in headless Chromium: scrubbing moves the robot and changes
the equation numbers; the paper's push, which fells the robot without step adjustment, is
survived after "Try again from here" with step adjustment on (at a moment where Eq. 6-8
recover it); past the kept window is said, the robot goes on."""

from __future__ import annotations

import time

import numpy as np
import pytest
from browser_page import LOAD_TIMEOUT_MS, UI_TIMEOUT_MS, Page, chromium, click, open_tab, sync_api
from pushes import push_in_step
from viser_ws import page_view

from dcm_stepping.demo.sim import commands as cmd

DEMO_APP = {"host": "127.0.0.1", "robot": "active", "preset": "walk"}  # conftest's `app`


@pytest.fixture(scope="module")
def page(app):
    for browser in chromium():
        p = Page(browser, app.url)
        open_tab(p.page, "Rewind", p.page.get_by_text("-> xi = ("))
        yield p
        p.page.close()


def _eq2_text(p) -> str:
    locator = p.page.get_by_text("-> xi = (").first
    locator.wait_for(timeout=LOAD_TIMEOUT_MS)  # the tab's panel: slow to draw on a busy machine
    return locator.inner_text()


def _slider_index(p) -> int:
    sliders = p.page.get_by_role("slider")
    for k in range(sliders.count()):
        if abs(float(sliders.nth(k).get_attribute("aria-valuemax")) - 25.0) < 1e-9:
            return k
    raise AssertionError("no 'Seconds back' slider (0 to 25 s) on the Rewind tab")


def _wait_for_the_numbers_of_the_shown_instant(p, view):
    """The equations name the instant the page shows. The 45 key presses reach the server one
    by one, so the shown instant may still move on while the page draws an earlier one: wait
    until the page's text names the instant shown now, and return that instant."""
    deadline = time.monotonic() + 2 * UI_TIMEOUT_MS / 1000
    while True:
        shown = view.rewind.shown()
        text = f"t = {shown.equations.t_s:.3f} s:"
        try:
            p.page.get_by_text(text).first.wait_for(timeout=5_000)
        except sync_api.TimeoutError:
            if time.monotonic() > deadline:
                raise AssertionError(f"the equation panel never showed {text!r}") from None
            continue
        if view.rewind.shown() is shown:
            return shown


def test_scrubbing_moves_the_robot_and_changes_the_equation_numbers(app, page):
    app.sim.wait_for(lambda s: s.t_s > 3.0, 60)
    view = page_view(app)
    live_text = _eq2_text(page)
    assert "t = " in live_text and "w0 = " in live_text
    thumb = page.page.get_by_role("slider").nth(_slider_index(page))
    for _ in range(45):  # 1.5 s back, one kept instant (1/30 s) at a time
        thumb.press("ArrowRight", timeout=LOAD_TIMEOUT_MS)
    page.page.get_by_text("Showing t = ").first.wait_for(timeout=UI_TIMEOUT_MS)
    shown = view.rewind.shown()
    assert shown is not None and app.sim.latest().paused
    latest = app.sim.latest()
    assert shown.t_s < latest.t_s - 0.05
    pelvis = 1
    assert not np.allclose(
        shown.bodies.positions_world[pelvis], latest.bodies.positions_world[pelvis]
    )
    # the panel's numbers are the scrubbed instant's, not the live robot's (paused at latest;
    # the live text read above may itself lag behind a busy page, so it is no reference)
    shown = _wait_for_the_numbers_of_the_shown_instant(page, view)
    assert shown.equations.t_s < latest.t_s - 0.05
    assert f"t = {latest.t_s:.3f} s:" not in _eq2_text(page)
    thumb.press("End", timeout=LOAD_TIMEOUT_MS)  # 25 s back: more than is kept
    page.page.get_by_text("past the kept window").first.wait_for(timeout=UI_TIMEOUT_MS)
    assert app.sim.alive
    thumb.press("Home", timeout=LOAD_TIMEOUT_MS)  # back to live
    page.page.get_by_text("Showing: live").first.wait_for(timeout=UI_TIMEOUT_MS)


def test_try_again_from_the_push_with_step_adjustment_recovers(app, page):
    sim = app.sim
    assert sim.submit(cmd.SetParameter("step_adjustment", "off")).accepted
    assert sim.submit(cmd.SetPaused(False)).accepted
    start = sim.wait_for(lambda s: not s.paused and s.parameters.step_adjustment == "off", 20)
    run = start.counters.resets
    weight = start.body_weight_n
    # the paper's push (Fig. 4b: 0.1 body weights to the left for 0.3 s) at 40 % of a step on
    # the right foot: without step adjustment it falls, with Eq. 6-8 it recovers (push map)
    push_in_step(sim, "left", 0.4, 0.1 * weight, 90.0)
    # waits in wall time, sized for a real-time factor of 0.05 (a loaded 2-core machine)
    fell = sim.wait_for(lambda s: s.counters.resets > run, 120)
    assert fell is not None and fell.counters.falls >= 1, "the push did not fell the robot"
    view = page_view(app)
    assert view.history.last_push_start() is not None, "the push is not in the kept window"
    deadline = time.monotonic() + 60  # live first: an instant left shown (a test above) is no push
    while view.rewind.shown() is not None:
        assert time.monotonic() < deadline, "Live did not go back to the live robot"
        click(page.page.get_by_role("button", name="Live", exact=True))
        time.sleep(1.0)
    shown = None
    for _ in range(3):  # a busy machine now and then loses a click
        click(page.page.get_by_role("button", name="To the push", exact=True))
        deadline = time.monotonic() + 60  # a page under software WebGL sends its click late
        while shown is None and time.monotonic() < deadline:
            shown = view.rewind.shown()
            time.sleep(0.2)
        if shown is not None:
            break
    assert shown is not None, "To the push did not show the push"
    assert np.linalg.norm(shown.push_force_world) > 0  # the first instant of the push
    assert sim.submit(cmd.SetParameter("step_adjustment", "location")).accepted
    sim.wait_for(lambda s: s.parameters.step_adjustment == "location", 10)
    falls = sim.latest().counters.falls
    click(page.page.get_by_role("button", name="Try again from here", exact=True))
    tried = sim.wait_for(lambda s: not s.paused and abs(s.t_s - shown.t_s) < 0.2, 60)
    assert tried is not None, "try again did not restore the instant"
    after = sim.wait_for(lambda s: s.t_s > shown.t_s + 2.5, 240)
    assert after is not None and after.counters.falls == falls, "it fell again"
