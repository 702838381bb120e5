"""The page's rewind controls: scrub the kept instants, jump to the push, replay, try again.

The slider counts seconds back from the newest kept instant (0: live). Moving it pauses the
robot and shows that instant (3D scene, plots up to it, equation panel); "Replay" plays the
last N seconds at a chosen speed; "Try again from here" restores the instant shown in the
simulation (`demo.sim.commands.TryAgainFrom`) with the settings as they are now, and runs on.
With the twin view's robot B beside A (`twin`), each acts on both: the shared clock stops, B
is shown at A's instant, and both are restored at it and run on together.
"""

from __future__ import annotations

import math
import time

import viser

from dcm_stepping.demo.rewind.history import KEEP_S, PUBLISH_HZ, SnapshotHistory
from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.snapshot import Snapshot


class RewindPanel:
    def __init__(self, gui: viser.GuiApi, sim, history: SnapshotHistory, read_only: bool) -> None:
        self.sim, self.history, self.read_only = sim, history, read_only
        self.index: float | None = None  # the index of the instant shown (None: live)
        # the instant shown, held (not its index: the kept window slides on until the
        # pause reaches the robot, and a full window shifts every index at each new snapshot)
        self._pinned: Snapshot | None = None
        self._replay: tuple[float, float, int] | None = None  # (wall start, speed, first index)
        self.twin = None  # the page's TwinView (set by the page): B beside A when active
        self.status = gui.add_markdown("Showing: **live**")
        self.back = gui.add_slider(
            "Seconds back",
            min=0.0,
            max=KEEP_S,
            step=1.0 / PUBLISH_HZ,
            initial_value=0.0,
            hint="scrub the kept instants (pauses the robot); 0: live",
        )
        self.to_push = gui.add_button("To the push", hint="the start of the last push kept")
        self.live = gui.add_button("Live", hint="back to the live robot (still paused)")
        self.replay_s = gui.add_slider(
            "Replay last (s)", min=1.0, max=20.0, step=0.5, initial_value=3.0
        )
        self.replay_speed = gui.add_slider(
            "Replay speed", min=0.1, max=1.0, step=0.05, initial_value=0.25
        )
        self.replay = gui.add_button("Replay")
        self.try_again = gui.add_button(
            "Try again from here", hint="restore this instant and run on with today's settings"
        )
        self.back.on_update(self._scrubbed)
        self.to_push.on_click(self._to_push)
        self.live.on_click(lambda _e: self.go_live())
        self.replay.on_click(self._start_replay)
        self.try_again.on_click(self._try_again)
        if read_only:  # a viewer's page: every control disabled, as the Controls tab's
            for handle in (
                self.back,
                self.to_push,
                self.live,
                self.replay_s,
                self.replay_speed,
                self.replay,
                self.try_again,
            ):
                handle.disabled = True

    # -- what the view shows --------------------------------------------------------------
    def shown(self) -> Snapshot | None:
        """The kept snapshot to show, or None for live."""
        return None if self.index is None else self._pinned

    def advance(self) -> None:
        """Move a replay on (called at every frame)."""
        if self._replay is None:
            return
        start, speed, first = self._replay
        index = first + (time.monotonic() - start) * speed * PUBLISH_HZ
        if index >= len(self.history) - 1:
            self._replay = None
            index = len(self.history) - 1
        self.index, self._pinned = index, self.history.at(max(int(index), 0))
        self._label()

    def go_live(self) -> None:
        self.index, self._replay, self._pinned = None, None, None
        self.status.content = "Showing: **live**"

    # -- controls -------------------------------------------------------------------------
    def _twin(self):
        twin = self.twin
        return twin if twin is not None and twin.active else None

    def _pause(self) -> None:
        twin = self._twin()
        if twin is not None and not self.read_only:  # the shared clock stops: both paused
            twin.pause()
        elif not self.read_only and not self.sim.latest().paused:
            self.sim.submit(cmd.SetPaused(True))

    def _show(self, index: int) -> None:
        self._pinned = self.history.at(index)
        self.index, self._replay = float(index), None
        self._label()

    def _label(self) -> None:
        s = self.shown()
        if s is not None:
            kept = self.history.span_s()
            twin = self._twin()
            b = "" if twin is None else twin.b_instant_text(s)
            self.status.content = (
                f"Showing **t = {s.t_s:.3f} s** (run {s.counters.resets}){b}, kept {kept:.1f} s"
            )

    def _in_range(self, handle, event: viser.GuiEvent) -> float | None:
        """A slider's value within its range; None (and the page told) if it is not a number."""
        value = float(handle.value)
        if not math.isfinite(value):
            self._tell(event, f"{handle.label}: {value} is not a number")
            return None
        return min(max(value, handle.min), handle.max)

    def _scrubbed(self, event: viser.GuiEvent) -> None:
        n = len(self.history)
        seconds = self._in_range(self.back, event)
        if seconds is None:
            return
        if seconds <= 0.0 or n == 0:
            self.go_live()
            return
        index = n - 1 - int(round(seconds * PUBLISH_HZ))
        kept_s = self.history.span_s()
        if index < 0 or seconds > kept_s + 1.0 / PUBLISH_HZ:
            self._tell(
                event,
                f"{seconds:.1f} s back is past the kept window ({n} instants, "
                f"{kept_s:.1f} s of simulated time): showing the oldest",
            )
            index = max(index, 0)
        self._show(index)  # held before the pause: the window moves on until it acts
        self._pause()

    def _to_push(self, event: viser.GuiEvent) -> None:
        index = self.history.last_push_start()
        if index is None:
            self._tell(event, "no push in the kept window")
            return
        self._show(index)  # held before the pause: the window moves on until it acts
        self._pause()

    def _start_replay(self, event: viser.GuiEvent) -> None:
        if not len(self.history):
            self._tell(event, "nothing kept yet")
            return
        seconds, speed = (
            self._in_range(self.replay_s, event),
            self._in_range(self.replay_speed, event),
        )
        if seconds is None or speed is None:
            return
        first = self.history.index_before(seconds)
        self._replay = (time.monotonic(), speed, first)
        self._pinned = self.history.at(first)
        self.index = float(first)
        self._pause()

    def _try_again(self, event: viser.GuiEvent) -> None:
        if self.read_only:
            self._tell(event, "view only: the controls are the presenter's")
            return
        s = self.shown()
        if s is None:
            self._tell(event, "scrub to an instant first (the slider, or To the push)")
            return
        twin = self._twin()
        if twin is not None:  # both, at the same instant, then on one clock
            if not twin.try_again_from(event.client, s):
                return
        else:
            receipt = self.sim.submit(cmd.TryAgainFrom(s.counters.resets, s.t_s))
            if not receipt.accepted:
                self._tell(event, receipt.message)
                return
            self.sim.submit(cmd.SetPaused(False))
        self.go_live()
        self.back.value = 0.0

    @staticmethod
    def _tell(event: viser.GuiEvent, message: str) -> None:
        if event.client is not None:
            event.client.add_notification("Rewind", message, color="yellow", auto_close_seconds=6.0)
