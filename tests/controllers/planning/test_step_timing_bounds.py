"""The timing QP as T-RO 2020 has it: b's viable bounds with slack, T never before now, and the
location-qp baseline (T frozen, the same landing cost)."""

import math

import numpy as np
import pytest
from step_timing_cases import OMEGA, REGION, T, plan_at, problem_for, world_region

from dcm_stepping.controllers.lipm.pendulum import natural_frequency
from dcm_stepping.controllers.planning.dcm_offset_bounds import viable_dcm_offset_bounds
from dcm_stepping.controllers.planning.gait import GaitScheduler
from dcm_stepping.controllers.planning.gait_parameters import GaitParameters
from dcm_stepping.controllers.planning.reachable_region import ReachableRegion
from dcm_stepping.controllers.planning.step_adjustment import (
    StepAdjustmentParameters,
    adjust_step,
    adjust_step_and_timing,
)
from dcm_stepping.controllers.planning.step_timing import (
    StepTimingLimits,
    StepTimingQP,
    StepTimingWeights,
)


def test_viable_bounds_are_the_periodic_offsets_of_the_extreme_gaits():
    """b' = b sigma - d: the bounds are the fixed points of the periodic gaits at the extremes
    (forward b' = b, sideways b' = -b), so a step from a bound back onto it exists."""
    box = ReachableRegion.from_vertices([[-0.2, 0.1], [0.3, 0.1], [0.3, 0.4], [-0.2, 0.4]])
    sigma_min, sigma_max = math.exp(OMEGA * 0.3), math.exp(OMEGA * 0.9)
    for heading, side in ((0.0, "left"), (0.7, "right")):
        bounds = viable_dcm_offset_bounds(
            box.in_world([1.0, 2.0], heading, side), sigma_min, sigma_max
        )
        (fwd_low, out_low), (fwd_high, out_high) = bounds.lower_m, bounds.upper_m
        assert fwd_high * sigma_min - 0.3 == pytest.approx(fwd_high)  # longest, quickest step
        assert fwd_low * sigma_max + 0.2 == pytest.approx(fwd_low)  # back 0.2 m, slowest
        # inward = -outward: the next step goes back across by the width W
        assert -out_low * sigma_min - 0.4 == pytest.approx(out_low)
        assert -out_high * sigma_max - 0.1 == pytest.approx(out_high)
        b_world = bounds.basis @ np.array([0.05, -0.05])
        np.testing.assert_allclose(bounds.in_heading(b_world), [0.05, -0.05], atol=1e-12)
        assert not bounds.violation_m(b_world).any()


def test_the_dcm_offset_stays_within_its_bounds_or_pays_its_slack():
    """Over random pushes: b's slack is how far b lies outside its bounds; the bounds never let
    b out further than the QP without them (a slack weight near zero), they keep it (nearly)
    inside in many cases where that one leaves, and b leaves them by more than 1 cm only with T
    on its bound or the landing point on the region's edge (the hard freedoms spent first)."""
    rng = np.random.default_rng(7)
    qp = StepTimingQP()
    unbounded = StepTimingQP(StepTimingWeights(dcm_offset_slack_per_m2=1e-9))
    kept, paid = 0, 0
    for _ in range(300):
        plan = plan_at(int(rng.integers(1, 8)))
        t = rng.uniform(0.0, 0.35)
        xi = plan.desired(t).dcm_world + rng.normal(0.0, 0.12, size=2)
        problem = problem_for(plan, xi, t)
        result = qp.solve(problem)
        assert result.solved
        bounds, slack = result.dcm_offset_bounds, result.dcm_offset_slack_m
        np.testing.assert_allclose(slack, bounds.violation_m(result.dcm_offset_world), atol=0)
        loose = bounds.violation_m(unbounded.solve(problem).dcm_offset_world)
        assert slack.max() <= loose.max() + 1e-6
        if loose.max() > 5e-3 and slack.max() < 0.1 * loose.max():
            kept += 1
        if slack.max() > 0.01:
            paid += 1
            low, high = result.duration_bounds_s
            on_t_bound = min(abs(result.step_duration_s - low), abs(result.step_duration_s - high))
            on_edge = not problem.region.contains(result.landing_world, -1e-4)
            assert on_t_bound < 2e-3 or on_edge
    assert kept >= 10 and paid >= 3


