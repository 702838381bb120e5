"""A saved recording in headless Chromium, opened from file:// with the network blocked: it
plays, and the scene differs between two instants of its timeline (and not at one instant)."""

from __future__ import annotations

import io

import numpy as np
from browser_page import CHROMIUM, CHROMIUM_ARGS, LOAD_TIMEOUT_MS, THROTTLE_RENDERING, sync_api
from PIL import Image

EARLY_S, LATE_S = 1, 3  # whole seconds: standing, then mid-walk (the pelvis 0.2 m further)


def _scene_at(page, t_s: int):
    """The 3D view's pixels after scrubbing to `t_s` by typing it in the time box (which
    pauses there). One keystroke: the box reformats its text on every change."""
    time_box = page.locator("input[inputmode='decimal']").first
    time_box.click(timeout=LOAD_TIMEOUT_MS)
    page.keyboard.press("Control+A")
    page.keyboard.type(str(t_s))
    page.wait_for_timeout(2500)  # a few frames of software WebGL
    assert float(time_box.input_value()) == t_s, time_box.input_value()  # paused there
    box = page.locator("canvas").first.bounding_box()  # the 3D view, not the playback bar
    png = page.screenshot(clip=box, timeout=LOAD_TIMEOUT_MS)
    return np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    """The fraction of pixels whose grey level changed by more than 8 of 255."""
    return float(np.mean(np.abs(a - b) > 8))


def test_a_recording_plays_from_disk_offline_and_moves_the_robot(walk_recording):
    _, path = walk_recording
    requested, console = [], []
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=list(CHROMIUM_ARGS))
        context = browser.new_context(viewport={"width": 640, "height": 440})

        def only_files(route) -> None:
            if route.request.url.startswith("file://"):
                route.continue_()
            else:  # the network: refused, and counted
                requested.append(route.request.url)
                route.abort()

        context.route("**/*", only_files)
        page = context.new_page()
        page.add_init_script(THROTTLE_RENDERING)
        page.on("console", lambda message: console.append(message.text))
        page.goto(path.as_uri())
        page.locator("input[inputmode='decimal']").first.wait_for(timeout=LOAD_TIMEOUT_MS)
        # it plays at once: pause first (the play / pause button leads the playback bar), so
        # that no late tick of the player's clock moves a scrubbed instant on
        page.locator(".mantine-ActionIcon-root").first.click(timeout=LOAD_TIMEOUT_MS)
        page.wait_for_timeout(1000)
        early = _scene_at(page, EARLY_S)
        late = _scene_at(page, LATE_S)
        early_again = _scene_at(page, EARLY_S)
        title = page.title()
        browser.close()
    assert requested == []  # every script and asset came with the file
    assert any("Embedded data loaded" in line for line in console)
    assert title == "walk"
    assert _changed(early, late) > 0.002, "the scene did not change between the two instants"
    assert _changed(early, early_again) < 0.2 * _changed(early, late)
