"""The two-step capture: the landing point chosen with the step after it, against Eq. 7."""

from __future__ import annotations

import math

import numpy as np

from dcm_stepping.controllers.capture.two_step_capture import (
    adjust_step_two_steps,
    dcm_after_two_steps,
    two_step_capture,
)
from dcm_stepping.controllers.planning.dcm_plan import plan_dcm
from dcm_stepping.controllers.planning.reachable_region import ReachableRegion
from dcm_stepping.controllers.planning.step_adjustment import (
    StepAdjustmentMode,
    StepAdjustmentParameters,
    adjust_step,
    footprint_for_boundary,
    predict_end_of_step_dcm,
)

OMEGA, T = 3.3, 0.5
# standing on the left foot (u_0), the right foot swings: the walk of the active robot
FOOTPRINTS = np.array([[0.0, 0.1], [0.15, -0.1], [0.3, 0.1], [0.45, -0.1], [0.6, 0.1]])
REGION = ReachableRegion.from_leg(0.86, 0.2, 0.79, min_separation_m=0.1)
LOCATION = StepAdjustmentParameters(StepAdjustmentMode.LOCATION, REGION)


def _regions(plan):
    first = REGION.in_world(plan.footprints_world[0], 0.0, "right")
    second = REGION.in_world(np.zeros(2), 0.0, "left")
    return first, second


def test_with_the_second_step_held_on_the_plan_it_is_eq7():
    plan = plan_dcm(FOOTPRINTS, T, OMEGA)
    xi = plan.desired(0.1).dcm_world + [0.03, -0.04]  # pushed, Eq. 7's point within reach
    capture = two_step_capture(plan, xi, 0.1, None, None, second_step_free=False)
    predicted = predict_end_of_step_dcm(xi, FOOTPRINTS[0], OMEGA, 0.1, T)
    eq7 = footprint_for_boundary(predicted, plan.boundary_dcm_world[2], OMEGA, T)
    np.testing.assert_allclose(capture.landing_world, eq7, atol=1e-9)
    np.testing.assert_allclose(capture.second_landing_world, FOOTPRINTS[2], atol=1e-12)
    assert capture.terminal_error_m < 1e-6  # the terminal row's compliance, times E^2


def test_on_the_plan_both_footprints_stay_nominal():
    plan = plan_dcm(FOOTPRINTS, T, OMEGA)
    xi = plan.desired(0.2).dcm_world
    capture = two_step_capture(plan, xi, 0.2, *_regions(plan))
    np.testing.assert_allclose(capture.landing_world, FOOTPRINTS[1], atol=1e-9)
    np.testing.assert_allclose(capture.second_landing_world, FOOTPRINTS[2], atol=1e-9)


def test_the_dcm_after_two_steps_is_eq3_run_twice():
    xi, u1, u2 = np.array([0.2, 0.15]), np.array([0.1, 0.0]), np.array([0.3, 0.5])
    grow = math.exp(OMEGA * T)
    after_one = (xi - u1) * grow + u1
    np.testing.assert_allclose(
        dcm_after_two_steps(xi, u1, u2, OMEGA, T), (after_one - u2) * grow + u2, atol=1e-12
    )


def test_a_push_over_the_stance_foot_leaves_the_second_step_to_take_the_dcm_back():
    """Pushed towards the stance foot's side, Eq. 7 asks the swing foot to cross; clipped to
    the no-crossing bound it leaves the DCM off the plan after the next step. Chosen with the
    next step, the landing point still meets the bound, and the second step (within its own
    reach) returns the DCM to the plan's xi_{0,3}."""
    plan = plan_dcm(FOOTPRINTS, T, OMEGA)
    xi = plan.desired(0.2).dcm_world + [0.0, 0.05]
    first, second = _regions(plan)
    eq7 = adjust_step(plan, xi, 0.2, LOCATION, "right", first)
    assert eq7.clipped  # Eq. 7's point crosses over the stance foot
    capture = two_step_capture(plan, xi, 0.2, first, second)
    assert first.contains(capture.landing_world)
    assert second.contains(capture.second_landing_world - capture.landing_world)
    assert capture.terminal_error_m < 1e-6
    # the DCM after two steps with Eq. 7's clipped point and the plan's second footprint
    eq7_end = dcm_after_two_steps(
        eq7.predicted_end_dcm_world, eq7.landing_world, FOOTPRINTS[2], OMEGA, T
    )
    assert np.linalg.norm(eq7_end - plan.boundary_dcm_world[3]) > 0.5


def test_in_the_gait_result_only_the_landing_point_differs_from_eq7():
    plan = plan_dcm(FOOTPRINTS, T, OMEGA)
    xi = plan.desired(0.2).dcm_world + [0.0, 0.05]
    first, second = _regions(plan)
    eq7 = adjust_step(plan, xi, 0.2, LOCATION, "right", first)
    two = adjust_step_two_steps(plan, xi, 0.2, LOCATION, "right", first, second)
    np.testing.assert_array_equal(two.landing_unclipped_world, eq7.landing_unclipped_world)
    np.testing.assert_allclose(two.modification_world, two.landing_world - FOOTPRINTS[1])
    assert first.contains(two.landing_world)
    off = StepAdjustmentParameters(StepAdjustmentMode.OFF, REGION)
    held = adjust_step_two_steps(plan, xi, 0.2, off, "right", first, second)
    np.testing.assert_array_equal(held.landing_world, FOOTPRINTS[1])


def test_with_fewer_than_three_previewed_steps_there_is_no_two_step_capture():
    plan = plan_dcm(FOOTPRINTS[:3], T, OMEGA)  # n = 2: no xi_{0,3}
    xi = plan.desired(0.2).dcm_world
    assert two_step_capture(plan, xi, 0.2, *_regions(plan)) is None
    eq7 = adjust_step(plan, xi, 0.2, LOCATION, "right", _regions(plan)[0])
    two = adjust_step_two_steps(plan, xi, 0.2, LOCATION, "right", *_regions(plan))
    np.testing.assert_array_equal(two.landing_world, eq7.landing_world)
