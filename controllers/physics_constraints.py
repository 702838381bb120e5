"""Rank 0 of the hierarchy: physical consistency (Eq. 9 and Eq. 11, torque limits, friction).

Every constraint yields its affine map in x = [q'', lambda] with a fixed number of rows whatever
the contact state (rows of a swinging foot's contact become 0 = 0), so that each QP level keeps
its sparsity pattern from tick to tick.
"""

from __future__ import annotations

import numpy as np

from controllers.qp_cascade import EqualityTask, InequalityTask, Level
from controllers.references import TaskGains, TaskReferences
from controllers.whole_body import CORNERS_PER_FOOT, WholeBodyModel, WholeBodyTerms
from robots.spec import SIDES


def dynamics_rows(model: WholeBodyModel, terms: WholeBodyTerms, rows: np.ndarray):
    """Rows of Eq. 9 as (A, b) with A x = M q'' - Jc^T lambda and b = -N: A x - b = S^T tau.

    The force columns carry the scale of x's force entries (`WholeBodyModel.force_scale_n`).
    """
    jc_t = terms.contact_jacobian[:, rows].T * model.force_scale_n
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
    """A foot that is not in contact carries no contact force (lambda of its corners = 0)."""
    n_foot = 3 * CORNERS_PER_FOOT
    a = np.zeros((2 * n_foot, model.n_variables))
    for k, side in enumerate(SIDES):
        if side not in refs.stance_sides:
            columns = model.force_slice(side)
            a[n_foot * k : n_foot * (k + 1), columns] = np.eye(n_foot)
    return EqualityTask("swing_foot_unloaded", a, np.zeros(2 * n_foot))


def torque_limits(model: WholeBodyModel, terms: WholeBodyTerms) -> InequalityTask:
    """Implements the actuated rows of Eq. 9 with |tau| <= tau_max."""
    a, b = dynamics_rows(model, terms, model.v_index_actuated)
    return InequalityTask("torque_limits", a, b - model.torque_limits, b + model.torque_limits)


def friction_pyramids(model: WholeBodyModel, gains: TaskGains) -> InequalityTask:
    """Unilateral corner forces inside linearised friction cones: fz >= 0, |fx|, |fy| <= mu fz.

    With every corner force unilateral, the CoP stays inside the support polygon (Sec. IV-C).
    """
    mu = gains.friction_coefficient
    n_corners = CORNERS_PER_FOOT * len(SIDES)
    pyramid = np.array(
        [[0, 0, 1], [1, 0, -mu], [-1, 0, -mu], [0, 1, -mu], [0, -1, -mu]], dtype=float
    )
    c = np.zeros((5 * n_corners, model.n_variables))
    for k in range(n_corners):
        c[5 * k : 5 * k + 5, model.nv + 3 * k : model.nv + 3 * k + 3] = pyramid
    lower = np.tile([0.0, -np.inf, -np.inf, -np.inf, -np.inf], n_corners)
    upper = np.tile([np.inf, 0.0, 0.0, 0.0, 0.0], n_corners)
    return InequalityTask("friction_pyramids", c, lower, upper)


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
        Level(inequalities=(torque_limits(model, terms), friction_pyramids(model, gains))),
    )
