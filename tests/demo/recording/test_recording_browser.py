"""A saved recording in headless Chromium, opened from file:// with the network blocked: it
plays, and the scene differs between two instants of its timeline (and not at one instant)."""

from __future__ import annotations

import io

import numpy as np
from browser_page import CHROMIUM, CHROMIUM_ARGS, LOAD_TIMEOUT_MS, THROTTLE_RENDERING, sync_api
from PIL import Image

EARLY_S, LATE_S = 0.2, 2.9  # standing still, then mid-walk (the robot walked about 0.3 m)


def _scene_at(page, t_s: float):
    """The scene's pixels after scrubbing to `t_s` with the time box (which pauses)."""
    page.locator("input[inputmode='decimal']").first.fill(f"{t_s:.1f}")
    page.wait_for_timeout(2500)  # a few frames of software WebGL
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
