"""The twin view in headless Chromium: "Compare" draws robot B beside A, and "Push both"
pushes both at the same simulated instant (one clock, one `ApplyPush.start_s`)."""

from __future__ import annotations

import re
import threading
import time

import numpy as np
import pytest
from browser_page import UI_TIMEOUT_MS, Page, chromium, click, open_tab
from viser_ws import ViserWsClient, page_view

from dcm_stepping.demo.compare.twin_rewind import instant_of
from dcm_stepping.demo.recording.page import kept_frames

DEMO_APP = {"host": "127.0.0.1", "robot": "active", "preset": "walk"}  # conftest's `app`


def _pushed(snapshot) -> bool:
    return bool(np.linalg.norm(snapshot.push_force_world) > 1e-6)


def test_compare_draws_two_robots_and_one_push_reaches_both_at_one_instant(app):
    for browser in chromium():
        page = Page(browser, app.url)
        p = page.page
        select_preset = p.get_by_role("button", name="Compare", exact=True)
        open_tab(p, "Compare", select_preset)
        click(select_preset)
        view = page_view(app)
        deadline = time.monotonic() + 180
        while view.twin.sim_b is None or view.twin.scene_b is None:
            assert time.monotonic() < deadline, "robot B did not start"
            time.sleep(0.5)
        assert view.twin.scene_b.robot is not None and view.scene.robot is not None
        assert view.twin.scene_b.robot.root.startswith("/twin_b/")
        sim_a, sim_b = app.sim, view.twin.sim_b
        sim_b.wait_for(lambda s: s.t_s > 1.0, 120)
        p.get_by_text("B: off").first.wait_for(timeout=UI_TIMEOUT_MS)  # the floor/status label
        # the shared clock stands while the page answers: the push then comes well before the
        # preset's own push (step 7), which fells B (off) and would restart its clock
        click(p.get_by_role("button", name="Pause both", exact=True))
        deadline = time.monotonic() + 60
        while view.twin.driver.stepping or not (sim_a.latest().paused and sim_b.latest().paused):
            assert time.monotonic() < deadline, "Pause both did not stop the shared clock"
            time.sleep(0.1)
        pushes_a, pushes_b = sim_a.latest().counters.pushes, sim_b.latest().counters.pushes
        runs = {"a": sim_a.latest().counters.resets, "b": sim_b.latest().counters.resets}
        seen = {"a": [], "b": []}
        sampling = threading.Event()
        sampling.set()

        def sample(sims=(("a", sim_a), ("b", sim_b)), seen=seen, sampling=sampling) -> None:
            """Both robots' published states, from before the click on."""
            while sampling.is_set():
                for side, sim in sims:
                    s = sim.latest()
                    seen[side].append((s.t_s, _pushed(s), s.counters.resets))
                time.sleep(0.005)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        click(p.get_by_role("button", name="Push both", exact=True))
        note = p.get_by_text(re.compile(r"deg at t = \d+\.\d{3} s")).first
        note.wait_for(timeout=UI_TIMEOUT_MS)
        start_s = float(re.search(r"at t = (\d+\.\d{3}) s", note.inner_text()).group(1))
        click(p.get_by_role("button", name="Resume both", exact=True))
        deadline = time.monotonic() + 120
        while min(sim_a.latest().t_s, sim_b.latest().t_s) < start_s + 0.4:
            now = {"a": sim_a.latest(), "b": sim_b.latest()}
            assert all(now[side].counters.resets == runs[side] for side in "ab"), (
                f"a robot fell before the push's end (t = {start_s:.3f} s): "
                f"{ {side: (s.t_s, s.counters) for side, s in now.items()} }"
            )
            assert time.monotonic() < deadline, (
                f"the robots did not reach the push's end (t = {start_s:.3f} s + 0.4 s): "
                f"A at {now['a'].t_s:.3f} s, B at {now['b'].t_s:.3f} s"
            )
            time.sleep(0.05)
        sampling.clear()
        sampler.join()
        assert sim_a.latest().counters.pushes == pushes_a + 1
        assert sim_b.latest().counters.pushes == pushes_b + 1
        for side in "ab":  # the push acts from start_s on, on both, not before
            run = runs[side]
            before = [t for t, pushed, r in seen[side] if r == run and t < start_s - 1e-6]
            during = [
                pushed
                for t, pushed, r in seen[side]
                if r == run and start_s + 1e-3 <= t < start_s + 0.29
            ]
            assert before and not any(
                pushed for t, pushed, r in seen[side] if r == run and t < start_s - 1e-6
            ), side
            assert during and all(during), side
        page.page.close()


