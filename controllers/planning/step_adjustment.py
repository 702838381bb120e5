"""Step adjustment: move the current swing foot's landing point from the measured DCM (Sec. III).

At time t in step i (stance footprint u_i, nominal landing u_{i+1}), from the DCM plan of that
step (boundary values xi_{0,k}, :mod:`controllers.planning.dcm_plan`):

    Eq. 6   xi_{0,i+1,es} = (xi_mea - u_i) e^(w0 (T - t)) + u_i
    Eq. 7   u_{i+1,es} = (xi_{0,i+2} - xi_{0,i+1,es} e^(w0 T)) / (1 - e^(w0 T))
    Eq. 8   mod = u_{i+1,es} - u_{i+1}

Eq. 6 as typed in the paper has e^(w0 (t - T)); with t the time since the step began, the DCM
at the end of the step is the expression above (Eq. 3 run for the remaining T - t), which is
what is implemented. With the DCM on its plan, xi_{0,i+1,es} = xi_{0,i+1} and mod = 0.

The landing point is then clipped to the region the swing leg can reach, relative to the stance
foot in the robot's heading frame (:mod:`controllers.planning.reachable_region`). The modes:
``off`` (the feet land on the plan), ``location`` (the paper: Eq. 6-8), ``timing`` (the
landing point and the step time, :mod:`controllers.planning.step_timing`, beyond the paper) and
``location-qp`` (timing's QP with T frozen: the landing point at timing's landing cost, the
baseline that measures what the freedom in T adds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from dcm_stepping.controllers.planning.dcm_plan import DcmPlan
from dcm_stepping.controllers.planning.reachable_region import ReachableRegion, WorldRegion
from dcm_stepping.controllers.planning.step_timing import (
    StepTimingProblem,
    StepTimingQP,
    StepTimingResult,
)


class StepAdjustmentMode(str, Enum):
    """What step adjustment may change: nothing, where the foot lands, or where and when."""

    OFF = "off"
    LOCATION = "location"  # the paper, Eq. 6-8
    TIMING = "timing"  # landing point and step time (controllers.planning.step_timing)
    LOCATION_QP = "location-qp"  # timing's QP with T frozen: the same landing cost, no timing

    @property
    def uses_timing_qp(self) -> bool:
        """``timing`` and ``location-qp`` both decide the landing point with the timing QP."""
        return self in (StepAdjustmentMode.TIMING, StepAdjustmentMode.LOCATION_QP)

    def __bool__(self) -> bool:
        """Any mode but ``off`` adjusts the step."""
        return self is not StepAdjustmentMode.OFF

    def __str__(self) -> str:
        return self.value

    @classmethod
    def parse(cls, value) -> StepAdjustmentMode:
        """A mode from its name, ``on`` (an alias of ``location``) or a bool (on/off)."""
        if isinstance(value, cls):
            return value
        if isinstance(value, bool):
            return cls.LOCATION if value else cls.OFF
        if isinstance(value, str):
            name = value.strip().lower()
            if name == "on":
                return cls.LOCATION
            for mode in cls:
                if mode.value == name:
                    return mode
        valid = ", ".join(m.value for m in cls if m is not cls.OFF)
        raise ValueError(
            f"unknown step adjustment mode {value!r}; valid: off, on (= location), {valid}"
        )


@dataclass(frozen=True)
class StepAdjustmentParameters:
    """The mode of step adjustment and the reachable landing region (stance-foot heading frame).

    ``region`` None: no bound (the landing point is never clipped).
    """

    mode: StepAdjustmentMode = StepAdjustmentMode.LOCATION
    region: ReachableRegion | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "mode", StepAdjustmentMode.parse(self.mode))

    @property
    def enabled(self) -> bool:
        return bool(self.mode)


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass(eq=False)
class StepAdjustmentResult:
    """What step adjustment decided at one instant (world frame, m).

    ``landing_unclipped_world`` is u_{i+1,es} of Eq. 7 (computed even when disabled, for
    display); ``landing_world`` is where the swing foot should land (nominal when disabled);
    ``modification_world`` = landing_world - nominal (Eq. 8 after clipping, zero when disabled).
    ``step_duration_s`` is the step time the result stands for: the plan's T, except in the
    ``timing`` mode (:func:`adjust_step_and_timing`).
    """

    predicted_end_dcm_world: np.ndarray
    nominal_landing_world: np.ndarray
    landing_unclipped_world: np.ndarray
    landing_world: np.ndarray
    modification_unclipped_world: np.ndarray
    modification_world: np.ndarray
    clipped: bool
    clip_distance_m: float
    enabled: bool
    mode: StepAdjustmentMode = StepAdjustmentMode.LOCATION
    step_duration_s: float = math.nan  # T of this step: the plan's, or the adapted one (timing)
    nominal_step_duration_s: float = math.nan


def predict_end_of_step_dcm(
    dcm_measured_world, cop_world, omega: float, time_in_step_s: float, step_duration_s: float
) -> np.ndarray:
    """DCM at the end of the step from the measured one, CoP held. Implements Eq. 6 (corrected).
    On arrays, or on one axis as floats.

    xi_es = (xi_mea - u_i) e^(w0 (T - t)); the paper's e^(w0 (t - T)) is a typo. Past the end of
    the step (t > T) the remaining time is taken as 0 (xi_es = xi_mea).
    """
    remaining = max(step_duration_s - time_in_step_s, 0.0)
    return (dcm_measured_world - cop_world) * math.exp(omega * remaining) + cop_world


def footprint_for_boundary(
    predicted_end_dcm_world, next_boundary_dcm_world, omega: float, step_duration_s: float
) -> np.ndarray:
    """Next footprint taking the DCM from xi_es to xi_{0,i+2} in one step. Implements Eq. 7.
    On arrays, or on one axis as floats."""
    grow = math.exp(omega * step_duration_s)
    return (next_boundary_dcm_world - predicted_end_dcm_world * grow) / (1.0 - grow)


def infer_landing_side(plan: DcmPlan) -> str:
    """The side of the swing foot from the nominal footprints: left if u_1 is left of u_0."""
    dy = plan.footprints_world[1, 1] - plan.footprints_world[0, 1]
    if dy == 0.0:
        raise ValueError("cannot infer the swing side from footprints at the same y; pass it")
    return "left" if dy > 0.0 else "right"


def adjust_step(
    plan: DcmPlan,
    dcm_measured_world,
    time_in_step_s: float,
    parameters: StepAdjustmentParameters = StepAdjustmentParameters(),
    landing_side: str | None = None,
    region_world: WorldRegion | None = None,
) -> StepAdjustmentResult:
    """Landing point of the current swing foot from the measured DCM. Implements Eq. 6, 7 and 8.

    ``plan`` is the DCM plan of the current step (footprint 0 the stance foot, footprint 1 the
    nominal landing). With only one previewed step left (n = 1) there is no xi_{0,i+2}: the foot
    lands on the predicted DCM (the capture point), where the robot can stand still.
    ``landing_side`` ("left"/"right", the swing foot) is inferred from the footprints if None.
    ``region_world``: the reachable region placed at the stance foot; None: the parameters'
    region at heading 0. The step time is the plan's in every mode here (``timing``:
    :func:`adjust_step_and_timing`).
    """
    if plan.n_steps < 1:
        raise ValueError("step adjustment needs a plan with at least one previewed step (n >= 1)")
    xi = np.asarray(dcm_measured_world, dtype=float)
    omega, big_t = plan.omega, plan.step_duration_s
    stance, nominal = plan.footprints_world[0], plan.footprints_world[1]
    predicted = predict_end_of_step_dcm(xi, stance, omega, time_in_step_s, big_t)  # Eq. 6
    if plan.n_steps >= 2:
        unclipped = footprint_for_boundary(predicted, plan.boundary_dcm_world[2], omega, big_t)
    else:
        unclipped = predicted
    if parameters.enabled:
        if region_world is None:
            region_world = _region_at(parameters, stance, landing_side or infer_landing_side(plan))
        landing = unclipped if region_world is None else region_world.nearest(unclipped)
    else:
        landing = nominal.copy()
    return _result(plan, predicted, unclipped, landing, parameters.mode, big_t)


def adjust_step_and_timing(
    plan: DcmPlan,
    dcm_measured_world,
    time_in_step_s: float,
    qp: StepTimingQP,
    region_world: WorldRegion,
    next_step_duration_s: float | None = None,
    current_step_duration_s: float | None = None,
    duration_frozen: bool = False,
) -> tuple[StepAdjustmentResult, StepTimingResult]:
    """Landing point and step time from the measured DCM (the ``timing`` mode): the QP of
    :mod:`controllers.planning.step_timing` on this step's plan. ``next_step_duration_s`` (T_1): the
    next step's nominal time, the plan's T if None; ``current_step_duration_s``: the T decided
    so far in this step (the plan's if None); ``duration_frozen``: T stays as decided (the
    ``location-qp`` mode)."""
    mode = StepAdjustmentMode.LOCATION_QP if duration_frozen else StepAdjustmentMode.TIMING
    if plan.n_steps < 1:
        raise ValueError("step adjustment needs a plan with at least one previewed step (n >= 1)")
    xi = np.asarray(dcm_measured_world, dtype=float)
    problem = StepTimingProblem(
        dcm_measured_world=xi,
        stance_world=plan.footprints_world[0],
        nominal_landing_world=plan.footprints_world[1],
        next_boundary_dcm_world=plan.boundary_dcm_world[2] if plan.n_steps >= 2 else None,
        omega=plan.omega,
        time_in_step_s=time_in_step_s,
        nominal_duration_s=plan.step_duration_s,
        next_duration_s=next_step_duration_s or plan.step_duration_s,
        region=region_world,
        current_duration_s=current_step_duration_s,
        duration_frozen=duration_frozen,
    )
    timing = qp.solve(problem)
    if not timing.solved:  # OSQP failed: the paper's landing point, T as decided so far
        location = StepAdjustmentParameters(StepAdjustmentMode.LOCATION)
        fallback = adjust_step(plan, xi, time_in_step_s, location, None, region_world)
        big_t = current_step_duration_s or plan.step_duration_s
        return replace(fallback, mode=mode, step_duration_s=big_t), timing
    result = _result(
        plan,
        timing.predicted_end_dcm_world,
        timing.landing_world,
        timing.landing_world,
        mode,
        timing.step_duration_s,
    )
    return result, timing


def _region_at(parameters: StepAdjustmentParameters, stance_world, side: str):
    return (
        None if parameters.region is None else parameters.region.in_world(stance_world, 0.0, side)
    )


def _result(plan, predicted, unclipped, landing, mode, step_duration_s) -> StepAdjustmentResult:
    nominal = plan.footprints_world[1]
    clip_distance = math.dist(unclipped, landing) if mode else 0.0
    return StepAdjustmentResult(
        predicted_end_dcm_world=predicted,
        nominal_landing_world=nominal,
        landing_unclipped_world=unclipped,
        landing_world=landing,
        modification_unclipped_world=unclipped - nominal,
        modification_world=landing - nominal,
        clipped=clip_distance > 0.0,
        clip_distance_m=clip_distance,
        enabled=bool(mode),
        mode=mode,
        step_duration_s=step_duration_s,
        nominal_step_duration_s=plan.step_duration_s,
    )
