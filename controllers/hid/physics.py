"""Rank 0 of the hierarchy: physical consistency (Eq. 9 and Eq. 11, torque limits, contact wrench).

Every constraint yields its affine map in x = [q'', lambda] with a fixed number of rows whatever
the contact state (rows of a swinging foot's contact become 0 = 0), so that each QP level keeps
its shapes from tick to tick.

Two ways in, one set of row functions (``equation_9``, ``_fill_stance``, ...): the task
builders (``floating_base_dynamics``, ``stance_contact``, ...) return checked task objects, one
call each; :class:`PhysicsLevels` keeps the two rank-0 levels as persistent buffers and has the
same row functions rewrite their values every tick. A test checks that they agree.

Joint-position limits (:mod:`controllers.hid.joint_limits`), where a robot has them, sit in
rank 0's inequality level beside the torque limits and the contact. On a hard landing near a
tight limit their damped bound can ask for more braking than the torques give; the HID then
solves that tick again on :meth:`PhysicsLevels.without_joint_limits` (rank 0 without them),
instead of failing the tick (:mod:`controllers.hid.inverse_dynamics`).
"""

from __future__ import annotations

import numpy as np

from dcm_stepping.controllers.hid.contact_wrench_cone import (
    CONE_ROWS,
    cone_rows,
    cone_view,
    fill_cones,
)
from dcm_stepping.controllers.hid.joint_limits import (
    fill_joint_limit_bounds,
    fill_joint_limit_rows,
    joint_position_limits,
)
from dcm_stepping.controllers.hid.rank0_nullspace import EquationPattern, NullSpaceStart
from dcm_stepping.controllers.hid.references import TaskGains, TaskReferences
from dcm_stepping.controllers.hid.whole_body import WRENCH_SIZE, WholeBodyModel, WholeBodyTerms
from dcm_stepping.controllers.qp.problem import EqualityTask, InequalityTask, Level
from dcm_stepping.robots.spec import SIDES


def dynamics_rows(model: WholeBodyModel, terms: WholeBodyTerms, rows: np.ndarray):
    """Rows of Eq. 9 as (A, b) with A x = M q'' - Jc^T lambda and b = -N: A x - b = S^T tau.

    The wrench columns carry the scale of x's wrench entries (`WholeBodyModel.wrench_scale`).
    """
    a = np.zeros((len(rows), model.n_variables))
    b = np.zeros(len(rows))
    _fill_dynamics(a, b, rows, equation_9(model, terms))
    return a, b


def equation_9(model: WholeBodyModel, terms: WholeBodyTerms, out=None):
    """Eq. 9 for every joint as (A, b), A x = M q'' - Jc^T lambda, b = -N; the wrench columns
    in x's wrench units. `out`: the (A, b) to write into."""
    nv = model.nv
    a, b = out if out is not None else (np.zeros((nv, model.n_variables)), np.zeros(nv))
    a[:, :nv] = terms.mass_matrix
    np.multiply(terms.contact_jacobian.T, -model.wrench_scale, out=a[:, nv:])
    np.negative(terms.nonlinear_effects, out=b)
    return a, b


def _fill_dynamics(a, b, rows, eq9) -> None:
    """Rows `rows` of Eq. 9 (`equation_9`'s (A, b)) into a and b."""
    eq9[0].take(rows, axis=0, out=a, mode="clip")
    eq9[1].take(rows, out=b, mode="clip")


def _fill_passive(a, b, model, terms, eq9) -> None:
    rows = model.v_index_passive
    _fill_dynamics(a, b, rows, eq9)
    b -= model.passive_damping * terms.v[rows]


