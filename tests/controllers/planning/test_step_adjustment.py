"""Eq. 6-8: predicted end-of-step DCM, adjusted landing point, modification, clipping."""

import math

import numpy as np
import pytest

from dcm_stepping.controllers.lipm.pendulum import dcm_at, natural_frequency
from dcm_stepping.controllers.planning.dcm_plan import DcmPlanner, plan_dcm
from dcm_stepping.controllers.planning.footsteps import in_place_plan, walking_plan
from dcm_stepping.controllers.planning.reachable_region import ReachableRegion
from dcm_stepping.controllers.planning.step_adjustment import (
    StepAdjustmentMode,
    StepAdjustmentParameters,
    adjust_step,
    predict_end_of_step_dcm,
)

OMEGA = natural_frequency(0.9)
T = 0.6
FREE = StepAdjustmentParameters(mode="location", region=None)


def walking_dcm_plan(step=0, n=3):
    return DcmPlanner(T, OMEGA, n).plan(walking_plan(0.25, 0.2, None), step)


def test_eq6_is_the_corrected_prediction():
    """Running Eq. 3 for the remaining T - t from the measured DCM (not e^(w0 (t - T)))."""
    xi, u, t = np.array([0.05, 0.02]), np.array([0.0, 0.1]), 0.2
    expected = dcm_at(xi, u, OMEGA, T - t)
    np.testing.assert_allclose(predict_end_of_step_dcm(xi, u, OMEGA, t, T), expected, atol=1e-15)
    np.testing.assert_allclose(predict_end_of_step_dcm(xi, u, OMEGA, T + 0.1, T), xi, atol=1e-15)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_undisturbed_dcm_gives_zero_modification(n):
    plan = walking_dcm_plan(step=5, n=n)
    for t in np.linspace(0.0, T, 13):
        res = adjust_step(plan, plan.desired(t).dcm_world, t)
        np.testing.assert_allclose(res.predicted_end_dcm_world, plan.end_dcm(0), atol=1e-12)
        np.testing.assert_allclose(res.modification_world, 0.0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.landing_world, plan.footprints_world[1], atol=1e-12)
        assert not res.clipped


def test_adjusted_footprint_reaches_the_planned_boundary_after_any_disturbance():
    """Exact LIPM: CoP at u_i for the rest of the step, then at the adjusted landing point for
    one step: the DCM ends on xi_{0,i+2} of the plan."""
    rng = np.random.default_rng(0)
    for trial in range(200):
        plan = walking_dcm_plan(step=int(rng.integers(0, 9)), n=int(rng.integers(2, 5)))
        t = rng.uniform(0.0, T)
        xi = plan.desired(t).dcm_world + rng.normal(0.0, 0.05, size=2)
        res = adjust_step(plan, xi, t, FREE)
        assert not res.clipped
        end_of_step = dcm_at(xi, plan.footprints_world[0], OMEGA, T - t)
        np.testing.assert_allclose(end_of_step, res.predicted_end_dcm_world, atol=1e-12)
        end_of_next = dcm_at(end_of_step, res.landing_world, OMEGA, T)
        np.testing.assert_allclose(
            end_of_next, plan.start_dcm(2), rtol=0, atol=1e-9, err_msg=f"{trial}"
        )
        np.testing.assert_allclose(
            res.modification_world, res.landing_world - plan.footprints_world[1]
        )


def test_eq7_by_its_formula():
    plan = walking_dcm_plan()
    xi, t = plan.desired(0.3).dcm_world + [0.0, 0.03], 0.3
    res = adjust_step(plan, xi, t, FREE)
    g = math.exp(OMEGA * T)
    expected = (plan.start_dcm(2) - res.predicted_end_dcm_world * g) / (1 - g)
    np.testing.assert_allclose(res.landing_unclipped_world, expected, atol=1e-15)


