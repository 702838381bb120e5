"""Joint-position limits as rank 0's soft part (controllers.hid.inverse_dynamics): whatever
braking they ask for, rank 0 stays feasible (a tick on which it cannot meet them is solved
without them) and its torque and contact rows hold; where they can be met, they are."""

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from dcm_stepping.controllers.hid.joint_limits import (
    fill_joint_limit_bounds,
    joint_position_limits,
)
from dcm_stepping.controllers.qp import Level
from dcm_stepping.controllers.qp.results import interval_violation
from dcm_stepping.controllers.walking import WalkingController
from dcm_stepping.robots.model import load_robot


@pytest.fixture(scope="module")
def controller():
    models = load_robot("active")
    spec = dataclasses.replace(models.spec, joint_limits_in_qp=True)
    return WalkingController(models.pin_model, spec)


def tick_near_limit(controller, joint, from_limit_rad, velocity_rad_s):
    """One tick in double support at the nominal posture, `joint` that far above its lower
    limit and moving at `velocity_rad_s` (negative: towards the limit)."""
    model = controller.model
    k = controller.spec.actuated_joints.index(joint)
    q, v = model.nominal_q(), np.zeros(model.nv)
    controller.reset(q, v)
    q[model.q_index_actuated[k]] = model.joint_lower[k] + from_limit_rad
    v[model.v_index_actuated[k]] = velocity_rad_s
    hid = controller.compute(0.25, q, v).hid
    return hid, k, Level(inequalities=(joint_position_limits(model, model.compute(q, v)),))


def violation(level: Level, x: np.ndarray) -> float:
    return max(
        float(interval_violation(t.C @ x, t.lower, t.upper).max()) for t in level.inequalities
    )


def test_an_ankle_racing_into_its_limit_keeps_rank_0_feasible(controller):
    """The ankle roll at its lower limit moving into it at 30 rad/s: the damped bound asks for
    q'' >= 1200 rad/s^2, more than the torques give. As rows beside the torque limits and the
    cones that level is infeasible, so the tick is solved without the limits: solved, the
    torque and cone rows held, the bound missed."""
    dropped = controller.hid.joint_limits_dropped
    hid, k, limits = tick_near_limit(controller, "left_ankle_roll", 0.0, -30.0)
    equations, hard = hid.problem.levels[:2]
    assert limits.inequalities[0].lower[k] == pytest.approx(1200.0)
    assert hid.solved, hid.status
    assert controller.hid.joint_limits_dropped == dropped + 1
    assert [t.name for t in hard.inequalities] == ["torque_limits", "contact_wrench_cones"]
    x, settings = hid.cascade.x, controller.hid.cascade.settings
    # held to the HID's infeasibility tolerance: the readable cascade's eps ||z||^2 trades a
    # little slack (here 3e-3 N m at q'' of 1e3 rad/s^2) against a smaller step
    assert violation(hard, x) < settings.infeasible_slack_tol and violation(limits, x) > 1000.0
    together = Level(inequalities=hard.inequalities + limits.inequalities)
    with_limits = type(controller.hid.cascade)(x.shape[0], settings)
    assert with_limits.solve([equations, together]).infeasible_level == 1


def test_a_bound_that_can_be_met_is_met(controller):
    """0.05 rad from its limit, closing at 0.8 rad/s: the bound, q'' >= -400 * 0.05 + 40 * 0.8 =
    12 rad/s^2 of braking, is within the torques' reach and met."""
    dropped = controller.hid.joint_limits_dropped
    hid, k, limits = tick_near_limit(controller, "left_ankle_roll", 0.05, -0.8)
    assert limits.inequalities[0].lower[k] == pytest.approx(12.0)
    assert "joint_limits" in [t.name for t in hid.problem.levels[1].inequalities]
    assert hid.solved and violation(limits, hid.cascade.x) < 1e-6
    assert controller.hid.joint_limits_dropped == dropped


def test_bounds_never_cross():
    """A range shorter than Kd |q'| / Kp: both bounds active, and the damped one of the limit
    the joint moves towards would pass the other. That one wins (lower = upper), so the QP is
    never handed crossed bounds (which its solver refuses: the previous torques applied)."""
    model = SimpleNamespace(
        v_index_actuated=np.array([6, 7, 8]),
        joint_lower=np.full(3, -0.06),
        joint_upper=np.full(3, 0.06),
    )
    q = np.zeros(10)
    v = np.concatenate([np.zeros(6), [3.0, -3.0, 0.5]])
    lo, hi = np.zeros(3), np.zeros(3)
    fill_joint_limit_bounds(lo, hi, model, SimpleNamespace(q=q, v=v))
    assert np.all(lo <= hi)
    # moving up at 3 rad/s: Kp 0.06 - Kd 3 = -96 for both; down: -Kp 0.06 + Kd 3 = 96 for both
    np.testing.assert_allclose(lo, [-96.0, 96.0, -24.0])
    np.testing.assert_allclose(hi, [-96.0, 96.0, 24.0 - 20.0])


def test_romeo_lands_near_its_hip_yaw_limits_without_a_qp_failure():
    """Romeo from its own files walking: at its landings rank 0 cannot meet its hip yaws' limit
    bounds (before, with no way out: 28 failed ticks in these 2.4 s, the first at 2.087 s,
    docs/qp-failures.md). Now those ticks are solved without the limits:
    no QP failure, no fall, and the joints stay within 0.06 rad of the model's limits (MuJoCo
    holds them; 0.047 rad before, 0.049 rad now)."""
    from dcm_stepping.demo.experiments.scenarios import (
        build_simulation,
        run_scenario,
        scenario_config,
    )

    runs, excess = [], [0.0]

    def factory(config):
        runs.append(build_simulation(config))
        return runs[-1]

    def on_step(sim, report):
        model = sim.controller.model
        q = sim.data.qpos[model.q_index_actuated]
        over = np.maximum(q - model.joint_upper, model.joint_lower - q).max()
        excess[0] = max(excess[0], float(over))

    spec = Path(__file__).parents[3] / "docs" / "robot_specs" / "romeo.toml"
    config = scenario_config("walk", robot=str(spec), duration_s=2.4)
    with pytest.warns(UserWarning):  # two arm links' inertias fixed at load
        result = run_scenario(config, simulation_factory=factory, on_step=on_step)
    assert not result.fell and result.steps_taken >= 1
    assert result.qp_failures == 0, result.qp_failure_reports[0].line()
    assert runs[0].controller.hid.joint_limits_dropped > 0  # the limits were unmet on some ticks
    assert excess[0] < 0.06
