"""Eq. 12-13: the desired CoP realises the DCM error dynamics; projection onto supports."""

import math

import numpy as np
import pytest

from dcm_stepping.controllers.lipm.pendulum import dcm_velocity, natural_frequency, propagate
from dcm_stepping.controllers.planning.dcm_control import (
    PointSupport,
    PolygonSupport,
    RectangleSupport,
    convex_hull,
    dcm_control,
    desired_cop,
    project_cop,
)
from dcm_stepping.controllers.planning.dcm_plan import plan_dcm

OMEGA = natural_frequency(0.9)


@pytest.mark.parametrize("gain", [0.0, 2.0, 5.0, np.array([3.0, 8.0])])
def test_eq13_realises_eq12_when_unconstrained(gain):
    rng = np.random.default_rng(1)
    for _ in range(50):
        xi, xi_d, xi_d_dot = rng.normal(size=(3, 2))
        u = desired_cop(xi, xi_d, xi_d_dot, OMEGA, gain)
        xi_dot = dcm_velocity(xi, u, OMEGA)  # Eq. 2
        np.testing.assert_allclose(xi_dot - xi_d_dot, -gain * (xi - xi_d), atol=1e-12)


def test_unconstrained_tracking_error_decays_exponentially():
    """Closed loop on the exact LIPM (1 ms, CoP held per tick): e(t) ~ e0 e^(-K t)."""
    u_plan = np.array([[0.0, 0.1], [0.25, -0.1], [0.5, 0.1], [0.75, -0.1]])
    plan, gain, dt = plan_dcm(u_plan, 0.6, OMEGA), 4.0, 1e-4
    com = xi = plan.start_dcm() + [0.0, 0.02]
    for k in range(3000):
        ref = plan.desired(k * dt)
        u = desired_cop(xi, ref.dcm_world, ref.dcm_velocity_world, OMEGA, gain)
        state = propagate(com, xi, u, OMEGA, dt)
        com, xi = state.com_world, state.dcm_world
    err = np.linalg.norm(xi - plan.desired(3000 * dt).dcm_world)
    assert err == pytest.approx(0.02 * math.exp(-gain * 0.3), rel=2e-3)


def test_rectangle_projection_axis_aligned_and_yawed():
    foot = RectangleSupport(np.array([1.0, 0.5]), 0.1, 0.05)
    np.testing.assert_allclose(foot.project(np.array([1.02, 0.49])), [1.02, 0.49])
    np.testing.assert_allclose(foot.project(np.array([1.5, 0.0])), [1.1, 0.45])
    yawed = RectangleSupport(np.array([0.0, 0.0]), 0.1, 0.05, yaw_rad=math.pi / 2)
    np.testing.assert_allclose(yawed.project(np.array([0.2, 0.3])), [0.05, 0.1], atol=1e-15)
    corners = yawed.corners_world()
    np.testing.assert_allclose(np.sort(corners[:, 0]), [-0.05, -0.05, 0.05, 0.05], atol=1e-15)


def test_point_support_and_projection_distance():
    cmd = dcm_control([0.1, 0.0], [0.0, 0.0], [0.0, 0.0], OMEGA, 3.0, PointSupport(np.zeros(2)))
    np.testing.assert_array_equal(cmd.cop_world, [0.0, 0.0])
    expected = 0.1 + 3.0 * 0.1 / OMEGA
    assert cmd.projection_distance_m == pytest.approx(expected, abs=1e-15) and cmd.projected


def test_polygon_projection_is_the_closest_point():
    left = RectangleSupport(np.array([0.0, 0.1]), 0.1, 0.05)
    right = RectangleSupport(np.array([0.2, -0.1]), 0.1, 0.05)
    double = PolygonSupport.hull_of(left, right)
    assert len(double.vertices_world) == 6
    inside = np.array([0.1, 0.0])
    np.testing.assert_allclose(project_cop(inside, double).cop_world, inside)
    assert not project_cop(inside, double).projected
    rng = np.random.default_rng(2)
    # brute force: the projection is not farther than any densely sampled boundary point
    v = double.vertices_world
    ts = np.linspace(0, 1, 400)[:, None]
    edges = zip(v, np.roll(v, -1, 0), strict=True)
    boundary = np.vstack([a + ts * (b - a) for a, b in edges])
    for p in rng.uniform(-0.5, 0.5, size=(100, 2)):
        q = double.project(p)
        d_brute = np.min(np.linalg.norm(boundary - p, axis=1))
        if np.linalg.norm(q - p) > 0:
            assert np.linalg.norm(q - p) <= d_brute + 1e-12
            assert np.linalg.norm(q - p) == pytest.approx(d_brute, abs=2e-3)


def test_convex_hull_drops_interior_and_collinear_points():
    pts = [[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0.0]]
    hull = convex_hull(pts)
    assert len(hull) == 4
    x, y = hull[:, 0], hull[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) == pytest.approx(1.0)  # CCW
