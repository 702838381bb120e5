"""The paper's experiments as headless scenarios (DESIGN.md's command-line contract).

- ``stand``: double support for the whole run (optionally pushed): the HID alone (Sec. IV).
- ``walk``: active ankles walking forward (Sec. V-A, Fig. 4a).
- ``walk-push``: the same, pushed laterally by 10 % of body weight for 0.3 s (Fig. 4b).
- ``step-in-place``: passive ankles stepping in place at the step time tuned to the robot's
  natural lateral rocking, posture-first hierarchy, no step adjustment (Sec. V-B, Fig. 5a).
- ``step-in-place-slow``: the same with the step time 50 % longer (Fig. 5b; with
  ``step_adjustment="location"`` Fig. 5c).

``step_adjustment`` is a mode: ``off``, ``location`` (the paper's Eq. 6-8) or ``timing``
(location and step time, :mod:`controllers.planning.step_timing`); True / "on" mean ``location``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from dcm_stepping.controllers.hid.hierarchy import get_preset
from dcm_stepping.controllers.planning.gait_parameters import PARAMETER_RANGES, GaitParameters
from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode
from dcm_stepping.controllers.walking import WalkingController, default_gait_parameters
from dcm_stepping.demo.sim.recorder import Recorder, Series
from dcm_stepping.demo.sim.simulation import Push, Simulation, StepReport
from dcm_stepping.robots.model import load_robot
from dcm_stepping.robots.spec import get_robot_spec

GRAVITY_MPS2 = 9.81
# Passive stepping has no natural limit cycle (README, `demo.experiments.timing_sweep`): 0.5 s
# (the passive robot's spec: gait.step_duration_s), the middle of the range that step
# adjustment holds, stands in for the tuned T of Fig. 5a; step-in-place-slow is then 0.75 s.


def body_weight_n(robot: str) -> float:
    """The weight of `robot` (name or spec file): its model's mass times g. Push forces are
    fractions of it."""
    return get_robot_spec(robot).mass_kg * GRAVITY_MPS2


@dataclass(frozen=True)
class ScenarioConfig:
    """One headless run. Push direction in degrees (90: towards the robot's left). `robot` is a
    name or a spec file's path; step time, walking step length and DCM gain left at None are
    the robot's (its spec's gait defaults), as are step width, apex and double-support times."""

    name: str
    robot: str = "active"
    hierarchy: str | None = None  # None: the robot's default preset
    step_adjustment: StepAdjustmentMode = StepAdjustmentMode.LOCATION
    two_step_capture: bool = False  # location mode: controllers.capture.two_step_capture
    walking: bool = True
    step_duration_s: float | None = None
    step_duration_scale: float = 1.0
    step_length_m: float | None = 0.0  # None: the robot's walking step length
    turn_rate_deg_per_s: float = 0.0  # the plan's heading turns at this rate (left positive)
    dcm_gain_per_s: float | None = None
    push_force_fraction: float = 0.0
    push_direction_deg: float = 90.0
    push_duration_s: float = 0.3
    push_step: int = 6  # the push starts in this step (counted from the first lift-off) ...
    push_phase: float = 0.2  # ... at this fraction of the step
    push_start_s: float | None = None  # or at this absolute time (stand)
    duration_s: float = 20.0
    support_switch: str = (
        "clock"  # or "touchdown" (controllers.planning.gait; the Fig. 5a experiments)
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "step_adjustment", StepAdjustmentMode.parse(self.step_adjustment))
        if not (np.isfinite(self.duration_s) and 0 < self.duration_s <= 3600):
            raise ValueError(f"duration must be in (0, 3600] s, got {self.duration_s}")
        if not (np.isfinite(self.step_duration_scale) and 0.2 <= self.step_duration_scale <= 3):
            raise ValueError(
                f"step duration scale must be in [0.2, 3], got {self.step_duration_scale}"
            )
        if not (np.isfinite(self.push_force_fraction) and 0 <= self.push_force_fraction <= 5):
            raise ValueError(
                f"push force fraction must be in [0, 5], got {self.push_force_fraction}"
            )
        if not 0 <= self.push_phase < 1:
            raise ValueError(f"push phase must be in [0, 1), got {self.push_phase}")
        low, high, unit, _ = PARAMETER_RANGES["turn_rate_deg_per_s"]
        if not (np.isfinite(self.turn_rate_deg_per_s) and low <= self.turn_rate_deg_per_s <= high):
            raise ValueError(
                f"turn rate must be in [{low:g}, {high:g}] {unit}, got {self.turn_rate_deg_per_s}"
            )
        if isinstance(self.push_step, bool) or not (
            isinstance(self.push_step, int) and 0 <= self.push_step <= 1000
        ):
            raise ValueError(f"push step must be a whole number in [0, 1000], got {self.push_step}")

    @property
    def gait_parameters(self) -> GaitParameters:
        gait = get_robot_spec(self.robot).gait
        step_duration_s = self.step_duration_s or gait.step_duration_s
        return default_gait_parameters(
            get_robot_spec(self.robot),
            step_duration_s=step_duration_s * self.step_duration_scale,
            step_length_m=gait.walk_step_length_m
            if self.step_length_m is None
            else self.step_length_m,
            turn_rate_deg_per_s=self.turn_rate_deg_per_s,
            dcm_gain_per_s=self.dcm_gain_per_s or gait.dcm_gain_per_s,
            step_adjustment=self.step_adjustment,
            two_step_capture=self.two_step_capture,
            walking=self.walking,
        )

    def push(self) -> Push | None:
        if self.push_force_fraction <= 0:
            return None
        if self.push_start_s is not None:
            start = self.push_start_s
        else:
            p = self.gait_parameters
            first_lift_off = p.stand_before_walk_s + p.transfer_duration_s
            start = first_lift_off + (self.push_step + self.push_phase) * p.step_duration_s
        return Push(
            self.push_force_fraction * body_weight_n(self.robot),
            self.push_direction_deg,
            start,
            self.push_duration_s,
        )


SCENARIOS: dict[str, ScenarioConfig] = {
    "stand": ScenarioConfig("stand", walking=False, duration_s=10.0, push_start_s=2.0),
    "walk": ScenarioConfig("walk", step_length_m=None),
    # pushed towards the swing foot: step 7 stands on the right foot and the push goes left
    "walk-push": ScenarioConfig(
        "walk-push", step_length_m=None, push_force_fraction=0.1, push_step=7
    ),
    "step-in-place": ScenarioConfig(
        "step-in-place",
        robot="passive",
        step_adjustment=False,
        duration_s=30.0,
    ),
    "step-in-place-slow": ScenarioConfig(
        "step-in-place-slow",
        robot="passive",
        step_adjustment=False,
        step_duration_scale=1.5,
        duration_s=30.0,
    ),
}


def scenario_config(name: str, **overrides) -> ScenarioConfig:
    """The named scenario with `overrides` (None values are ignored)."""
    try:
        base = SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; scenarios: {', '.join(SCENARIOS)}") from None
    return replace(base, **{k: v for k, v in overrides.items() if v is not None})


@dataclass
class HeadingRecord:
    """How the base followed the plan's heading, and how far it walked along the plan.

    The distance walked is the base's displacement along the plan's heading, summed over the
    stretches in which that heading stays the same: the whole run of a straight plan (its
    displacement along world x), one step each of a turning plan (the stance footprint's
    heading), so that the lateral sway of each step does not count.
    """

    distance_walked_m: float = 0.0
    max_heading_error_rad: float = 0.0  # the largest |base yaw - desired yaw| (single support)
    final_heading_error_rad: float = 0.0  # at the end (or the fall)
    final_base_yaw_rad: float = 0.0  # unwrapped: a base that turned 360 deg ends at 2 pi
    final_plan_yaw_rad: float = 0.0
    _stretch_start_world: np.ndarray | None = None
    _stretch_yaw_rad: float = 0.0

    @classmethod
    def starting_at(cls, base_world: np.ndarray, base_yaw_rad: float) -> HeadingRecord:
        """A record from the base's position and yaw at the start."""
        return cls(final_base_yaw_rad=base_yaw_rad, _stretch_start_world=base_world.copy())

    def record(self, base_world: np.ndarray, base_yaw_rad: float, gait) -> None:
        """One tick: the base's position and yaw, and the gait's reference (GaitReference)."""
        if gait.plan_yaw_rad != self._stretch_yaw_rad:
            self._end_stretch(base_world)
            self._stretch_yaw_rad = gait.plan_yaw_rad
        turned = wrapped_angle_rad(base_yaw_rad - self.final_base_yaw_rad)
        self.final_base_yaw_rad += turned
        self.final_plan_yaw_rad = gait.plan_yaw_rad
        self.final_heading_error_rad = self.final_base_yaw_rad - gait.base_yaw_desired_rad
        if gait.swing is not None:
            self.max_heading_error_rad = max(
                self.max_heading_error_rad, abs(self.final_heading_error_rad)
            )

    def finish(self, base_world: np.ndarray) -> HeadingRecord:
        """The record with the last stretch ended at ``base_world``."""
        self._end_stretch(base_world)
        return self

    def _end_stretch(self, base_world: np.ndarray) -> None:
        moved = (base_world - self._stretch_start_world)[:2]
        heading = np.array([math.cos(self._stretch_yaw_rad), math.sin(self._stretch_yaw_rad)])
        self.distance_walked_m += float(moved @ heading)
        self._stretch_start_world = base_world.copy()


