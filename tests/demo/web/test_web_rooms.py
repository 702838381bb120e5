"""A room in headless Chromium: a viewer's link (its token reaches the websocket as a cookie,
every control disabled) and a student's page with a robot of its own in a process of its own.

Needs /usr/bin/chromium (Debian package `chromium`) and playwright; skipped without them.
"""

from __future__ import annotations

import time

import pytest
from browser_page import (
    LOAD_TIMEOUT_MS,
    THROTTLE_RENDERING,
    UI_TIMEOUT_MS,
    Page,
    chromium,
    click,
    sync_api,
)
from viser_ws import page_view


@pytest.fixture(scope="module")
def browser():
    yield from chromium()


def test_a_viewer_link_opens_a_page_with_every_control_disabled(browser):
    """The token in the page's address reaches the websocket (as a cookie) in a real browser,
    and a viewer's page shows its controls disabled; without the token, no page."""
    from dcm_stepping.demo.web.access import Access, Role
    from dcm_stepping.demo.web.app import DemoApp

    access = Access("browser-presenter-0123456789", "browser-viewer-0123456789")
    demo = DemoApp(port=0, robot="active", preset="stand", access=access)
    demo.start()
    context = browser.new_context(viewport={"width": 1000, "height": 700})
    try:
        p = context.new_page()
        p.add_init_script(THROTTLE_RENDERING)
        assert p.goto(demo.url).status == 403
        p.goto(access.url(demo.url, Role.VIEWER))
        push = p.get_by_role("button", name="Push", exact=True)
        push.wait_for(timeout=LOAD_TIMEOUT_MS)
        sync_api.expect(push).to_be_disabled(timeout=UI_TIMEOUT_MS)
        for name in ("Reset", "Step 10 ms"):
            sync_api.expect(p.get_by_role("button", name=name, exact=True)).to_be_disabled()
        sync_api.expect(p.get_by_label("Paused", exact=True)).to_be_disabled()
        sync_api.expect(p.get_by_label("Camera follows robot", exact=True)).to_be_enabled()
        assert page_view(demo).read_only and page_view(demo).who == "viewer"
    finally:
        context.close()
        demo.stop()


def test_a_students_page_drives_its_own_robot_in_a_process_of_its_own(browser):
    """`sessions`: the page gets a robot of its own, run by a child process; the page's push
    button pushes that robot, and the shared one (held: no page shows it) is left alone."""
    from dcm_stepping.demo.sim.process import SimProcess
    from dcm_stepping.demo.web.app import DemoApp

    demo = DemoApp(port=0, robot="active", preset="walk", sessions=1)
    demo.start()
    try:
        p = Page(browser, demo.url)
        (session,) = demo.sessions.values()
        assert isinstance(session, SimProcess) and session.alive
        assert page_view(demo).sim is session and not page_view(demo).read_only
        shared_pushes = demo.sim.latest().counters.pushes
        for _ in range(3):  # a busy machine now and then loses an input event
            click(p.page.get_by_role("button", name="Push", exact=True))
            if session.wait_for(lambda s: s.counters.pushes >= 1, 15) is not None:
                break
        assert session.latest().counters.pushes >= 1
        assert demo.sim.held and demo.sim.latest().counters.pushes == shared_pushes
        moved = session.wait_for(lambda s: s.t_s > 1.0, 20)
        assert moved is not None and moved.counters.falls == 0
        p.page.close()
        deadline = time.monotonic() + 10
        while (demo.sessions or session.alive) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert demo.sessions == {} and not session.alive
    finally:
        demo.stop()
