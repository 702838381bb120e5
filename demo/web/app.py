"""The web demo: a viser server, the shared simulation, each page's view of it or of its own.

`DemoApp.start()` starts the shared simulation (a thread; with sessions, a process), the viser
server and a publisher thread.
Each page that connects gets its own `ClientView` (status, panel, plots, notes, 3D scene):

- a presenter's page (the presenter's token, or any page of a server that asks for none) drives
  the shared robot;
- a viewer's page (the viewer's token) watches the shared robot, every control disabled;
- with `sessions` > 0, a page of a server without a token, or a viewer's page, gets a simulation
  of its own, in a process of its own (`demo.sim.process`: the machine's cores, and all its
  memory back when it ends), while fewer than `sessions` run and every running one keeps up
  with real time (`keeps_up`), one new robot at a time (`admit`); otherwise it watches the
  shared robot, with a notice saying why. The shared robot is held (`SimThread.hold`) while no
  page shows it.

A session ends with its page: its process is stopped and its view dropped. A page's view is built
in a short-lived thread of its own, so connecting never blocks viser's event loop and no thread
outlives its page. The publisher reads the latest snapshots about 30 times a second and moves
each page's scene in one atomic batch; every 0.2 s it also updates plots, status, controls,
notifications and camera (`demo.web.view`). It never touches MuJoCo data. `demo.web.guard`
decides what the websocket lets in, `demo.web.access` who may connect and as what.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import gc
import logging
import math
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import viser

from dcm_stepping.demo.exercise.plugin import ExercisePlugin
from dcm_stepping.demo.sim.process import SimProcess, prepare_workers
from dcm_stepping.demo.sim.snapshot import Snapshot
from dcm_stepping.demo.sim.thread import SimThread
from dcm_stepping.demo.web.access import Access, Role
from dcm_stepping.demo.web.guard import LOOPBACK_NAMES, WebGuard, harden
from dcm_stepping.demo.web.view import CAMERA_LOOK_AT_M, CAMERA_OFFSET_M, ClientView
from dcm_stepping.robots.model import load_robot

log = logging.getLogger(__name__)
FRAME_PERIOD_S = 1.0 / 30.0
SLOW_PERIOD_S = 0.2  # plots, status, controls, notifications, camera
MAX_SESSIONS = 64
KEEP_UP_FRACTION = 0.9  # below 0.9 x its target speed (at most 1): behind (a 2 s window is noisy)
SETTLING_S = 6.0  # a robot's first seconds are slow: not judged for this long after its start
CLOSE_TIMEOUT_S = 5.0
# a page that left between the publisher's look at the views and its update: viser warns that
# the update is never delivered, which is all that happens (the view goes at the disconnect)
warnings.filterwarnings("ignore", message="Queued a .* on a closed connection", module="viser")


def keeps_up(snapshot: Snapshot) -> bool:
    """Whether a simulation holds real time: paused, not measured yet, or at least
    `KEEP_UP_FRACTION` of its target speed (a target above real time counts as 1)."""
    rtf = snapshot.real_time_factor
    if snapshot.paused or not math.isfinite(rtf):
        return True
    return rtf >= KEEP_UP_FRACTION * min(snapshot.speed, 1.0)


@dataclass(frozen=True)
class Admission:
    """Whether a page gets a simulation of its own, and if not, why (shown to it)."""

    own: bool
    notice: str = ""


def admit(running: int, cap: int, snapshots: list[Snapshot], starting: int = 0) -> Admission:
    """A new session while fewer than `cap` run (`running`), none is `starting` (its first
    `SETTLING_S`, which cannot be judged yet) and all `snapshots` keep up: robots are added one
    at a time, each after the machine has shown it holds the last one."""
    if running >= cap:
        return Admission(False, f"all {cap} robots of this class are taken")
    if starting:
        return Admission(False, "another robot is starting; reload in a few seconds for your own")
    behind = [s for s in snapshots if not keeps_up(s)]
    if behind:
        rtf = min(s.real_time_factor for s in behind)
        return Admission(False, f"the machine is at capacity (a robot runs {rtf:.2f} x real time)")
    return Admission(True)


def release_memory() -> None:
    """Collect the pages that left now (a page's view, scene and GUI handles form reference
    cycles, which Python's collector would otherwise reach only later, while new pages fragment
    the heap around them) and hand free memory back to the system (glibc's `malloc_trim`)."""
    gc.collect()
    libc = _libc()
    if libc is not None and hasattr(libc, "malloc_trim"):
        libc.malloc_trim(0)


@functools.cache
def _libc():
    """The C library (None where it cannot be found), looked up once."""
    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name) if name else None
    except OSError:
        return None


