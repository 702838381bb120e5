"""Headless Chromium for the browser tests: the page helpers they share (a page of the demo
that counts its websocket frames, clicks and dropdowns that do not wait for software WebGL).

Importing it skips the importing test module where /usr/bin/chromium (Debian package
`chromium`) or playwright is missing.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from dcm_stepping.demo.web.screenshot import CHROMIUM, CHROMIUM_ARGS

if not Path(CHROMIUM).exists():
    pytest.skip(f"{CHROMIUM} is missing (apt-get install -y chromium)", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")

LOAD_TIMEOUT_MS = 60_000
UI_TIMEOUT_MS = 30_000  # a slow, busy machine renders a notification late
# Software WebGL takes all the CPU it gets: render at about 5 frames per second in the tests.
THROTTLE_RENDERING = """(() => {
  const raf = window.requestAnimationFrame.bind(window);
  window.requestAnimationFrame = (callback) => setTimeout(() => raf(callback), 200);
})();"""


def click(locator) -> None:
    """Click without playwright's scroll-and-settle wait (slow under software WebGL)."""
    locator.wait_for(timeout=LOAD_TIMEOUT_MS)
    locator.dispatch_event("click")


def open_tab(page, name: str, shows) -> None:
    """Open the GUI tab `name` until the locator `shows` (something on it) is visible: a click
    sent while a busy page still builds its GUI can be lost."""
    tab = page.get_by_role("tab", name=name)
    for _ in range(3):
        tab.click(force=True, timeout=LOAD_TIMEOUT_MS)
        try:
            shows.first.wait_for(timeout=LOAD_TIMEOUT_MS // 2)
            return
        except sync_api.TimeoutError:
            continue
    shows.first.wait_for(timeout=LOAD_TIMEOUT_MS)  # raises, naming what did not show


def select(page, label: str, option: str) -> None:
    """Pick `option` in the dropdown labelled `label` (opening it again if it did not open)."""
    box = page.get_by_label(label, exact=True)
    item = page.get_by_role("option", name=option, exact=True)
    for _ in range(3):
        if not item.is_visible():
            box.click(force=True, timeout=LOAD_TIMEOUT_MS)
        try:
            item.wait_for(timeout=10_000)
        except sync_api.TimeoutError:
            continue
        item.dispatch_event("click")
        return
    pytest.fail(f"the dropdown {label!r} did not open")


def chromium() -> Iterator:
    """A headless Chromium for the length of a fixture (`yield from chromium()`)."""
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=list(CHROMIUM_ARGS))
        yield browser
        browser.close()


class Page:
    """A page of the demo and the websocket frames it received."""

    def __init__(self, browser, url: str) -> None:
        self.page = browser.new_page(viewport={"width": 1000, "height": 700})
        self.page.add_init_script(THROTTLE_RENDERING)
        self.frames = 0
        self.page.on("websocket", lambda ws: ws.on("framereceived", self._count))
        self.page.goto(url)
        self.page.get_by_role("button", name="Push", exact=True).wait_for(timeout=LOAD_TIMEOUT_MS)

    def _count(self, _frame) -> None:
        self.frames += 1

    def frame_rate(self, seconds: float = 1.5, *others: Page) -> list[float]:
        """Websocket frames per second received by this page (and `others`, at the same time)."""
        pages = (self, *others)
        start, t0 = [q.frames for q in pages], time.perf_counter()
        self.page.wait_for_timeout(int(1000 * seconds))
        elapsed = time.perf_counter() - t0
        return [(q.frames - n) / elapsed for q, n in zip(pages, start, strict=True)]
