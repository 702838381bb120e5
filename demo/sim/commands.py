"""The commands the web page may send to the simulation thread, and their validation.

Every command is a small frozen dataclass. `validate` checks a command against the current
settings (types, finiteness, ranges, names) and returns the checked command, or raises
`CommandRefused` with a message that says what is allowed. The thread validates again when it
applies a command, so a command that became invalid in between (two clients editing at once)
is refused there, never half-applied. Nothing here touches MuJoCo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from numbers import Real

from dcm_stepping.controllers.hid.hierarchy import PRESETS, Hierarchy
from dcm_stepping.controllers.hid.tasks import MOTION_TASKS
from dcm_stepping.controllers.planning.gait_parameters import PARAMETER_RANGES, GaitParameters
from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode
from dcm_stepping.robots.registry import ROBOTS

SPEED_RANGE = (0.1, 1.0)  # fraction of real time
PUSH_MAX_BODY_WEIGHTS = 2.0  # the largest push force, in body weights
PUSH_DURATION_RANGE_S = (0.01, 2.0)
SINGLE_STEP_MAX_TICKS = 1000


class CommandRefused(ValueError):
    """A command that is not applied; the message says why and what is allowed."""


@dataclass(frozen=True)
class SetParameter:
    """Change one gait parameter (`GaitParameters` field)."""

    name: str
    value: float | bool | str  # str: the step adjustment mode


@dataclass(frozen=True)
class ApplyPush:
    """Push the pelvis now: `force_n` newtons towards `direction_deg` (0 = forward, 90 = left)."""

    force_n: float
    direction_deg: float
    duration_s: float
    start_s: float | None = None  # simulated time it starts (now if None or past): the twin view


@dataclass(frozen=True)
class Reset:
    """Back to the standing posture with the current robot, parameters and hierarchy."""


@dataclass(frozen=True)
class SwitchRobot:
    """Use robot `robot` ('active' or 'passive') with its default hierarchy."""

    robot: str


@dataclass(frozen=True)
class LoadScenario:
    """Set up one of the page's presets (`demo.web.presets.WEB_PRESETS`) and reset."""

    name: str


@dataclass(frozen=True)
class SetHierarchyPreset:
    """Use hierarchy preset `name` ('dcm-first' or 'posture-first')."""

    name: str


@dataclass(frozen=True)
class SetTaskRank:
    """Move `task` to `rank` (1 = highest after physics), or switch it off with None."""

    task: str
    rank: int | None


@dataclass(frozen=True)
class SetSpeed:
    """Run the simulation at `factor` times real time (at most; the controller may be slower)."""

    factor: float


@dataclass(frozen=True)
class SetPaused:
    paused: bool


@dataclass(frozen=True)
class TryAgainFrom:
    """Go back to instant `t_s` of run `run` (the snapshot's `counters.resets`) and run on from
    it with the settings as they are now (`demo.rewind.checkpoints`)."""

    run: int
    t_s: float


@dataclass(frozen=True)
class SingleStep:
    """Pause (if running) and advance `ticks` control ticks."""

    ticks: int = 10


Command = (
    SetParameter
    | ApplyPush
    | Reset
    | SwitchRobot
    | LoadScenario
    | SetHierarchyPreset
    | SetTaskRank
    | SetSpeed
    | SetPaused
    | SingleStep
    | TryAgainFrom
)
COMMAND_TYPES = (
    SetParameter,
    ApplyPush,
    Reset,
    SwitchRobot,
    LoadScenario,
    SetHierarchyPreset,
    SetTaskRank,
    SetSpeed,
    SetPaused,
    SingleStep,
    TryAgainFrom,
)


def _number(label: str, value: object, low: float, high: float, unit: str = "") -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise CommandRefused(f"{label} must be a number in [{low:g}, {high:g}] {unit}".rstrip())
    value = float(value)
    if not (math.isfinite(value) and low <= value <= high):
        raise CommandRefused(
            f"{label} must be in [{low:g}, {high:g}] {unit}, got {value:g}".rstrip()
        )
    return value


def _name(label: str, value: object, valid) -> str:
    if not isinstance(value, str) or value not in valid:
        raise CommandRefused(f"unknown {label} {value!r}; valid: {', '.join(valid)}")
    return value