def _fill_stance(a, b, model, terms, refs, gains, clear_swing: bool = True) -> None:
    """Eq. 11 rows of the stance soles; those of a sole that is not in stance are 0 = 0
    (written only with `clear_swing`, as are the constant entries of a point foot's rows: they
    stay so while the contact state does).

    A point foot in stance: Eq. 11 on the contact point's linear acceleration only (the foot
    may roll about it), and its wrench's moment held at zero (a point transmits no moment), so
    each foot keeps its 6 rows."""
    nv = model.nv
    for k, side in enumerate(SIDES):
        r = slice(6 * k, 6 * k + 6)
        if side in refs.stance_sides and model.point_contact[side]:
            foot = terms.feet[side]
            if clear_swing:  # the moment rows (and the zeros) stay while the contact state does
                a[r] = 0.0
                moments = model.wrench_slice(side)
                rows = np.arange(6 * k + 3, 6 * k + 6)
                a[rows, np.arange(moments.start + 3, moments.stop)] = 1.0
                b[r] = 0.0
            a[6 * k : 6 * k + 3, :nv] = foot.jacobian[:3]
            b[6 * k : 6 * k + 3] = (
                -foot.drift[:3] - gains.stance_damping * foot.twist_sole_world[:3]
            )
        elif side in refs.stance_sides:
            foot = terms.feet[side]
            a[r, :nv] = foot.jacobian
            if gains.stance_damping:
                b[r] = -foot.drift - gains.stance_damping * foot.twist_sole_world
            else:
                np.negative(foot.drift, out=b[r])
        elif clear_swing:
            a[r] = 0.0
            b[r] = 0.0


def _fill_unloaded(a, b, model, refs) -> None:
    eye = np.eye(WRENCH_SIZE)
    for k, side in enumerate(SIDES):
        r = slice(WRENCH_SIZE * k, WRENCH_SIZE * (k + 1))
        a[r, model.wrench_slice(side)] = 0.0 if side in refs.stance_sides else eye
    b[:] = 0.0


def _fill_torque_limits(c, lo, hi, model, eq9) -> None:
    _fill_dynamics(c, lo, model.v_index_actuated, eq9)
    np.add(lo, model.torque_limits, out=hi)
    lo -= model.torque_limits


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
    _fill_passive(a, b, model, terms, equation_9(model, terms))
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
    _fill_torque_limits(c, lo, hi, model, equation_9(model, terms))
    return InequalityTask("torque_limits", c, lo, hi)


def contact_wrench_cones(
    model: WholeBodyModel, terms: WholeBodyTerms, gains: TaskGains
) -> InequalityTask:
    """Unilateral contact, friction pyramid and CoP inside each sole, on the wrench rotated
    into the sole frame (a yawed or tilted foot is handled; a swinging foot's is zero)."""
    rows = CONE_ROWS * len(SIDES)
    c = np.zeros((rows, model.n_variables))
    fill_cones(cone_view(c, model.nv), terms, cone_rows(model, gains))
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
    inequalities = [torque_limits(model, terms), contact_wrench_cones(model, terms, gains)]
    if model.joint_limits:
        inequalities.append(joint_position_limits(model, terms))
    return (
        Level(equalities=tuple(t for t in equalities if t is not None)),
        Level(inequalities=tuple(inequalities)),
    )


