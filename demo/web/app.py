"""The web demo: a viser server showing the simulation thread's snapshots, and its controls.

`DemoApp.start()` starts the simulation thread, the viser server and a publisher thread. The
publisher reads the latest snapshot about 30 times a second and moves the scene in one atomic
batch; every 0.2 s it also updates the plots, the status line and the controls, turns new
simulation events (falls, instabilities, errors, QP failures, refusals) into notifications, and
moves each client's camera along with the robot. It never touches MuJoCo data: everything it
shows comes from snapshots. `demo.web.guard` decides what the websocket lets in; a drag that
its client's disconnection ends is dropped, never applied.
"""

from __future__ import annotations

import html
import logging
import math
import threading
import time
from dataclasses import dataclass

import numpy as np
import viser
from dcm_stepping.demo.sim.snapshot import Snapshot
from dcm_stepping.demo.sim.thread import SimThread
from dcm_stepping.demo.web.controls import Controls
from dcm_stepping.demo.web.guard import WebGuard, harden
from dcm_stepping.demo.web.plots import DcmPlots
from dcm_stepping.demo.web.scene import SceneView
from dcm_stepping.demo.web.teaching import TOPICS, load_topic
from dcm_stepping.robots.model import load_robot

log = logging.getLogger(__name__)
FRAME_PERIOD_S = 1.0 / 30.0
SLOW_PERIOD_S = 0.2  # plots, status, controls, notifications, camera
DRAG_BODY_WEIGHTS_PER_M = 0.4  # a 0.25 m drag pushes with 10 % of the body weight
DRAG_MAX_BODY_WEIGHTS = 1.0
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
NOTIFY_MIN_INTERVAL_S = 2.0  # per kind of event
EVENT_STYLE = {  # kind -> (notification title, colour)
    "fall": ("Fall", "orange"),
    "unstable": ("Unstable simulation", "red"),
    "error": ("Error", "red"),
    "qp": ("QP failure", "orange"),
    "refused": ("Refused", "red"),
    "info": ("Info", "blue"),
}
CAMERA_OFFSET_M = np.array([2.1, -1.3, 1.05])  # front right of the robot (it walks along +x)
CAMERA_LOOK_AT_M = np.array([0.0, 0.35, 0.5])  # beside the pelvis: robot clear of the panel
CAMERA_ROBOT_HEIGHT_M = 0.84  # the view above is for a pelvis this high; others scale it
FOLLOW_TOLERANCE_M = 0.01
CAMERA_PLACE_S = 5.0  # a new page's view is set this long (the page may reset it once)


def status_html(s: Snapshot) -> str:
    """The status line: four lines of fixed height, so the panel below never jumps."""
    c = s.counters
    if s.paused:
        rtf = "paused"
    elif math.isfinite(s.real_time_factor):
        rtf = f"{s.real_time_factor:.2f}"
    else:
        rtf = "..."
    phase = s.phase.replace("_", " ") + (f", swing {s.swing_side}" if s.swing_side else "")
    controller = f"{s.controller_ms:.1f} ms/tick" if math.isfinite(s.controller_ms) else "-"
    unstable = f" ({c.unstable} unstable)" if c.unstable else ""
    fallback = "" if s.qp_solved else ' <b style="color: #d9480f">fallback acting</b>'
    lines = (
        f"<b>t</b> {s.t_s:.1f} s &middot; <b>steps</b> {s.steps} &middot; <b>falls</b> {c.falls}"
        f"{unstable} &middot; <b>resets</b> {c.resets}",
        f"<b>real-time factor</b> {rtf} (target {s.speed:.1f}) &middot; <b>QP failures</b>"
        f" {c.qp_failures}{fallback} &middot; <b>errors</b> {c.errors}",
        f"{html.escape(s.robot_title)} &middot; preset <i>{html.escape(s.scenario)}</i>",
        f"{phase} &middot; DCM error {100 * s.dcm_error_m:.1f} cm &middot; controller {controller}",
    )
    rows = "".join(f'<div style="{_LINE_STYLE}">{line}</div>' for line in lines)
    return f'<div style="{_BOX_STYLE}">{rows}</div>'


_BOX_STYLE = "height: 5.8em; font-size: 0.8em; line-height: 1.45em; padding: 0 0.75em;"
_LINE_STYLE = "white-space: nowrap; overflow: hidden; text-overflow: ellipsis;"


@dataclass(frozen=True, eq=False)
class DragPush:
    """The push a drag on the robot describes (world frame, horizontal)."""

    force_n: float
    direction_deg: float  # 0 = +x (forward), 90 = +y (the robot's left)
    force_world: np.ndarray  # (3,)


