"""The simulation core the thread drives: one run at a time, commands, falls, errors, resets.

`SimRunner` owns the `Simulation` (MuJoCo data and controller) and is used by exactly one
thread (`demo.sim.thread.SimThread`'s). It applies validated commands, advances one control
tick at a time, and turns what happens into counters and events: a fall, a non-finite state or
MuJoCo warning (checked before and after every step, so within one tick), or an exception in
the controller or the simulation step is logged, counted, reported and followed by a fresh run
with the same settings; a QP that fails is counted and reported (the controller's fallback
acts for that tick). `inject` applies the faults of `demo.sim.faults`. It has no clock and no
thread of its own, so tests can drive it directly.
"""

from __future__ import annotations

import logging
from collections import deque
from dataclasses import replace

from dcm_stepping.controllers.hid.hierarchy import get_preset
from dcm_stepping.demo.exercise.plugin import ExercisePlugin
from dcm_stepping.demo.exercise.status import StudentCodeError
from dcm_stepping.demo.rewind.checkpoints import CheckpointRing, RewindRefused, rewind_to
from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.faults import FaultInjector, InjectFault
from dcm_stepping.demo.sim.simulation import FallCheck, Push, check_state
from dcm_stepping.demo.sim.snapshot import Counters, PlotBuffer, SimEvent, Snapshot, plot_row
from dcm_stepping.demo.sim.snapshot_builder import build_snapshot
from dcm_stepping.demo.web.presets import (
    DEFAULT_PRESET,
    WEB_PRESETS,
    RunSetup,
    SimulationFactory,
    preset_setup,
    robot_setup,
)
from dcm_stepping.robots.spec import get_robot_spec

log = logging.getLogger(__name__)
QUICK_FAILURE_TICKS = 50  # a run that fails within this many ticks counts as a repeated failure
MAX_QUICK_FAILURES = 5  # then the runner pauses and says so
QP_EVENT_MIN_INTERVAL_S = 1.0  # simulated time between two "qp" events


