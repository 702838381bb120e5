"""A LIPM simulator and the paper's stepping controller closed around it (teaching view, tests).

The simulator is a point mass at constant height over a CoP (Eq. 1), advanced by the exact
closed-form solution (:func:`controllers.lipm.pendulum.propagate`) with the CoP held over each fixed
time step, so it has no integration error. A push is a constant external acceleration a (force over
mass) over an interval; the LIPM then behaves as if the CoP were at u - a / w0^2, which keeps the
step exact. A push of duration 0 is an instantaneous velocity change.

:func:`run_closed_loop` runs the planner (Eq. 4-5), DCM tracking (Eq. 12-13, active ankles) or a
CoP fixed at the ankle (passive ankles), and step adjustment (Eq. 6-8) with the swing foot
re-targeted in flight (:mod:`controllers.planning.swing`). Support switches when the step time
T is up; the new stance footprint is where the swing foot landed, i.e. its last accepted target.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from dcm_stepping.controllers.lipm.pendulum import (
    STANDARD_GRAVITY_MPS2,
    as_vector2,
    natural_frequency,
    propagate,
)
from dcm_stepping.controllers.planning.dcm_control import dcm_control
from dcm_stepping.controllers.planning.dcm_plan import check_step_duration
from dcm_stepping.controllers.planning.gait import GaitScheduler
from dcm_stepping.controllers.planning.gait_parameters import GaitParameters
from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentParameters
from dcm_stepping.controllers.planning.swing import SwingParameters


@dataclass(frozen=True)
class LipmPush:
    """An external push: a velocity change (m/s, world) spread over ``duration_s`` (0: impulse)."""

    start_time_s: float
    delta_velocity_world: tuple[float, float]
    duration_s: float = 0.0

    def __post_init__(self) -> None:
        as_vector2(self.delta_velocity_world, "delta_velocity_world")
        if not self.duration_s >= 0.0:
            raise ValueError(f"push duration_s must be >= 0 s, got {self.duration_s}")

    @classmethod
    def from_force_fraction(
        cls,
        start_time_s: float,
        fraction_of_weight: float,
        duration_s: float,
        direction_world,
        gravity_mps2: float = STANDARD_GRAVITY_MPS2,
    ) -> LipmPush:
        """A force of ``fraction_of_weight`` times the body weight along ``direction_world``."""
        direction = as_vector2(direction_world, "direction_world")
        dv = direction / np.linalg.norm(direction) * fraction_of_weight * gravity_mps2 * duration_s
        return cls(start_time_s, (float(dv[0]), float(dv[1])), duration_s)


class LipmSimulator:
    """Exact fixed-step LIPM: CoM position and velocity over a CoP held for each time step."""

    def __init__(
        self,
        omega: float,
        com_world,
        com_velocity_world,
        time_step_s: float = 0.001,
        pushes: tuple[LipmPush, ...] = (),
    ):
        self.omega = float(omega)
        self.time_step_s = check_step_duration(time_step_s)
        self.com_world = as_vector2(com_world, "com_world").copy()
        self.com_velocity_world = as_vector2(com_velocity_world, "com_velocity_world").copy()
        self.pushes = tuple(pushes)
        self.time_s = 0.0
        self._tick = 0

    @property
    def dcm_world(self) -> np.ndarray:
        """Current DCM xi = x + x' / w0 (Eq. 2)."""
        return self.com_world + self.com_velocity_world / self.omega

    def apply_velocity_change(self, delta_velocity_world) -> None:
        """An instantaneous CoM velocity change (an impulse divided by the mass)."""
        self.com_velocity_world = self.com_velocity_world + as_vector2(delta_velocity_world, "dv")

    def external_acceleration(self, t_s: float) -> np.ndarray:
        """Acceleration of the pushes active at ``t_s`` (the middle of a time step)."""
        acc = np.zeros(2)
        for p in self.pushes:
            if p.duration_s > 0.0 and p.start_time_s <= t_s < p.start_time_s + p.duration_s:
                acc += np.asarray(p.delta_velocity_world) / p.duration_s
        return acc

    def step(self, cop_world, support=None) -> np.ndarray:
        """Advance one time step with the CoP held (projected onto ``support`` if given).

        Returns the CoP applied. Implements Eq. 1-2 exactly (closed form of :func:`propagate`).
        """
        dt = self.time_step_s
        t0, t_mid = self._tick * dt, (self._tick + 0.5) * dt
        for p in self.pushes:
            if p.duration_s == 0.0 and t0 - 0.5 * dt <= p.start_time_s < t0 + 0.5 * dt:
                self.apply_velocity_change(p.delta_velocity_world)
        cop = np.asarray(cop_world, dtype=float)
        if support is not None:
            cop = support.project(cop)
        effective_cop = cop - self.external_acceleration(t_mid) / self.omega**2
        state = propagate(self.com_world, self.dcm_world, effective_cop, self.omega, dt)
        self.com_world, self.com_velocity_world = state.com_world, state.com_velocity_world
        self._tick += 1
        self.time_s = self._tick * dt
        return cop


