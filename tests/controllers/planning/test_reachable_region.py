"""The reachable landing region from the legs, in the robot's heading frame."""

import math

import numpy as np
import pytest

from dcm_stepping.controllers.planning.reachable_region import ReachableRegion

LEG, HIPS, HIP_HEIGHT, SEPARATION = 0.86, 0.2, 0.79, 0.1
RADIUS = 2.0 * math.sqrt((0.97 * LEG) ** 2 - HIP_HEIGHT**2)


@pytest.fixture(scope="module")
def region():
    return ReachableRegion.from_leg(LEG, HIPS, HIP_HEIGHT, SEPARATION, n_sides=16)


def test_the_polygon_is_inscribed_in_the_legs_disc_and_cut_by_the_no_crossing_bound(region):
    centre = np.array([0.0, HIPS])
    distances = np.linalg.norm(region.vertices_m - centre, axis=1)
    on_rim = region.vertices_m[:, 1] > SEPARATION + 1e-12
    np.testing.assert_allclose(distances[on_rim], RADIUS, rtol=1e-12)
    assert region.vertices_m[:, 1].min() == pytest.approx(SEPARATION, abs=1e-12)
    assert region.contains([0.0, HIPS]) and region.contains([0.15, 0.2])  # the nominal step
    assert not region.contains([0.0, SEPARATION - 1e-3])  # closer than the bound
    assert not region.contains([RADIUS * 1.01, HIPS])
    # the inscribed polygon reaches at least cos(pi / 16) of the radius in every direction
    for angle in np.linspace(0.0, math.pi, 40):
        d = centre + 0.98 * RADIUS * np.array([math.cos(angle), math.sin(angle)])
        assert region.contains(d)


def test_nearest_point_is_on_the_boundary_and_closest(region):
    rng = np.random.default_rng(0)
    for _ in range(300):
        d = rng.uniform(-1.0, 1.0, size=2)
        p = region.nearest(d)
        assert region.contains(p, 1e-12)
        if region.contains(d, 0.0):
            np.testing.assert_array_equal(p, d)
            continue
        # no vertex or sampled boundary point is closer than the projection
        edges = np.linspace(0, 1, 50)[:, None]
        v, w = region.vertices_m, np.roll(region.vertices_m, -1, axis=0)
        boundary = (v[:, None, :] * (1 - edges) + w[:, None, :] * edges).reshape(-1, 2)
        assert np.linalg.norm(p - d) <= np.linalg.norm(boundary - d, axis=1).min() + 1e-12


def test_in_world_turns_with_the_heading_and_mirrors_for_the_right_foot(region):
    stance = np.array([1.0, 2.0])
    left = region.in_world(stance, 0.0, "left")
    right = region.in_world(stance, 0.0, "right")
    assert left.contains(stance + [0.1, 0.2]) and not left.contains(stance + [0.1, -0.2])
    assert right.contains(stance + [0.1, -0.2]) and not right.contains(stance + [0.1, 0.2])
    turned = region.in_world(stance, math.pi / 2, "left")  # facing +y: "left" is -x
    assert turned.contains(stance + [-0.2, 0.1]) and not turned.contains(stance + [0.2, 0.1])
    rng = np.random.default_rng(1)
    for world in (left, right, turned):
        for _ in range(100):  # the halfplanes in the world say what the heading frame says
            p = stance + rng.uniform(-0.8, 0.8, size=2)
            inside = bool(np.all(world.normals_world @ p <= world.offsets_world_m + 1e-12))
            assert inside == world.contains(p, 1e-12)
        np.testing.assert_allclose(world.nearest(world.vertices_world[3]), world.vertices_world[3])


def test_bad_input_is_reported():
    with pytest.raises(ValueError, match="convex polygon"):
        ReachableRegion.from_vertices([[0, 0], [1, 0], [0.2, 0.2], [0, 1]])
    with pytest.raises(ValueError, match="max_leg_extension"):
        ReachableRegion.from_leg(LEG, HIPS, HIP_HEIGHT, SEPARATION, max_leg_extension=1.2)
    with pytest.raises(ValueError, match="unknown side"):
        ReachableRegion.unlimited().in_world([0, 0], 0.0, "middle")
