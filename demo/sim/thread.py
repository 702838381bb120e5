"""The simulation loop in a background thread: commands in, immutable snapshots out.

The thread owns the `SimRunner` (and through it the MuJoCo data and the controller); nothing
else touches them. Other threads (the web page's callbacks) talk to it through one queue of
validated commands (`demo.sim.commands`) and read the latest `Snapshot` (`demo.sim.snapshot`),
published about `publish_hz` times per wall second. The loop runs at `speed` x real time when
the controller is fast enough, and as fast as it can otherwise, without trying to catch up
(the snapshot reports the real-time factor it reached). Ticks run in bursts up to `RUN_AHEAD_S`
ahead of the wall clock, then the thread sleeps (a sleep per tick costs CPU). Falls and
exceptions in the step are handled by the runner (count, event, reset); anything else is caught
here, so no command can stop the thread. At most `MAX_QUEUED_COMMANDS` commands wait at a time
(a page that floods the channel gets refusals, not unbounded memory). `inject` queues a fault of
`demo.sim.faults`, which `submit` refuses: the page cannot send one.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from dcm_stepping.demo.exercise.plugin import ExercisePlugin
from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.faults import InjectFault
from dcm_stepping.demo.sim.runner import SimRunner
from dcm_stepping.demo.sim.snapshot import Snapshot
from dcm_stepping.demo.web.presets import (
    WEB_PRESETS,
    SimulationFactory,
    default_simulation_factory,
    preset_setup,
    robot_setup,
)
from dcm_stepping.robots.registry import spec_path

log = logging.getLogger(__name__)
MAX_LAG_S = 0.1  # behind real time by more than this: give up catching up
RUN_AHEAD_S = 0.01  # ticks run in bursts up to this far ahead of real time, then one sleep
RTF_WINDOW_S = 2.0
MAX_QUEUED_COMMANDS = 500


@dataclass(frozen=True)
class CommandReceipt:
    """Whether `SimThread.submit` queued a command, and if not, why."""

    accepted: bool
    message: str


def check_setup(robot: str, preset: str | None, publish_hz: float) -> None:
    """A clear error for an unknown robot or preset or a publish rate out of range."""
    spec_path(robot)  # an unknown robot: an error that lists the known ones
    if preset is not None and preset not in WEB_PRESETS:
        raise ValueError(f"unknown preset {preset!r}; presets: {', '.join(WEB_PRESETS)}")
    if not 1.0 <= publish_hz <= 120.0:
        raise ValueError(f"publish rate must be in [1, 120] Hz, got {publish_hz}")


def validate_for(command: object, snapshot: Snapshot):
    """`command` checked against what `snapshot` shows (`demo.sim.commands.validate`)."""
    return cmd.validate(
        command,
        snapshot.parameters,
        snapshot.hierarchy,
        snapshot.body_weight_n,
        tuple(WEB_PRESETS),
    )


class LatestSnapshot:
    """The latest published snapshot, for any thread to read or wait on."""

    def __init__(self, first: Snapshot) -> None:
        self._snapshot = first
        self._new = threading.Condition()

    def get(self) -> Snapshot:
        return self._snapshot

    def publish(self, snapshot: Snapshot) -> None:
        with self._new:
            self._snapshot = snapshot
            self._new.notify_all()

    def wait_for(
        self, predicate: Callable[[Snapshot], bool], timeout_s: float, alive: Callable[[], bool]
    ) -> Snapshot | None:
        """The first snapshot (the current one included) that satisfies `predicate`, or None
        after `timeout_s` or once `alive()` is false."""
        deadline = time.monotonic() + timeout_s
        with self._new:
            while not predicate(self._snapshot):
                left = deadline - time.monotonic()
                if left <= 0 or not alive():
                    return None
                self._new.wait(min(left, 0.1))
            return self._snapshot


class SimThread:
    """The simulation loop in a daemon thread. `submit` commands, read `latest()`."""

    def __init__(
        self,
        robot: str = "active",
        preset: str | None = None,
        factory: SimulationFactory = default_simulation_factory,
        publish_hz: float = 30.0,
        exercise: ExercisePlugin | None = None,
    ) -> None:
        check_setup(robot, preset, publish_hz)
        setup = preset_setup(preset) if preset else robot_setup(robot)
        self._runner = SimRunner(setup, factory, exercise=exercise)
        self._publish_period_s = 1.0 / publish_hz
        self._commands: queue.Queue = queue.Queue(MAX_QUEUED_COMMANDS)
        self._stop = threading.Event()
        self._held = threading.Event()  # `hold`: no ticks while nobody watches
        self.started_at = float("inf")  # time.monotonic() at `start`
        self._refused_lock = threading.Lock()
        self._refused_at_submit = 0
        self._rtf_samples: deque[tuple[float, float]] = deque()
        self._rtf_restarts = self._runner.restarts
        self._seq = 0
        self._latest = LatestSnapshot(self._make_snapshot())
        self._thread = threading.Thread(target=self._run, name="dcm-sim", daemon=True)

    # -- the interface for other threads --------------------------------------------------
    def start(self) -> None:
        self.started_at = time.monotonic()
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop the loop and wait for the thread (at most `timeout_s`)."""
        self._stop.set()
        try:
            self._commands.put_nowait(None)  # wake the loop (a full queue wakes it anyway)
        except queue.Full:
            pass
        if self._thread.is_alive():
            self._thread.join(timeout_s)
        if self._runner.exercise is not None:
            self._runner.exercise.uninstall()  # the project's functions back in this process

    def hold(self, held: bool) -> None:
        """Stop ticking (and publishing) until released, e.g. while no page shows this
        simulation; unlike `SetPaused` no page sees it, and the clock restarts on release."""
        if held:
            self._held.set()
        else:
            self._held.clear()

    @property
    def held(self) -> bool:
        return self._held.is_set()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    @property
    def publish_period_s(self) -> float:
        """Wall time between two published snapshots, s."""
        return self._publish_period_s

    def latest(self) -> Snapshot:
        return self._latest.get()

    def wait_for(self, predicate: Callable[[Snapshot], bool], timeout_s: float) -> Snapshot | None:
        """The first snapshot (the current one included) that satisfies `predicate`, or None."""
        return self._latest.wait_for(predicate, timeout_s, self._thread.is_alive)

    def submit(self, command: object) -> CommandReceipt:
        """Validate `command` against the latest snapshot and queue it; the thread applies it
        before its next tick (and validates it again then)."""
        try:
            checked = validate_for(command, self.latest())
        except Exception as error:  # CommandRefused, or anything a strange value raises
            message = str(error) if isinstance(error, cmd.CommandRefused) else repr(error)
            return self._refuse(message)
        try:
            self._commands.put_nowait(checked)
        except queue.Full:
            return self._refuse(f"too many commands waiting ({MAX_QUEUED_COMMANDS}); try again")
        return CommandReceipt(True, "")

    def inject(self, fault: InjectFault, timeout_s: float = 5.0) -> None:
        """Queue a fault of `demo.sim.faults` (tests, soak); not reachable from the page."""
        if not isinstance(fault, InjectFault):
            raise TypeError(f"inject takes an InjectFault, not {type(fault).__name__}")
        self._commands.put(fault, timeout=timeout_s)

    def _refuse(self, message: str) -> CommandReceipt:
        with self._refused_lock:
            self._refused_at_submit += 1
        return CommandReceipt(False, message)

    # -- the loop -------------------------------------------------------------------------
    def _run(self) -> None:
        runner = self._runner
        next_publish = time.perf_counter()
        self._anchor()
        while not self._stop.is_set():
            try:
                self._drain()
                now = time.perf_counter()
                if self._held.is_set():
                    self._wait(self._publish_period_s)
                    self._anchor()
                    self._rtf_samples.clear()  # the real-time factor starts afresh
                    continue
                if runner.paused:
                    if runner.pending_ticks:
                        self._single_steps()
                    else:
                        self._wait(max(next_publish - now, 0.001))
                    self._anchor()
                else:
                    target = self._anchor_wall + (runner.t_s - self._anchor_sim) / runner.speed
                    if target > now + RUN_AHEAD_S:
                        self._wait(min(target - now, max(next_publish - now, 0.0)))
                    else:
                        if now - target > MAX_LAG_S:
                            self._anchor()
                        if not runner.tick():
                            self._anchor()
                if time.perf_counter() >= next_publish:
                    runner.poll_exercise()  # a student's file changed: loaded again
                    self._publish()
                    next_publish = max(next_publish + self._publish_period_s, time.perf_counter())
            except Exception as error:  # the loop itself must never die
                log.exception("simulation thread: unexpected error")
                self._stop.wait(0.1)
                try:
                    runner.recover(error)
                except Exception:
                    log.exception("simulation thread: restart failed")

    def _anchor(self) -> None:
        self._anchor_wall, self._anchor_sim = time.perf_counter(), self._runner.t_s

    def _apply(self, command) -> None:
        if command is None:
            return
        speed, paused, restarts = self._runner.speed, self._runner.paused, self._runner.restarts
        runner = self._runner
        if isinstance(command, InjectFault):
            runner.inject(command)
        else:
            runner.apply(command)
        if (runner.speed, runner.paused, runner.restarts) != (speed, paused, restarts):
            self._anchor()
        if runner.paused:
            self._publish()  # a paused page still sees what its command did

    def _single_steps(self) -> None:
        """Pending single-step ticks for at most one publish period, then publish: commands and
        snapshots go on between the chunks of a long step."""
        runner = self._runner
        deadline = time.perf_counter() + self._publish_period_s
        while runner.pending_ticks and time.perf_counter() < deadline:
            runner.pending_ticks -= 1
            if not runner.tick():
                runner.pending_ticks = 0  # the run ended (fall or error): the step with it
        self._publish()

    def _wait(self, timeout_s: float) -> None:
        """Sleep up to `timeout_s`, waking at once for a command."""
        if timeout_s <= 0:
            return
        try:
            command = self._commands.get(timeout=timeout_s)
        except queue.Empty:
            return
        self._apply(command)

    def _drain(self) -> None:
        while True:
            try:
                command = self._commands.get_nowait()
            except queue.Empty:
                return
            self._apply(command)

    # -- snapshots ------------------------------------------------------------------------
    def _real_time_factor(self, now: float) -> float:
        runner = self._runner
        if runner.paused or runner.restarts != self._rtf_restarts:
            self._rtf_samples.clear()
            self._rtf_restarts = runner.restarts
            if runner.paused:
                return 0.0
        self._rtf_samples.append((now, runner.t_s))
        while len(self._rtf_samples) > 2 and now - self._rtf_samples[0][0] > RTF_WINDOW_S:
            self._rtf_samples.popleft()
        (w0, s0), (w1, s1) = self._rtf_samples[0], self._rtf_samples[-1]
        return (s1 - s0) / (w1 - w0) if w1 - w0 > 0.2 else float("nan")

    def _make_snapshot(self) -> Snapshot:
        with self._refused_lock:
            refused = self._refused_at_submit
        self._seq += 1
        rtf = self._real_time_factor(time.perf_counter())
        return self._runner.snapshot(self._seq, rtf, refused)

    def _publish(self) -> None:
        self._latest.publish(self._make_snapshot())
