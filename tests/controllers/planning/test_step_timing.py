"""Step timing adaptation: the QP over landing point, sigma = e^(w T), DCM offset and its slack."""

import math

import numpy as np
import pytest
from step_timing_cases import OMEGA, REGION, T, plan_at, problem_for, world_region

from dcm_stepping.controllers.lipm.pendulum import dcm_at
from dcm_stepping.controllers.planning.step_adjustment import (
    StepAdjustmentParameters,
    adjust_step,
    adjust_step_and_timing,
)
from dcm_stepping.controllers.planning.step_timing import (
    StepTimingLimits,
    StepTimingQP,
    StepTimingWeights,
    constraints,
    cost_residuals,
)
from dcm_stepping.controllers.planning.swing import SwingParameters, SwingTrajectory


def test_without_active_bounds_the_qp_is_the_papers_step_adjustment():
    """alpha_u = 0, no bound active: T stays nominal and the landing point is Eq. 7's
    footprint from Eq. 6's prediction."""
    rng = np.random.default_rng(1)
    qp = StepTimingQP(StepTimingWeights(landing_per_m2=0.0))
    checked = 0
    for _ in range(100):
        plan = plan_at(int(rng.integers(1, 8)))
        t = rng.uniform(0.0, 0.35)
        xi = plan.desired(t).dcm_world + rng.normal(0.0, 0.01, size=2)
        paper = adjust_step(plan, xi, t, StepAdjustmentParameters("location", None))
        if not world_region(plan).contains(paper.landing_world, -1e-6):
            continue  # a landing bound would be active
        checked += 1
        adj, timing = adjust_step_and_timing(plan, xi, t, qp, world_region(plan))
        assert timing.solved
        assert timing.step_duration_s == pytest.approx(T, abs=1e-7)
        np.testing.assert_allclose(adj.landing_world, paper.landing_world, atol=1e-7)
        np.testing.assert_allclose(
            adj.predicted_end_dcm_world, paper.predicted_end_dcm_world, atol=1e-7
        )
    assert checked >= 80


def test_with_a_landing_weight_the_qp_is_the_closed_form_of_its_kkt_system():
    """alpha_u > 0 and no bound active: the equality-constrained optimum, solved here from its
    KKT system with numpy, independently of OSQP."""
    rng = np.random.default_rng(2)
    weights = StepTimingWeights()  # the defaults, alpha_u > 0
    assert weights.landing_per_m2 > 0.0
    qp = StepTimingQP(weights)
    checked = 0
    for _ in range(100):
        plan = plan_at(int(rng.integers(1, 8)))
        t = rng.uniform(0.0, 0.3)
        xi = plan.desired(t).dcm_world + rng.normal(0.0, 0.01, size=2)
        problem = problem_for(plan, xi, t)
        E, f = cost_residuals(problem, weights)
        C, lower, upper, bounds = constraints(problem, qp.limits)
        A_eq, b_eq = C[:2], lower[:2]
        kkt = np.block([[2 * E.T @ E, A_eq.T], [A_eq, np.zeros((2, 2))]])
        z = np.linalg.solve(kkt, np.concatenate((2 * E.T @ f, b_eq)))[:7]
        inactive = np.all(C[2:] @ z < upper[2:] - 1e-6) and np.all(C[2:5] @ z > lower[2:5] + 1e-6)
        if not inactive:
            continue
        checked += 1
        result = qp.solve(problem)
        np.testing.assert_allclose(result.landing_world, z[:2], atol=1e-6)
        assert result.sigma == pytest.approx(z[2], abs=1e-6)
        np.testing.assert_allclose(result.dcm_offset_world, z[3:5], atol=1e-6)
        assert result.step_duration_s == pytest.approx(math.log(z[2]) / OMEGA, abs=1e-6)
    assert checked >= 80


def test_bounds_always_hold_and_the_step_never_ends_in_the_past():
    rng = np.random.default_rng(3)
    limits = StepTimingLimits(min_duration_s=0.25, max_duration_s=0.8, min_remaining_s=0.1)
    qp = StepTimingQP(limits=limits)
    for _ in range(300):
        plan = plan_at(int(rng.integers(1, 8)))
        current = rng.uniform(0.25, 0.8)  # T as decided so far in this step
        t = rng.uniform(0.0, current)
        xi = plan.desired(t).dcm_world + rng.normal(0.0, 0.3, size=2)  # pushes of any size
        problem = problem_for(plan, xi, t, current_duration_s=current)
        result = qp.solve(problem)
        low, high = result.duration_bounds_s
        assert low == pytest.approx(max(0.25, min(t + 0.1, current)), abs=1e-12)
        assert low - 1e-12 <= result.step_duration_s <= high + 1e-12
        assert result.step_duration_s >= min(t + 0.1, current) - 1e-12
        assert result.step_duration_s > t
        assert problem.region.contains(result.landing_world, 1e-9)
        # b is the DCM offset of the adapted step (the QP's equality, exactly)
        end = dcm_at(xi, plan.footprints_world[0], OMEGA, result.step_duration_s - t)
        np.testing.assert_allclose(result.predicted_end_dcm_world, end, atol=1e-9)
        np.testing.assert_allclose(end - result.landing_world, result.dcm_offset_world, atol=1e-9)
    assert qp.failures == 0