class DemoApp:
    """The server, the simulation threads and the publisher; `start`, then `stop`."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8080,
        robot: str = "active",
        preset: str | None = None,
        publish_hz: float = 30.0,
        access: Access | None = None,
        sessions: int = 0,
        exercise: Path | None = None,
    ) -> None:
        if isinstance(sessions, bool) or not isinstance(sessions, int):
            raise ValueError(f"sessions must be a whole number, got {sessions!r}")
        if not 0 <= sessions <= MAX_SESSIONS:
            raise ValueError(f"sessions must be in [0, {MAX_SESSIONS}], got {sessions}")
        self.host, self.requested_port = host, port
        self.robot, self.preset, self.publish_hz = robot, preset, publish_hz
        self.access = access or Access()
        self.session_cap = sessions
        # with sessions, the shared robot too runs in a process: the server's own process then
        # only serves the pages, and no robot competes with them for its interpreter
        shared = SimProcess if sessions > 0 else SimThread
        if exercise is None:
            self.sim = shared(robot, preset, publish_hz=publish_hz)
        else:  # the student's functions run in this process, in the shared robot's thread
            if sessions > 0:
                raise ValueError("--exercise runs one robot in the server: drop --sessions")
            plugin = ExercisePlugin(exercise)
            self.sim = SimThread(robot, preset, publish_hz=publish_hz, exercise=plugin)
        self.frames_published = 0
        self.guard: WebGuard | None = None
        self._stopping = threading.Event()
        self._page_left = threading.Event()  # the publisher then gives the page's memory back
        self._models: dict[str, object] = {}
        self._lock = threading.Lock()  # views, sessions, pending
        self._views: dict[int, ClientView] = {}
        self._sessions: dict[int, SimProcess] = {}
        self._pending: set[int] = set()  # pages whose view is being built
        self._reserved = 0  # sessions admitted, their thread not registered yet
        self._gone: set[int] = set()  # pages that left while their view was being built
        self._thread = threading.Thread(target=self._loop, name="dcm-web", daemon=True)

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}"

    @property
    def views(self) -> dict[int, ClientView]:
        """The pages' views, by viser client id."""
        with self._lock:
            return dict(self._views)

    @property
    def sessions(self) -> dict[int, SimProcess]:
        """The pages' own simulations, by viser client id."""
        with self._lock:
            return dict(self._sessions)

    def start(self) -> None:
        if self.session_cap > 0:
            prepare_workers()  # loads the project in the background, once
        self.sim.start()
        self.server = viser.ViserServer(
            host=self.host, port=self.requested_port, label="DCM stepping", verbose=False
        )
        self.port = self.server.get_port()
        self.guard = harden(self.server, loopback=self.host in LOOPBACK_NAMES, access=self.access)
        if not self.access.open and "token" not in self.guard.installed:
            self.stop()
            raise RuntimeError("cannot check tokens with this viser release: not serving")
        # no public share link: the page's share button (which would request one) is hidden
        self.server.gui.configure_theme(show_share_button=False)
        self.server.initial_camera.position = tuple(CAMERA_LOOK_AT_M + CAMERA_OFFSET_M)
        self.server.initial_camera.look_at = tuple(CAMERA_LOOK_AT_M)  # the robot starts at 0
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        self._hold_unwatched()
        self._thread.start()

    def stop(self) -> None:
        self._stopping.set()
        if self._thread.is_alive():
            self._thread.join(2.0)
        with self._lock:
            sessions = list(self._sessions.values())
            self._sessions.clear()
            self._views.clear()
        for sim in sessions:
            sim.stop()
        self.sim.stop()
        if hasattr(self, "server"):
            self.server.stop()

    def models(self, name: str):
        """Robot `name`'s models for drawing (loaded once)."""
        with self._lock:
            if name not in self._models:
                self._models[name] = load_robot(name)
            return self._models[name]

    # -- pages coming and going -----------------------------------------------------------
    async def _on_connect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._pending.add(client.client_id)
        threading.Thread(
            target=self._open, args=(client,), name="dcm-open-page", daemon=True
        ).start()

    def _open(self, client: viser.ClientHandle) -> None:
        client_id = client.client_id
        session = None
        try:
            role = self.guard.role_of(client_id) if self.guard else Role.PRESENTER
            sim, read_only, notice = self.sim, role is not Role.PRESENTER, ""
            wants_own = self.session_cap > 0 and (self.access.open or role is Role.VIEWER)
            if wants_own:
                admission = self._reserve()
                if admission.own:
                    try:
                        session = SimProcess(self.robot, self.preset, publish_hz=self.publish_hz)
                        session.start()
                    except Exception:
                        log.exception("web: a robot of its own for client %s failed", client_id)
                        session, admission = None, Admission(False, "your robot did not start")
                    finally:
                        with self._lock:
                            self._reserved -= 1
                            if session is not None:
                                self._sessions[client_id] = session
                if session is not None:
                    sim, read_only = session, False
                else:
                    read_only, notice = True, admission.notice
            if self.guard is not None:
                self.guard.set_read_only(client_id, read_only)
            who = "your robot" if session else ("viewer" if read_only else "presenter")
            view = ClientView(self.server, client, sim, read_only, self.models, who)
            with self._lock:
                self._pending.discard(client_id)
                left = client_id in self._gone
                self._gone.discard(client_id)
                if not left:
                    self._views[client_id] = view
                else:
                    self._sessions.pop(client_id, None)
            if left:
                if session is not None:
                    session.stop()
                return
            if self.guard is not None:
                self.guard.view_only_uuids.update(view.view_only_uuids)
            self._hold_unwatched()
            if read_only:
                client.add_notification(
                    "Watching",
                    (notice + ": " if notice else "")
                    + "you watch the shared robot; its controls are the presenter's",
                    color="blue",
                    auto_close_seconds=10.0,
                )
        except Exception:
            log.exception("web: the page of client %s could not be set up", client_id)
            with self._lock:
                self._pending.discard(client_id)
                self._gone.discard(client_id)
            if session is not None:
                with self._lock:
                    self._sessions.pop(client_id, None)
                    self._views.pop(client_id, None)
                session.stop()

    def _reserve(self) -> Admission:
        """`admit`, and if admitted, a place held until the session is registered."""
        with self._lock:
            now = time.monotonic()
            running = [s for s in (self.sim, *self._sessions.values()) if not s.held]
            judged = [s for s in running if now - s.started_at >= SETTLING_S]
            starting = sum(now - s.started_at < SETTLING_S for s in self._sessions.values())
            admission = admit(
                len(self._sessions) + self._reserved,
                self.session_cap,
                [s.latest() for s in judged],
                starting + self._reserved,
            )
            self._reserved += admission.own
        return admission

    async def _on_disconnect(self, client: viser.ClientHandle) -> None:
        client_id = client.client_id
        with self._lock:
            view = self._views.pop(client_id, None)
            session = self._sessions.pop(client_id, None)
            if client_id in self._pending:
                self._gone.add(client_id)
        self._hold_unwatched()
        self._page_left.set()
        if view is not None:
            if self.guard is not None:
                self.guard.view_only_uuids.difference_update(view.view_only_uuids)
            if view.dragging:  # viser normally ends the drag first
                view.end_drag()
            view.close()
        if session is not None:  # stopped in a thread of its own: the loop never waits
            threading.Thread(
                target=session.stop, args=(CLOSE_TIMEOUT_S,), name="dcm-close", daemon=True
            ).start()

    def _hold_unwatched(self) -> None:
        """With sessions, the shared robot runs only while a page shows it: its time goes to
        the students' robots otherwise."""
        if self.session_cap > 0:
            self.sim.hold(not any(v.sim is self.sim for v in self.views.values()))

    # -- the publisher --------------------------------------------------------------------
    def _update_pages(self, slow: bool) -> None:
        """One frame for every page (and, if `slow`, the rest); a method of its own, so that no
        local of the loop keeps a page that has left (and its memory) alive."""
        for client_id, view in self.views.items():
            try:
                self.frames_published += view.frame()
                if slow:
                    view.slow_update()
            except Exception:  # the pages must keep going whatever a frame does
                if client_id in self.server.get_clients():
                    log.exception("web: update failed")

    def _loop(self) -> None:
        next_frame = next_slow = time.perf_counter()
        while not self._stopping.is_set():
            now = time.perf_counter()
            slow = now >= next_slow
            if slow:
                next_slow = now + SLOW_PERIOD_S
                self._hold_unwatched()  # again: pages come and go on two threads
                if self._page_left.is_set():
                    self._page_left.clear()
                    release_memory()
            self._update_pages(slow)
            next_frame = max(next_frame + FRAME_PERIOD_S, time.perf_counter() - FRAME_PERIOD_S)
            self._stopping.wait(max(next_frame - time.perf_counter(), 0.001))
