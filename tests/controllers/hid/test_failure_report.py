"""A failed QP tick says when, which level, which rows and which joints."""

import dataclasses

import numpy as np

from dcm_stepping.controllers.walking import WalkingController
from dcm_stepping.robots.model import load_robot


def test_a_joint_racing_into_its_limit_names_rank_0_the_torques_and_the_limit():
    """The hip roll at its lower limit moving towards it at 30 rad/s: its limit row asks for
    more braking than the motors give, and with the feet held Eq. 9's velocity terms ask for
    more torque than they have even without it (so the tick is not saved by dropping the
    limits); rank 0 is infeasible, and the report names the limit and the torque rows that
    needed slack."""
    models = load_robot("active")
    spec = dataclasses.replace(models.spec, joint_limits_in_qp=True)
    controller = WalkingController(models.pin_model, spec)
    model = controller.model
    joint = "left_hip_roll"
    k = spec.actuated_joints.index(joint)
    q, v = model.nominal_q(), np.zeros(model.nv)
    controller.reset(q, v)
    q[model.q_index_actuated[k]] = model.joint_lower[k]
    v[model.v_index_actuated[k]] = -30.0
    out = controller.compute(0.25, q, v)
    assert not out.hid.solved and controller.qp_failures == 1
    assert controller.hid.joint_limits_dropped == 0
    failure = controller.last_qp_failure
    assert failure is controller.qp_failure_reports[0]
    assert failure.t_s == 0.25 and failure.level == "rank 0: inequalities"
    assert any(row.startswith(f"joint_limits: {joint} lower bound by ") for row in failure.rows)
    assert any(row.startswith("torque_limits: ") for row in failure.rows)
    assert joint in failure.joints and set(failure.joints) <= set(spec.actuated_joints)
    line = failure.line()
    assert line.startswith("t = 0.250 s, rank 0: inequalities: ") and joint in line
    assert failure.to_json()["joints"] == list(failure.joints)


def test_a_solved_tick_leaves_no_report():
    models = load_robot("active")
    controller = WalkingController(models.pin_model, models.spec)
    q, v = controller.model.nominal_q(), np.zeros(controller.model.nv)
    controller.reset(q, v)
    assert controller.compute(0.0, q, v).hid.solved
    assert controller.last_qp_failure is None and controller.qp_failure_reports == []
