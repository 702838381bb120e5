"""Bolt walks forward on its point feet with step timing, keeps its heading, and survives the
paper's push (10 % of its weight for 0.3 s, lateral) with timing (docs/bolt.md)."""

from dcm_stepping.demo.experiments.metrics import scenario_metrics
from dcm_stepping.demo.experiments.scenarios import run_scenario, scenario_config


def test_bolt_walks_forward_with_timing_and_keeps_its_heading():
    config = scenario_config("walk", robot="bolt", step_adjustment="timing", duration_s=6.0)
    m = scenario_metrics(run_scenario(config))
    assert not m["fell"], m["fall_reason"]
    walking_s = 6.0 - config.gait_parameters.transfer_duration_s
    assert m["distance_walked_m"] >= 0.1 * walking_s  # at least 0.1 m/s, the bound
    assert m["max_base_yaw_deg"] < 15.0  # it spun 78 deg in 3.5 s on a point fixed on the ball
    assert m["qp_failures"] == 0


def test_bolt_survives_the_papers_push_with_timing():
    config = scenario_config("walk-push", robot="bolt", step_adjustment="timing", duration_s=4.5)
    push = config.push()
    assert push.duration_s == 0.3 and push.direction_deg == 90.0
    assert push.start_s + push.duration_s < 4.5 - 1.0  # a second to recover
    m = scenario_metrics(run_scenario(config))
    assert not m["fell"], m["fall_reason"]
    assert m["push_force_n"] > 0.0 and m["max_modification_after_push_m"] > 0.02