def drag_point(position) -> np.ndarray | None:
    """A drag event's position as a finite 3-vector, or None (a page may send anything)."""
    try:
        point = np.asarray(position, dtype=float)
    except (TypeError, ValueError):
        return None
    return point if point.shape == (3,) and np.all(np.isfinite(point)) else None


def drag_to_push(start_world, end_world, body_weight_n: float) -> DragPush:
    """Direction: the drag's horizontal direction; force: `DRAG_BODY_WEIGHTS_PER_M` body
    weights per metre of drag, at most `DRAG_MAX_BODY_WEIGHTS`."""
    d = np.asarray(end_world, dtype=float) - np.asarray(start_world, dtype=float)
    length_m = float(np.hypot(d[0], d[1]))
    force_n = min(DRAG_BODY_WEIGHTS_PER_M * length_m, DRAG_MAX_BODY_WEIGHTS) * body_weight_n
    angle = math.atan2(d[1], d[0])
    force_world = force_n * np.array([math.cos(angle), math.sin(angle), 0.0])
    return DragPush(force_n, math.degrees(angle), force_world)


class DemoApp:
    """The server, the simulation thread and the publisher; `start`, then `stop`."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8080,
        robot: str = "active",
        preset: str | None = None,
        publish_hz: float = 30.0,
    ) -> None:
        self.host, self.requested_port = host, port
        self.sim = SimThread(robot, preset, publish_hz=publish_hz)
        self.frames_published = 0
        self._stopping = threading.Event()
        self._models: dict[str, object] = {}
        self._last_seq = -1
        self._last_event_seq = 0
        self._placing_until: dict[int, float] = {}
        self._view_scale = 1.0  # camera offsets times the robot's pelvis height over 0.84 m
        self._last_notified: dict[str, float] = {}
        self._dragging: set[int] = set()  # clients with a drag on the robot under way
        self.guard: WebGuard | None = None
        self._thread = threading.Thread(target=self._loop, name="dcm-web", daemon=True)

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}"

    def start(self) -> None:
        self.sim.start()
        self.server = viser.ViserServer(
            host=self.host, port=self.requested_port, label="DCM stepping", verbose=False
        )
        self.port = self.server.get_port()
        self.guard = harden(self.server, loopback=self.host in LOOPBACK_HOSTS)
        gui = self.server.gui
        # no public share link: the page's share button (which would request one) is hidden
        gui.configure_theme(show_share_button=False)
        self.status = gui.add_html(status_html(self.sim.latest()))
        tabs = gui.add_tab_group()
        with tabs.add_tab("Controls"):
            self.controls = Controls(self.server, self.sim)
        with tabs.add_tab("Plots"):
            self.plots = DcmPlots(gui)
        with tabs.add_tab("Learn"):
            self._add_teaching(gui)
        self.scene = SceneView(self.server)
        self.server.initial_camera.position = tuple(CAMERA_LOOK_AT_M + CAMERA_OFFSET_M)
        self.server.initial_camera.look_at = tuple(CAMERA_LOOK_AT_M)  # the robot starts at 0
        self.server.on_client_disconnect(self._on_disconnect)
        self._last_event_seq = max((e.seq for e in self.sim.latest().events), default=0)
        self._thread.start()

    def stop(self) -> None:
        self._stopping.set()
        if self._thread.is_alive():
            self._thread.join(2.0)
        self.sim.stop()
        if hasattr(self, "server"):
            self.server.stop()

    def _on_disconnect(self, client) -> None:
        self._placing_until.pop(client.client_id, None)
        if client.client_id in self._dragging:  # viser normally ends the drag first
            self._end_drag(client.client_id)

    def _add_teaching(self, gui: viser.GuiApi) -> None:
        topic = gui.add_dropdown("Topic", tuple(TOPICS), hint="teaching notes (static/*.md)")
        text = gui.add_markdown(load_topic(TOPICS[topic.value]))
        shown = [topic.value]

        @topic.on_update
        def _(_event) -> None:
            if topic.value not in TOPICS:  # not one of the options: a page sent it
                topic.value = shown[0]
                return
            shown[0] = topic.value
            text.content = load_topic(TOPICS[topic.value])

    # -- the publisher --------------------------------------------------------------------
    def _loop(self) -> None:
        next_frame = next_slow = time.perf_counter()
        while not self._stopping.is_set():
            now = time.perf_counter()
            try:
                self._frame()
                if now >= next_slow:
                    self._slow_update()
                    next_slow = now + SLOW_PERIOD_S
            except Exception:  # the page must keep going whatever a frame does
                log.exception("web: update failed")
            next_frame = max(next_frame + FRAME_PERIOD_S, time.perf_counter() - FRAME_PERIOD_S)
            self._stopping.wait(max(next_frame - time.perf_counter(), 0.001))

    def _frame(self) -> None:
        snapshot = self.sim.latest()
        if snapshot.robot != self.scene.robot_name:
            if snapshot.robot not in self._models:
                self._models[snapshot.robot] = load_robot(snapshot.robot)
            models = self._models[snapshot.robot]
            foot = models.spec.feet[0]
            robot = self.scene.set_robot(
                snapshot.robot, models.mj_model, (2 * foot.half_length_m, 2 * foot.half_width_m)
            )
            self._view_scale = models.spec.nominal_base_height_m / CAMERA_ROBOT_HEIGHT_M
            self._placing_until.clear()  # every page's view is set again, to this robot's size
            for mesh in robot.meshes:
                mesh.on_drag("left")(self.on_robot_drag)
            self._last_seq = -1
        if snapshot.seq == self._last_seq or not self.server.get_clients():
            return  # nothing new, or nobody to show it to (a new page gets the last state)
        with self.server.atomic():
            self.scene.update(snapshot)
        self._last_seq = snapshot.seq
        self.frames_published += 1

    def _slow_update(self) -> None:
        snapshot = self.sim.latest()
        self.plots.update(snapshot.series)
        self.controls.sync(snapshot)
        self.status.content = status_html(snapshot)
        clients = list(self.server.get_clients().values())
        for event in snapshot.events:
            if event.seq <= self._last_event_seq:
                continue
            self._last_event_seq = event.seq
            # a "refused" event is a command the thread refused when it applied it (it had
            # become invalid after it was sent): everyone is told, as the sender is unknown
            now = time.monotonic()
            if now - self._last_notified.get(event.kind, -math.inf) < NOTIFY_MIN_INTERVAL_S:
                continue  # a burst (falls in a row): the status line counts them
            self._last_notified[event.kind] = now
            title, color = EVENT_STYLE.get(event.kind, (event.kind, None))
            for client in clients:
                client.add_notification(title, event.message, color=color, auto_close_seconds=6.0)
        self._follow(snapshot, clients)

    def _follow(self, snapshot: Snapshot, clients) -> None:
        """Keep each client's look-at point beside the robot. For the first seconds of a
        client the whole view is set (front right of the robot); later only translated, so
        the view direction and distance stay as the user left them."""
        if not self.controls.follow.value:
            return
        scale = self._view_scale
        offset = scale * CAMERA_OFFSET_M
        target = np.array([*snapshot.push_point_world[:2], 0.0]) + scale * CAMERA_LOOK_AT_M
        now = time.monotonic()
        for client in clients:
            camera = client.camera
            if not (np.all(np.isfinite(camera.position)) and np.all(np.isfinite(camera.look_at))):
                continue  # a page that reports no usable view is left alone
            placing = now < self._placing_until.setdefault(client.client_id, now + CAMERA_PLACE_S)
            if placing and np.linalg.norm(camera.position - camera.look_at - offset) > 0.01:
                camera.look_at = target  # before the page has settled its own initial view
                camera.position = target + offset
                camera.look_at = target
                continue
            shift = target - np.asarray(camera.look_at)
            if np.linalg.norm(shift) > FOLLOW_TOLERANCE_M:
                camera.position = np.asarray(camera.position) + shift

    # -- pushing by dragging on the robot -------------------------------------------------
    async def on_robot_drag(self, event) -> None:
        """A drag on the robot's meshes: show the push while dragging, apply it on release.
        A drag that ends because its client went away (viser ends it then) is dropped."""
        client_id = event.client_id
        start, end = drag_point(event.start_position), drag_point(event.end_position)
        if start is None or end is None:
            self._end_drag(client_id)
            return
        push = drag_to_push(start, end, self.sim.latest().body_weight_n)
        if event.phase in ("start", "update"):
            self._dragging.add(client_id)
            self.scene.show_drag(start, push.force_world)
            return
        self._end_drag(client_id)
        if client_id not in self.server.get_clients():
            log.info("client %s left during a drag: no push", client_id)
            return
        if push.force_n >= 1.0:
            self.controls.submit_push(event.client, push.force_n, push.direction_deg)

    def _end_drag(self, client_id: int) -> None:
        self._dragging.discard(client_id)
        self.scene.show_drag(None, None)
