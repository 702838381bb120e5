"""A screenshot of the web demo mid-walk (robot, footprints, plots) for the README.

    python -m dcm_stepping.demo.web.screenshot static/screenshot.png [--preset walk-push]
        [--sim-seconds S]
    python -m dcm_stepping.demo.web.screenshot static/talos.png --robot talos --tab Controls

Starts the demo on a free local port, lets the simulation run to `--sim-seconds` (default:
0.2 s into the preset's push, or 4.8 s without one; `--robot`: that robot walking, the `walk`
preset's run with its own gait defaults), pauses it there, opens the page in
headless Chromium (/usr/bin/chromium, software WebGL), shows the plots tab and saves the page
as PNG.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from dcm_stepping.demo.cli.paths import writable_file
from dcm_stepping.demo.web.presets import WEB_PRESETS

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


def take_screenshot(
    out: Path,
    preset: str = "walk-push",
    sim_seconds: float | None = None,
    width: int = 1600,
    height: int = 900,
    tab: str = "Plots",
    robot: str | None = None,
) -> Path:
    from playwright.sync_api import sync_playwright

    from dcm_stepping.demo.sim import commands as cmd
    from dcm_stepping.demo.web.app import DemoApp

    if not Path(CHROMIUM).exists():
        raise RuntimeError(f"{CHROMIUM} is missing: apt-get install -y chromium")
    config = WEB_PRESETS[preset].config
    if robot is not None:  # that robot walking (its own gait defaults), no preset's push
        config = replace(WEB_PRESETS["walk"].config, robot=robot)
        preset = None
    if sim_seconds is None:
        push = config.push()
        sim_seconds = 4.8 if push is None else push.start_s + 0.2
    app = DemoApp(port=0, robot=config.robot, preset=preset)
    app.start()
    try:
        reached = app.sim.wait_for(lambda s: s.t_s >= sim_seconds, timeout_s=60 + 20 * sim_seconds)
        app.sim.submit(cmd.SetPaused(True))
        if reached is None or app.sim.wait_for(lambda s: s.paused, 5.0) is None:
            raise RuntimeError(f"the simulation did not reach t = {sim_seconds} s")
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=CHROMIUM, args=list(CHROMIUM_ARGS))
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(app.url)
            page.get_by_text(tab, exact=True).click(timeout=30_000)
            close = page.locator(".mantine-Notification-closeButton")  # viser's WebGL notice
            for k in range(close.count()):
                close.nth(k).click()
            page.wait_for_timeout(4000)  # camera, scene and plots settle (software WebGL)
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out))
            browser.close()
    finally:
        app.stop()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path, help="PNG file to write")
    parser.add_argument("--preset", choices=list(WEB_PRESETS), default="walk-push")
    parser.add_argument("--sim-seconds", type=float, help="simulated time to show")
    parser.add_argument("--tab", choices=("Controls", "Plots", "Learn"), default="Plots")
    parser.add_argument("--robot", metavar="NAME|PATH", help="that robot walking, not a preset")
    args = parser.parse_args(argv)
    try:
        writable_file(args.out, "out")
    except ValueError as error:
        parser.error(str(error))
    try:
        path = take_screenshot(
            args.out, args.preset, args.sim_seconds, tab=args.tab, robot=args.robot
        )
    except RuntimeError as error:
        print(f"screenshot: {error}", file=sys.stderr)
        return 1
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