class PhysicsLevels:
    """The two levels of :func:`physics_levels` as persistent buffers, refilled every tick.

    Same tasks, same rows, same order; the shapes and weights are checked once here, the values
    by the cascade at each solve. :meth:`update` returns the two levels (valid until the next
    update) and keeps the torque rows for the torques of Eq. 9; :meth:`null_space_start` gives
    the first level's solution and null space from its known structure
    (:mod:`controllers.hid.rank0_nullspace`), so that the cascade need not solve it.
    """

    def __init__(self, model: WholeBodyModel, gains: TaskGains) -> None:
        self.model = model
        self.gains = gains
        n, nv, n_passive = model.n_variables, model.nv, len(model.v_index_passive)
        equalities = [("floating_base_dynamics", 6, 1.0)]
        if n_passive:
            equalities.append(("passive_joint_torque", n_passive, 1.0))
        equalities += [("stance_contact", 12, 1.0), ("swing_foot_unloaded", 2 * WRENCH_SIZE, 1.0)]
        n_act = len(model.v_index_actuated)
        inequalities = [("torque_limits", n_act, 1.0), ("contact_wrench_cones", 22, 1.0)]
        if model.joint_limits:
            inequalities.append(("joint_limits", n_act, 1.0))
        self.equations, self.inequalities = Level.group_from_buffers(
            n, [(equalities,), ((), inequalities)]
        )
        self._cone_rows = cone_rows(model, gains)
        if model.joint_limits:
            fill_joint_limit_rows(self.inequalities.task("joint_limits").C, model)
        cones = self.inequalities.task("contact_wrench_cones")
        cones.upper[:] = 0.0  # lower stays -inf
        self._cones = cone_view(cones.C, nv)
        self._rotations_t = np.empty((len(SIDES), 1, 3, 3))
        self._base_rows = np.arange(6)
        self._equation_9 = (np.zeros((nv, n)), np.zeros(nv))  # Eq. 9 for every joint
        self._stance: tuple[str, ...] | None = None
        first_stance = 6 + n_passive
        self._patterns = {
            stance: EquationPattern(
                np.concatenate(
                    [np.arange(first_stance)]
                    + [first_stance + 6 * SIDES.index(s) + np.arange(6) for s in stance]
                ),
                np.concatenate(
                    [np.arange(nv)]
                    + [nv + WRENCH_SIZE * SIDES.index(s) + np.arange(WRENCH_SIZE) for s in stance]
                ),
                n,
            )
            for stance in (("left",), ("right",), ("left", "right"), ("right", "left"))
        }

    def update(self, terms: WholeBodyTerms, refs: TaskReferences) -> tuple[Level, Level]:
        """Rewrite both levels' rows for this tick with the row functions above."""
        model, gains = self.model, self.gains
        eq9 = equation_9(model, terms, self._equation_9)
        eq = self.equations
        base = eq.equalities[0]
        _fill_dynamics(base.A, base.b, self._base_rows, eq9)
        if len(model.v_index_passive):
            passive = eq.equalities[1]
            _fill_passive(passive.A, passive.b, model, terms, eq9)
        stance, unloaded = eq.equalities[-2], eq.equalities[-1]
        # only a contact switch changes the unloaded sole's rows and the zero contact rows of
        # a sole that is not in stance
        switched = refs.stance_sides != self._stance
        _fill_stance(stance.A, stance.b, model, terms, refs, gains, clear_swing=switched)
        if switched:
            _fill_unloaded(unloaded.A, unloaded.b, model, refs)
            self._stance = refs.stance_sides
        limits = self.inequalities.inequalities[0]
        _fill_torque_limits(limits.C, limits.lower, limits.upper, model, eq9)
        if model.joint_limits:
            joints = self.inequalities.inequalities[2]
            fill_joint_limit_bounds(joints.lower, joints.upper, model, terms)
        fill_cones(self._cones, terms, self._cone_rows, self._rotations_t)
        return self.equations, self.inequalities

    def without_joint_limits(self) -> Level:
        """Rank 0's inequality level as last updated, without the joint limits (a copy)."""
        torques, cones = self.inequalities.inequalities[:2]
        return Level(inequalities=(torques, cones))

    def null_space_start(self) -> NullSpaceStart | None:
        """x0 and Z of the first level as last updated (None: let the cascade solve it)."""
        A, b = self.equations.stacked[:2]
        return self._patterns[self._stance].eliminate(A, b)

    def torques(self, x: np.ndarray, terms: WholeBodyTerms) -> np.ndarray:
        """tau = M_a q'' + N_a - Jc_a^T lambda (Eq. 9, actuated rows) for the last update."""
        limits = self.inequalities.inequalities[0]
        return limits.C.dot(x) - limits.lower - self.model.torque_limits
