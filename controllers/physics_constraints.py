"""Rank 0 of the hierarchy: physical consistency (Eq. 9 and Eq. 11, torque limits, contact wrench).

Every constraint yields its affine map in x = [q'', lambda] with a fixed number of rows whatever
the contact state (rows of a swinging foot's contact become 0 = 0), so that each QP level keeps
its shapes from tick to tick.

Two ways in: the functions (``floating_base_dynamics``, ``stance_contact``, ...) build checked
task objects, one call each; :class:`PhysicsLevels` keeps the two rank-0 levels as persistent
buffers and rewrites only their values every tick (the controller's fast path). Both fill the
rows through the same ``_fill_*`` helpers, so they cannot disagree.
"""

from __future__ import annotations

import numpy as np

from controllers.qp_cascade import EqualityTask, InequalityTask, Level
from controllers.references import TaskGains, TaskReferences
from controllers.whole_body import WRENCH_SIZE, WholeBodyModel, WholeBodyTerms
from robots.spec import SIDES

CONE_ROWS = 11  # rows of `contact_wrench_rows` per foot


def dynamics_rows(model: WholeBodyModel, terms: WholeBodyTerms, rows: np.ndarray):
    """Rows of Eq. 9 as (A, b) with A x = M q'' - Jc^T lambda and b = -N: A x - b = S^T tau.

    The wrench columns carry the scale of x's wrench entries (`WholeBodyModel.wrench_scale`).
    """
    a = np.zeros((len(rows), model.n_variables))
    b = np.zeros(len(rows))
    _fill_dynamics(a, b, model, terms, rows, _scaled_contact_jacobian_t(model, terms))
    return a, b


def _scaled_contact_jacobian_t(model: WholeBodyModel, terms: WholeBodyTerms) -> np.ndarray:
    """Jc^T scaled by x's wrench units, (nv, 12): the wrench columns of Eq. 9."""
    return terms.contact_jacobian.T * model.wrench_scale


def _fill_dynamics(a, b, model, terms, rows, jc_t) -> None:
    nv = model.nv
    a[:, :nv] = terms.mass_matrix[rows]
    np.negative(jc_t[rows], out=a[:, nv:])
    np.negative(terms.nonlinear_effects[rows], out=b)


def _fill_passive(a, b, model, terms, jc_t) -> None:
    rows = model.v_index_passive
    _fill_dynamics(a, b, model, terms, rows, jc_t)
    b -= model.passive_damping * terms.v[rows]


def _fill_stance(a, b, model, terms, refs, gains) -> None:
    nv = model.nv
    for k, side in enumerate(SIDES):
        r = slice(6 * k, 6 * k + 6)
        if side in refs.stance_sides:
            foot = terms.feet[side]
            a[r, :nv] = foot.jacobian
            b[r] = -foot.drift - gains.stance_damping * foot.twist_sole_world
        else:
            a[r, :nv] = 0.0
            b[r] = 0.0


def _fill_unloaded(a, b, model, refs) -> None:
    eye = np.eye(WRENCH_SIZE)
    for k, side in enumerate(SIDES):
        r = slice(WRENCH_SIZE * k, WRENCH_SIZE * (k + 1))
        a[r, model.wrench_slice(side)] = 0.0 if side in refs.stance_sides else eye
    b[:] = 0.0


def _fill_torque_limits(c, lo, hi, model, terms, jc_t) -> None:
    _fill_dynamics(c, lo, model, terms, model.v_index_actuated, jc_t)
    np.add(lo, model.torque_limits, out=hi)
    lo -= model.torque_limits


def _cone_blocks(model: WholeBodyModel, gains: TaskGains) -> tuple[np.ndarray, ...]:
    """Force and moment parts of the wrench rows of one foot, columns scaled like x."""
    foot = model.spec.feet[0]
    g = contact_wrench_rows(foot.half_length_m, foot.half_width_m, gains.friction_coefficient)
    blocks = []
    for k in range(len(SIDES)):
        scale = model.wrench_scale[WRENCH_SIZE * k : WRENCH_SIZE * (k + 1)]
        blocks.append((g[:, :3], g[:, 3:], scale[:3], scale[3:]))
    return tuple(blocks)


def _fill_cones(c, model, terms, blocks) -> None:
    # G w_sole with w_sole = blockdiag(R^T, R^T) w_world, columns scaled like x's wrench.
    for k, side in enumerate(SIDES):
        r = terms.feet[side].rotation_world_sole
        g_f, g_m, s_f, s_m = blocks[k]
        rows = slice(CONE_ROWS * k, CONE_ROWS * (k + 1))
        start = model.nv + WRENCH_SIZE * k
        c[rows, start : start + 3] = (g_f @ r.T) * s_f
        c[rows, start + 3 : start + 6] = (g_m @ r.T) * s_m


def floating_base_dynamics(model: WholeBodyModel, terms: WholeBodyTerms) -> EqualityTask:
    """Implements the unactuated (floating-base) rows of Eq. 9: M q'' + N = Jc^T lambda."""
    a, b = dynamics_rows(model, terms, np.arange(6))
    return EqualityTask("floating_base_dynamics", a, b)