@dataclass(frozen=True)
class ClosedLoopConfig:
    """Settings of :func:`run_closed_loop` (SI units; active: CoP by Eq. 13 within the foot).

    n_steps: steps before the loop stops walking (the last one a closing step beside the one
    before, as the robot stops), None: walk on. transfer_duration_s: the double support before
    the first lift-off, in which the DCM moves onto the first stance foot (not logged).
    """

    com_height_m: float = 0.9
    gravity_mps2: float = STANDARD_GRAVITY_MPS2
    step_duration_s: float = 0.6
    step_length_m: float = 0.2
    step_width_m: float = 0.2
    n_steps: int | None = None
    n_preview_steps: int = 3
    time_step_s: float = 0.001
    ankles: Literal["active", "passive"] = "active"
    foot_half_length_m: float = 0.1
    foot_half_width_m: float = 0.05
    dcm_gain_per_s: float = 3.0
    step_adjustment: StepAdjustmentParameters = field(default_factory=StepAdjustmentParameters)
    swing: SwingParameters = field(default_factory=SwingParameters)
    transfer_duration_s: float = 0.5

    def __post_init__(self) -> None:
        if self.ankles not in ("active", "passive"):
            raise ValueError(f"ankles must be 'active' or 'passive', got {self.ankles!r}")
        check_step_duration(self.step_duration_s)
        if self.n_steps is not None and self.n_steps < 2:
            raise ValueError(f"n_steps must be >= 2 or None, got {self.n_steps}")
        self.gait_parameters()  # validates the gait's own ranges

    def gait_parameters(self) -> GaitParameters:
        """The scheduler's parameters: no standing before the transfer."""
        return GaitParameters(
            step_duration_s=self.step_duration_s,
            step_length_m=self.step_length_m,
            step_width_m=self.step_width_m,
            swing_apex_m=self.swing.apex_height_m,
            dcm_gain_per_s=self.dcm_gain_per_s,
            step_adjustment=self.step_adjustment.mode,
            stand_before_walk_s=0.0,
            transfer_duration_s=self.transfer_duration_s,
        )


@dataclass(frozen=True, eq=False)
class ClosedLoopLog:
    """Logged arrays of a closed-loop run from the first lift-off, one row per time step (world
    frame, m, s); footprints by step: where each stance foot stood and its nominal place."""

    time_s: np.ndarray
    step_index: np.ndarray
    single_support: np.ndarray  # (n,) bool: one foot on the ground
    dcm_world: np.ndarray
    dcm_desired_world: np.ndarray
    com_world: np.ndarray
    cop_world: np.ndarray
    cop_desired_world: np.ndarray
    modification_world: np.ndarray
    landing_target_world: np.ndarray
    swing_foot_world: np.ndarray
    plan_footprints_world: np.ndarray  # (n, n_preview + 1, 2): u_0 .. u_n of the tick's plan
    footprints_world: np.ndarray
    nominal_footprints_world: np.ndarray
    step_start_times_s: np.ndarray
    omega: float

    @property
    def dcm_error_m(self) -> np.ndarray:
        """|xi - xi_d| at every time step."""
        return np.linalg.norm(self.dcm_world - self.dcm_desired_world, axis=1)


