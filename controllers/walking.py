"""The walking controller: (time, robot state, parameters) -> joint torques.

Per tick: rigid-body terms (Pinocchio), measured DCM (Eq. 2), the gait's references (contact
schedule, DCM plan of Eq. 3-5, swing trajectory and step adjustment of Eq. 6-8), the desired CoP
of Eq. 13 projected onto the support, and the HID of Eq. 9-16 for the torques.

Hierarchies: the robot's preset (or one set live, applied from the next tick). A hierarchy
without the DCM (CoM) task, like the paper's posture-first one for passive ankles, cannot move
the DCM onto the first stance foot before lift-off; during double support (stand, transfer)
the controller therefore puts the CoM task alone at a new rank 1, above the others (at the same
rank as the posture task it would be traded against the posture and the DCM would barely
move). In single support the hierarchy is used exactly as given. A robot on two point feet
cannot do this: with its CoM held, its pitch about the line through the feet is left to its
angular momentum alone (no contact moment can act about that line), so its spec puts the CoM
task into rank 1 instead (`RobotSpec.double_support_com = "rank-1"`), weighed against the
base orientation: the CoP can still move along the line between the feet, laterally.

The CoM task (Eq. 14) gets Eq. 13's CoP before projection: the QP's rank-0 CoP constraint does
the projection onto the sole (Sec. IV-C), and whatever CoM acceleration the CoP cannot give may
then come from angular momentum. With the projected CoP a passive-ankle robot in double support
would get no sagittal feedback at all, its CoP being pinned to the line between the ankles.
The projected CoP is still computed and reported (`ControlOutput.cop`).

w of the LIPM (Eq. 1-8, 12-14) is sqrt(g / z0) unless the robot's spec gives the one identified
from its own motion (`RobotSpec.pendulum_frequency_rad_s`: the passive robot, 3.43 rad/s against
3.58). How the swing foot lands, the CoP margin, the reachable region and the gait defaults are
the robot's (its spec file).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields

import numpy as np
import pinocchio as pin

from dcm_stepping.controllers.hid.contact_wrench_cone import cop_half_sizes_m
from dcm_stepping.controllers.hid.failure_report import QpFailure, describe_failure
from dcm_stepping.controllers.hid.hierarchy import Hierarchy, get_preset
from dcm_stepping.controllers.hid.inverse_dynamics import HidResult, HierarchicalInverseDynamics
from dcm_stepping.controllers.hid.references import TaskGains, TaskReferences
from dcm_stepping.controllers.hid.whole_body import WholeBodyModel
from dcm_stepping.controllers.lipm.pendulum import dcm_from_com, natural_frequency
from dcm_stepping.controllers.planning.dcm_control import CopCommand, dcm_control
from dcm_stepping.controllers.planning.gait import GaitReference, GaitScheduler
from dcm_stepping.controllers.planning.gait_parameters import GaitParameters
from dcm_stepping.controllers.planning.reachable_region import ReachableRegion
from dcm_stepping.controllers.planning.step_timing import (
    StepTimingLimits,
    StepTimingQP,
    StepTimingWeights,
)
from dcm_stepping.robots.spec import SIDES, RobotSpec

# How a robot's swing foot lands (its downward speed at touch-down, the last fraction of the step
# without re-planning), its CoP margin, reachable landing region and gait defaults come from its
# spec (`RobotSpec.swing`, `cop_margin_m`, `reach`, `gait`): the measurements behind the
# home-made robots' numbers are in their spec files.


MAX_FAILURE_REPORTS = 50  # failed ticks described in full; `qp_failures` counts them all


def yaw_rotation_or_level(yaw_rad: float | None) -> np.ndarray | None:
    """R_z(yaw), the desired orientation of a base or sole that follows the plan's heading;
    None (the tasks' upright base, level sole) at yaw 0 or without one."""
    if not yaw_rad:
        return None
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def step_timing_qp(spec: RobotSpec) -> StepTimingQP:
    """The step timing QP with the weights and step-time bounds of robot ``spec`` (its spec's
    ``[step_timing]``; the QP's defaults for what it leaves out)."""
    timing = spec.step_timing
    weights = timing.given(*(f.name for f in fields(StepTimingWeights)))
    limits = timing.given("min_duration_s", "max_duration_s")
    return StepTimingQP(StepTimingWeights(**weights), StepTimingLimits(**limits))


def reachable_region(spec: RobotSpec, hip_height_m: float) -> ReachableRegion:
    """Where the swing foot of robot ``spec`` can land: from its leg length, hip width and
    hip height, and the spec's no-crossing margin and leg extension (`RobotSpec.reach`;
    controllers.planning.reachable_region)."""
    return ReachableRegion.from_leg(
        spec.leg_length_m,
        spec.hip_width_m,
        hip_height_m,
        spec.reach.min_separation_m,
        max_leg_extension=spec.reach.max_leg_extension,
    )


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass
class TickTiming:
    """Wall time of the parts of one controller tick (s)."""

    dynamics_s: float
    gait_s: float
    assembly_s: float
    qp_s: float
    total_s: float


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass(eq=False)
class ControlOutput:
    """One tick of the walking controller: the torques and everything a plot or test needs."""

    tau: np.ndarray
    t_s: float
    gait: GaitReference
    dcm_world: np.ndarray  # measured DCM (2,)
    p_com_world: np.ndarray  # (3,)
    cop: CopCommand  # Eq. 13 before and after projection
    p_feet_world: dict[str, np.ndarray]
    hid: HidResult
    timing: TickTiming
    v_com_world: np.ndarray | None = None  # (3,): x' of Eq. 2

    @property
    def dcm_error_m(self) -> float:
        return float(np.linalg.norm(self.dcm_world - self.gait.dcm_desired_world))


def default_gait_parameters(spec: RobotSpec, **changes) -> GaitParameters:
    """`GaitParameters` with the robot's gait defaults (`RobotSpec.gait`) and `changes`."""
    g = spec.gait
    values = dict(
        step_duration_s=g.step_duration_s,
        step_width_m=g.step_width_m,
        swing_apex_m=g.swing_apex_m,
        dcm_gain_per_s=g.dcm_gain_per_s,
        stand_before_walk_s=g.stand_before_walk_s,
        transfer_duration_s=g.transfer_duration_s,
    )
    values.update(changes)
    return GaitParameters(**values)


class WalkingController:
    """The method of the paper for one robot."""

    def __init__(
        self,
        pin_model: pin.Model,
        spec: RobotSpec,
        parameters: GaitParameters | None = None,
        hierarchy: Hierarchy | None = None,
        gains: TaskGains | None = None,
        region: ReachableRegion | None = None,
        support_switch: str = "clock",
    ) -> None:
        self.spec = spec
        self.model = WholeBodyModel(pin_model, spec)
        self.omega = spec.pendulum_frequency_rad_s or natural_frequency(spec.com_height_m)
        if region is None:
            region = reachable_region(spec, self.model.hip_height_m())
        self.gait = GaitScheduler(
            self.omega,
            *cop_half_sizes_m(spec),  # the CoP's rectangle, as in the wrench cone
            cop_in_foot=spec.has_ankle_torque,
            parameters=parameters if parameters is not None else default_gait_parameters(spec),
            region=region,
            swing_landing_speed_m_s=spec.swing.landing_speed_m_s,
            swing_freeze_fraction=spec.swing.freeze_fraction,
            timing_qp=step_timing_qp(spec),
            support_switch=support_switch,
        )
        self.hid = HierarchicalInverseDynamics(
            self.model, hierarchy or get_preset(spec.default_hierarchy), gains
        )
        self.set_hierarchy(self.hid.hierarchy)
        self.posture = np.asarray(spec.nominal_joint_positions_rad, dtype=float)
        # the failed ticks described (the first MAX_FAILURE_REPORTS), and the latest one
        self.qp_failure_reports: list[QpFailure] = []
        self.last_qp_failure: QpFailure | None = None

    @property
    def parameters(self) -> GaitParameters:
        return self.gait.parameters

    def set_parameters(self, **changes) -> GaitParameters:
        """Change gait parameters (validated; see `GaitParameters` for when each applies)."""
        self.gait.parameters = self.gait.parameters.replaced(**changes)
        return self.gait.parameters

    @property
    def hierarchy(self) -> Hierarchy:
        return self._hierarchy

    def set_hierarchy(self, hierarchy: Hierarchy) -> None:
        """Use `hierarchy` from the next tick on."""
        self._hierarchy = hierarchy
        if hierarchy.rank_of("com") is None and self.spec.double_support_com == "rank-1":
            self._double_support_hierarchy = hierarchy.with_task_at("com", 1)
        elif hierarchy.rank_of("com") is None:
            self._double_support_hierarchy = hierarchy.with_task_on_top("com")
        else:
            self._double_support_hierarchy = hierarchy

    @property
    def qp_failures(self) -> int:
        return self.hid.failures

    @property
    def joint_limit_ticks_dropped(self) -> int:
        """Ticks solved without the joint limits (rank 0's soft part)."""
        return self.hid.joint_limits_dropped

    def _report_failure(self, t_s: float, result: HidResult) -> None:
        """Which level, rows and joints failed at ``t_s`` (controllers.hid.failure_report)."""
        failure = describe_failure(t_s, result, self.spec.actuated_joints)
        self.last_qp_failure = failure
        if len(self.qp_failure_reports) < MAX_FAILURE_REPORTS:
            self.qp_failure_reports.append(failure)

    def reset(self, q: np.ndarray, v: np.ndarray, t_s: float = 0.0) -> None:
        terms = self.model.compute(q, v)
        self.gait.reset(t_s, {s: terms.feet[s].p_sole_world for s in SIDES})
        self.hid.reset()

    def compute(self, t_s: float, q: np.ndarray, v: np.ndarray) -> ControlOutput:
        t0 = time.perf_counter()
        terms = self.model.compute(q, v)
        t1 = time.perf_counter()
        p_com, v_com = terms.p_com_world, terms.v_com_world
        dcm = dcm_from_com(p_com[:2], v_com[:2], self.omega)  # Eq. 2: xi = x + x' / w0
        p_feet = {s: terms.feet[s].p_sole_world for s in SIDES}
        heading = None  # the plan's heading
        if self.spec.reach.frame == "heading":
            r_base = terms.rotation_world_base
            heading = math.atan2(r_base[1, 0], r_base[0, 0])
        gait = self.gait.update(t_s, dcm, p_feet, heading)
        cop = dcm_control(
            dcm,
            gait.dcm_desired_world,
            gait.dcm_desired_velocity_world,
            self.omega,
            self.parameters.dcm_gain_per_s,
            gait.support,
        )
        swing = gait.swing
        refs = TaskReferences(
            stance_sides=gait.stance_sides,
            cop_desired_world=cop.cop_desired_world,
            com_height_m=self.spec.com_height_m,
            omega=self.omega,
            posture_joint_positions_rad=self.posture,
            p_swing_world=None if swing is None else swing.position_world,
            v_swing_world=None if swing is None else swing.velocity_world,
            a_swing_world=None if swing is None else swing.acceleration_world,
            rotation_world_base=yaw_rotation_or_level(gait.base_yaw_desired_rad),
            rotation_world_swing=yaw_rotation_or_level(gait.swing_yaw_desired_rad),
        )
        self.hid.hierarchy = (
            self._hierarchy if swing is not None else self._double_support_hierarchy
        )
        t2 = time.perf_counter()
        result = self.hid.solve(terms, refs)
        if not result.solved:
            self._report_failure(t_s, result)
        t3 = time.perf_counter()
        timing = TickTiming(
            dynamics_s=t1 - t0,
            gait_s=t2 - t1,
            assembly_s=result.assembly_time_s,
            qp_s=result.solve_time_s,
            total_s=t3 - t0,
        )
        return ControlOutput(
            tau=result.tau,
            t_s=t_s,
            gait=gait,
            dcm_world=dcm,
            p_com_world=p_com,
            cop=cop,
            p_feet_world=p_feet,
            hid=result,
            timing=timing,
            v_com_world=v_com,
        )
