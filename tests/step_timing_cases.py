"""A walking plan and step-timing problems on it, shared by the step-timing QP tests."""

from __future__ import annotations

import numpy as np

from dcm_stepping.controllers.lipm.pendulum import natural_frequency
from dcm_stepping.controllers.planning.dcm_plan import DcmPlanner
from dcm_stepping.controllers.planning.footsteps import walking_plan
from dcm_stepping.controllers.planning.reachable_region import ReachableRegion
from dcm_stepping.controllers.planning.step_timing import StepTimingProblem

OMEGA = natural_frequency(0.8)
T = 0.5
REGION = ReachableRegion.from_leg(0.86, 0.2, 0.79, min_separation_m=0.1)


def plan_at(step):
    return DcmPlanner(T, OMEGA, 4).plan(walking_plan(0.15, 0.2, None), step)


def swing_side(plan):
    return "left" if plan.footprints_world[1, 1] > plan.footprints_world[0, 1] else "right"


def world_region(plan, region=REGION):
    return region.in_world(plan.footprints_world[0], 0.0, swing_side(plan))


def problem_for(plan, xi, t, region=REGION, current_duration_s=None):
    return StepTimingProblem(
        dcm_measured_world=np.asarray(xi, dtype=float),
        stance_world=plan.footprints_world[0],
        nominal_landing_world=plan.footprints_world[1],
        next_boundary_dcm_world=plan.boundary_dcm_world[2],
        omega=OMEGA,
        time_in_step_s=t,
        nominal_duration_s=T,
        next_duration_s=T,
        region=world_region(plan, region),
        current_duration_s=current_duration_s,
    )