def test_switched_off_means_zero_modification():
    plan = walking_dcm_plan()
    res = adjust_step(
        plan,
        plan.desired(0.3).dcm_world + [0.0, 0.05],
        0.3,
        StepAdjustmentParameters(mode="off"),
    )
    np.testing.assert_array_equal(res.modification_world, 0.0)
    np.testing.assert_array_equal(res.landing_world, plan.footprints_world[1])
    assert not res.enabled and np.linalg.norm(res.modification_unclipped_world) > 0.1


def test_clipping_to_the_reachable_region_never_crossing_the_stance_foot():
    # step 0 of an in-place plan: stance left at y=+0.1, the right foot lands at y=-0.1
    plan = DcmPlanner(T, OMEGA, 3).plan(in_place_plan(0.2, None), 0)
    region = ReachableRegion.from_leg(0.86, 0.2, 0.79, min_separation_m=0.1, n_sides=64)
    params = StepAdjustmentParameters("location", region)
    xi = plan.desired(0.3).dcm_world
    outward = adjust_step(plan, xi + [0.6, -0.3], 0.3, params)
    assert outward.clipped and outward.clip_distance_m > 0.0
    # on the rim of the disc of radius 2 sqrt((0.97 l)^2 - h^2) around the nominal stance
    radius = 2 * math.sqrt((0.97 * 0.86) ** 2 - 0.79**2)
    offset = outward.landing_world - (plan.footprints_world[0] + [0.0, -0.2])
    assert np.linalg.norm(offset) == pytest.approx(radius, rel=2e-3)
    inward = adjust_step(plan, xi + [0.0, 0.1], 0.3, params)
    assert inward.landing_unclipped_world[1] > 0.1  # would cross over the stance foot
    np.testing.assert_allclose(inward.landing_world[1], 0.0, atol=1e-12)  # 0.1 m right of it
    dist = np.linalg.norm(inward.landing_unclipped_world - inward.landing_world)
    assert inward.clip_distance_m == pytest.approx(dist, abs=1e-15)
    small = adjust_step(plan, xi + [0.0, -0.002], 0.3, params)
    assert not small.clipped


def test_modes_parse_and_on_is_location():
    assert StepAdjustmentMode.parse("on") is StepAdjustmentMode.LOCATION
    assert StepAdjustmentMode.parse(True) is StepAdjustmentMode.LOCATION
    assert StepAdjustmentMode.parse(False) is StepAdjustmentMode.OFF
    assert StepAdjustmentMode.parse(" Timing") is StepAdjustmentMode.TIMING
    assert StepAdjustmentMode.parse("location-qp") is StepAdjustmentMode.LOCATION_QP
    assert (
        StepAdjustmentMode.LOCATION_QP.uses_timing_qp and StepAdjustmentMode.TIMING.uses_timing_qp
    )
    assert not StepAdjustmentMode.LOCATION.uses_timing_qp
    assert not StepAdjustmentMode.OFF and StepAdjustmentMode.TIMING
    with pytest.raises(
        ValueError, match="valid: off, on .= location., location, timing, location-qp"
    ):
        StepAdjustmentMode.parse("sometimes")


def test_last_previewed_step_lands_on_the_capture_point():
    plan = plan_dcm(np.array([[0.0, 0.1], [0.3, -0.1]]), T, OMEGA)
    xi = plan.desired(0.2).dcm_world + [0.01, 0.0]
    res = adjust_step(plan, xi, 0.2, FREE)
    np.testing.assert_allclose(res.landing_world, res.predicted_end_dcm_world, atol=1e-15)
    np.testing.assert_allclose(
        adjust_step(plan, xi - [0.01, 0], 0.2).modification_world, 0, atol=1e-12
    )


def test_bad_regions_are_reported():
    with pytest.raises(ValueError, match="hip height"):
        ReachableRegion.from_leg(0.86, 0.2, 0.9, 0.1)
    with pytest.raises(ValueError, match="below the hip width"):
        ReachableRegion.from_leg(0.86, 0.2, 0.79, 0.3)
    with pytest.raises(ValueError, match="at least one previewed step"):
        adjust_step(plan_dcm(np.zeros((1, 2)), T, OMEGA), np.zeros(2), 0.0)
