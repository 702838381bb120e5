"""metrics.json's distance walked and heading (scenarios.HeadingRecord): the displacement along
the plan's heading, stretch by stretch, so a turning walk counts its arc and not its sway."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from dcm_stepping.demo.experiments.scenarios import HeadingRecord


def gait(plan_yaw_rad, desired_yaw_rad=None, single_support=True):
    return SimpleNamespace(
        plan_yaw_rad=plan_yaw_rad,
        base_yaw_desired_rad=plan_yaw_rad if desired_yaw_rad is None else desired_yaw_rad,
        swing=object() if single_support else None,
    )


def test_a_turning_walk_counts_each_stretch_along_its_heading_and_not_the_sway():
    record = HeadingRecord.starting_at(np.zeros(3), 0.0)
    for x in np.linspace(0.0, 1.0, 11):  # 1 m along x, swaying 3 cm across
        record.record(np.array([x, 0.03 * math.sin(20 * x), 0.3]), 0.0, gait(0.0))
    for y in np.linspace(0.0, 1.0, 11):  # then 1 m along y, the plan turned by 90 deg
        position = np.array([1.0 - 0.03 * math.sin(20 * y), y, 0.3])
        record.record(position, math.pi / 2, gait(math.pi / 2))
    record.finish(np.array([1.0, 1.0, 0.3]))
    assert record.distance_walked_m == pytest.approx(2.0, abs=0.04)  # the chord is 1.41 m
    assert record.final_plan_yaw_rad == pytest.approx(math.pi / 2)
    assert record.final_heading_error_rad == pytest.approx(0.0)


def test_the_base_yaw_is_unwrapped_and_the_error_taken_in_single_support_only():
    record = HeadingRecord.starting_at(np.zeros(3), 3.0)
    record.record(np.zeros(3), -3.0, gait(3.2))  # crossed +-pi: 2 pi - 6 = 0.283 rad on
    assert record.final_base_yaw_rad == pytest.approx(2 * math.pi - 3.0)
    assert record.max_heading_error_rad == pytest.approx(abs(2 * math.pi - 3.0 - 3.2))
    record.record(np.zeros(3), 1.0, gait(3.2, single_support=False))  # double support
    assert record.max_heading_error_rad == pytest.approx(abs(2 * math.pi - 3.0 - 3.2))


def test_a_straight_walk_is_its_displacement_along_world_x_exactly():
    start, end = np.array([0.013, -0.002, 0.3]), np.array([2.471, 0.0318, 0.29])
    record = HeadingRecord.starting_at(start, 0.0)
    record.record(np.array([1.0, 0.05, 0.3]), 0.01, gait(0.0))
    assert record.finish(end).distance_walked_m == float((end - start)[:2] @ np.array([1.0, 0.0]))
