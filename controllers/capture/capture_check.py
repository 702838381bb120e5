"""Whether the swing foot can still land where the DCM returns: the capture region of the step
now (Eq. 6-7, :mod:`controllers.capture.capture_region`) against the reachable region."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.capture.capture_region import (
    CaptureRegion,
    capture_region,
    polygon_gap_m,
)
from dcm_stepping.controllers.planning.gait import GaitReference, GaitScheduler
from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode

FALL_EXPECTED = "no reachable landing point returns the DCM: a fall is expected"


@dataclass(frozen=True, eq=False)
class CaptureCheck:
    """The capture region of this instant and its distance to the reachable region (world
    frame, m); ``gap_m`` 0 when they meet."""

    region: CaptureRegion
    gap_m: float

    @property
    def fall_expected(self) -> bool:
        return self.gap_m > 0.0


def check_capture(
    gait: GaitScheduler, reference: GaitReference, dcm_measured_world
) -> CaptureCheck | None:
    """The capture check of a single-support tick (None in double support). The region is
    for the step time now, or over the step times the timing mode allows at this instant.
    Without a reachable bound, or with step adjustment off, no fall is expected from it."""
    plan = gait.plan
    if plan is None or reference.phase != "single_support" or plan.n_steps < 1:
        return None
    t_step = reference.time_in_phase_s
    adjustment = reference.adjustment
    durations = None
    if adjustment is not None and adjustment.mode is StepAdjustmentMode.TIMING:
        durations = gait.timing_qp.limits.duration_bounds_s(
            t_step, plan.step_duration_s, adjustment.step_duration_s
        )
    elif adjustment is not None:
        big_t = float(adjustment.step_duration_s)
        durations = (big_t, big_t)
    half_sizes = gait.foot_half_sizes if gait.cop_in_foot else (0.0, 0.0)
    region = capture_region(
        plan,
        np.asarray(dcm_measured_world, dtype=float)[:2],
        t_step,
        half_sizes,
        durations,
        gait.parameters.step_duration_s,
        reference.plan_yaw_rad,
    )
    reachable = reference.region
    if reachable is None or adjustment is None or not adjustment.mode:
        return CaptureCheck(region, 0.0)  # off: the foot lands on the plan, nothing to expect
    return CaptureCheck(region, polygon_gap_m(region.vertices_world, reachable.vertices_world))