def run_closed_loop(
    config: ClosedLoopConfig,
    duration_s: float,
    pushes: tuple[LipmPush, ...] = (),
    dcm_offset_at_lift_off_world=(0.0, 0.0),
) -> ClosedLoopLog:
    """The robot's gait scheduler and the DCM law on the LIPM for ``duration_s`` after the
    first lift-off (Eq. 1-8, 12-13). Push times count from the lift-off too;
    ``dcm_offset_at_lift_off_world`` moves the DCM then (the CoM keeps its place)."""
    if not duration_s > 0.0:
        raise ValueError(f"duration_s must be > 0 s, got {duration_s}")
    omega = natural_frequency(config.com_height_m, config.gravity_mps2)
    dt, half_width = config.time_step_s, 0.5 * config.step_width_m
    gait = GaitScheduler(
        omega,
        config.foot_half_length_m,
        config.foot_half_width_m,
        cop_in_foot=config.ankles == "active",
        parameters=config.gait_parameters(),
        n_preview_steps=config.n_preview_steps,
        region=config.step_adjustment.region,
        swing_freeze_fraction=config.swing.freeze_fraction,
    )
    feet = {"left": np.array([0.0, half_width, 0.0]), "right": np.array([0.0, -half_width, 0.0])}
    gait.reset(0.0, feet)
    sim = LipmSimulator(omega, np.zeros(2), np.zeros(2), dt)
    n = int(round(duration_s / dt))
    rows: list[tuple] = []
    footprints, nominal, starts = [feet["left"][:2].copy()], [feet["left"][:2].copy()], []
    lift_off_s = None
    while len(rows) < n:
        t_s = sim.time_s
        stop = config.n_steps is not None and gait.steps_completed >= config.n_steps - 2
        if stop and gait.parameters.walking:  # the step after this one is the closing one
            gait.parameters = gait.parameters.replaced(walking=False)
        ref = gait.update(t_s, sim.dcm_world, feet)
        single = ref.phase == "single_support"
        if single and lift_off_s is None:  # the log (and the pushes' clock) starts here
            lift_off_s = t_s
            sim.pushes = tuple(replace(p, start_time_s=p.start_time_s + t_s) for p in pushes)
            offset = as_vector2(dcm_offset_at_lift_off_world, "dcm_offset_at_lift_off_world")
            sim.apply_velocity_change(omega * offset)
            ref = gait.update(t_s, sim.dcm_world, feet)
        if ref.step_index == len(footprints):  # a step has ended: its foot landed there
            footprints.append(rows[-1][10][:2].copy())
            nominal.append(rows[-1][-1])
        if single and ref.step_index == len(starts):
            starts.append(t_s - lift_off_s)
        cop = dcm_control(
            sim.dcm_world,
            ref.dcm_desired_world,
            ref.dcm_desired_velocity_world,
            omega,
            config.dcm_gain_per_s,
            ref.support,
        )
        if single:
            feet[ref.swing_side] = ref.swing.position_world
        if lift_off_s is not None:
            rows.append(_log_row(t_s - lift_off_s, ref, sim, cop, config.n_preview_steps))
        sim.step(cop.cop_world)
    if rows[-1][2]:  # the last step has not landed: its foot is where it would land
        footprints.append(rows[-1][9].copy())
        nominal.append(rows[-1][-1])
    columns = [np.array(c) for c in zip(*rows, strict=True)]
    return ClosedLoopLog(
        *columns[:12],
        footprints_world=np.array(footprints),
        nominal_footprints_world=np.array(nominal),
        step_start_times_s=np.array(starts),
        omega=omega,
    )


def _log_row(t_s, ref, sim, cop, n_preview: int) -> tuple:
    """One tick of the log, in ClosedLoopLog's field order, then the nominal landing point."""
    adjustment, single = ref.adjustment, ref.phase == "single_support"
    stance = np.asarray(ref.support.project(sim.dcm_world))  # a point of the support
    if single:
        target = ref.footprints_world[1] + adjustment.modification_world
        nominal = adjustment.nominal_landing_world
        preview = ref.footprints_world
        swing_xyz = ref.swing.position_world
    else:  # standing: the feet where they are, no plan
        target = nominal = stance
        preview = np.full((n_preview + 1, 2), np.nan)
        swing_xyz = np.full(3, np.nan)
    return (
        t_s,
        ref.step_index,
        single,
        sim.dcm_world,
        ref.dcm_desired_world,
        sim.com_world.copy(),
        cop.cop_world,
        cop.cop_desired_world,
        adjustment.modification_world if single else np.zeros(2),
        target,
        np.array(swing_xyz, dtype=float),
        preview,
        nominal,
    )