def passive_joint_torque(model: WholeBodyModel, terms: WholeBodyTerms) -> EqualityTask | None:
    """Implements Eq. 9 for joints without a motor: their only torque is the modelled damping."""
    rows = model.v_index_passive
    if len(rows) == 0:
        return None
    a, b = np.zeros((len(rows), model.n_variables)), np.zeros(len(rows))
    _fill_passive(a, b, model, terms, _scaled_contact_jacobian_t(model, terms))
    return EqualityTask("passive_joint_torque", a, b)


def stance_contact(
    model: WholeBodyModel, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> EqualityTask:
    """Implements Eq. 11: J_st q'' + J_st' q' = 0 for each stance sole (6 rows per foot)."""
    a, b = np.zeros((12, model.n_variables)), np.zeros(12)
    _fill_stance(a, b, model, terms, refs, gains)
    return EqualityTask("stance_contact", a, b)


def swing_foot_unloaded(model: WholeBodyModel, refs: TaskReferences) -> EqualityTask:
    """A foot that is not in contact carries no contact wrench."""
    a, b = np.zeros((2 * WRENCH_SIZE, model.n_variables)), np.zeros(2 * WRENCH_SIZE)
    _fill_unloaded(a, b, model, refs)
    return EqualityTask("swing_foot_unloaded", a, b)


def torque_limits(model: WholeBodyModel, terms: WholeBodyTerms) -> InequalityTask:
    """Implements the actuated rows of Eq. 9 with |tau| <= tau_max."""
    rows = len(model.v_index_actuated)
    c, lo, hi = np.zeros((rows, model.n_variables)), np.zeros(rows), np.zeros(rows)
    _fill_torque_limits(c, lo, hi, model, terms, _scaled_contact_jacobian_t(model, terms))
    return InequalityTask("torque_limits", c, lo, hi)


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
    rows = CONE_ROWS * len(SIDES)
    c = np.zeros((rows, model.n_variables))
    _fill_cones(c, model, terms, _cone_blocks(model, gains))
    return InequalityTask("contact_wrench_cones", c, np.full(rows, -np.inf), np.zeros(rows))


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


class PhysicsLevels:
    """The two levels of :func:`physics_levels` as persistent buffers, refilled every tick.

    Same tasks, same rows, same order; the shapes and weights are checked once here, the values
    by the cascade at each solve. :meth:`update` returns the two levels (valid until the next
    update) and keeps the scaled Jc^T and the torque rows for the torques of Eq. 9.
    """

    def __init__(self, model: WholeBodyModel, gains: TaskGains) -> None:
        self.model = model
        self.gains = gains
        n, n_passive = model.n_variables, len(model.v_index_passive)
        equalities = [("floating_base_dynamics", 6, 1.0)]
        if n_passive:
            equalities.append(("passive_joint_torque", n_passive, 1.0))
        equalities += [("stance_contact", 12, 1.0), ("swing_foot_unloaded", 2 * WRENCH_SIZE, 1.0)]
        self.equations = Level.from_buffers(n, equalities)
        n_act = len(model.v_index_actuated)
        self.inequalities = Level.from_buffers(
            n, inequalities=[("torque_limits", n_act, 1.0), ("contact_wrench_cones", 22, 1.0)]
        )
        self._cones = _cone_blocks(model, gains)
        cones = self.inequalities.task("contact_wrench_cones")
        cones.upper[:] = 0.0  # lower stays -inf
        self._stance: tuple[str, ...] | None = None

    def update(self, terms: WholeBodyTerms, refs: TaskReferences) -> tuple[Level, Level]:
        model, gains = self.model, self.gains
        jc_t = _scaled_contact_jacobian_t(model, terms)
        eq = self.equations
        base = eq.equalities[0]
        _fill_dynamics(base.A, base.b, model, terms, slice(0, 6), jc_t)
        if len(model.v_index_passive):
            passive = eq.equalities[1]
            _fill_passive(passive.A, passive.b, model, terms, jc_t)
        stance, unloaded = eq.equalities[-2], eq.equalities[-1]
        _fill_stance(stance.A, stance.b, model, terms, refs, gains)
        if refs.stance_sides != self._stance:  # only a contact switch changes these rows
            _fill_unloaded(unloaded.A, unloaded.b, model, refs)
            self._stance = refs.stance_sides
        limits, cones = self.inequalities.inequalities
        _fill_torque_limits(limits.C, limits.lower, limits.upper, model, terms, jc_t)
        _fill_cones(cones.C, model, terms, self._cones)
        return self.equations, self.inequalities

    def torques(self, x: np.ndarray, terms: WholeBodyTerms) -> np.ndarray:
        """tau = M_a q'' + N_a - Jc_a^T lambda (Eq. 9, actuated rows) for the last update."""
        limits = self.inequalities.inequalities[0]
        return limits.C @ x - limits.lower - self.model.torque_limits