def test_location_qp_keeps_the_step_time_and_shrinks_eq_8_by_the_weights_share():
    """T frozen: T is the one decided so far, and with no bound active the landing change is
    Eq. 8's times alpha_b (1 - c)^2 / (alpha_b (1 - c)^2 + alpha_u), c = e^(-w T_1)."""
    weights = StepTimingWeights()
    c = math.exp(-OMEGA * T)
    share = weights.dcm_offset_per_m2 * (1 - c) ** 2
    share /= share + weights.landing_per_m2
    assert share > 0.998  # the default weights: the landing point is Eq. 7's to 0.2 %
    qp = StepTimingQP(weights)
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(60):
        plan = plan_at(int(rng.integers(1, 8)))
        t = rng.uniform(0.0, 0.3)
        xi = plan.desired(t).dcm_world + rng.normal(0.0, 0.02, size=2)
        paper = adjust_step(plan, xi, t, StepAdjustmentParameters("location", None))
        if not world_region(plan).contains(paper.landing_world, -1e-3):
            continue  # the region would bind
        checked += 1
        adj, timing = adjust_step_and_timing(
            plan, xi, t, qp, world_region(plan), current_step_duration_s=T, duration_frozen=True
        )
        assert adj.mode == "location-qp" and timing.solved
        assert adj.step_duration_s == T
        np.testing.assert_allclose(
            adj.modification_world, share * paper.modification_world, atol=2e-6
        )
    assert checked >= 40


def test_the_step_time_bound_never_lies_before_now():
    limits = StepTimingLimits(min_duration_s=0.25, max_duration_s=1.2, min_remaining_s=0.1)
    assert limits.duration_bounds_s(0.3, 0.5, 0.5) == (0.4, 1.2)
    assert limits.duration_bounds_s(0.45, 0.5, 0.5)[0] == 0.5  # near the end: not lengthened
    # a touch-down switch waiting past the clock: T = 0.502 s decided, now t = 0.6 s
    low, high = limits.duration_bounds_s(0.6, 0.5, 0.502)
    assert low == pytest.approx(0.7) and high == 1.2


@pytest.mark.parametrize("mode", ["timing", "location-qp"])
def test_with_the_touchdown_switch_the_step_never_ends_before_now(mode):
    """A swing foot that stays up past its clock (touch-down switch): the QP never times the
    step to end before now, and the gait runs on to the latest switch without an error."""
    omega = natural_frequency(0.8)
    parameters = GaitParameters(
        step_duration_s=T, step_length_m=0.15, step_adjustment="location",
        stand_before_walk_s=0.0, transfer_duration_s=0.3,
    )  # fmt: skip
    gait = GaitScheduler(
        omega, 0.09, 0.04, True, parameters, region=REGION, support_switch="touchdown"
    )
    solved = []
    solve = gait.timing_qp.solve

    def recording(problem):
        result = solve(problem)
        solved.append((problem.time_in_step_s, result.step_duration_s))
        return result

    gait.timing_qp.solve = recording
    feet = {"left": np.array([0.0, 0.1, 0.0]), "right": np.array([0.0, -0.1, 0.0])}
    gait.reset(0.0, feet)
    t, dcm = 0.0, np.zeros(2)
    while gait.steps_completed < 3 and t < 4.0:
        ref = gait.update(t, dcm, feet)
        dcm = ref.dcm_desired_world + [0.0, 0.01]  # pushed sideways a little: something to adapt
        if ref.swing is not None:
            if ref.time_in_phase_s > 1.05 * T:  # the mode changes past the clock
                gait.parameters = gait.parameters.replaced(step_adjustment=mode)
            feet[ref.swing_side] = ref.swing.position_world + [0.0, 0.0, 0.01]  # never down
        t += 1e-3
    assert gait.steps_completed >= 2
    assert any(t_in_step > T for t_in_step, _ in solved)  # the QP ran past the clock
    assert all(duration > t_in_step for t_in_step, duration in solved)