def test_a_push_beyond_the_legs_reach_shortens_the_step():
    """Pushed forward so hard that Eq. 7's landing point lies beyond the region: location alone
    clips it; timing lands sooner, and the DCM after the next step misses its plan by less."""
    plan = plan_at(4)
    t = 0.1
    xi = plan.desired(t).dcm_world + [0.12, 0.0]
    region = world_region(plan)
    location = adjust_step(plan, xi, t, StepAdjustmentParameters("location", REGION), None, region)
    assert location.clipped
    adj, timing = adjust_step_and_timing(plan, xi, t, StepTimingQP(), region)
    assert timing.step_duration_s < 0.9 * T

    def next_step_miss(landing, duration_s):
        end = dcm_at(xi, plan.footprints_world[0], OMEGA, duration_s - t)
        return np.linalg.norm(dcm_at(end, landing, OMEGA, T) - plan.boundary_dcm_world[2])

    assert next_step_miss(adj.landing_world, timing.step_duration_s) < 0.5 * next_step_miss(
        location.landing_world, T
    )


def test_bad_weights_and_limits_are_reported():
    with pytest.raises(ValueError, match="step time, DCM offset and slack weights must be > 0"):
        StepTimingWeights(step_time=0.0)
    with pytest.raises(ValueError, match="min_duration_s <= max_duration_s"):
        StepTimingLimits(min_duration_s=0.6, max_duration_s=0.5)


def test_retimed_swing_is_continuous_and_lands_at_the_new_time():
    params = SwingParameters(apex_height_m=0.05, landing_speed_m_s=0.2)
    swing = SwingTrajectory.plan([0.0, 0.1, 0.0], [0.15, 0.1, 0.0], T, params)
    for t, new_t in ((0.05, 0.35), (0.2, 0.3), (0.3, 0.7)):
        retimed = swing.retimed(t, [0.25, 0.2], new_t)
        before, after = swing.evaluate(t), retimed.evaluate(t)
        for a, b in zip(
            (before.position_world, before.velocity_world, before.acceleration_world),
            (after.position_world, after.velocity_world, after.acceleration_world),
            strict=True,
        ):
            np.testing.assert_allclose(a, b, atol=1e-9)
        end = retimed.evaluate(new_t)
        np.testing.assert_allclose(end.position_world, [0.25, 0.2, 0.0], atol=1e-9)
        np.testing.assert_allclose(end.velocity_world, [0.0, 0.0, -0.2], atol=1e-9)
        heights = [retimed.evaluate(s).position_world[2] for s in np.linspace(t, new_t, 60)]
        assert min(heights) > -1e-9 and max(heights) < 0.08
    with pytest.raises(ValueError, match="must lie after now"):
        swing.retimed(0.3, [0.2, 0.1], 0.25)


def test_a_failed_qp_falls_back_to_the_papers_landing_point_at_the_current_time():
    plan = plan_at(3)
    xi = plan.desired(0.2).dcm_world + [0.0, 0.02]
    qp = StepTimingQP()
    failed = qp.solve(problem_for(plan, xi, 0.2))
    failed = type(failed)(**{**vars(failed), "solved": False, "status": "stand-in failure"})
    qp.solve = lambda problem: failed
    adj, timing = adjust_step_and_timing(plan, xi, 0.2, qp, world_region(plan), None, 0.55)
    paper = adjust_step(plan, xi, 0.2, StepAdjustmentParameters("location", REGION))
    assert not timing.solved
    np.testing.assert_allclose(adj.landing_world, paper.landing_world, atol=1e-12)
    assert adj.step_duration_s == 0.55 and adj.mode == "timing"


def test_the_equality_row_is_read_from_end_of_step_dcm(monkeypatch):
    """u_T + b - k sigma = u_0 with k = (xi_mea - u_0) e^(-w0 t), read from end_of_step_dcm (the
    function the step-timing exercise replaces): another function gives another row."""
    import dcm_stepping.controllers.planning.step_timing as step_timing

    plan = plan_at(1)
    problem = problem_for(plan, plan.footprints_world[0] + [0.03, -0.02], 0.2)
    C, lower, upper, _ = constraints(problem, StepTimingLimits())
    k = (problem.dcm_measured_world - problem.stance_world) * math.exp(-OMEGA * 0.2)
    np.testing.assert_allclose(C[:2, 2], -k, rtol=0, atol=1e-15)
    np.testing.assert_allclose(lower[:2], problem.stance_world, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(lower[:2], upper[:2])
    flipped = k * math.exp(2 * OMEGA * 0.2)  # e^(+w0 t): a student's flipped exponent
    monkeypatch.setattr(
        step_timing, "end_of_step_dcm", lambda p, sigma: flipped * sigma + p.stance_world
    )
    C_flipped, lower_flipped, _, _ = constraints(problem, StepTimingLimits())
    np.testing.assert_allclose(C_flipped[:2, 2], -flipped, rtol=1e-12)
    np.testing.assert_allclose(lower_flipped[:2], problem.stance_world, rtol=0, atol=1e-15)
