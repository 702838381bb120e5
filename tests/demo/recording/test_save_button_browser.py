"""The live page's "Save recording" button in headless Chromium: the browser downloads the
last seconds of the page's robot as a recording, and the simulation runs on."""

from __future__ import annotations

import time

import pytest
from browser_page import LOAD_TIMEOUT_MS, Page, chromium, click
from conftest import recorded_messages

from dcm_stepping.demo.recording.frames import FRAME_RATE_HZ
from dcm_stepping.demo.recording.page import kept_frames

DEMO_APP = {"host": "127.0.0.1", "robot": "active", "preset": "walk"}  # conftest's `app`


def _wait_until_the_page_has_shown(app, seconds: float, timeout_s: float = 120.0) -> None:
    """Until the page's own history holds `seconds` of its robot (it starts with the page)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        views = list(app.views.values())
        if views and len(kept_frames(views[0].history)) > seconds * FRAME_RATE_HZ:
            return
        time.sleep(0.5)
    pytest.fail(f"the page did not show {seconds} s of its robot in {timeout_s} s")


def test_save_recording_downloads_the_pages_last_seconds(app, tmp_path):
    for browser in chromium():
        page = Page(browser, app.url)
        _wait_until_the_page_has_shown(app, seconds=2.0)
        with page.page.expect_download(timeout=LOAD_TIMEOUT_MS) as download:
            click(page.page.get_by_role("button", name="Save recording", exact=True))
        path = tmp_path / download.value.suggested_filename
        download.value.save_as(path)
        page.page.get_by_text("Recording saved").first.wait_for(timeout=LOAD_TIMEOUT_MS)
        page.page.close()
    assert path.name.startswith("dcm-stepping-active-") and path.suffix == ".html"
    recording = recorded_messages(path.read_text())
    assert recording["durationSeconds"] > 1.0  # the seconds the page had shown
    pelvis = [
        message["position"]
        for _, message in recording["messages"]
        if message["type"] == "SetPositionMessage" and message["name"] == "/robot_active/pelvis"
    ]
    assert len(pelvis) > 10 and pelvis[0] != pelvis[-1]
    t_saved = app.sim.latest().t_s
    assert app.sim.wait_for(lambda s: s.t_s > t_saved + 0.5, 30.0) is not None  # runs on
