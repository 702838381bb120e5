"""The capture check on the gait's own state (no simulation): the DCM on its plan can always be
returned; pushed far over the stance foot's outer edge it cannot, without crossing the feet."""

from __future__ import annotations

import numpy as np

from dcm_stepping.controllers.capture.capture_check import check_capture
from dcm_stepping.controllers.lipm.pendulum import natural_frequency
from dcm_stepping.controllers.planning.gait import GaitScheduler
from dcm_stepping.controllers.planning.gait_parameters import GaitParameters
from dcm_stepping.controllers.planning.reachable_region import ReachableRegion

T = 0.5
REGION = ReachableRegion.from_leg(0.86, 0.2, 0.79, min_separation_m=0.1)


def _first_step_checks(mode: str, dcm_offset_world) -> list:
    """The checks of every tick of the first step (stance: left foot), the measured DCM the
    desired one plus `dcm_offset_world`."""
    parameters = GaitParameters(
        step_duration_s=T, step_length_m=0.1, step_adjustment=mode,
        stand_before_walk_s=0.0, transfer_duration_s=0.3,
    )  # fmt: skip
    gait = GaitScheduler(natural_frequency(0.8), 0.1, 0.05, True, parameters, region=REGION)
    feet = {"left": np.array([0.0, 0.1, 0.0]), "right": np.array([0.0, -0.1, 0.0])}
    gait.reset(0.0, feet)
    checks, t, dcm = [], 0.0, np.zeros(2)
    while gait.steps_completed < 1 and t < 2.0:
        ref = gait.update(t, dcm, feet)
        check = check_capture(gait, ref, dcm)
        assert (check is None) == (ref.phase != "single_support")
        if check is not None:
            checks.append(check)
        dcm = ref.dcm_desired_world + np.asarray(dcm_offset_world, dtype=float)
        t += 2e-3
    assert checks, "the first step never began"
    return checks


def test_on_the_plan_a_landing_point_is_always_in_reach():
    for mode in ("location", "timing"):
        checks = _first_step_checks(mode, [0.0, 0.0])
        assert all(c.gap_m == 0.0 and not c.fall_expected for c in checks), mode


def test_pushed_over_the_stance_foot_a_fall_is_expected_early_in_the_step():
    # 8 cm to the left of the plan while standing on the left foot: early in the step Eq. 6
    # grows it e^(w0 (T - t)) times, and the right foot would have to land left of the left
    # one; late in the step the same offset is caught by a step inside the region
    location = _first_step_checks("location", [0.0, 0.08])
    n = len(location)
    assert all(c.fall_expected for c in location[: int(0.4 * n)])
    assert not any(c.fall_expected for c in location[int(0.6 * n) :])
    assert location[0].gap_m > 0.1
    # the timing mode may land sooner: its region (every step time allowed) is larger, and it
    # meets the reachable region sooner in the step
    timing = _first_step_checks("timing", [0.0, 0.08])
    assert 0 < sum(c.fall_expected for c in timing) < sum(c.fall_expected for c in location)
    spread = [np.ptp(c.region.vertices_world[:, 1]) for c in (location[10], timing[10])]
    assert spread[1] > spread[0]
    # off: the feet land on the plan whatever the check says, no fall is announced from it
    assert not any(c.fall_expected for c in _first_step_checks("off", [0.0, 0.08]))
