"""The contact schedule and the references of walking (Sec. II-III), one tick at a time.

Phases:
- ``stand``: double support; the desired DCM moves smoothly to (or rests at) the middle of the
  feet.
- ``transfer``: double support before the first lift-off (the paper does not say how the DCM
  gets onto the first stance foot): a quintic to the first step's xi_{0,0}, arriving with the
  plan's own velocity and acceleration; the CoP is free in the hull of both feet.
- ``single_support``: step i. At its start the DCM boundary values are replanned (Eq. 4-5) from
  the measured stance foot and the next nominal footprints, the swing from the measured swing
  foot. Every tick the measured DCM gives the adjusted landing point (Eq. 6-8), inside the
  region the swing leg reaches, and in the ``timing`` mode the step time T
  (:mod:`controllers.planning.step_timing`); the swing is re-solved to both, until its freeze.
  When T is up the support switches, wherever the swing foot is (as in the paper).

Turning (`GaitParameters.turn_rate_deg_per_s`): the plan's heading turns by rate x T every
step; the base's and the swing foot's desired yaw go linearly over the step from their
footprints' headings at its start to those at its end.

Parameter changes (`GaitParameters`): timing and geometry at the next step start, the DCM gain
and step adjustment at once (the next tick).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from dcm_stepping.controllers.capture.two_step_capture import (
    adjust_step_two_steps,
    with_two_step_landing,
)
from dcm_stepping.controllers.planning.dcm_control import (
    DoubleSupportHull,
    SupportRegion,
    foot_support,
)
from dcm_stepping.controllers.planning.dcm_move import DcmMove, DcmSettle
from dcm_stepping.controllers.planning.dcm_plan import DcmPlan, plan_dcm
from dcm_stepping.controllers.planning.footsteps import CentreLinePoint, GaitPattern, other_side
from dcm_stepping.controllers.planning.gait_parameters import GaitParameters
from dcm_stepping.controllers.planning.gait_reference import GaitReference
from dcm_stepping.controllers.planning.reachable_region import ReachableRegion, WorldRegion
from dcm_stepping.controllers.planning.step_adjustment import (
    StepAdjustmentMode,
    StepAdjustmentParameters,
    StepAdjustmentResult,
    adjust_step,
    adjust_step_and_timing,
)
from dcm_stepping.controllers.planning.step_timing import StepTimingQP
from dcm_stepping.controllers.planning.swing import SwingParameters, SwingTrajectory

RETARGET_THRESHOLD_M = 5e-4
RETIME_THRESHOLD_S = 1e-3  # the timing mode re-solves the swing when T moved by more
SUPPORT_SWITCHES = ("clock", "touchdown")
# support_switch="touchdown": the swing sole counts as down below this height, once half the step
# is over; a foot that has not come down by 1.5 T switches all the same
TOUCHDOWN_HEIGHT_M = 0.002
TOUCHDOWN_EARLIEST_FRACTION = 0.5
TOUCHDOWN_LATEST_FRACTION = 1.5
FIRST_STANCE_SIDE = "left"


class GaitScheduler:
    """Owns the contact schedule, the DCM plan, the swing trajectory and step adjustment."""

    def __init__(
        self,
        omega: float,
        foot_half_length_m: float,
        foot_half_width_m: float,
        cop_in_foot: bool,
        parameters: GaitParameters | None = None,
        n_preview_steps: int = 5,
        region: ReachableRegion | None = None,
        swing_landing_speed_m_s: float = 0.0,
        swing_freeze_fraction: float = SwingParameters.freeze_fraction,
        timing_qp: StepTimingQP | None = None,
        support_switch: str = "clock",
    ) -> None:
        if n_preview_steps < 2:
            raise ValueError(f"n_preview_steps must be >= 2, got {n_preview_steps}")
        self.omega = omega
        self.foot_half_sizes = (foot_half_length_m, foot_half_width_m)
        self.cop_in_foot = cop_in_foot
        self.parameters = parameters if parameters is not None else GaitParameters()
        self.n_preview_steps = n_preview_steps
        self.region = region  # None: landing points are never clipped
        if support_switch not in SUPPORT_SWITCHES:
            raise ValueError(
                f"unknown support switch {support_switch!r}; valid: {', '.join(SUPPORT_SWITCHES)}"
            )
        self.support_switch = support_switch
        self.timing_qp = timing_qp if timing_qp is not None else StepTimingQP()
        self._adjustment_parameters: StepAdjustmentParameters | None = None
        self._swing_parameters = SwingParameters(  # validates; the apex comes per step
            landing_speed_m_s=swing_landing_speed_m_s, freeze_fraction=swing_freeze_fraction
        )

    @property
    def plan(self) -> DcmPlan | None:
        """The DCM plan of the current step (None in double support)."""
        return self._plan if self.phase == "single_support" else None

    # -- phases ---------------------------------------------------------------------------
    def reset(self, t_s: float, p_feet_world: dict[str, np.ndarray]) -> None:
        """Standing on both feet at `t_s`, DCM at rest between them."""
        middle = 0.5 * (p_feet_world["left"][:2] + p_feet_world["right"][:2])
        self.phase = "stand"
        self.phase_start_s = t_s
        self.steps_completed = 0
        self._move = DcmMove.between(
            t_s, 1e-3, middle, np.zeros(2), middle, np.zeros(2), np.zeros(2)
        )
        self._plan: DcmPlan | None = None
        self._stance_support: SupportRegion | None = None  # the plan's stance footprint
        self._swing: SwingTrajectory | None = None
        self._stance_side = FIRST_STANCE_SIDE
        self._line = CentreLinePoint((float(middle[0]), float(middle[1])))
        self._step_yaws_rad = (0.0, 0.0, 0.0)  # footprints i - 1, i and i + 1 of this step
        self._stopping = False
        self._last_adjustment: StepAdjustmentResult | None = None
        self._step_duration_s = self.parameters.step_duration_s  # T of the current step
        self._region_world: WorldRegion | None = None
        self._second_region_world: WorldRegion | None = None
        self._heading_rad = 0.0
        self._swing_start_yaw_rad = 0.0  # the heading of the foot that swings next
        self._hull = DoubleSupportHull(self.foot_half_sizes if self.cop_in_foot else None)

    def update(
        self,
        t_s: float,
        dcm_world: np.ndarray,
        p_feet_world: dict[str, np.ndarray],
        heading_rad: float | None = None,
    ) -> GaitReference:
        """Advance the schedule to `t_s` and return this tick's references. ``heading_rad``:
        the robot's yaw, which orients the reachable region of the next step (None: the
        plan's heading)."""
        self._heading_rad = heading_rad
        if self.phase == "stand" and self.parameters.walking:
            if t_s - self.phase_start_s >= self.parameters.stand_before_walk_s and self._move.done(
                t_s
            ):
                self._start_transfer(t_s, p_feet_world)
        if self.phase == "transfer" and self._move.done(t_s):
            self._start_step(self.phase_start_s + self.parameters.transfer_duration_s, p_feet_world)
        if self.phase == "single_support":
            end_s = self._step_end_s(t_s, p_feet_world)
            if end_s is not None:
                self._finish_step(end_s, p_feet_world)
        if self.phase == "single_support":
            return self._single_support_reference(t_s, dcm_world)
        return self._double_support_reference(t_s, p_feet_world)

    def _step_end_s(self, t_s: float, p_feet_world) -> float | None:
        """When the step ended, if it has: T up ("clock", the paper) or the sole down."""
        big_t, t_step = self._step_duration_s, t_s - self.phase_start_s
        if self.support_switch == "clock":
            return self.phase_start_s + big_t if t_step >= big_t - 1e-9 else None
        swing_z = float(p_feet_world[other_side(self._stance_side)][2])
        stance_z = float(p_feet_world[self._stance_side][2])
        down = swing_z - stance_z <= TOUCHDOWN_HEIGHT_M
        if (down and t_step >= TOUCHDOWN_EARLIEST_FRACTION * big_t) or (
            t_step >= TOUCHDOWN_LATEST_FRACTION * big_t - 1e-9
        ):
            return t_s
        return None

    def _pattern(self, stance_side: str) -> GaitPattern:
        """The nominal gait from the current stance footprint on (footprint 0 of it)."""
        p = self.parameters
        return self._line.pattern(p.step_length_m, p.step_width_m, stance_side, p.yaw_per_step_rad)

    def _nominal_footprints(self, stance_xy: np.ndarray, stance_side: str) -> np.ndarray:
        """u_0 (measured stance) and the next n nominal footprints (or a closing step)."""
        pattern = self._pattern(stance_side)
        return pattern.preview_world(stance_xy, self.n_preview_steps, self._stopping)

    def _region_heading_rad(self) -> float:
        return self._line.yaw_rad if self._heading_rad is None else self._heading_rad

    def _start_transfer(self, t_s: float, p_feet_world) -> None:
        self._stopping = False
        self._stance_side = FIRST_STANCE_SIDE
        stance_xy = p_feet_world[self._stance_side][:2]
        self._line = self._line.beside(stance_xy)
        self._swing_start_yaw_rad = self._line.yaw_rad
        plan = plan_dcm(
            self._nominal_footprints(stance_xy, self._stance_side),
            self.parameters.step_duration_s,
            self.omega,
        )
        start = plan.desired(0.0)
        xi_now, v_now = self._move.at(t_s)
        accel = self.omega * start.dcm_velocity_world
        self._move = DcmMove.between(
            t_s,
            self.parameters.transfer_duration_s,
            xi_now,
            v_now,
            start.dcm_world,
            start.dcm_velocity_world,
            accel,
        )
        self.phase, self.phase_start_s = "transfer", t_s

    def _start_step(self, t_s: float, p_feet_world) -> None:
        p = self.parameters
        stance_xy = p_feet_world[self._stance_side][:2]
        self._step_pattern = self._pattern(self._stance_side)  # the centre line advances on it
        footprints = self._step_pattern.preview_world(
            stance_xy, self.n_preview_steps, self._stopping
        )
        self._plan = plan_dcm(footprints, p.step_duration_s, self.omega)
        yaw = self._line.yaw_rad
        landing_yaw = self._step_pattern.heading_rad(0 if self._stopping else 1)
        self._step_yaws_rad = (self._swing_start_yaw_rad, yaw, landing_yaw)
        self._stance_support = foot_support(
            self._plan.footprints_world[0], yaw, self._hull.half_sizes_m
        )
        swing_side = other_side(self._stance_side)
        start = np.asarray(p_feet_world[swing_side], dtype=float)
        target = np.array([footprints[1][0], footprints[1][1], 0.0])
        self._swing = SwingTrajectory.plan(
            start,
            target,
            p.step_duration_s,
            replace(self._swing_parameters, apex_height_m=p.swing_apex_m),
        )
        self._last_adjustment = None
        self._step_duration_s = p.step_duration_s
        self._region_world = (
            None
            if self.region is None
            else self.region.in_world(
                self._plan.footprints_world[0], self._region_heading_rad(), swing_side
            )
        )
        # the next step's region at the origin: bounds u_{i+2} - u_{i+1} (two-step capture)
        self._second_region_world = (
            None
            if self.region is None
            else self.region.in_world(np.zeros(2), self._region_heading_rad(), self._stance_side)
        )
        self.phase, self.phase_start_s = "single_support", t_s

    def _finish_step(self, t_s: float, p_feet_world) -> None:
        """The support switch at the end of a step (time is up, as in the paper)."""
        self.steps_completed += 1
        self._stance_side = other_side(self._stance_side)
        if self._stopping:  # that was the closing step: stand on both feet
            self._stopping = False
            self._enter_stand(t_s, p_feet_world)
            return
        self._swing_start_yaw_rad = self._step_yaws_rad[1]  # the old stance foot swings next
        self._line = CentreLinePoint.after_one_step(self._step_pattern)  # the step as planned
        self._stopping = not self.parameters.walking  # asked to stop: one closing step
        self._start_step(t_s, p_feet_world)

    def _enter_stand(self, t_s: float, p_feet_world) -> None:
        """After the closing step (the one that just landed is the stance side now)."""
        middle = 0.5 * (p_feet_world["left"][:2] + p_feet_world["right"][:2])
        landed = p_feet_world[self._stance_side][:2]
        self._move = DcmSettle.onto_middle(
            t_s, landed, middle, self._plan.step_duration_s, self.omega
        )
        self._plan, self._swing, self._stance_support = None, None, None
        self._region_world = None
        self.phase, self.phase_start_s = "stand", t_s

    # -- references -----------------------------------------------------------------------
    def _double_support_reference(self, t_s: float, p_feet_world) -> GaitReference:
        xi_d, xi_d_dot = self._move.at(t_s)
        return GaitReference(
            phase=self.phase,
            step_index=self.steps_completed,
            time_in_phase_s=t_s - self.phase_start_s,
            stance_sides=("left", "right"),
            dcm_desired_world=xi_d,
            dcm_desired_velocity_world=xi_d_dot,
            support=self._hull.of(p_feet_world, self._line.yaw_rad),
            base_yaw_desired_rad=self._line.yaw_rad,
            plan_yaw_rad=self._line.yaw_rad,
        )

    def _single_support_reference(self, t_s: float, dcm_world: np.ndarray) -> GaitReference:
        t_step = t_s - self.phase_start_s
        plan = self._plan
        swing_side = other_side(self._stance_side)
        parameters = self._step_adjustment_parameters()
        last = self._last_adjustment
        if parameters.mode.uses_timing_qp:
            adjustment = self._adjust_step_and_timing(t_step, dcm_world, parameters.mode)
        elif (
            last is not None
            and last.mode is parameters.mode
            and not self._swing.can_retarget(t_step)
        ):
            adjustment = last  # the swing's freeze: the landing point decided last is executed
        elif self.parameters.two_step_capture and parameters.mode is StepAdjustmentMode.LOCATION:
            adjustment = adjust_step_two_steps(
                plan,
                dcm_world,
                t_step,
                parameters,
                swing_side,
                self._region_world,
                self._second_region_world,
            )
            self._retarget_swing(t_step, adjustment)
        else:
            adjustment = adjust_step(
                plan, dcm_world, t_step, parameters, swing_side, self._region_world
            )
            self._retarget_swing(t_step, adjustment)
        self._last_adjustment = adjustment
        desired = plan.desired(t_step)
        swing_start_yaw, stance_yaw, landing_yaw = self._step_yaws_rad
        progress = min(max(t_step / self._step_duration_s, 0.0), 1.0)
        return GaitReference(
            phase=self.phase,
            step_index=self.steps_completed,
            time_in_phase_s=t_step,
            stance_sides=(self._stance_side,),
            dcm_desired_world=desired.dcm_world,
            dcm_desired_velocity_world=desired.dcm_velocity_world,
            support=self._stance_support,
            swing_side=swing_side,
            swing=self._swing.evaluate(t_step),
            footprints_world=plan.footprints_world,
            adjustment=adjustment,
            region=self._region_world,
            base_yaw_desired_rad=stance_yaw + progress * (landing_yaw - stance_yaw),
            swing_yaw_desired_rad=swing_start_yaw + progress * (landing_yaw - swing_start_yaw),
            plan_yaw_rad=stance_yaw,
        )

    def _retarget_swing(self, t_step: float, adjustment: StepAdjustmentResult) -> None:
        """The swing re-planned to the adjusted landing point when it moved (Eq. 8)."""
        moved = math.dist(adjustment.landing_world, self._swing.target_world[:2])
        if moved > RETARGET_THRESHOLD_M:
            self._swing = self._swing.retargeted(t_step, adjustment.landing_world)

    def _adjust_step_and_timing(
        self, t_step: float, dcm_world, mode: StepAdjustmentMode
    ) -> StepAdjustmentResult:
        """The timing and location-qp modes: landing point (and T) from the QP, the swing
        re-solved to both; in the swing's freeze, the last decision stands."""
        swing = self._swing
        last = self._last_adjustment
        frozen = not swing.can_retarget(t_step)
        if frozen and last is not None and last.mode is mode:
            return last
        region = self._region_world
        if region is None:
            region = ReachableRegion.unlimited().in_world(
                self._plan.footprints_world[0],
                self._region_heading_rad(),
                other_side(self._stance_side),
            )
        adjustment, _ = adjust_step_and_timing(
            self._plan,
            dcm_world,
            t_step,
            self.timing_qp,
            region,
            next_step_duration_s=self.parameters.step_duration_s,
            current_step_duration_s=self._step_duration_s,
            duration_frozen=mode is StepAdjustmentMode.LOCATION_QP,
        )
        if self.parameters.two_step_capture and mode is StepAdjustmentMode.TIMING:
            # T from the QP, the landing point chosen with the next step for that T
            adjustment = with_two_step_landing(
                adjustment, self._plan, dcm_world, t_step, region, self._second_region_world
            )
        big_t = adjustment.step_duration_s
        moved = math.dist(adjustment.landing_world, swing.target_world[:2])
        if big_t > t_step and abs(big_t - swing.step_duration_s) > RETIME_THRESHOLD_S:
            self._swing = swing.retimed(t_step, adjustment.landing_world, big_t)
        elif moved > RETARGET_THRESHOLD_M:
            self._swing = swing.retargeted(t_step, adjustment.landing_world)
        self._step_duration_s = self._swing.step_duration_s
        return adjustment

    def _step_adjustment_parameters(self) -> StepAdjustmentParameters:
        """The mode and region of step adjustment now, built again only when one changed."""
        mode, region = self.parameters.step_adjustment, self.region
        cached = self._adjustment_parameters
        if cached is None or cached.mode is not mode or cached.region is not region:
            cached = self._adjustment_parameters = StepAdjustmentParameters(mode, region)
        return cached
