"""Swing foot trajectories: quintic horizontal, sextic vertical, continuous re-targeting."""

import numpy as np
import pytest
from numpy.polynomial import Polynomial
from numpy.polynomial import polynomial as npp

from dcm_stepping.controllers.planning.swing import (
    SwingParameters,
    SwingTrajectory,
    derivative_matrix,
    quintic_coefficients,
    sextic_apex_coefficients,
)

T = 0.6
START = np.array([0.0, -0.1, 0.0])
TARGET = np.array([0.5, -0.1, 0.0])


def test_endpoints_rest_and_apex():
    swing = SwingTrajectory.plan(START, TARGET, T, SwingParameters(apex_height_m=0.07))
    s0, s1, mid = swing.evaluate(0.0), swing.evaluate(T), swing.evaluate(T / 2)
    np.testing.assert_allclose(s0.position_world, START, atol=1e-9)
    np.testing.assert_allclose(s1.position_world, TARGET, atol=1e-9)
    for s in (s0, s1):
        np.testing.assert_allclose(s.velocity_world, 0.0, atol=1e-9)
        np.testing.assert_allclose(s.acceleration_world, 0.0, atol=1e-9)
    assert mid.position_world[2] == pytest.approx(0.07, abs=1e-9)
    assert mid.velocity_world[2] == pytest.approx(0.0, abs=1e-9)  # apex is the top
    np.testing.assert_allclose(mid.position_world[:2], (START[:2] + TARGET[:2]) / 2, atol=1e-9)


def test_landing_speed_is_reached_without_dipping_below_the_ground():
    swing = SwingTrajectory.plan(START, TARGET, T, SwingParameters(landing_speed_m_s=0.2))
    end = swing.evaluate(T - 1e-9)
    assert end.position_world[2] == pytest.approx(0.0, abs=1e-9)
    assert end.velocity_world[2] == pytest.approx(-0.2, abs=1e-6)
    assert end.acceleration_world[2] == pytest.approx(0.0, abs=1e-6)
    heights = [swing.evaluate(t).position_world[2] for t in np.linspace(0.0, T, 301)]
    assert min(heights) >= -1e-12
    # it is off the ground longer than the at-rest landing: 1 cm above it 8 % of T later
    at_rest = SwingTrajectory.plan(START, TARGET, T)
    t_1cm = [
        max(t for t in np.linspace(0.5 * T, T, 501) if sw.evaluate(t).position_world[2] > 0.01)
        for sw in (at_rest, swing)
    ]
    assert t_1cm[1] - t_1cm[0] > 0.08 * T
    with pytest.raises(ValueError, match="landing_speed_m_s"):
        SwingParameters(landing_speed_m_s=-0.1)


def test_uneven_end_heights_and_derivatives_match_finite_differences():
    swing = SwingTrajectory.plan([0, 0, 0.0], [0.3, 0.1, 0.04], T)
    assert swing.evaluate(T / 2).position_world[2] == pytest.approx(0.02 + 0.05, abs=1e-9)
    assert swing.evaluate(T).position_world[2] == pytest.approx(0.04, abs=1e-9)
    h = 1e-6
    for t in (0.1, 0.31, 0.5):
        s = swing.evaluate(t)
        fd_v = (swing.evaluate(t + h).position_world - swing.evaluate(t - h).position_world) / (
            2 * h
        )
        fd_a = (swing.evaluate(t + h).velocity_world - swing.evaluate(t - h).velocity_world) / (
            2 * h
        )
        np.testing.assert_allclose(s.velocity_world, fd_v, atol=1e-6)
        np.testing.assert_allclose(s.acceleration_world, fd_a, atol=1e-5)


