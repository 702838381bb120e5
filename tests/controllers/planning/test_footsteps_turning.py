"""Footstep plans that turn (controllers.planning.footsteps): equal chords turning by the same
angle every step, footprints across their own heading; no turn is the straight plan, exactly."""

import argparse
import math

import numpy as np
import pytest

from dcm_stepping.controllers.planning.footsteps import GaitPattern, rotated_by_yaw, walking_plan
from dcm_stepping.controllers.planning.gait_parameters import GaitParameters
from dcm_stepping.demo.cli.scenario import turn_rate_deg_per_s
from dcm_stepping.demo.experiments.scenarios import scenario_config


def test_no_turn_is_the_straight_plan_bit_for_bit():
    pattern = GaitPattern(0.15, 0.2, "left", (0.0123, -0.0031))
    for i in range(-1, 40):
        steps = max(i, 0)
        lateral = 0.1 if pattern.side(i) == "left" else -0.1
        expected = np.array([0.0123 + steps * 0.15, -0.0031 + lateral])
        footprint = pattern.footprint(i)
        assert np.array_equal(footprint.position_world, expected)  # no rounding either
        assert footprint.yaw_rad == 0.0


def test_a_turning_plan_is_equal_chords_turning_by_the_same_angle():
    turn = math.radians(45.0)
    pattern = GaitPattern(0.2, 0.25, "left", (1.0, 2.0), origin_yaw_rad=0.3, yaw_per_step_rad=turn)
    centres = np.array([pattern.centre_world(k) for k in range(9)])
    chords = np.diff(centres, axis=0)
    np.testing.assert_allclose(np.linalg.norm(chords, axis=1), 0.2, atol=1e-12)
    chord_yaws = np.arctan2(chords[:, 1], chords[:, 0])
    np.testing.assert_allclose(np.diff(np.unwrap(chord_yaws)), turn, atol=1e-12)
    np.testing.assert_allclose(centres[8], centres[0], atol=1e-12)  # 8 x 45 deg: back home
    for i in range(9):  # each footprint half the width to its side, across its own heading
        footprint = pattern.footprint(i)
        assert footprint.yaw_rad == pytest.approx(0.3 + i * turn)
        across = rotated_by_yaw(footprint.position_world - centres[i], -footprint.yaw_rad)
        sign = 1.0 if footprint.side == "left" else -1.0
        np.testing.assert_allclose(across, (0.0, sign * 0.125), atol=1e-12)


def test_the_stopping_preview_and_the_closing_step_stand_beside_at_the_same_heading():
    pattern = GaitPattern(0.1, 0.2, "left", (0.0, 0.0), yaw_per_step_rad=0.2)
    stance = pattern.footprint(0).position_world
    preview = pattern.preview_world(stance, 3, stopping=True)
    np.testing.assert_allclose(preview[1], (0.0, -0.1), atol=1e-15)
    plan = walking_plan(0.1, 0.2, 4, yaw_per_step_rad=0.2)
    last, before = plan.footprint(4), plan.footprint(3)
    assert last.yaw_rad == before.yaw_rad
    gap = rotated_by_yaw(last.position_world - before.position_world, -before.yaw_rad)
    np.testing.assert_allclose(gap, (0.0, 0.2), atol=1e-12)  # side by side


def test_turn_rate_gives_the_turn_per_step_and_is_bounded_with_a_clear_error():
    parameters = GaitParameters(step_duration_s=0.5, turn_rate_deg_per_s=10.0)
    assert parameters.yaw_per_step_rad == pytest.approx(math.radians(5.0))
    with pytest.raises(ValueError, match=r"turn_rate_deg_per_s must be in \[-20.0, 20.0\] deg/s"):
        GaitParameters(turn_rate_deg_per_s=25.0)
    with pytest.raises(ValueError, match="turn rate must be in"):
        scenario_config("walk", turn_rate_deg_per_s=-21.0)
    with pytest.raises(argparse.ArgumentTypeError, match=r"within \[-20, 20\] deg/s, got 30"):
        turn_rate_deg_per_s("30")
    with pytest.raises(argparse.ArgumentTypeError, match="not a number"):
        turn_rate_deg_per_s("left")
    assert turn_rate_deg_per_s("-4.5") == -4.5


def test_the_pages_turn_rate_slider_is_checked_like_every_gait_parameter():
    from dcm_stepping.controllers.hid.hierarchy import get_preset
    from dcm_stepping.demo.sim import commands as cmd

    def check(value):
        command = cmd.SetParameter("turn_rate_deg_per_s", value)
        return cmd.validate(command, GaitParameters(), get_preset("dcm-first"), 100.0, ("walk",))

    assert check(12.0) == cmd.SetParameter("turn_rate_deg_per_s", 12.0)
    with pytest.raises(cmd.CommandRefused, match="turn_rate_deg_per_s"):
        check(45.0)
