"""One page's view of one simulation: its status line, panel, plots, notes and 3D scene.

Every page (viser client) has its own `ClientView` on `client.gui` and `client.scene`: the
presenter's and the viewers' show the shared simulation thread, a student's (`--sessions`) its
own. A viewer's view is `read_only`: every control disabled, its drags ignored. The app's
publisher calls `frame` about 30 times a second and `slow_update` every 0.2 s; both read
snapshots only, never MuJoCo data.
"""

from __future__ import annotations

import html
import logging
import math
import time
from dataclasses import dataclass

import numpy as np
import viser

from dcm_stepping.controllers.capture.capture_check import FALL_EXPECTED
from dcm_stepping.demo.compare.twin import TwinView
from dcm_stepping.demo.exercise.status import ExerciseStatus
from dcm_stepping.demo.lessons.panel import EquationPanel
from dcm_stepping.demo.recording.page import SaveRecordingButton, kept_frames
from dcm_stepping.demo.rewind.history import SnapshotHistory
from dcm_stepping.demo.rewind.panel import RewindPanel
from dcm_stepping.demo.sim.process import SimProcess
from dcm_stepping.demo.sim.snapshot import Snapshot
from dcm_stepping.demo.sim.thread import SimThread
from dcm_stepping.demo.web.controls import Controls
from dcm_stepping.demo.web.plots import DcmPlots
from dcm_stepping.demo.web.scene import SceneView
from dcm_stepping.demo.web.teaching import TOPICS, load_topic

log = logging.getLogger(__name__)
DRAG_BODY_WEIGHTS_PER_M = 0.4  # a 0.25 m drag pushes with 10 % of the body weight
DRAG_MAX_BODY_WEIGHTS = 1.0
NOTIFY_MIN_INTERVAL_S = 2.0  # per kind of event
EVENT_STYLE = {  # kind -> (notification title, colour)
    "fall": ("Fall", "orange"),
    "unstable": ("Unstable simulation", "red"),
    "error": ("Error", "red"),
    "qp": ("QP failure", "orange"),
    "refused": ("Refused", "red"),
    "info": ("Info", "blue"),
    "exercise": ("Your code", "red"),
}
CAMERA_OFFSET_M = np.array([2.1, -1.3, 1.05])  # front right of the robot (it walks along +x)
CAMERA_LOOK_AT_M = np.array([0.0, 0.35, 0.5])  # beside the pelvis: robot clear of the panel
CAMERA_ROBOT_HEIGHT_M = 0.84  # the view above is for a pelvis this high; others scale it
FOLLOW_TOLERANCE_M = 0.01
CAMERA_PLACE_S = 5.0  # a new page's view is set this long (the page may reset it once)


def status_html(s: Snapshot, who: str = "") -> str:
    """The status line: four lines of fixed height, so the panel below never jumps; `who`
    (the page's role) leads the third line."""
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
    if c.last_qp_failure:  # when and where at a glance, the rows and joints on hover
        when = html.escape(c.last_qp_failure.split(": ")[0])
        fallback += f' <span title="{html.escape(c.last_qp_failure)}">(last: {when})</span>'
    if c.joint_limit_ticks_dropped:  # rank 0 met without the joint limits on these ticks
        fallback += f" ({c.joint_limit_ticks_dropped} ticks without joint limits)"
    who = f"<b>{html.escape(who)}</b> &middot; " if who else ""
    lines = (
        f"<b>t</b> {s.t_s:.1f} s &middot; <b>steps</b> {s.steps} &middot; <b>falls</b> {c.falls}"
        f"{unstable} &middot; <b>resets</b> {c.resets}",
        f"<b>real-time factor</b> {rtf} (target {s.speed:.1f}) &middot; <b>QP failures</b>"
        f" {c.qp_failures}{fallback} &middot; <b>errors</b> {c.errors}",
        f"{who}{html.escape(s.robot_title)} &middot; preset <i>{html.escape(s.scenario)}</i>",
        f"{phase} &middot; DCM error {100 * s.dcm_error_m:.1f} cm &middot; controller {controller}",
    )
    if s.fall_expected:  # the capture region and the reachable region do not meet
        lines = (*lines[:3], f'{phase} &middot; <b style="color: #d9480f">{FALL_EXPECTED}</b>')
    rows = "".join(f'<div style="{_LINE_STYLE}">{line}</div>' for line in lines)
    if s.exercise is None:
        return f'<div style="{_BOX_STYLE}">{rows}</div>'
    return f'<div style="{_BOX_STYLE}">{rows}</div>{exercise_html(s.exercise)}'


