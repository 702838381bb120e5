"""Joint-position limits as rank 0's soft level (controllers.hid.physics): whatever braking
they ask for, rank 0 stays feasible and its hard rows hold; where they can be met, they are."""

import dataclasses

import numpy as np
import pytest

from dcm_stepping.controllers.qp import Level, QPCascade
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
    return controller.compute(0.25, q, v).hid, k


def violation(level: Level, x: np.ndarray) -> float:
    return max(
        float(interval_violation(t.C @ x, t.lower, t.upper).max()) for t in level.inequalities
    )


def test_an_ankle_racing_into_its_limit_keeps_rank_0_feasible(controller):
    """The ankle roll at its lower limit moving into it at 30 rad/s: the damped bound asks for
    q'' >= 1200 rad/s^2, more than the torques give. As rows beside the torque limits and the
    cones (the former rank 0) that level is infeasible; as a level below them the tick is
    solved, the torque and cone rows hold, and the ankle brakes as hard as they allow."""
    hid, k = tick_near_limit(controller, "left_ankle_roll", 0.0, -30.0)
    equations, hard, limits = hid.problem.levels[:3]
    assert hid.problem.labels[2] == "rank 0: joint limits (soft)"
    assert hid.solved, hid.status
    x = hid.cascade.x
    assert violation(hard, x) < 1e-6
    bound = limits.inequalities[0].lower[k]
    assert bound == pytest.approx(1200.0)
    qdd = float(limits.inequalities[0].C[k] @ x)
    assert 0.0 < qdd < bound  # braking, and the limit's row missed by what rank 0 cannot give
    together = Level(inequalities=hard.inequalities + limits.inequalities)
    former = QPCascade(x.shape[0], controller.hid.cascade.settings).solve([equations, together])
    assert former.infeasible_level == 1


def test_a_bound_that_can_be_met_is_met(controller):
    """0.05 rad from its limit, closing at 0.8 rad/s: the bound, q'' >= -400 * 0.05 + 40 * 0.8 =
    12 rad/s^2 of braking, is within the torques' reach and met."""
    hid, k = tick_near_limit(controller, "left_ankle_roll", 0.05, -0.8)
    limits = hid.problem.levels[2]
    assert limits.inequalities[0].lower[k] == pytest.approx(12.0)
    assert hid.solved and violation(limits, hid.cascade.x) < 1e-6
