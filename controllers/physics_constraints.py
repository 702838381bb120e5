"""Rank 0 of the hierarchy: physical consistency (Eq. 9 and Eq. 11, torque limits, contact wrench).

Every constraint yields its affine map in x = [q'', lambda] with a fixed number of rows whatever
the contact state (rows of a swinging foot's contact become 0 = 0), so that each QP level keeps
its sparsity pattern from tick to tick.
"""

from __future__ import annotations

import numpy as np

from controllers.qp_cascade import EqualityTask, InequalityTask, Level
from controllers.references import TaskGains, TaskReferences
from controllers.whole_body import WRENCH_SIZE, WholeBodyModel, WholeBodyTerms
from robots.spec import SIDES


def dynamics_rows(model: WholeBodyModel, terms: WholeBodyTerms, rows: np.ndarray):
    """Rows of Eq. 9 as (A, b) with A x = M q'' - Jc^T lambda and b = -N: A x - b = S^T tau.

    The wrench columns carry the scale of x's wrench entries (`WholeBodyModel.wrench_scale`).
    """
    jc_t = terms.contact_jacobian[:, rows].T * model.wrench_scale
    a = np.hstack([terms.mass_matrix[rows], -jc_t])
    return a, -terms.nonlinear_effects[rows]


def floating_base_dynamics(model: WholeBodyModel, terms: WholeBodyTerms) -> EqualityTask:
    """Implements the unactuated (floating-base) rows of Eq. 9: M q'' + N = Jc^T lambda."""
    a, b = dynamics_rows(model, terms, np.arange(6))
    return EqualityTask("floating_base_dynamics", a, b)


def passive_joint_torque(model: WholeBodyModel, terms: WholeBodyTerms) -> EqualityTask | None:
    """Implements Eq. 9 for joints without a motor: their only torque is the modelled damping."""
    rows = model.v_index_passive
    if len(rows) == 0:
        return None
    a, b = dynamics_rows(model, terms, rows)
    return EqualityTask("passive_joint_torque", a, b - model.passive_damping * terms.v[rows])


def stance_contact(
    model: WholeBodyModel, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> EqualityTask:
    """Implements Eq. 11: J_st q'' + J_st' q' = 0 for each stance sole (6 rows per foot)."""
    a = np.zeros((12, model.n_variables))
    b = np.zeros(12)
    for k, side in enumerate(SIDES):
        if side in refs.stance_sides:
            foot = terms.feet[side]
            a[6 * k : 6 * k + 6, : model.nv] = foot.jacobian
            b[6 * k : 6 * k + 6] = -foot.drift - gains.stance_damping * foot.twist_sole_world
    return EqualityTask("stance_contact", a, b)


def swing_foot_unloaded(model: WholeBodyModel, refs: TaskReferences) -> EqualityTask:
    """A foot that is not in contact carries no contact wrench."""
    a = np.zeros((2 * WRENCH_SIZE, model.n_variables))
    for k, side in enumerate(SIDES):
        if side not in refs.stance_sides:
            a[WRENCH_SIZE * k : WRENCH_SIZE * (k + 1), model.wrench_slice(side)] = np.eye(
                WRENCH_SIZE
            )
    return EqualityTask("swing_foot_unloaded", a, np.zeros(2 * WRENCH_SIZE))


def torque_limits(model: WholeBodyModel, terms: WholeBodyTerms) -> InequalityTask:
    """Implements the actuated rows of Eq. 9 with |tau| <= tau_max."""
    a, b = dynamics_rows(model, terms, model.v_index_actuated)
    return InequalityTask("torque_limits", a, b - model.torque_limits, b + model.torque_limits)


def contact_wrench_rows(half_length_m: float, half_width_m: float, mu: float) -> np.ndarray:
    """Rows G with G w_sole <= 0 for a wrench w = [f, m] in the sole frame (Sec. IV-C):
    fz >= 0; |fx|, |fy| <= mu fz (friction pyramid); CoP inside the sole rectangle,
    |m_x| <= half_width fz and |m_y| <= half_length fz; |m_z| <= mu * half_width fz."""
    return np.array(
        [
            [0, 0, -1, 0, 0, 0],
            [1, 0, -mu, 0, 0, 0],
            [-1, 0, -mu, 0, 0, 0],
            [0, 1, -mu, 0, 0, 0],
            [0, -1, -mu, 0, 0, 0],
            [0, 0, -half_width_m, 1, 0, 0],
            [0, 0, -half_width_m, -1, 0, 0],
            [0, 0, -half_length_m, 0, 1, 0],
            [0, 0, -half_length_m, 0, -1, 0],
            [0, 0, -mu * half_width_m, 0, 0, 1],
            [0, 0, -mu * half_width_m, 0, 0, -1],
        ],
        dtype=float,
    )


def contact_wrench_cones(
    model: WholeBodyModel, terms: WholeBodyTerms, gains: TaskGains
) -> InequalityTask:
    """Unilateral contact, friction pyramid and CoP inside each sole, on the sole's wrench.

    The rows act on the wrench rotated into the sole frame, so a yawed or tilted foot is
    handled; a swinging foot's wrench is zero and meets them trivially.
    """
    foot = model.spec.feet[0]
    g = contact_wrench_rows(foot.half_length_m, foot.half_width_m, gains.friction_coefficient)
    rows = g.shape[0]
    c = np.zeros((rows * len(SIDES), model.n_variables))
    for k, side in enumerate(SIDES):
        r = terms.feet[side].rotation_world_sole
        to_sole = np.zeros((6, 6))
        to_sole[:3, :3] = r.T
        to_sole[3:, 3:] = r.T
        columns = model.wrench_slice(side)
        scale = model.wrench_scale[WRENCH_SIZE * k : WRENCH_SIZE * (k + 1)]
        c[rows * k : rows * (k + 1), columns] = g @ to_sole * scale
    upper = np.zeros(rows * len(SIDES))
    return InequalityTask("contact_wrench_cones", c, np.full_like(upper, -np.inf), upper)


def physics_levels(
    model: WholeBodyModel, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> tuple[Level, Level]:
    """Rank 0: everything the motion must obey, whatever the hierarchy below.

    It is solved as two cascade levels: first the equations (Eq. 9's unactuated rows, Eq. 11,
    unloaded swing foot), which always have an exact solution, then the inequalities (torque
    limits, friction) in their null space. Mixing both in one least-squares level lets OSQP
    trade a little of each against the other and converge slowly; in this order the equations
    hold exactly and only the inequalities can report infeasibility.
    """
    equalities = [
        floating_base_dynamics(model, terms),
        passive_joint_torque(model, terms),
        stance_contact(model, terms, refs, gains),
        swing_foot_unloaded(model, refs),
    ]
    return (
        Level(equalities=tuple(t for t in equalities if t is not None)),
        Level(
            inequalities=(torque_limits(model, terms), contact_wrench_cones(model, terms, gains))
        ),
    )
