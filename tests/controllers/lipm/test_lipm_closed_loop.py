"""The paper's two experiments on the LIPM, run by the robot's gait scheduler: planner + DCM law
+ step adjustment (Eq. 1-8, 12-13). Times count from the first lift-off.

A. Active ankles, walking, CoP free inside a 0.2 m x 0.1 m foot, lateral push of 10 % of the
   body weight for 0.3 s mid-step (Delta v = 0.29 m/s).
B. Passive ankles (CoP fixed at the ankle), stepping in place, initial 1 cm DCM error, at the
   nominal step time and at 1.5 times it.
"""

import math

import numpy as np
import pytest

from dcm_stepping.controllers.lipm.closed_loop import ClosedLoopConfig, LipmPush, run_closed_loop
from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentParameters

WALK_T = 0.6
PUSH_STEP = 2  # the push starts 0.15 s into step 2 and lasts 0.3 s
NOMINAL_T = 0.5  # stepping in place; the slow case is 1.5 x = 0.75 s


def walk_with_push(direction_y, step_adjustment=True, duration_s=5.0):
    cfg = ClosedLoopConfig(
        com_height_m=0.9,
        step_duration_s=WALK_T,
        step_length_m=0.2,
        step_width_m=0.2,
        ankles="active",
        foot_half_length_m=0.1,
        foot_half_width_m=0.05,
        dcm_gain_per_s=3.0,
        step_adjustment=StepAdjustmentParameters(mode=step_adjustment),
    )
    push = LipmPush.from_force_fraction(PUSH_STEP * WALK_T + 0.15, 0.1, 0.3, (0.0, direction_y))
    return run_closed_loop(cfg, duration_s, pushes=(push,))


@pytest.mark.parametrize("direction_y", [-1.0, 1.0])
def test_walking_push_is_recovered_within_two_steps(direction_y):
    log = walk_with_push(direction_y)
    err, t = log.dcm_error_m, log.time_s
    t_push = PUSH_STEP * WALK_T + 0.15
    assert np.max(err[t < t_push]) < 2e-3  # tracking before the push
    assert np.max(err) > 0.05  # the push pushed the DCM far beyond the foot (5 cm half-width)
    after_two_steps = t >= (PUSH_STEP + 3) * WALK_T  # steps PUSH_STEP+1 and PUSH_STEP+2 done
    assert np.max(err[after_two_steps]) < 0.01
    assert err[-1] < 1e-3
    # the landing point of the push step moved towards the push, the later ones are nominal
    mod = log.footprints_world - log.nominal_footprints_world
    assert direction_y * mod[PUSH_STEP + 1, 1] > 0.05
    np.testing.assert_allclose(mod[PUSH_STEP + 4 :], 0.0, atol=5e-3)


def test_walking_push_without_step_adjustment_is_lost():
    log = walk_with_push(-1.0, step_adjustment=False, duration_s=4.0)
    assert np.all(log.modification_world == 0.0)
    assert log.dcm_error_m[-1] > 0.5  # the CoP alone cannot hold a 0.29 m/s push


def test_finite_walk_tracks_and_comes_to_rest_between_the_last_two_footprints():
    log = run_closed_loop(ClosedLoopConfig(step_duration_s=WALK_T, n_steps=6), 6.0)
    assert log.step_index[-1] == 6 and not log.single_support[-1]
    feet = log.footprints_world
    assert len(feet) == 7 and feet[6][0] == pytest.approx(feet[5][0], abs=0.01)  # closing step
    # as the robot stops: the DCM at rest midway between the feet
    np.testing.assert_allclose(log.dcm_world[-1], 0.5 * (feet[5] + feet[6]), atol=1e-3)
    walking = log.step_index < 5  # the closing step's plan makes the desired DCM jump
    assert np.max(log.dcm_error_m[walking]) < 2e-3
    # standing, the DCM settles midway on the plan's own last step (CoP on the landed foot),
    # never past that foot
    standing = log.step_index == 6
    assert np.max(log.dcm_error_m[standing]) < 5e-3
    assert np.all(np.abs(log.dcm_world[standing, 1] - feet[5][1]) <= abs(feet[6][1] - feet[5][1]))
    np.testing.assert_allclose(feet[:6], log.nominal_footprints_world[:6], atol=1e-3)
    single = log.single_support
    cop_in_foot = np.abs(log.cop_world[single] - feet[log.step_index[single]])
    assert np.all(cop_in_foot <= [0.1 + 1e-12, 0.05 + 1e-12])


def step_in_place(step_duration_s, step_adjustment, duration_s):
    cfg = ClosedLoopConfig(
        step_duration_s=step_duration_s,
        step_length_m=0.0,
        ankles="passive",
        step_adjustment=StepAdjustmentParameters(mode=step_adjustment),
    )
    return run_closed_loop(cfg, duration_s, dcm_offset_at_lift_off_world=(0.0, -0.01))


@pytest.mark.parametrize("scale", [1.0, 1.5])
def test_passive_stepping_without_adjustment_diverges_at_e_to_the_w0_t(scale):
    big_t = scale * NOMINAL_T
    log = step_in_place(big_t, step_adjustment=False, duration_s=3 * big_t)
    err, t, w0 = log.dcm_error_m, log.time_s, log.omega
    assert err[0] == pytest.approx(0.01, abs=5e-4)  # the offset, and what the transfer left
    first = t < big_t
    np.testing.assert_allclose(err[first], err[0] * np.exp(w0 * t[first]), rtol=1e-9)
    rate = np.polyfit(t, np.log(err), 1)[0]
    assert rate == pytest.approx(w0, rel=0.01)
    assert err[-1] > err[0] * math.exp(w0 * t[-1]) * 0.98


@pytest.mark.parametrize("scale", [1.0, 1.5])
def test_passive_stepping_with_adjustment_stays_within_1cm_for_60s(scale):
    big_t = scale * NOMINAL_T
    log = step_in_place(big_t, step_adjustment=True, duration_s=60.0)
    err, t = log.dcm_error_m, log.time_s
    # the CoP cannot act during the first step: the error grows until the first landing...
    assert np.max(err[t < big_t]) == pytest.approx(err[0] * math.exp(log.omega * big_t), rel=0.01)
    # ...which repairs it: from the second step on it stays well under 1 cm, for 60 s
    assert np.max(err[t >= big_t]) < 0.01
    starts = np.searchsorted(t, log.step_start_times_s[1:] - 1e-9)
    assert np.max(err[starts]) < 0.002  # error at each step start: decayed from 1 cm
    assert log.step_index[-1] >= int(60.0 / big_t) - 1
    assert np.all(np.isfinite(log.dcm_world))
