"""Eq. 4-5: DCM boundary values, the desired DCM inside a step, and the footstep plans."""

import math

import numpy as np
import pytest

from dcm_stepping.controllers.lipm.pendulum import dcm_at, natural_frequency
from dcm_stepping.controllers.planning.dcm_plan import DcmPlanner, plan_dcm
from dcm_stepping.controllers.planning.footsteps import (
    Footprint,
    FootstepPlan,
    in_place_plan,
    walking_plan,
)

OMEGA = natural_frequency(0.9)
T = 0.6


def random_footprints(rng, n):
    return np.cumsum(rng.uniform(-0.3, 0.3, size=(n + 1, 2)), axis=0)


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_each_step_ends_where_the_next_begins_and_last_on_its_footprint(n):
    rng = np.random.default_rng(n)
    u = random_footprints(rng, n)
    plan = plan_dcm(u, T, OMEGA)
    assert plan.n_steps == n
    for k in range(n):
        end = plan.desired(T, step=k).dcm_world  # Eq. 3 run over the whole step k
        np.testing.assert_allclose(end, plan.start_dcm(k + 1), rtol=0, atol=1e-12)
        np.testing.assert_allclose(plan.end_dcm(k), plan.start_dcm(k + 1), rtol=0, atol=0)
    np.testing.assert_allclose(plan.desired(T, step=n - 1).dcm_world, u[-1], rtol=0, atol=1e-12)


def test_recursion_is_eq4_and_eq5():
    u = random_footprints(np.random.default_rng(7), 3)
    xi = plan_dcm(u, T, OMEGA).boundary_dcm_world
    a = math.exp(-OMEGA * T)
    np.testing.assert_allclose(xi[2], (u[3] - u[2]) * a + u[2], atol=1e-15)  # Eq. 4
    for i in (2, 1):
        np.testing.assert_allclose(xi[i - 1], (xi[i] - u[i - 1]) * a + u[i - 1], atol=1e-15)


def test_desired_dcm_is_eq3_and_its_derivative_is_eq2():
    u = random_footprints(np.random.default_rng(3), 3)
    plan = plan_dcm(u, T, OMEGA)
    for t in (0.0, 0.13, 0.42, T):
        ref = plan.desired(t, step=1)
        np.testing.assert_allclose(
            ref.dcm_world, dcm_at(plan.start_dcm(1), u[1], OMEGA, t), atol=1e-14
        )
        np.testing.assert_allclose(
            ref.dcm_velocity_world, OMEGA * (ref.dcm_world - u[1]), atol=1e-13
        )
        h = 1e-6
        fd = (plan.desired(t + h, 1).dcm_world - plan.desired(t - h, 1).dcm_world) / (2 * h)
        np.testing.assert_allclose(ref.dcm_velocity_world, fd, atol=1e-7)


def test_desired_dcm_continuous_across_step_change_with_unchanged_plan():
    plan = DcmPlanner(T, OMEGA, 3).plan(walking_plan(0.25, 0.2, None), 0)
    ts = np.arange(0, 4 * T, 1e-3)
    xi = plan.sample(ts)
    assert np.max(np.linalg.norm(np.diff(xi, axis=0), axis=1)) < 2e-3  # no jump, only motion
    for k in range(3):
        left = plan.desired(T, step=k).dcm_world
        right = plan.desired(0.0, step=k + 1).dcm_world
        np.testing.assert_allclose(left, right, rtol=0, atol=1e-12)
    np.testing.assert_allclose(xi[-1], plan.footprints_world[-1], atol=1e-12)


def test_recomputed_plan_is_continuous_at_the_end_of_a_finite_walk():
    """Near the end of a finite plan the previewed window does not change: no DCM jump."""
    steps = walking_plan(0.25, 0.2, n_steps=4)
    planner = DcmPlanner(T, OMEGA, 3)
    for i in (1, 2, 3):
        before, after = planner.plan(steps, i), planner.plan(steps, i + 1)
        np.testing.assert_allclose(
            before.desired(T).dcm_world, after.desired(0.0).dcm_world, atol=1e-12
        )
    final = planner.plan(steps, 4)
    assert final.n_steps == 0
    np.testing.assert_allclose(final.desired(0.3).dcm_world, steps.footprint(4).position_world)


