"""The web page in headless Chromium: it loads, its controls are there and they act on the
simulation thread's published state; two clients at once work.

Needs /usr/bin/chromium (Debian package `chromium`) and playwright; skipped without them.
The tests check callbacks and state, not frame rates (software WebGL is slow), and need
only a few simulated seconds.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from browser_page import (
    UI_TIMEOUT_MS,
    Page,
    chromium,
    click,
    select,
    sync_api,
)
from viser_ws import page_view

from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode
from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.thread import MAX_LAG_S

DEMO_APP = {"host": "127.0.0.1", "robot": "active", "preset": "walk"}


@pytest.fixture(scope="module")
def browser():
    yield from chromium()


@pytest.fixture(scope="module")
def page(app, browser):
    p = Page(browser, app.url)
    yield p
    p.page.close()


def wait(app, predicate, timeout_s: float = 20.0):
    snapshot = app.sim.wait_for(predicate, timeout_s)
    assert snapshot is not None, "the expected state was not published in time"
    return snapshot


def until(app, action, predicate, attempts: int = 3, timeout_s: float = 15.0):
    """Do `action` (a page interaction) until the published state satisfies `predicate`; a
    busy machine now and then loses an input event, so the action is retried."""
    for _ in range(attempts):
        action()
        snapshot = app.sim.wait_for(predicate, timeout_s)
        if snapshot is not None:
            return snapshot
    pytest.fail(f"the page's action did not reach the simulation in {attempts} attempts")


def restart_walk(app):
    seq = app.sim.latest().counters.resets
    assert app.sim.submit(cmd.LoadScenario("walk")).accepted
    return wait(app, lambda s: s.counters.resets > seq and s.scenario == "walk")


def test_page_loads_with_its_controls(app, page):
    p = page.page
    for label in (
        "Step duration T (s)",
        "Step length (m)",
        "Step width (m)",
        "Turn rate (deg/s)",
        "DCM gain K_xi (1/s)",
    ):
        assert p.get_by_text(label, exact=True).count() == 1, label  # sliders
    for label in ("Speed (x real time)", "Force (body weights)", "Duration (s)", "Direction (deg)"):
        assert p.get_by_text(label, exact=True).count() == 1, label
    for label in ("Robot", "Step adjustment", "Walk", "Paused", "Camera follows robot"):
        assert p.get_by_label(label, exact=True).count() == 1, label  # inputs with a <label>
    for task in ("com", "swing_foot", "posture", "base_orientation"):
        assert p.get_by_label(f"{task} rank", exact=True).count() == 1
    for name in (
        "Reset",
        "Step 10 ms",
        "A: walk, active ankles",
        "B: T + 50 %, with step adjustment",
    ):
        assert p.get_by_role("button", name=name, exact=True).count() == 1, name
    for tab in ("Controls", "Plots", "Learn"):
        assert p.get_by_text(tab, exact=True).count() >= 1
    p.get_by_text("real-time factor").first.wait_for(timeout=UI_TIMEOUT_MS)
    assert len(app.server.get_clients()) >= 1
    assert page.frame_rate()[0] > 5  # scene updates arrive (about 30 per second)


def test_push_button_pushes_the_robot_and_moves_its_dcm(app, page):
    restart_walk(app)
    before = app.sim.latest()
    push_button = page.page.get_by_role("button", name="Push", exact=True)
    pushed = until(
        app,
        lambda: click(push_button),
        lambda s: s.counters.pushes > before.counters.pushes and s.push_force_world[1],
    )
    assert pushed.push_force_world[1] == pytest.approx(0.1 * pushed.body_weight_n, rel=1e-6)
    assert pushed.push_force_world[0] == pytest.approx(0.0, abs=1e-6)  # 90 deg: to the left
    t_push = pushed.t_s
    errors = []

    def deviated(s) -> bool:
        errors.append(s.dcm_world[1] - s.dcm_desired_world[1])
        return s.t_s > t_push + 0.25

    wait(app, deviated, timeout_s=30)
    assert max(errors) > 0.01  # the DCM leaves its plan towards the push (+y)


def test_step_adjustment_mode_changes_the_controller_within_one_step(app, page):
    before = app.sim.latest()
    assert before.parameters.step_adjustment is StepAdjustmentMode.LOCATION
    arrived = []  # simulated time when the page's change reached the server
    control = page_view(app).controls.inputs["step_adjustment"]
    control.on_update(lambda event: arrived.append(app.sim.latest().t_s) if event.client else None)
    timing = until(
        app,
        lambda: select(page.page, "Step adjustment", "timing"),
        lambda s: s.parameters.step_adjustment is StepAdjustmentMode.TIMING,
    )
    assert arrived, "the change did not come through the page's callback"
    assert timing.t_s - arrived[0] < before.parameters.step_duration_s  # within one step
    # in fact at the next tick: what the snapshots can show of it is two publish periods (the
    # newest snapshot when the page's change came in, the first one after the tick that
    # applied it), plus the simulated time a loop that fell behind makes up on the way
    assert timing.t_s - arrived[0] < 2 * app.sim.publish_period_s + MAX_LAG_S
    until(
        app,
        lambda: select(page.page, "Step adjustment", "location"),
        lambda s: s.parameters.step_adjustment is StepAdjustmentMode.LOCATION,
    )


def test_switch_robot_and_preset_from_the_page(app, page):
    p = page.page
    s = until(app, lambda: select(p, "Robot", "passive"), lambda s: s.robot == "passive")
    assert s.hierarchy.name == "posture-first"
    preset = p.get_by_role("button", name="A: walk + lateral push (10 % weight, 0.3 s)", exact=True)
    s = until(app, lambda: click(preset), lambda s: s.scenario == "walk-push")
    assert s.robot == "active" and s.hierarchy.name == "dcm-first"
    assert s.parameters.step_length_m == pytest.approx(0.15)
    # the page's controls follow the published state (the preset switched the robot back)
    sync_api.expect(p.get_by_label("Robot", exact=True)).to_have_value(
        "active", timeout=UI_TIMEOUT_MS
    )


def test_a_refused_edit_says_so_and_keeps_the_last_good_value(app, page):
    p = page.page
    before = app.sim.latest().counters.refused
    # only ranks 1 to 3 exist here: refused when the page sends it
    until(app, lambda: select(p, "com rank", "4"), lambda s: s.counters.refused > before)
    p.get_by_text("Refused", exact=True).first.wait_for(timeout=UI_TIMEOUT_MS)
    assert app.sim.latest().hierarchy.rank_of("com") == 1


def test_two_browser_clients_at_once(app, browser, page):
    second = Page(browser, app.url)
    try:
        deadline = time.monotonic() + 20
        while len(app.server.get_clients()) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert len(app.server.get_clients()) >= 2
        before = app.sim.latest().counters.pushes
        push_button = second.page.get_by_role("button", name="Push", exact=True)
        until(app, lambda: click(push_button), lambda s: s.counters.pushes > before)
        assert min(page.frame_rate(1.5, second)) > 5
    finally:
        second.page.close()
        page.page.bring_to_front()  # a background tab renders nothing


def test_a_fall_is_announced_on_the_page_and_the_robot_reset(app, page):
    restart_walk(app)
    before = app.sim.latest()
    assert app.sim.submit(cmd.ApplyPush(2.0 * before.body_weight_n, 90.0, 1.0)).accepted
    after = wait(app, lambda s: s.counters.falls > before.counters.falls, timeout_s=30)
    assert after.counters.resets > before.counters.resets
    page.page.get_by_text("the robot fell at", exact=False).first.wait_for(timeout=UI_TIMEOUT_MS)


def torso_on_screen(page, save_to: Path, timeout_s: float = 10.0) -> tuple[float, float] | None:
    """Pixel of the robot's torso in a screenshot: the torso box's blue, between the
    notifications (left) and the panel (right); the camera keeps the robot there. Software
    WebGL may show a frame from before the camera settled: screenshots are retaken until the
    torso shows or `timeout_s` has passed. None when it does not show (the last screenshot is
    saved to `save_to`)."""
    from io import BytesIO

    from PIL import Image

    # the torso box is the only clearly blue thing there (geom_rgba 0.20 0.45 0.75); its shade
    # depends on the light and the camera angle (lit face seen as 114 150 173), so it is found
    # by hue, not by exact colour
    deadline = time.monotonic() + timeout_s
    while True:
        shot = page.screenshot()
        image = np.asarray(Image.open(BytesIO(shot)).convert("RGB")).astype(int)
        r, g, b = image[..., 0], image[..., 1], image[..., 2]
        mask = (b - r > 30) & (b - g > 8) & (b > 90)
        mask[:, int(0.62 * image.shape[1]) :] = False  # not the blue buttons of the panel ...
        mask[:, : int(0.33 * image.shape[1])] = False  # ... nor the notifications' blue stripes
        ys, xs = np.nonzero(mask)
        if len(xs) > 200:
            return float(np.median(xs)), float(np.median(ys))
        if time.monotonic() > deadline:
            save_to.write_bytes(shot)
            return None
        page.wait_for_timeout(250)


def centre_camera_on_robot(app, client, timeout_s: float = 20.0) -> None:
    """Camera following on until the page's look-at point is where the app puts it beside the
    robot, then off (the view stays while the test drags)."""
    from dcm_stepping.demo.web.view import CAMERA_LOOK_AT_M

    follow = page_view(app).controls.follow
    follow.value = True
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        snapshot = app.sim.latest()
        target = np.array([*snapshot.push_point_world[:2], 0.0]) + CAMERA_LOOK_AT_M
        if np.linalg.norm(np.asarray(client.camera.look_at) - target) < 0.05:
            break
        time.sleep(0.1)
    follow.value = False
    deadline = time.monotonic() + timeout_s
    while time.time() - client.camera.update_timestamp < 0.5 and time.monotonic() < deadline:
        time.sleep(0.1)  # until the page's camera has settled


def test_dragging_on_the_robot_pushes_it(app, page, tmp_path):
    assert app.sim.submit(cmd.LoadScenario("stand")).accepted
    wait(app, lambda s: s.scenario == "stand")
    p = page.page
    p.bring_to_front()  # hit tests need the page in front (a background tab does not render)
    drags = []  # what the server hears of the gesture, for the failure message
    for mesh in page_view(app).scene.robot.meshes:
        mesh.on_drag("left")(lambda event: drags.append(event.phase))
    try:
        client = min(app.server.get_clients().items())[1]  # the first page's client
        p.wait_for_timeout(1500)  # the reset robot settles
        centre_camera_on_robot(app, client)
        spot = torso_on_screen(p, tmp_path / "no_torso.png")
        if spot is None:  # a view from before the camera arrived: once more
            centre_camera_on_robot(app, client)
            spot = torso_on_screen(p, tmp_path / "no_torso.png")
        assert spot is not None, (
            f"the robot's torso is not in view (screenshot {tmp_path / 'no_torso.png'}; camera "
            f"at {client.camera.position}, looking at {client.camera.look_at}; robot at "
            f"{app.sim.latest().push_point_world})"
        )
        x, y = spot
        before = app.sim.latest().counters.pushes

        def drag() -> None:
            p.mouse.move(x, y)
            p.mouse.down()
            for k in range(1, 7):  # 120 px to the left, giving the page time to see each move
                p.mouse.move(x - 20 * k, y)
                p.wait_for_timeout(50)
            p.mouse.up()

        pushed = None
        for _ in range(3):
            drag()
            pushed = app.sim.wait_for(
                lambda s: s.counters.pushes > before and np.any(s.push_force_world), 15.0
            )
            if pushed is not None:
                break
        assert pushed is not None, f"no push from the drag; drag events seen: {drags}"
    finally:
        page_view(app).controls.follow.value = True
    force = pushed.push_force_world
    assert 10.0 < np.linalg.norm(force) <= pushed.body_weight_n
    assert force[1] < 0  # the camera looks from the robot's front right: screen left is -y
