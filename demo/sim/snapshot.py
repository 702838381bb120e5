"""What the simulation thread publishes: immutable snapshots of the robot and the controller.

A `Snapshot` holds copies (read-only arrays), never views of MuJoCo data, so any thread may
read it while the simulation goes on. `PlotBuffer` keeps the sliding window of the plot series
(Fig. 4 and 5 of the paper: DCM desired and measured, feet, step modification).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.hid.hierarchy import Hierarchy
from dcm_stepping.controllers.planning.gait_parameters import GaitParameters
from dcm_stepping.demo.exercise.status import ExerciseStatus

PLOT_WINDOW_S = 10.0
PLOT_SAMPLE_PERIOD_S = 0.02  # 50 Hz in simulated time
PLOT_COLUMNS = (
    "t_s",
    "dcm_x",
    "dcm_y",
    "dcm_desired_x",
    "dcm_desired_y",
    "left_x",
    "left_y",
    "right_x",
    "right_y",
    "modification_x",
    "modification_y",
    "step_duration",
)


def frozen(array) -> np.ndarray:
    """A read-only float copy of `array`."""
    out = np.array(array, dtype=float, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class PlotSeries:
    """The plot window: one read-only array per column of `PLOT_COLUMNS`, all the same length."""

    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __len__(self) -> int:
        return len(self.columns["t_s"])


class PlotBuffer:
    """A ring buffer of plot rows sampled every `PLOT_SAMPLE_PERIOD_S` of simulated time."""

    def __init__(self, window_s: float = PLOT_WINDOW_S, period_s: float = PLOT_SAMPLE_PERIOD_S):
        self.period_s = period_s
        self._rows = np.full((int(round(window_s / period_s)), len(PLOT_COLUMNS)), np.nan)
        self.clear()

    def clear(self) -> None:
        self._n = 0
        self._next = 0
        self._next_sample_s = -np.inf

    def maybe_record(self, t_s: float, row) -> None:
        if t_s < self._next_sample_s:
            return
        self._next_sample_s = t_s + self.period_s - 1e-9
        self._rows[self._next] = row
        self._next = (self._next + 1) % len(self._rows)
        self._n = min(self._n + 1, len(self._rows))

    def series(self) -> PlotSeries:
        if self._n < len(self._rows):
            rows = self._rows[: self._n]
        else:
            rows = np.concatenate([self._rows[self._next :], self._rows[: self._next]])
        return PlotSeries({name: frozen(rows[:, k]) for k, name in enumerate(PLOT_COLUMNS)})


@dataclass(frozen=True)
class Counters:
    """What happened since the thread started."""

    ticks: int = 0
    falls: int = 0  # runs ended by a fall, the unstable ones included
    unstable: int = 0  # of the falls: a non-finite state, a MuJoCo warning or MuJoCo's reset
    errors: int = 0  # exceptions in the controller or the simulation step
    resets: int = 0  # every reset: asked for, after a fall, after an error
    pushes: int = 0
    refused: int = 0  # commands refused
    qp_failures: int = 0  # over all runs
    joint_limit_ticks_dropped: int = 0  # ticks solved without the joint limits, over all runs
    last_qp_failure: str = ""  # the latest failed tick: time, level, rows, joints


@dataclass(frozen=True)
class SimEvent:
    """Something the page should say: a fall, an error, a refusal, an applied preset."""

    seq: int
    kind: str  # "fall", "unstable", "error", "qp", "refused", "info"
    message: str
    t_s: float


@dataclass(frozen=True, eq=False)
class BodyPoses:
    """World poses of every MuJoCo body (index = body id; row 0 is the world)."""

    names: tuple[str, ...]
    positions_world: np.ndarray  # (nbody, 3)
    wxyz_world: np.ndarray  # (nbody, 4)


@dataclass(frozen=True, eq=False)
class Snapshot:
    """One published state of the simulation (world frame, SI units)."""

    seq: int
    wall_time_s: float
    t_s: float
    robot: str
    robot_title: str
    scenario: str  # the preset that set things up last ("custom" once edited)
    parameters: GaitParameters
    hierarchy: Hierarchy
    problem: str  # the HID's cascade of the last tick, level by level, and how each went
    paused: bool
    speed: float
    real_time_factor: float  # measured: simulated seconds per wall second while running
    body_weight_n: float
    phase: str
    steps: int  # steps of the current run
    swing_side: str | None
    bodies: BodyPoses
    com_world: np.ndarray  # (3,)
    dcm_world: np.ndarray  # (2,) measured
    dcm_desired_world: np.ndarray  # (2,)
    cop_world: np.ndarray  # (2,) applied (projected) desired CoP
    cop_desired_world: np.ndarray  # (2,) Eq. 13 before projection
    feet_world: dict[str, np.ndarray]  # side -> sole position (3,)
    footprints_planned_world: np.ndarray  # (n+1, 2) previewed footprints u_0..u_n, or (0, 2)
    landing_nominal_world: np.ndarray | None  # (2,) this step's planned landing
    landing_adjusted_world: np.ndarray | None  # (2,) after Eq. 6-8 (and clipping)
    modification_world: np.ndarray  # (2,) Eq. 8 (zero in double support)
    landing_clipped: bool
    step_duration_s: float  # T of the current step (adapted in the timing mode)
    reachable_region_world: np.ndarray | None  # (k, 2) polygon where the swing foot may land
    push_force_world: np.ndarray  # (3,) acting now
    push_point_world: np.ndarray  # (3,) where it acts (pelvis)
    dcm_error_m: float
    qp_solved: bool
    controller_ms: float  # mean controller time per tick over the last publish period
    series: PlotSeries
    counters: Counters
    events: tuple[SimEvent, ...]  # the most recent events, oldest first
    # where the swing foot could land and still return the DCM (controllers.capture), and its
    # distance to the reachable region (0: they meet; > 0: a fall is expected)
    capture_region_world: np.ndarray | None = None
    capture_gap_m: float = 0.0
    exercise: ExerciseStatus | None = None  # the student's functions the robot runs, if any
    equations: object = None  # demo.lessons.equations.LiveEquations of the last tick, or None

    @property
    def fall_expected(self) -> bool:
        return self.capture_gap_m > 0.0


def plot_row(output, t_s: float) -> tuple[float, ...]:
    """One `PLOT_COLUMNS` row from a `ControlOutput`."""
    adjustment = output.gait.adjustment
    modification = adjustment.modification_world if adjustment is not None else (0.0, 0.0)
    step_duration = adjustment.step_duration_s if adjustment is not None else np.nan
    return (
        t_s,
        *output.dcm_world,
        *output.gait.dcm_desired_world,
        *output.p_feet_world["left"][:2],
        *output.p_feet_world["right"][:2],
        *modification,
        step_duration,
    )
