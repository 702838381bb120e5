"""Bolt (point feet) and the active robot turn when the plan asks (`turn_rate_deg_per_s`), the
base's heading following the plan's; the distance walked is measured along the turning plan
(docs/bolt.md has the 20 s runs)."""

import pytest

from dcm_stepping.demo.experiments.metrics import scenario_metrics
from dcm_stepping.demo.experiments.scenarios import run_scenario, scenario_config


@pytest.mark.parametrize(
    ("robot", "mode", "rate_deg_per_s", "max_error_deg"),
    [
        # Bolt's yaw swings by some 10 deg each step, turning or not (a point foot holds no
        # yaw moment); the active robot's base lags the ramp by rate x kd / kp = 3 deg
        ("bolt", "timing", 15.0, 12.0),
        ("active", "location", 20.0, 4.0),
    ],
)
def test_the_robot_turns_as_the_plan_asks(robot, mode, rate_deg_per_s, max_error_deg):
    duration_s = 4.0
    config = scenario_config(
        "walk",
        robot=robot,
        step_adjustment=mode,
        duration_s=duration_s,
        turn_rate_deg_per_s=rate_deg_per_s,
    )
    m = scenario_metrics(run_scenario(config))
    assert not m["fell"], m["fall_reason"]
    assert m["qp_failures"] == 0
    p = config.gait_parameters
    walking_s = duration_s - p.stand_before_walk_s - p.transfer_duration_s
    assert m["final_plan_yaw_deg"] >= 0.8 * rate_deg_per_s * walking_s  # the plan turned
    assert abs(m["final_base_yaw_deg"] - m["final_plan_yaw_deg"]) < max_error_deg + 10.0
    assert m["max_heading_error_deg"] < max_error_deg
    assert m["distance_walked_m"] >= 0.1 * walking_s  # along the turning plan