class SimRunner:
    """One simulation and everything that happens to it; not thread-safe by design."""

    def __init__(
        self,
        setup: RunSetup,
        factory: SimulationFactory,
        max_events: int = 20,
        exercise: ExercisePlugin | None = None,
    ):
        if exercise is not None:  # the controller's QP back end the student's code needs
            factory = _prepared_by(exercise, factory)
        self.factory = factory
        self.setup = setup
        self.paused, self.speed, self.pending_ticks = False, 1.0, 0
        self.counters = Counters()
        self.events: deque[SimEvent] = deque(maxlen=max_events)
        self._event_seq = 0
        self._qp_failures_before = 0
        self._joint_limit_ticks_before = 0
        self._plot = PlotBuffer()
        self._controller_s, self._controller_ticks = 0.0, 0
        self._run_ticks, self._quick_failures, self._last_error_text = 0, 0, ""
        self.restarts = 0  # bumps whenever the simulation is rebuilt (the clock jumps back)
        self.faults = FaultInjector()
        self._qp_failed_ticks, self._next_qp_event_s = 0, 0.0
        self.checkpoints = CheckpointRing()  # "try again from here" (demo.rewind)
        self.sim = factory(setup)
        self._start_run()
        self.exercise, self._paused_by_exercise = exercise, False
        if exercise is not None:
            exercise.install()
            if exercise.error is not None:
                self._pause_for_exercise(exercise.error)

    @property
    def t_s(self) -> float:
        return self.sim.t_s

    @property
    def body_weight_n(self) -> float:
        return self.sim.models.spec.mass_kg * 9.81

    @property
    def last_output(self):
        """The controller's output of the last tick of this run (None right after a reset)."""
        return self._last_output

    # -- ticks ----------------------------------------------------------------------------
    def tick(self) -> bool:
        """One control tick; False when it ended the run (fall or error, then a reset)."""
        t_s = self.sim.t_s
        state = check_state(self.sim.data)  # corrupted between ticks: the controller never sees it
        if state.fell:
            self._on_fall(t_s, state)
            return False
        try:
            report = self.sim.step()
            self.faults.after_tick()
            row = plot_row(report.output, report.t_s)  # a malformed output raises here
            controller_s = report.output.timing.total_s
        except StudentCodeError as error:
            self._count(errors=1)
            self.restart()
            self._pause_for_exercise(error)
            return False
        except Exception as error:
            self._on_step_error(t_s, error)
            return False
        self._last_output, self._last_push_force = report.output, report.push_force_world
        self._plot.maybe_record(report.t_s, row)
        self._controller_s += controller_s
        self._controller_ticks += 1
        self._run_ticks += 1
        self._count(ticks=1)
        self.checkpoints.maybe_take(self.sim, self.counters.resets)
        self._check_qp(report.t_s, report.output)
        if report.fall.fell:
            self._on_fall(report.t_s, report.fall)
            return False
        return True

    def _on_fall(self, t_s: float, fall: FallCheck) -> None:
        if fall.unstable:
            log.warning("simulation unstable at t = %.3f s: %s", t_s, fall.reason)
            self._count(falls=1, unstable=1)
            self.event(
                "unstable",
                f"the simulation became unstable at t = {t_s:.2f} s ({fall.reason}); reset",
            )
        else:
            log.info("fall at t = %.2f s: %s", t_s, fall.reason)
            self._count(falls=1)
            self.event("fall", f"the robot fell at t = {t_s:.2f} s ({fall.reason}); reset")
        self.restart()

    def _check_qp(self, t_s: float, output) -> None:
        """Report the first tick of a run of failed QPs (at most one event a second)."""
        hid = getattr(output, "hid", None)
        if hid is None or hid.solved:
            self._qp_failed_ticks = 0
            return
        self._qp_failed_ticks += 1
        if self._qp_failed_ticks == 1 and t_s >= self._next_qp_event_s:
            self._next_qp_event_s = t_s + QP_EVENT_MIN_INTERVAL_S
            log.warning("QP failed at t = %.3f s: %s", t_s, hid.status)
            failure = getattr(self.sim.controller, "last_qp_failure", None)
            where = f"; {failure.where()}" if failure is not None else ""
            self.event(
                "qp", f"QP failed at t = {t_s:.2f} s ({hid.status}); fallback torques{where}"
            )

    def _on_step_error(self, t_s: float, error: Exception) -> None:
        """Log (a repeated error without its traceback), count, report, reset; after
        `MAX_QUICK_FAILURES` runs that each fail at once, pause instead of spinning."""
        text = f"{type(error).__name__}: {error}"
        if text != self._last_error_text:
            log.exception("controller/simulation step failed at t = %.3f s", t_s)
        else:
            log.warning("controller/simulation step failed again at t = %.3f s: %s", t_s, text)
        self._last_error_text = text
        quick = self._run_ticks < QUICK_FAILURE_TICKS
        self._quick_failures = self._quick_failures + 1 if quick else 1
        self._count(errors=1)
        self.restart()
        if self._quick_failures >= MAX_QUICK_FAILURES:
            self.paused, self._quick_failures = True, 0
            self.event(
                "error",
                f"the controller fails at once ({text}), {MAX_QUICK_FAILURES} times in a row: "
                "paused; change a setting, a preset or the robot, then resume",
            )
        else:
            self.event("error", f"controller error at t = {t_s:.2f} s ({text}); reset")

    # -- a student's functions (demo.exercise) ---------------------------------------------
    def _pause_for_exercise(self, error: StudentCodeError) -> None:
        log.warning("the student's code failed: %s", error)
        self.paused, self._paused_by_exercise = True, True
        self.event("exercise", f"{error}. Paused: fix the file, it is loaded again when saved")

    def poll_exercise(self) -> None:
        """Load the student's file again if it changed; a fixed file resumes a fresh run."""
        exercise = self.exercise
        if exercise is None or not exercise.poll():
            return
        if exercise.error is not None:
            self._pause_for_exercise(exercise.error)
            return
        self.event("info", f"loaded {exercise.path.name}: {', '.join(exercise.functions)}")
        if self._paused_by_exercise:
            self.restart()
            self.paused, self._paused_by_exercise = False, False

    # -- commands -------------------------------------------------------------------------
    def validate(self, command: object) -> cmd.Command:
        controller = self.sim.controller
        return cmd.validate(
            command,
            controller.parameters,
            controller.hierarchy,
            self.body_weight_n,
            tuple(WEB_PRESETS),
        )

    def apply(self, command: object) -> bool:
        """Validate and apply `command`; a refusal becomes a "refused" event. True if applied."""
        try:
            self._apply_checked(self.validate(command))
            return True
        except cmd.CommandRefused as error:
            self._count(refused=1)
            self.event("refused", str(error))
            return False
        except Exception as error:  # a command that fails while applied: report, keep going
            log.exception("applying %r failed", command)
            self._count(errors=1)
            self.event("error", f"could not apply {type(command).__name__} ({error})")
            return False

    def _apply_checked(self, command: cmd.Command) -> None:
        controller = self.sim.controller
        if isinstance(command, cmd.SetParameter):
            controller.set_parameters(**{command.name: command.value})
            self.setup = replace(self.setup, parameters=controller.parameters)
        elif isinstance(command, cmd.ApplyPush):
            start = max(self.sim.t_s, command.start_s or 0.0)
            self.sim.push(Push(command.force_n, command.direction_deg, start, command.duration_s))
            self._count(pushes=1)
        elif isinstance(command, cmd.TryAgainFrom):
            self.try_again_from(command.run, command.t_s)
        elif isinstance(command, cmd.Reset):
            self.restart()
        elif isinstance(command, cmd.SwitchRobot):
            if command.robot in DEFAULT_PRESET:  # the two of a size: the parameters stay
                hierarchy = get_preset(get_robot_spec(command.robot).default_hierarchy)
                self.setup = RunSetup(command.robot, self.setup.parameters, hierarchy, "custom")
            else:  # another robot: its own gait defaults and start (its spec)
                self.setup = robot_setup(command.robot)
            self.checkpoints.clear()  # another robot: its instants cannot be restored
            self.restart()
            self.event("info", f"robot: {self.sim.models.spec.title}")
        elif isinstance(command, cmd.LoadScenario):
            self.setup = preset_setup(command.name)
            self.checkpoints.clear()
            self.restart()
            self.event("info", f"preset: {WEB_PRESETS[command.name].title}")
        elif isinstance(command, (cmd.SetHierarchyPreset, cmd.SetTaskRank)):
            hierarchy = cmd.hierarchy_after(controller.hierarchy, command)
            controller.set_hierarchy(hierarchy)
            self.setup = replace(self.setup, hierarchy=hierarchy)
        elif isinstance(command, cmd.SetSpeed):
            self.speed = command.factor
        elif isinstance(command, cmd.SetPaused):
            self.paused = command.paused
        elif isinstance(command, cmd.SingleStep):
            self.paused = True
            self.pending_ticks = min(self.pending_ticks + command.ticks, cmd.SINGLE_STEP_MAX_TICKS)

    def try_again_from(self, run: int, t_s: float) -> None:
        """Back to `t_s` of `run` (MuJoCo's and the controller's state), with the settings as
        they are now, as a new run; an instant not kept is refused with the kept window."""
        try:
            checkpoint = self.checkpoints.at_or_before(run, t_s)
        except RewindRefused as error:
            raise cmd.CommandRefused(f"try again from here: {error}") from None
        try:
            rewind_to(self.sim, checkpoint, t_s)
        except RewindRefused as error:
            raise cmd.CommandRefused(f"try again from here: {error}") from None
        controller = self.sim.controller
        controller.gait.parameters = self.setup.parameters
        controller.set_hierarchy(self.setup.hierarchy)
        self._count(resets=1)
        self._run_ticks = 0
        self._plot.clear()
        self._last_output, self._last_push_force = None, None
        self.event("info", f"trying again from t = {self.sim.t_s:.2f} s with the settings of now")

    def recover(self, error: Exception) -> None:
        """An error outside the step (the thread's own code): count, report, reset."""
        self._count(errors=1)
        self.event("error", f"simulation thread error ({type(error).__name__}: {error}); reset")
        self.restart()

    def inject(self, fault: InjectFault) -> None:
        """Inject a fault of `demo.sim.faults` into the running simulation (tests, soak)."""
        self.faults.inject(self.sim, fault)
        self.event("info", f"fault injected: {fault.fault.value} ({fault.ticks} ticks)")

    # -- runs, events, snapshots ----------------------------------------------------------
    def restart(self) -> None:
        """A fresh simulation from the current setup (the robot's default preset if that fails)."""
        self._qp_failures_before += self.sim.controller.qp_failures
        self._joint_limit_ticks_before += _joint_limit_ticks(self.sim.controller)
        last = _failure_line(self.sim.controller) or self.counters.last_qp_failure
        self.counters = replace(self.counters, last_qp_failure=last)
        try:
            self.sim = self.factory(self.setup)
        except Exception as error:
            log.exception("could not build the simulation for %s", self.setup)
            self._count(errors=1)
            self.event("error", f"could not set up {self.setup.scenario} ({error}); default preset")
            self.setup = preset_setup(DEFAULT_PRESET.get(self.setup.robot, "walk"))
            self.sim = self.factory(self.setup)
        self._count(resets=1)
        self._start_run()

    def _start_run(self) -> None:
        self.faults.forget()
        self._qp_failed_ticks, self._next_qp_event_s = 0, 0.0
        if self.setup.scheduled_push is not None:
            self.sim.push(self.setup.scheduled_push)
        self._run_ticks = 0
        self._plot.clear()
        self._last_output, self._last_push_force = None, None
        self.restarts += 1

    def _count(self, **increments: int) -> None:
        c = self.counters
        self.counters = replace(c, **{k: getattr(c, k) + v for k, v in increments.items()})

    def event(self, kind: str, message: str) -> None:
        self._event_seq += 1
        self.events.append(SimEvent(self._event_seq, kind, message, self.sim.t_s))

    def snapshot(self, seq: int, real_time_factor: float, refused_elsewhere: int = 0) -> Snapshot:
        """The published state; `refused_elsewhere`: commands refused before they got here."""
        counters = replace(
            self.counters,
            refused=self.counters.refused + refused_elsewhere,
            qp_failures=self._qp_failures_before + self.sim.controller.qp_failures,
            joint_limit_ticks_dropped=self._joint_limit_ticks_before
            + _joint_limit_ticks(self.sim.controller),
            last_qp_failure=_failure_line(self.sim.controller) or self.counters.last_qp_failure,
        )
        ticks = self._controller_ticks
        mean_s = self._controller_s / ticks if ticks else float("nan")
        self._controller_s, self._controller_ticks = 0.0, 0
        return build_snapshot(
            seq=seq,
            sim=self.sim,
            output=self._last_output,
            push_force_world=self._last_push_force,
            scenario=self.setup.scenario,
            paused=self.paused,
            speed=self.speed,
            real_time_factor=real_time_factor,
            controller_ms=1e3 * mean_s,
            series=self._plot.series(),
            counters=counters,
            events=tuple(self.events),
            exercise=None if self.exercise is None else self.exercise.status(),
        )


def _failure_line(controller) -> str:
    """The controller's latest failed QP tick in one line ("" if none, or not reported)."""
    failure = getattr(controller, "last_qp_failure", None)
    return failure.line() if failure is not None else ""


def _joint_limit_ticks(controller) -> int:
    """Ticks the controller solved without its joint limits (0 for one without them)."""
    return getattr(controller, "joint_limit_ticks_dropped", 0)


def _prepared_by(exercise: ExercisePlugin, factory: SimulationFactory) -> SimulationFactory:
    return lambda setup: exercise.prepare(factory(setup))
