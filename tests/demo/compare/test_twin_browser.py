"""The twin view in headless Chromium: "Compare" draws robot B beside A, and "Push both"
pushes both at the same simulated instant (one clock, one `ApplyPush.start_s`)."""

from __future__ import annotations

import re
import threading
import time

import numpy as np
import pytest
from browser_page import LOAD_TIMEOUT_MS, UI_TIMEOUT_MS, Page, chromium, click
from viser_ws import page_view


@pytest.fixture(scope="module")
def app():
    from dcm_stepping.demo.web.app import DemoApp

    demo = DemoApp(host="127.0.0.1", port=0, robot="active", preset="walk")
    demo.start()
    yield demo
    demo.stop()


def _pushed(snapshot) -> bool:
    return bool(np.linalg.norm(snapshot.push_force_world) > 1e-6)


def test_compare_draws_two_robots_and_one_push_reaches_both_at_one_instant(app):
    for browser in chromium():
        page = Page(browser, app.url)
        p = page.page
        p.get_by_role("tab", name="Compare").click(force=True, timeout=LOAD_TIMEOUT_MS)
        select_preset = p.get_by_role("button", name="Compare", exact=True)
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
        pushes_a, pushes_b = sim_a.latest().counters.pushes, sim_b.latest().counters.pushes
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
        deadline = time.monotonic() + 120
        while min(sim_a.latest().t_s, sim_b.latest().t_s) < start_s + 0.4:
            assert time.monotonic() < deadline, "the robots did not reach the push's end"
            time.sleep(0.05)
        sampling.clear()
        sampler.join()
        assert sim_a.latest().counters.pushes == pushes_a + 1
        assert sim_b.latest().counters.pushes == pushes_b + 1
        for side in "ab":  # the push acts from start_s on, on both, not before
            run = seen[side][-1][2]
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
