"""Experiment B (Sec. V-B): the passive-ankle robot stepping in place, in MuJoCo at 1 kHz.

A fast subset; the full runs are `dcm-stepping scenario step-in-place-slow [--step-adjustment
on|off] --duration-s 60`. Also the identification of the robot's pendulum frequency.
"""

import numpy as np
import pytest

from dcm_stepping.controllers.lipm.pendulum_fit import fit_pendulum_frequency
from dcm_stepping.demo.experiments.identify_pendulum import lateral_fit
from dcm_stepping.demo.experiments.metrics import scenario_metrics
from dcm_stepping.demo.experiments.scenarios import run_scenario, scenario_config
from dcm_stepping.robots.spec import get_robot_spec


def test_pendulum_fit_recovers_the_frequency_of_a_lipm():
    w, dt = 3.3, 1e-3
    t = np.arange(0.0, 0.5, dt)
    pivot = np.where(t < 0.25, 0.1, -0.1)  # a support switch in the middle
    com = np.where(t < 0.25, 0.1 - 0.02 * np.cosh(w * t), -0.1 + 0.03 * np.cosh(w * (t - 0.25)))
    mask = np.abs(t - 0.25) > 2 * dt  # the switch itself is no pendulum motion
    fit = fit_pendulum_frequency(com, pivot, dt, mask)
    assert abs(fit.frequency_rad_s - w) < 1e-3
    assert fit.residual_ratio < 1e-3
    with pytest.raises(ValueError, match="do not diverge"):
        fit_pendulum_frequency(0.1 + 0.02 * np.cos(w * t), np.full_like(t, 0.1), dt)
    with pytest.raises(ValueError, match="same length"):
        fit_pendulum_frequency(com, pivot[:-1], dt)


@pytest.fixture(scope="module")
def slow_with_adjustment():
    return run_scenario(
        scenario_config("step-in-place-slow", step_adjustment=True, duration_s=12.0)
    )


def test_slow_passive_stepping_with_step_adjustment_does_not_fall(slow_with_adjustment):
    m = scenario_metrics(slow_with_adjustment)
    assert not m["fell"], m["fall_reason"]
    assert m["qp_failures"] == 0
    assert m["steps_taken"] >= 12
    s = slow_with_adjustment.series
    late = s["step_index"] >= 4
    assert s.dcm_error_m()[late].max() < 0.05  # the DCM stays near its plan: a limit cycle
    assert np.abs(s["modification_y"]).max() > 0.005  # ... because the landing points move


def test_the_controllers_pendulum_frequency_is_the_robots(slow_with_adjustment):
    fit = lateral_fit(slow_with_adjustment)
    assert abs(fit.frequency_rad_s - get_robot_spec("passive").pendulum_frequency_rad_s) < 0.1


def test_slow_passive_stepping_without_step_adjustment_falls_within_30s():
    m = scenario_metrics(run_scenario(scenario_config("step-in-place-slow", step_adjustment=False)))
    assert m["fell"]
    assert m["time_to_fall_s"] < 30.0


def test_fig5a_rolling_sole_is_one_sphere_touching_the_ground_under_each_ankle():
    import mujoco

    from dcm_stepping.demo.experiments.fig5a import (
        ROLLING_SOLE_RADIUS_M,
        _rolling_sole_simulation,
        run_variant,
    )

    sim = _rolling_sole_simulation(scenario_config("step-in-place", step_adjustment="off"))
    model, data = sim.model, mujoco.MjData(sim.model)
    mujoco.mj_forward(model, data)
    for foot in sim.models.spec.feet:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, foot.body)
        touching = [
            g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_contype[g]
        ]
        assert len(touching) == 1
        assert model.geom_size[touching[0], 0] == ROLLING_SOLE_RADIUS_M
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, foot.sole_frame)
        lowest = data.geom_xpos[touching[0]] - [0.0, 0.0, ROLLING_SOLE_RADIUS_M]
        np.testing.assert_allclose(lowest, data.site_xpos[site], atol=1e-9)  # under the ankle
    with pytest.raises(ValueError, match="unknown variant"):
        run_variant("moonwalk", 0.5, 1.0)
