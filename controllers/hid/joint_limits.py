"""Joint-position limits in rank 0 (Sec. IV's physical consistency, beside Eq. 9's torque limits).

Each actuated joint's acceleration is bounded so that its position approaches a limit like a
critically damped second-order system and never overshoots it by much:

    Kp (q_min - q) - Kd min(q', 0) <= q'' <= Kp (q_max - q) - Kd max(q', 0)

with Kp = 400 /s^2 and Kd = 40 /s (20 rad/s), each bound only within 0.1 rad of its limit and
damped only for motion towards it: a joint closing on its limit is braked before it gets there; one
past it is pushed back. Bounds everywhere, damped both ways, would ask for more braking than the
torque limits give after hard landings (joint velocities of several rad/s far from any limit) and
make rank 0 infeasible. Even so, a hard landing near a tight limit can ask for more braking
than the torques give: such a tick is solved without the limits (they are rank 0's soft part,
:mod:`controllers.hid.inverse_dynamics`), and where the range is so short that the two damped
bounds cross, the bound of the limit the joint moves towards wins. The rows are q'' of the
actuated joints, the same every tick; only the bounds change. Whether a robot uses them:
`RobotSpec.joint_limits_in_qp` (the model's limits).
"""

from __future__ import annotations

import numpy as np

from dcm_stepping.controllers.hid.whole_body import WholeBodyModel, WholeBodyTerms
from dcm_stepping.controllers.qp.problem import InequalityTask

JOINT_LIMIT_KP = 400.0
JOINT_LIMIT_KD = 40.0
JOINT_LIMIT_ACTIVE_RAD = 0.1  # a bound exists only this close to its limit


def fill_joint_limit_rows(c, model) -> None:
    """The rows of the joint-limit bounds: q'' of each actuated joint (the same every tick)."""
    c[np.arange(len(model.v_index_actuated)), model.v_index_actuated] = 1.0


def fill_joint_limit_bounds(lo, hi, model, terms) -> None:
    """The bounds of the module docstring for this tick, written into lo and hi."""
    rows = model.v_index_actuated
    q = terms.q.take(rows + 1)  # q has the quaternion: joint k at 7 + k, its velocity at 6 + k
    v = terms.v.take(rows)
    to_lower, to_upper = q - model.joint_lower, model.joint_upper - q
    lo[:] = -np.inf
    hi[:] = np.inf
    near = to_lower < JOINT_LIMIT_ACTIVE_RAD
    lo[near] = -JOINT_LIMIT_KP * to_lower[near] - JOINT_LIMIT_KD * np.minimum(v[near], 0.0)
    near = to_upper < JOINT_LIMIT_ACTIVE_RAD
    hi[near] = JOINT_LIMIT_KP * to_upper[near] - JOINT_LIMIT_KD * np.maximum(v[near], 0.0)
    # the bounds cross where the range is shorter than Kd |q'| / Kp: the limit it moves to wins
    crossed = lo > hi
    if crossed.any():
        towards_upper = crossed & (v > 0.0)
        lo[towards_upper] = hi[towards_upper]
        towards_lower = crossed & ~(v > 0.0)
        hi[towards_lower] = lo[towards_lower]


def joint_position_limits(model: WholeBodyModel, terms: WholeBodyTerms) -> InequalityTask:
    """Joint-position limits of the actuated joints as velocity-damped bounds on q''."""
    rows = len(model.v_index_actuated)
    c, lo, hi = np.zeros((rows, model.n_variables)), np.zeros(rows), np.zeros(rows)
    fill_joint_limit_rows(c, model)
    fill_joint_limit_bounds(lo, hi, model, terms)
    return InequalityTask("joint_limits", c, lo, hi)