def exercise_html(e: ExerciseStatus) -> str:
    """The student's file under the status line: its functions, or the error that paused."""
    names = ", ".join(e.functions) or "none"
    head = f"<b>your code</b> {html.escape(e.path)}: {html.escape(names)}"
    if e.error is None:
        return f'<div style="{_EXERCISE_STYLE}">{head} &middot; running</div>'
    line = f"line {e.error_line}" if e.error_line is not None else "error"
    return (
        f'<div style="{_EXERCISE_STYLE}">{head} &middot; <b style="color: #c92a2a">paused, '
        f'{line}</b><div style="color: #c92a2a; white-space: pre-wrap">{html.escape(e.error)}'
        "</div>fix the file: it is loaded again when saved</div>"
    )


_BOX_STYLE = "height: 5.8em; font-size: 0.8em; line-height: 1.45em; padding: 0 0.75em;"
_LINE_STYLE = "white-space: nowrap; overflow: hidden; text-overflow: ellipsis;"
_EXERCISE_STYLE = "font-size: 0.8em; line-height: 1.45em; padding: 0.3em 0.75em;"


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


class ClientView:
    """`client`'s page (of `server`) showing `sim`; `models(name)` gives a robot's (cached)
    models; `who` names the page's role on its status line."""

    def __init__(
        self,
        server: viser.ViserServer,
        client: viser.ClientHandle,
        sim: SimThread | SimProcess,
        read_only: bool,
        models,
        who: str,
    ) -> None:
        self.server, self.client, self.sim = server, client, sim
        self.read_only, self.who = read_only, who
        self._models = models
        self.last_seq = -1
        self._last_event_seq = max((e.seq for e in sim.latest().events), default=0)
        self._last_notified: dict[str, float] = {}
        self._placing_until = math.inf  # set at the first camera follow
        self._view_scale = 1.0  # camera offsets times the robot's pelvis height over 0.84 m
        self.dragging = False
        gui = client.gui
        self.status = gui.add_html(status_html(sim.latest(), who))
        tabs = gui.add_tab_group()
        self.history = SnapshotHistory()  # the last 25 s shown, to rewind (demo.rewind)
        with tabs.add_tab("Controls"):
            self.controls = Controls(client, sim, read_only)
            with gui.add_folder("Recording"):
                self.save = SaveRecordingButton(
                    gui,
                    client,
                    lambda: kept_frames(self.history),
                    models,
                    lambda frames_a: self.twin.recording_frames(frames_a),
                )
        with tabs.add_tab("Plots"):
            self.plots = DcmPlots(gui)
        with tabs.add_tab("Learn"):
            topic = self._add_teaching(gui)
        with tabs.add_tab("Rewind"):
            self.rewind = RewindPanel(gui, sim, self.history, read_only)
            self.equations = EquationPanel(gui)
        with tabs.add_tab("Compare"):
            self.twin = TwinView(gui, client, sim, models, self.controls, read_only)
        self.rewind.twin = self.twin  # with B beside A, the Rewind tab acts on both
        # what a viewer may still change: its own page's topic, camera and downloads (viser's uuids)
        self.view_only_uuids = frozenset(
            handle._impl.uuid for handle in (topic, self.controls.follow, self.save.button)
        )
        self.scene = SceneView(client)

    def _add_teaching(self, gui: viser.GuiApi):
        topic = gui.add_dropdown("Topic", tuple(TOPICS), hint="teaching notes (static/*.md)")
        text = gui.add_markdown(load_topic(TOPICS[topic.value]))
        shown = [topic.value]

        @topic.on_update
        async def _(_event) -> None:
            if topic.value not in TOPICS:  # not one of the options: a page sent it
                topic.value = shown[0]
                return
            shown[0] = topic.value
            text.content = load_topic(TOPICS[topic.value])

        return topic

    def frame(self) -> bool:
        """Move the scene to the latest snapshot, or the rewound one (a robot switch redraws
        it); True if sent."""
        latest = self.sim.latest()
        self.history.add(latest)
        self.twin.keep()
        self.rewind.advance()
        snapshot = self.rewind.shown() or latest
        if snapshot.robot != self.scene.robot_name:
            models = self._models(snapshot.robot)
            foot = models.spec.feet[0]
            robot = self.scene.set_robot(
                snapshot.robot, models.mj_model, (2 * foot.half_length_m, 2 * foot.half_width_m)
            )
            self._view_scale = models.spec.nominal_base_height_m / CAMERA_ROBOT_HEIGHT_M
            self._placing_until = math.inf  # the view is set again, to this robot's size
            if not self.read_only:
                for mesh in robot.meshes:
                    mesh.on_drag("left")(self.on_robot_drag)
            self.last_seq = -1
        if snapshot.seq == self.last_seq:
            return False
        with self.client.atomic():
            self.scene.update(snapshot)
            self.twin.frame(self.rewind.shown())
        self.last_seq = snapshot.seq
        return True

    def slow_update(self) -> None:
        snapshot = self.sim.latest()
        shown = self.rewind.shown()
        # rewound: the plot window up to that instant
        series = snapshot.series if shown is None else self.history.series_at(shown)
        self.plots.update(series)
        label = "live" if shown is None else f"rewound to t = {shown.t_s:.3f} s"
        self.equations.update((shown or snapshot).equations, label)
        self.controls.sync(snapshot)
        self.twin.slow_update(shown, series)
        self.status.content = status_html(snapshot, self.who)
        for event in snapshot.events:
            if event.seq <= self._last_event_seq:
                continue
            self._last_event_seq = event.seq
            # a "refused" event is a command the thread refused when it applied it (it had
            # become invalid after it was sent): every page of it is told
            now = time.monotonic()
            if now - self._last_notified.get(event.kind, -math.inf) < NOTIFY_MIN_INTERVAL_S:
                continue  # a burst (falls in a row): the status line counts them
            self._last_notified[event.kind] = now
            title, color = EVENT_STYLE.get(event.kind, (event.kind, None))
            self.client.add_notification(title, event.message, color=color, auto_close_seconds=6.0)
        self._follow(snapshot)

    def _follow(self, snapshot: Snapshot) -> None:
        """Keep the look-at point beside the robot. For the first seconds the whole view is
        set (front right of the robot); later only translated, so the view direction and
        distance stay as the user left them."""
        if not self.controls.follow.value:
            return
        scale = self._view_scale
        offset = scale * CAMERA_OFFSET_M
        target = np.array([*snapshot.push_point_world[:2], 0.0]) + scale * CAMERA_LOOK_AT_M
        now = time.monotonic()
        camera = self.client.camera
        if not (np.all(np.isfinite(camera.position)) and np.all(np.isfinite(camera.look_at))):
            return  # a page that reports no usable view is left alone
        if self._placing_until == math.inf:
            self._placing_until = now + CAMERA_PLACE_S
        placing = now < self._placing_until
        if placing and np.linalg.norm(camera.position - camera.look_at - offset) > 0.01:
            camera.look_at = target  # before the page has settled its own initial view
            camera.position = target + offset
            camera.look_at = target
            return
        shift = target - np.asarray(camera.look_at)
        if np.linalg.norm(shift) > FOLLOW_TOLERANCE_M:
            camera.position = np.asarray(camera.position) + shift

    # -- pushing by dragging on the robot -------------------------------------------------
    async def on_robot_drag(self, event) -> None:
        """A drag on the robot's meshes: show the push while dragging, apply it on release.
        A drag that ends because the client went away (viser ends it then) is dropped."""
        start, end = drag_point(event.start_position), drag_point(event.end_position)
        if self.read_only or start is None or end is None:
            self.end_drag()
            return
        push = drag_to_push(start, end, self.sim.latest().body_weight_n)
        if event.phase in ("start", "update"):
            self.dragging = True
            self.scene.show_drag(start, push.force_world)
            return
        self.end_drag()
        if self.client.client_id not in self.server.get_clients():
            log.info("client %s left during a drag: no push", self.client.client_id)
            return
        if push.force_n >= 1.0 and self.twin.active:  # the twin view: the same push on B
            self.twin.push_both(event.client, push.force_n, push.direction_deg)
        elif push.force_n >= 1.0:
            self.controls.submit_push(event.client, push.force_n, push.direction_deg)

    def close(self) -> None:
        """The page left: stop what it started (the twin view's robot B)."""
        self.twin.close()

    def end_drag(self) -> None:
        self.dragging = False
        self.scene.show_drag(None, None)