def hierarchy_after(hierarchy: Hierarchy, command: SetHierarchyPreset | SetTaskRank) -> Hierarchy:
    """The hierarchy that `command` makes of `hierarchy` (validated)."""
    if isinstance(command, SetHierarchyPreset):
        return PRESETS[_name("hierarchy preset", command.name, tuple(PRESETS))]
    task = _name("task", command.task, tuple(t.name for t in MOTION_TASKS))
    try:
        if command.rank is None:
            return hierarchy.without(task)
        if isinstance(command.rank, bool) or not isinstance(command.rank, int):
            raise CommandRefused(f"rank of {task} must be a whole number or off")
        return hierarchy.with_task_at(task, command.rank)
    except CommandRefused:
        raise
    except ValueError as error:
        raise CommandRefused(f"hierarchy edit refused: {error}") from None


def validate(
    command: object,
    parameters: GaitParameters,
    hierarchy: Hierarchy,
    body_weight_n: float,
    scenario_names: tuple[str, ...],
) -> Command:
    """`command`, checked against the current settings; raises `CommandRefused`."""
    if not isinstance(command, COMMAND_TYPES):
        names = ", ".join(t.__name__ for t in COMMAND_TYPES)
        raise CommandRefused(f"unknown command {type(command).__name__}; valid: {names}")
    if isinstance(command, SetParameter):
        known = tuple(f.name for f in fields(GaitParameters))
        name = _name("gait parameter", command.name, known)
        if name in PARAMETER_RANGES:
            low, high, unit, _ = PARAMETER_RANGES[name]
            value: float | bool | str = _number(name, command.value, low, high, unit)
        elif name == "step_adjustment":
            try:
                value = str(StepAdjustmentMode.parse(command.value))
            except ValueError as error:
                raise CommandRefused(str(error)) from None
        elif isinstance(command.value, bool):
            value = command.value
        else:
            raise CommandRefused(f"{name} must be true or false, got {command.value!r}")
        try:
            parameters.replaced(**{name: value})
        except ValueError as error:
            raise CommandRefused(str(error)) from None
        return SetParameter(name, value)
    if isinstance(command, ApplyPush):
        force = _number(
            "push force", command.force_n, 0.0, PUSH_MAX_BODY_WEIGHTS * body_weight_n, "N"
        )
        duration = _number("push duration", command.duration_s, *PUSH_DURATION_RANGE_S, "s")
        direction = _number("push direction", command.direction_deg, -1e6, 1e6, "deg")
        start = None if command.start_s is None else _number("push start", command.start_s, 0, 1e9)
        return ApplyPush(force, (direction + 180.0) % 360.0 - 180.0, duration, start)
    if isinstance(command, SwitchRobot):
        return SwitchRobot(_name("robot", command.robot, tuple(sorted(ROBOTS))))
    if isinstance(command, LoadScenario):
        return LoadScenario(_name("scenario", command.name, scenario_names))
    if isinstance(command, (SetHierarchyPreset, SetTaskRank)):
        hierarchy_after(hierarchy, command)
        return command
    if isinstance(command, SetSpeed):
        return SetSpeed(_number("speed", command.factor, *SPEED_RANGE, "x real time"))
    if isinstance(command, SetPaused):
        if not isinstance(command.paused, bool):
            raise CommandRefused(f"paused must be true or false, got {command.paused!r}")
        return command
    if isinstance(command, SingleStep):
        if isinstance(command.ticks, bool) or not isinstance(command.ticks, int):
            raise CommandRefused(f"single step must be 1 to {SINGLE_STEP_MAX_TICKS} ticks")
        if not 1 <= command.ticks <= SINGLE_STEP_MAX_TICKS:
            raise CommandRefused(f"single step must be 1 to {SINGLE_STEP_MAX_TICKS} ticks")
        return command
    if isinstance(command, TryAgainFrom):
        if isinstance(command.run, bool) or not isinstance(command.run, int) or command.run < 0:
            raise CommandRefused(f"try again: run must be a count >= 0, got {command.run!r}")
        return TryAgainFrom(command.run, _number("try again: time", command.t_s, 0, 1e9, "s"))
    return command  # Reset