def test_planner_errors_name_the_range():
    with pytest.raises(ValueError, match="step duration must be > 0 s"):
        plan_dcm(np.zeros((3, 2)), 0.0, OMEGA)
    with pytest.raises(ValueError, match="omega"):
        plan_dcm(np.zeros((3, 2)), T, -1.0)
    with pytest.raises(ValueError, match="shape"):
        plan_dcm(np.zeros((3, 3)), T, OMEGA)
    with pytest.raises(ValueError, match="n_preview_steps must be >= 1"):
        DcmPlanner(T, OMEGA, 0)


def test_walking_plan_layout():
    plan = walking_plan(0.3, 0.2, n_steps=4, first_swing_side="right", start=(1.0, 0.0))
    pos = plan.positions_world(0, 10)
    np.testing.assert_allclose(pos[:, 0], [1.0, 1.3, 1.6, 1.9, 1.9])  # closing step at the end
    np.testing.assert_allclose(pos[:, 1], [0.1, -0.1, 0.1, -0.1, 0.1])
    assert [fp.side for fp in plan.footprints] == ["left", "right", "left", "right", "left"]
    np.testing.assert_allclose(plan.footprint(-1).position_world, [1.0, -0.1])
    assert not plan.is_indefinite
    with pytest.raises(IndexError):
        plan.footprint(5)


def test_indefinite_plans_and_replacing_a_footprint():
    plan = in_place_plan(0.2, None)
    assert plan.is_indefinite
    window = plan.window(100, 4)
    assert [fp.step_index for fp in window] == [100, 101, 102, 103]
    np.testing.assert_allclose([fp.position_world[1] for fp in window], [0.1, -0.1, 0.1, -0.1])
    moved = plan.replaced(7, (0.02, -0.15))
    np.testing.assert_allclose(moved.footprint(7).position_world, [0.02, -0.15])
    np.testing.assert_allclose(moved.footprint(8).position_world, [0.0, 0.1])
    np.testing.assert_allclose(plan.footprint(7).position_world, [0.0, -0.1])  # unchanged
    walk = walking_plan(0.25, 0.2, None)
    np.testing.assert_allclose(walk.footprint(40).position_world, [10.0, 0.1])


def test_footprint_is_immutable_and_validated():
    fp = Footprint((0.0, 0.1), "left", 0)
    with pytest.raises(ValueError):
        fp.position_world[0] = 1.0
    with pytest.raises(ValueError, match="side must be one of"):
        Footprint((0.0, 0.1), "middle", 0)
    with pytest.raises(ValueError, match="step_index"):
        FootstepPlan((Footprint((0, 0), "left", 1),), Footprint((0, 0), "right", -1))


def test_preview_of_a_pattern_walking_and_stopping():
    """The footprints the gait previews (Eq. 4-5) come from the gait pattern: u_0 where the
    stance foot stands, then one step length and the step width apart; a stop puts u_1 beside
    u_0 and ends the DCM between the feet."""
    from dcm_stepping.controllers.planning.footsteps import GaitPattern

    pattern = GaitPattern(0.15, 0.2, "left", (1.0, 0.05))
    u = pattern.preview_world([1.01, 0.14], 3)
    np.testing.assert_allclose(
        u, [[1.01, 0.14], [1.15, -0.05], [1.30, 0.15], [1.45, -0.05]], atol=1e-12
    )
    stop = pattern.preview_world([1.01, 0.14], 3, stopping=True)
    np.testing.assert_allclose(stop[1], [1.0, -0.05], atol=1e-12)
    np.testing.assert_allclose(stop[2:], [[1.005, 0.045]] * 2, atol=1e-12)