def test_quintic_meets_general_boundary_conditions():
    d = 0.8
    c = quintic_coefficients([1.0], [0.5], [-2.0], [3.0], [0.2], [1.0], d)[:, 0]
    p = Polynomial(c, domain=[0.0, d], window=[0.0, 1.0])
    ends = [[p(t), p.deriv(1)(t), p.deriv(2)(t)] for t in (0.0, d)]
    np.testing.assert_allclose(ends, [[1.0, 0.5, -2.0], [3.0, 0.2, 1.0]], atol=1e-12)


@pytest.mark.parametrize("t_move", [0.05, 0.2, 0.45])
def test_moving_the_target_keeps_the_desired_state_continuous(t_move):
    swing = SwingTrajectory.plan(START, TARGET, T)
    before = swing.evaluate(t_move)
    moved = swing.retargeted(t_move, [0.62, -0.27])
    after = moved.evaluate(t_move)
    np.testing.assert_allclose(after.position_world, before.position_world, atol=1e-12)
    np.testing.assert_allclose(after.velocity_world, before.velocity_world, atol=1e-10)
    np.testing.assert_allclose(after.acceleration_world, before.acceleration_world, atol=1e-8)
    end = moved.evaluate(T)
    np.testing.assert_allclose(end.position_world, [0.62, -0.27, 0.0], atol=1e-9)
    np.testing.assert_allclose(end.velocity_world, 0.0, atol=1e-9)
    np.testing.assert_allclose(end.acceleration_world, 0.0, atol=1e-9)
    # vertical motion untouched by the re-plan
    assert moved.evaluate(T / 2).position_world[2] == pytest.approx(0.05, abs=1e-9)


def test_retargeting_every_tick_stays_smooth():
    """A target drifting at every 1 ms tick: no jump in desired position or velocity."""
    swing, dt = SwingTrajectory.plan(START, TARGET, T), 1e-3
    prev = swing.evaluate(0.0)
    for k in range(1, int(T / dt) + 1):
        t = k * dt
        swing = swing.retargeted(t, TARGET[:2] + [0.0, 0.1 * np.sin(3 * t)])
        now = swing.evaluate(t)
        assert np.linalg.norm(now.position_world - prev.position_world) < 5e-3
        assert np.linalg.norm(now.velocity_world - prev.velocity_world) < 0.1
        prev = now
    np.testing.assert_allclose(prev.velocity_world, 0.0, atol=1e-9)


def test_retarget_is_frozen_near_touch_down():
    swing = SwingTrajectory.plan(START, TARGET, T, SwingParameters(freeze_fraction=0.05))
    assert swing.can_retarget(0.9 * T) and not swing.can_retarget(0.96 * T)
    assert swing.retargeted(0.96 * T, [1.0, 1.0]) is swing
    np.testing.assert_allclose(swing.evaluate(T + 0.1).position_world, TARGET, atol=1e-9)
    np.testing.assert_allclose(swing.evaluate(T + 0.1).velocity_world, 0.0)


def test_bad_parameters_are_reported():
    with pytest.raises(ValueError, match="step duration must be > 0 s"):
        SwingTrajectory.plan(START, TARGET, 0.0)
    with pytest.raises(ValueError, match="apex_height_m must be > 0"):
        SwingParameters(apex_height_m=0.0)
    with pytest.raises(ValueError, match=r"freeze_fraction must be in \[0, 1\)"):
        SwingParameters(freeze_fraction=1.0)


def testderivative_matrix_equals_numpy_polyder():
    d = 0.37
    for coef in (
        quintic_coefficients([0.1, 0.2], [1, 2], [3, 4], [5, 6], [0, 1], [2, 0], d),
        sextic_apex_coefficients(0.0, 0.02, 0.08)[:, None],
    ):
        m, k = coef.shape
        mat = derivative_matrix(coef, d)
        for order in (1, 2):
            ref = npp.polyder(coef, order, scl=1 / d)
            np.testing.assert_allclose(
                mat[: m - order, order * k : (order + 1) * k], ref, rtol=1e-15
            )
            np.testing.assert_array_equal(mat[m - order :, order * k : (order + 1) * k], 0.0)
