"""Joint-position limits in rank 0 (Sec. IV's physical consistency, beside Eq. 9's torque limits).

Each actuated joint's acceleration is bounded so that its position approaches a limit like a
critically damped second-order system and never overshoots it by much:

    Kp (q_min - q) - Kd q' <= q'' <= Kp (q_max - q) - Kd q'

with Kp = 400 /s^2 and Kd = 40 /s (20 rad/s). Far from a limit the bound is loose (0.5 rad
away at rest: 200 rad/s^2 of room); a joint closing on it is braked before it gets there; one
past it is pushed back. The rows are q'' of the actuated joints, the same every tick; only the
bounds change. Whether a robot uses them: `RobotSpec.joint_limits_in_qp` (the model's limits).
"""

from __future__ import annotations

import numpy as np

from controllers.qp_tasks import InequalityTask
from controllers.whole_body import WholeBodyModel, WholeBodyTerms

JOINT_LIMIT_KP = 400.0
JOINT_LIMIT_KD = 40.0


def fill_joint_limit_rows(c, model) -> None:
    """The rows of the joint-limit bounds: q'' of each actuated joint (the same every tick)."""
    c[np.arange(len(model.v_index_actuated)), model.v_index_actuated] = 1.0


def fill_joint_limit_bounds(lo, hi, model, terms) -> None:
    """The bounds of the module docstring for this tick, written into lo and hi."""
    rows = model.v_index_actuated
    q = terms.q.take(rows + 1)  # q has the quaternion: joint k at 7 + k, its velocity at 6 + k
    v = terms.v.take(rows)
    np.subtract(model.joint_lower, q, out=lo)
    lo *= JOINT_LIMIT_KP
    lo -= JOINT_LIMIT_KD * v
    np.subtract(model.joint_upper, q, out=hi)
    hi *= JOINT_LIMIT_KP
    hi -= JOINT_LIMIT_KD * v


def joint_position_limits(model: WholeBodyModel, terms: WholeBodyTerms) -> InequalityTask:
    """Joint-position limits of the actuated joints as velocity-damped bounds on q''."""
    rows = len(model.v_index_actuated)
    c, lo, hi = np.zeros((rows, model.n_variables)), np.zeros(rows), np.zeros(rows)
    fill_joint_limit_rows(c, model)
    fill_joint_limit_bounds(lo, hi, model, terms)
    return InequalityTask("joint_limits", c, lo, hi)
