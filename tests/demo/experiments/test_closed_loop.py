"""Closed loop in MuJoCo at 1 kHz, torques from the controller only (Sec. IV-V).

A fast subset of the paper's experiments; the full runs are `dcm-stepping scenario NAME`.
Each test asserts the paper's claim as a number that could fail.
"""

import numpy as np
import pytest
from spec_copy import active_spec_copy

from dcm_stepping.demo.experiments.metrics import scenario_metrics
from dcm_stepping.demo.experiments.scenarios import run_scenario, scenario_config
from dcm_stepping.demo.push_sweep.cases import PushCase, simulate_case


@pytest.fixture(scope="module")
def standing():
    return run_scenario(scenario_config("stand", duration_s=10.0))


def test_active_robot_stands_ten_seconds_with_little_drift(standing):
    m = scenario_metrics(standing)
    assert not m["fell"]
    assert m["com_drift_m"] < 0.005
    assert m["qp_failures"] == 0


def test_active_robot_recovers_from_a_lateral_push_in_double_support():
    result = run_scenario(scenario_config("stand", push_force_fraction=0.1, duration_s=4.0))
    m = scenario_metrics(result)
    assert not m["fell"]
    assert m["qp_failures"] == 0
    s = result.series
    late = s["t_s"] > 3.5  # 1.2 s after the push ended, the DCM is back on its reference
    assert s.dcm_error_m()[late].max() < 0.005
    assert m["max_dcm_error_during_push_m"] > 0.02  # the push did move the DCM


def test_torques_stay_within_limits():
    # the recorder keeps no torques: rerun a short push and check every tick's output
    from dcm_stepping.demo.experiments.scenarios import build_simulation

    config = scenario_config("stand", push_force_fraction=0.1, duration_s=2.6)
    sim = build_simulation(config)
    sim.push(config.push())
    limits = sim.controller.model.torque_limits
    worst = 0.0
    for _ in range(int(config.duration_s * 1000)):
        report = sim.step()
        assert report.output.hid.solved, report.output.hid.status
        worst = max(worst, float(np.max(np.abs(report.output.tau) / limits)))
    assert worst <= 1.0 + 1e-9
    assert worst > 0.05  # the check saw real torques


@pytest.fixture(scope="module")
def walking():
    return run_scenario(scenario_config("walk", duration_s=6.0))


def test_walking_tracks_the_dcm_without_large_modifications(walking):
    m = scenario_metrics(walking)
    assert not m["fell"]
    assert m["steps_taken"] >= 8
    assert m["max_dcm_error_m"] < 0.03
    assert m["max_step_modification_m"] < 0.02
    assert walking.series["com_x"][-1] > 0.8  # it walked forward, 0.15 m a step


@pytest.mark.parametrize("mode", ["off", "location", "timing"])
def test_the_papers_push_per_step_adjustment_mode(mode):
    """Fig. 4b's push (10 % of body weight, 0.3 s, lateral): lost without step adjustment,
    recovered by the landing point alone (the paper) and by landing point and timing."""
    result = run_scenario(scenario_config("walk-push", duration_s=8.0, step_adjustment=mode))
    m = scenario_metrics(result)
    if mode == "off":
        assert m["fell"]
        return
    assert not m["fell"], m["fall_reason"]
    assert m["max_modification_after_push_m"] > 0.03
    assert m["dcm_error_two_steps_after_push_m"] < 0.02
    if mode == "location":  # the paper's mode never changes T
        assert m["min_step_duration_s"] == m["max_step_duration_s"] == 0.5


def test_a_backward_push_saved_by_the_landing_weight_not_by_timing(tmp_path):
    """0.125 of body weight backwards at 20 % of step 2 fells the robot with location alone,
    and with timing at T-RO's weights (T does not move: no bound binds). With the active
    robot's own weights (landing 100, step time 0.5) it survives with T frozen (location-qp):
    what saves it is the landing weight, not the freedom in T (docs/step-timing.md)."""
    location = simulate_case(PushCase("active", 180.0, 0.2, "location", 0.125))
    assert not location.survived
    # no [step_timing]: the QP's defaults, T-RO's
    rename = ('name = "active"', 'name = "active-t-ro-weights"')
    t_ro_weights = active_spec_copy(tmp_path, rename, own_step_timing=False)
    timing = simulate_case(PushCase(str(t_ro_weights), 180.0, 0.2, "timing", 0.125))
    assert not timing.survived
    frozen = simulate_case(PushCase("active", 180.0, 0.2, "location-qp", 0.125))
    assert frozen.survived, frozen.fall_reason


@pytest.mark.parametrize(("force_fraction", "push_phase"), [(0.09, 0.1), (0.1, 0.3)])
def test_smaller_pushes_at_other_moments_are_recovered_too(force_fraction, push_phase):
    """Two pushes at or below walk-push's that fell while the swing target was still re-planned
    in the last 25 ms of the step (the foot landed sliding sideways; swing.py's notes)."""
    config = scenario_config(
        "walk-push", duration_s=7.5, push_force_fraction=force_fraction, push_phase=push_phase
    )
    m = scenario_metrics(run_scenario(config))
    assert not m["fell"], m["fall_reason"]
    assert m["dcm_error_two_steps_after_push_m"] < 0.02


@pytest.mark.parametrize("mode", ["location", "timing"])
def test_recorded_landing_point_is_the_executed_one(mode):
    """In the swing's last part (the freeze) the foot no longer re-targets; the landing point
    the gait reports there is the one the foot goes to, not a new wish it will not execute."""
    from dcm_stepping.demo.experiments.scenarios import build_simulation

    config = scenario_config("walk-push", step_adjustment=mode, duration_s=4.0)
    sim = build_simulation(config)
    sim.push(config.push())
    frozen_landings, step_end_swing = {}, {}
    for _ in range(4000):
        report = sim.step()
        assert not report.fall.fell
        gait = report.output.gait
        if gait.adjustment is None:
            continue
        swing = sim.controller.gait._swing
        if not swing.can_retarget(gait.time_in_phase_s):
            frozen_landings.setdefault(gait.step_index, []).append(gait.adjustment.landing_world)
            step_end_swing[gait.step_index] = swing.target_world[:2]
    assert len(frozen_landings) >= 5
    for step, landings in frozen_landings.items():
        np.testing.assert_array_equal(np.ptp(landings, axis=0), 0.0, err_msg=f"step {step}")
        # the executed target differs from the last decision by less than a re-target
        assert np.linalg.norm(landings[-1] - step_end_swing[step]) <= 5e-4 + 1e-12


@pytest.mark.parametrize("robot", ["active", "talos"])
def test_walking_switched_off_mid_walk_closes_with_a_step_and_stands(robot):
    # the page's "Walk" box unticked in a step: the closing step lands beside, then the DCM
    # settles midway between the feet without passing the landed foot
    from dcm_stepping.demo.experiments.scenarios import build_simulation

    sim = build_simulation(scenario_config("walk", robot=robot, duration_s=6.0))
    stand_errors = []
    for tick in range(5500):
        if tick == 2700:
            sim.controller.set_parameters(walking=False)
        report = sim.step()
        assert not report.fall.fell, f"fell at {report.t_s:.2f} s: {report.fall.reason}"
        if report.output.gait.phase == "stand":
            stand_errors.append(report.output.dcm_error_m)
    assert len(stand_errors) > 2000  # standing from the closing step's end on
    assert max(stand_errors) < 0.015
    assert sim.controller.gait.steps_completed <= 7  # stopped: no step after the closing one