def test_rewind_scrubs_both_robots_and_tries_again_on_both_from_one_instant(app):
    """With B beside A, scrubbing stops the shared clock and shows B at A's instant; "try
    again from here" restores both at that instant, and the driver runs them on together.
    A page's websocket (no browser: the page's callbacks, cheaper under load)."""
    with ViserWsClient(app.port).hello() as page:
        _rewind_both(app, page)


def _rewind_both(app, page: ViserWsClient) -> None:
    sim_a = app.sim
    view = page_view(app, newest=True)  # this page's (the test above closed its own)
    twin = view.twin
    page.click("Compare")
    deadline = time.monotonic() + 180
    while twin.sim_b is None or twin.scene_b is None:
        assert time.monotonic() < deadline, "robot B did not start"
        time.sleep(0.5)
    sim_b = twin.sim_b
    sim_b.wait_for(lambda s: s.t_s > 2.5, 120)
    while len(twin.kept.snapshots) < 60:  # 2 s of B kept by this page
        assert time.monotonic() < deadline, "the page kept nothing of B"
        time.sleep(0.2)
    page.set("Seconds back", 1.0)
    while view.rewind.shown() is None:
        assert time.monotonic() < deadline, "scrubbing showed no kept instant"
        time.sleep(0.1)
    shown_a = view.rewind.shown()
    shown_b = twin.kept.b_at(shown_a)
    assert shown_b is not None, "B has no kept instant at A's"
    while twin.driver.stepping:  # the chunk under way ends, then the shared clock stands
        assert time.monotonic() < deadline, "the shared clock did not stop"
        time.sleep(0.1)
    t_a, t_b = sim_a.latest().t_s, sim_b.latest().t_s
    time.sleep(1.0)  # the shared clock stopped: neither robot moves on
    assert (sim_a.latest().t_s, sim_b.latest().t_s) == (t_a, t_b)
    assert shown_b.t_s < t_b - 0.05  # 30 kept instants back: 1 s of wall time or less
    pelvis = 1
    deadline = time.monotonic() + 20  # B's scene shows B's kept instant, not B live
    while not np.allclose(
        twin.scene_b.robot.frames[pelvis].position, shown_b.bodies.positions_world[pelvis]
    ):
        assert time.monotonic() < deadline, "B's scene does not show B's kept instant"
        time.sleep(0.1)
    live_b = sim_b.latest().bodies.positions_world[pelvis]
    assert not np.allclose(shown_b.bodies.positions_world[pelvis], live_b)
    instant_b = twin.kept.clock.b_instant(instant_of(shown_a))
    resets_a, resets_b = sim_a.latest().counters.resets, sim_b.latest().counters.resets
    page.click("Try again from here")
    a = sim_a.wait_for(lambda s: s.counters.resets > resets_a, 60)
    b = sim_b.wait_for(lambda s: s.counters.resets > resets_b, 60)
    assert a is not None and b is not None, "try again did not restore both"
    assert a.t_s == pytest.approx(shown_a.t_s, abs=1e-9)
    assert b.t_s == pytest.approx(instant_b.t_s, abs=1e-9)
    # one clock after: both run on, at every chunk boundary B's clock is A's less one offset
    b = sim_b.wait_for(lambda s: s.t_s > instant_b.t_s + 0.5, 120)
    assert b is not None, "the robots did not run on after try again"
    offset = twin.kept.clock.offset_s(sim_a.latest().counters.resets, b.counters.resets)
    assert offset == pytest.approx(shown_a.t_s - instant_b.t_s, abs=1e-6)
    # "Save recording" saves both: B's newest run on A's clock beside A's frames
    frames_a = kept_frames(view.history)
    both = twin.recording_frames(frames_a)
    assert both is not None and both.label_b.startswith("B: ")
    assert both.frames_b[0].t_s >= frames_a[0].t_s - 1e-9
    assert abs(both.frames_b[-1].t_s - frames_a[-1].t_s) < 0.5
    page.click("Save recording")
    deadline = time.monotonic() + 120
    while not any(title == "Recording saved" for title, _ in page.notes()):
        assert time.monotonic() < deadline, "the recording of both was not saved"
        time.sleep(0.5)