def wrapped_angle_rad(angle_rad: float) -> float:
    """``angle_rad`` in [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class ScenarioResult:
    config: ScenarioConfig
    series: Series
    fell: bool
    fall_reason: str
    time_to_fall_s: float | None
    steps_taken: int
    qp_failures: int
    wall_time_s: float
    push: Push | None
    qp_failure_reports: tuple = ()  # controllers.hid.failure_report.QpFailure, the first ones
    base_start_world: np.ndarray | None = None  # (3,) the base's position at the start, m
    base_end_world: np.ndarray | None = None  # and at the end (or the fall)
    max_base_yaw_rad: float = 0.0  # the largest |yaw| of the base: how well it kept its heading
    joint_limits_dropped: int = (
        0  # ticks solved without the joint limits (rank 0 could not meet them)
    )
    heading: HeadingRecord | None = None  # the base's heading against the plan's, the distance

    @property
    def real_time_factor(self) -> float:
        simulated = float(self.series["t_s"][-1]) if len(self.series) else 0.0
        return simulated / self.wall_time_s if self.wall_time_s > 0 else float("nan")


def build_simulation(config: ScenarioConfig) -> Simulation:
    models = load_robot(config.robot)
    hierarchy = get_preset(config.hierarchy) if config.hierarchy else None
    controller = WalkingController(
        models.pin_model,
        models.spec,
        config.gait_parameters,
        hierarchy,
        support_switch=config.support_switch,
    )
    return Simulation(models, controller)


def run_scenario(
    config: ScenarioConfig,
    progress: Callable[[float, float], None] | None = None,
    simulation_factory: Callable[[ScenarioConfig], Simulation] | None = None,
    on_step: Callable[[Simulation, StepReport], None] | None = None,
) -> ScenarioResult:
    """Run `config` headless until its duration or a fall; `progress(t_s, duration_s)` is
    called about once per simulated second. `simulation_factory` builds the simulation
    (default `build_simulation`; an experiment may bring its own controller); `on_step` sees
    every tick's report (a recording samples its frames there)."""
    sim = (simulation_factory or build_simulation)(config)
    push = config.push()
    if push is not None:
        sim.push(push)
    recorder = Recorder(capacity=int(config.duration_s / sim.dt_s) + 16)
    n_ticks = int(round(config.duration_s / sim.dt_s))
    fell, reason, t_fall = False, "", None
    base_start, max_yaw = sim.data.qpos[:3].copy(), 0.0
    heading = HeadingRecord.starting_at(base_start, base_yaw_rad(sim.data.qpos[3:7]))
    wall_start = time.perf_counter()
    for k in range(n_ticks):
        report = sim.step()
        recorder.record(report)
        yaw = base_yaw_rad(sim.data.qpos[3:7])
        max_yaw = max(max_yaw, abs(yaw))
        heading.record(sim.data.qpos[:3], yaw, report.output.gait)
        if on_step is not None:
            on_step(sim, report)
        if report.fall.fell:
            fell, reason, t_fall = True, report.fall.reason, sim.t_s
            break
        if progress is not None and k % 1000 == 999:
            progress(sim.t_s, config.duration_s)
    wall = time.perf_counter() - wall_start
    return ScenarioResult(
        config=config,
        series=recorder.series(),
        fell=fell,
        fall_reason=reason,
        time_to_fall_s=t_fall,
        steps_taken=sim.controller.gait.steps_completed,
        qp_failures=sim.controller.qp_failures,
        wall_time_s=wall,
        push=push,
        qp_failure_reports=tuple(sim.controller.qp_failure_reports),
        base_start_world=base_start,
        base_end_world=sim.data.qpos[:3].copy(),
        max_base_yaw_rad=max_yaw,
        joint_limits_dropped=sim.controller.hid.joint_limits_dropped,
        heading=heading.finish(sim.data.qpos[:3]),
    )


def base_yaw_rad(quaternion_wxyz) -> float:
    """The yaw of a free joint's quaternion (MuJoCo's w, x, y, z order)."""
    w, x, y, z = quaternion_wxyz
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
