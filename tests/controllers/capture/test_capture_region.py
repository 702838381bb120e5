"""The capture region (Eq. 6-7 with the CoP anywhere on the soles) and the polygon gap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dcm_stepping.controllers.capture.capture_region import (
    capture_region,
    capture_scale,
    convex_hull,
    polygon_gap_m,
)
from dcm_stepping.controllers.planning.dcm_plan import plan_dcm
from dcm_stepping.controllers.planning.step_adjustment import footprint_for_boundary

OMEGA, T = 3.5, 0.5
HALF = (0.1, 0.05)  # sole half length, half width (m)
FOOTPRINTS = np.array([[0.0, 0.1], [0.2, -0.1], [0.4, 0.1], [0.6, -0.1], [0.8, 0.1]])


def _end_of_next_step_dcm(plan, xi, t, big_t, landing, c0, c1, t_next=T):
    """Eq. 3 twice: CoP u_0 + c0 for the rest of this step, landing + c1 for the next."""
    u0 = plan.footprints_world[0]
    xi_touchdown = (xi - u0 - c0) * math.exp(OMEGA * (big_t - t)) + u0 + c0
    return (xi_touchdown - landing - c1) * math.exp(OMEGA * t_next) + landing + c1


def test_on_the_plan_the_region_is_the_scaled_sole_around_the_nominal_footprint():
    plan = plan_dcm(FOOTPRINTS, T, OMEGA)
    t = 0.2
    xi = plan.desired(t).dcm_world
    region = capture_region(plan, xi, t, HALF)
    np.testing.assert_allclose(region.center_world, FOOTPRINTS[1], atol=1e-12)
    scale = capture_scale(OMEGA, T - t, T)
    g, grow = math.exp(OMEGA * T), math.exp(OMEGA * (T - t))
    assert scale == pytest.approx(1 + g * (grow - 1) / (g - 1)) and scale > 1
    lo, hi = region.vertices_world.min(axis=0), region.vertices_world.max(axis=0)
    np.testing.assert_allclose(hi - lo, 2 * scale * np.array(HALF), rtol=1e-12)
    # at the end of the step only the landing sole's CoP is left: the sole itself
    late = capture_region(plan, plan.desired(T).dcm_world, T, HALF)
    np.testing.assert_allclose(np.ptp(late.vertices_world, axis=0), 2 * np.array(HALF))


def test_a_turned_stance_sole_turns_the_region():
    # a plan heading 90 deg to the left: the sole's length lies along world y
    plan = plan_dcm(FOOTPRINTS, T, OMEGA)
    t = 0.2
    xi = plan.desired(t).dcm_world
    straight = capture_region(plan, xi, t, HALF)
    turned = capture_region(plan, xi, t, HALF, stance_yaw_rad=math.pi / 2)
    np.testing.assert_allclose(
        np.ptp(turned.vertices_world, axis=0), np.ptp(straight.vertices_world, axis=0)[::-1]
    )
    np.testing.assert_allclose(turned.center_world, straight.center_world, atol=1e-12)


def test_every_corner_returns_the_dcm_to_the_plan_with_cops_on_the_soles():
    plan = plan_dcm(FOOTPRINTS, T, OMEGA)
    t = 0.15
    xi = plan.desired(t).dcm_world + np.array([0.03, 0.08])  # pushed
    region = capture_region(plan, xi, t, HALF)
    k = capture_scale(OMEGA, T - t, T) - 1.0
    for vertex in region.vertices_world:
        corner = (vertex - region.center_world) / (1.0 + k)  # a corner of the sole
        assert np.all(np.abs(np.abs(corner) - HALF) < 1e-9)
        end = _end_of_next_step_dcm(plan, xi, t, T, vertex, -corner, -corner)
        np.testing.assert_allclose(end, plan.boundary_dcm_world[2], atol=1e-9)
    # the push moved the region: Eq. 7's point is its centre
    eq7 = footprint_for_boundary(
        (xi - FOOTPRINTS[0]) * math.exp(OMEGA * (T - t)) + FOOTPRINTS[0],
        plan.boundary_dcm_world[2],
        OMEGA,
        T,
    )
    np.testing.assert_allclose(region.center_world, eq7, atol=1e-12)
    assert np.linalg.norm(eq7 - FOOTPRINTS[1]) > 0.1


def test_a_point_foot_has_one_landing_point_and_the_timing_range_a_segment():
    plan = plan_dcm(FOOTPRINTS, T, OMEGA)
    xi = plan.desired(0.1).dcm_world + np.array([0.0, 0.05])
    point = capture_region(plan, xi, 0.1, (0.0, 0.0))
    assert point.vertices_world.shape == (1, 2)
    segment = capture_region(plan, xi, 0.1, (0.0, 0.0), (0.3, 0.8))
    assert segment.vertices_world.shape == (2, 2)


def test_the_region_over_step_times_holds_every_step_time_between():
    plan = plan_dcm(FOOTPRINTS, T, OMEGA)
    t = 0.1
    xi = plan.desired(t).dcm_world + np.array([0.02, 0.1])
    hull = capture_region(plan, xi, t, HALF, (0.3, 0.9))
    for big_t in np.linspace(0.3, 0.9, 13):
        inner = capture_region(plan, xi, t, HALF, (big_t, big_t))
        assert polygon_gap_m(inner.vertices_world, hull.vertices_world) == 0.0
        for v in inner.vertices_world:  # inside (or on) the hull
            assert polygon_gap_m(v[None], hull.vertices_world) < 1e-9
    # landing sooner or later moves the region: the union is larger than either end
    ends = [capture_region(plan, xi, t, HALF, (b, b)).vertices_world for b in (0.3, 0.9)]
    assert np.ptp(hull.vertices_world[:, 1]) > max(np.ptp(e[:, 1]) for e in ends) + 0.05


def test_the_last_previewed_step_stands_on_the_capture_point():
    plan = plan_dcm(FOOTPRINTS[:2], T, OMEGA)  # n = 1
    t = 0.2
    xi = plan.desired(t).dcm_world + np.array([0.0, 0.04])
    region = capture_region(plan, xi, t, HALF)
    predicted = (xi - FOOTPRINTS[0]) * math.exp(OMEGA * (T - t)) + FOOTPRINTS[0]
    np.testing.assert_allclose(region.center_world, predicted, atol=1e-12)
    scale = math.exp(OMEGA * (T - t))
    np.testing.assert_allclose(np.ptp(region.vertices_world, axis=0), 2 * scale * np.array(HALF))


def test_polygon_gap():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    assert polygon_gap_m(square, square + [2.5, 0]) == pytest.approx(1.5)
    assert polygon_gap_m(square, square + [0.5, 0.5]) == 0.0
    assert polygon_gap_m(square, square * 0.2 + 0.4) == 0.0  # one inside the other
    assert polygon_gap_m(square * 0.2 + 0.4, square) == 0.0
    assert polygon_gap_m(np.array([[3.0, 4.0]]), square) == pytest.approx(math.hypot(2, 3))
    cross = np.array([[-1.0, 0.5], [2.0, 0.5]])  # a segment through the square
    assert polygon_gap_m(cross, square) == 0.0
    diamond = np.array([[0.5, -0.5], [1.5, 0.5], [0.5, 1.5], [-0.5, 0.5]])  # edges cross only
    assert polygon_gap_m(square, diamond) == 0.0
    np.testing.assert_allclose(convex_hull(np.vstack((square, [[0.5, 0.5]]))), square)


def test_bad_input_names_what_to_fix():
    plan = plan_dcm(FOOTPRINTS, T, OMEGA)
    with pytest.raises(ValueError, match="foot half sizes"):
        capture_region(plan, np.zeros(2), 0.1, (-0.1, 0.05))
    with pytest.raises(ValueError, match="T_low <= T_high"):
        capture_region(plan, np.zeros(2), 0.1, HALF, (0.6, 0.4))
    with pytest.raises(ValueError, match="at least one previewed step"):
        capture_region(plan_dcm(FOOTPRINTS[:1], T, OMEGA), np.zeros(2), 0.1, HALF)
