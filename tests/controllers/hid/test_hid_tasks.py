"""The HID's tasks and rank-0 rows against finite differences and Pinocchio's own algorithms."""

import numpy as np
import pinocchio as pin
import pytest

from dcm_stepping.controllers.hid.hierarchy import get_preset
from dcm_stepping.controllers.hid.inverse_dynamics import HierarchicalInverseDynamics
from dcm_stepping.controllers.hid.physics import dynamics_rows, physics_levels
from dcm_stepping.controllers.hid.rank0_nullspace import EquationPattern
from dcm_stepping.controllers.hid.references import TaskGains, TaskReferences
from dcm_stepping.controllers.hid.tasks import ComTask, SwingFootTask
from dcm_stepping.controllers.hid.whole_body import WholeBodyModel
from dcm_stepping.controllers.qp.problem import EqualityTask, Level
from dcm_stepping.robots.model import load_robot

EPS = 1e-6


@pytest.fixture(scope="module", params=["active", "passive"])
def model(request):
    models = load_robot(request.param)
    return WholeBodyModel(models.pin_model, models.spec)


def _random_state(model, seed):
    rng = np.random.default_rng(seed)
    q = model.nominal_q()
    q[7:] += rng.uniform(-0.2, 0.2, len(q) - 7)
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(*rng.uniform(-0.2, 0.2, 3))).coeffs()
    v = rng.uniform(-1, 1, model.nv)
    return q, v


def _finite_difference(model, f, q, v):
    """d/dt f(q (+) t v) at t = 0, central differences."""
    plus = f(pin.integrate(model.model, q, EPS * v))
    minus = f(pin.integrate(model.model, q, -EPS * v))
    return (plus - minus) / (2 * EPS)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jacobians_match_finite_differences(model, seed):
    q, v = _random_state(model, seed)
    terms = model.compute(q, v)
    data = model.model.createData()

    def com(qq):
        return pin.centerOfMass(model.model, data, qq)

    np.testing.assert_allclose(
        terms.com_jacobian @ v, _finite_difference(model, com, q, v), atol=1e-6
    )
    for side, frame_id in model.sole_frame_ids.items():

        def sole(qq, frame_id=frame_id):
            pin.framesForwardKinematics(model.model, data, qq)
            return pd_copy(data.oMf[frame_id])

        foot = terms.feet[side]
        plus = sole(pin.integrate(model.model, q, EPS * v))
        minus = sole(pin.integrate(model.model, q, -EPS * v))
        lin = (plus.translation - minus.translation) / (2 * EPS)
        ang = pin.log3(plus.rotation @ minus.rotation.T) / (2 * EPS)
        np.testing.assert_allclose(foot.jacobian @ v, np.concatenate([lin, ang]), atol=1e-6)
        np.testing.assert_allclose(foot.twist_sole_world, foot.jacobian @ v, atol=1e-10)


@pytest.mark.parametrize("seed", [3, 4])
def test_drift_terms_match_finite_differences(model, seed):
    """J' q' is the time derivative of J(q) q' along q(t) = q (+) t q' (q' held)."""
    q, v = _random_state(model, seed)
    terms = model.compute(q, v)
    plus = model.compute(pin.integrate(model.model, q, EPS * v), v)
    minus = model.compute(pin.integrate(model.model, q, -EPS * v), v)
    com_drift = (plus.com_jacobian @ v - minus.com_jacobian @ v) / (2 * EPS)
    np.testing.assert_allclose(terms.com_drift, com_drift, atol=1e-5)
    for side in ("left", "right"):
        d = (plus.feet[side].jacobian @ v - minus.feet[side].jacobian @ v) / (2 * EPS)
        # classical acceleration: the linear part includes omega x v of the moving frame origin
        np.testing.assert_allclose(terms.feet[side].drift, d, atol=1e-5)


def test_dynamics_rows_are_equation_9(model):
    """A x - b = S^T tau for x = [q'', lambda / scale], with tau from Pinocchio's RNEA."""
    q, v = _random_state(model, 5)
    terms = model.compute(q, v)
    rng = np.random.default_rng(5)
    qdd = rng.normal(size=model.nv)
    forces = rng.normal(size=model.n_forces) * 100.0
    generalized = pin.rnea(model.model, model.model.createData(), q, v, qdd)
    generalized -= terms.contact_jacobian.T @ forces
    x = np.concatenate([qdd, forces / model.wrench_scale])
    rows = np.arange(model.nv)
    a, b = dynamics_rows(model, terms, rows)
    np.testing.assert_allclose(a @ x - b, generalized, rtol=1e-9, atol=1e-8)


def test_com_and_swing_tasks_realise_their_references(model):
    """A q'' solving a task exactly produces the task-space acceleration it asked for."""
    q, v = _random_state(model, 6)
    terms = model.compute(q, v)
    omega = np.sqrt(9.81 / model.spec.com_height_m)
    refs = TaskReferences(
        ("left",),
        np.array([0.02, 0.05]),
        model.spec.com_height_m,
        omega,
        np.zeros(12),
        p_swing_world=np.array([0.1, -0.1, 0.05]),
        v_swing_world=np.zeros(3),
        a_swing_world=np.array([0.0, 0.0, 1.0]),
    )
    gains = TaskGains()
    com = ComTask().compute(model, terms, refs, gains)
    swing = SwingFootTask().compute(model, terms, refs, gains)
    stacked_a = np.vstack([com.A[:, : model.nv], swing.A[:, : model.nv]])
    stacked_b = np.concatenate([com.b, swing.b])
    qdd = np.linalg.lstsq(stacked_a, stacked_b, rcond=None)[0]
    data = model.model.createData()
    pin.forwardKinematics(model.model, data, q, v, qdd)
    pin.centerOfMass(model.model, data, q, v, qdd)
    expected_horizontal = omega**2 * (terms.p_com_world[:2] - refs.cop_desired_world)
    np.testing.assert_allclose(data.acom[0][:2], expected_horizontal, atol=1e-8)
    pin.updateFramePlacements(model.model, data)
    # Eq. 10 on the sole (active ankles) or on the ankle above a dangling foot (passive ankles)
    if model.spec.has_ankle_torque:
        frame, p_desired = model.sole_frame_ids["right"], refs.p_swing_world
    else:
        frame = model.model.getFrameId("right_foot")  # the foot body's origin: the ankle
        lift = model.spec.feet[0].ankle_height_m
        p_desired = refs.p_swing_world + np.array([0.0, 0.0, lift])
    a_point = pin.getFrameClassicalAcceleration(
        model.model, data, frame, pin.LOCAL_WORLD_ALIGNED
    ).linear
    v_point = pin.getFrameVelocity(model.model, data, frame, pin.LOCAL_WORLD_ALIGNED).linear
    p_point = data.oMf[frame].translation
    expected = (
        refs.a_swing_world
        + gains.swing_kd * (refs.v_swing_world - v_point)
        + gains.swing_kp * (p_desired - p_point)
    )
    np.testing.assert_allclose(a_point, expected, atol=1e-8)


def test_standing_solution_is_physical(model):
    """At rest in double support the HID returns torques that hold the robot (Eq. 9) and
    unilateral contact wrenches carrying its weight, with the CoP inside each sole."""
    q = model.nominal_q()
    v = np.zeros(model.nv)
    terms = model.compute(q, v)
    hid = HierarchicalInverseDynamics(
        model, get_preset(model.spec.default_hierarchy).with_task_at("com", 1)
    )
    omega = np.sqrt(9.81 / model.spec.com_height_m)
    refs = TaskReferences(
        ("left", "right"), terms.p_com_world[:2], model.spec.com_height_m, omega, q[7:]
    )
    result = hid.solve(terms, refs)
    assert result.solved, result.status
    wrenches = result.contact_wrenches
    assert np.sum(wrenches[:, 2]) == pytest.approx(model.spec.mass_kg * 9.81, rel=1e-4)
    assert np.all(wrenches[:, 2] > 0.3 * model.spec.mass_kg * 9.81)
    cop_sole = np.column_stack([-wrenches[:, 4], wrenches[:, 3]]) / wrenches[:, 2:3]
    assert np.all(np.abs(cop_sole) <= [0.1 + 1e-6, 0.05 + 1e-6])
    assert np.all(np.abs(result.tau) <= model.torque_limits + 1e-9)
    assert np.max(np.abs(result.qdd)) < 1e-3  # at rest, to the solver's tolerance


def pd_copy(placement):
    return pin.SE3(placement.rotation.copy(), placement.translation.copy())


@pytest.mark.parametrize("stance", [("left",), ("left", "right")])
def test_built_problem_equals_the_plain_levels(model, stance):
    """`build` (the levels the cascade solves, refilled in place) equals levels made afresh:
    rank 0 from the plain constraint functions (an independent writing of the same rows), each
    rank from its tasks' fresh rows and weights; tick after tick, across a contact switch
    (no row of a previous tick left behind)."""
    hid = HierarchicalInverseDynamics(model, get_preset(model.spec.default_hierarchy))
    omega = np.sqrt(9.81 / model.spec.com_height_m)
    for seed, sides in ((7, stance), (8, ("right",)), (9, stance)):
        q, v = _random_state(model, seed)
        terms = model.compute(q, v)
        refs = TaskReferences(
            sides,
            np.array([0.01, -0.02]),
            model.spec.com_height_m,
            omega,
            q[7:] + 0.05,
            p_swing_world=np.array([0.1, 0.1, 0.05]),
            v_swing_world=np.array([0.1, 0.0, 0.2]),
            a_swing_world=np.array([0.0, 0.0, 1.0]),
        )
        reference = [*physics_levels(model, terms, refs, hid.gains)]
        for level in hid.hierarchy.ranks:
            tasks = []
            for entry in level:
                rows = entry.task.compute(model, terms, refs, hid.gains)
                tasks.append(EqualityTask(entry.name, rows.A, rows.b, entry.weight))
            reference.append(Level(equalities=tuple(tasks)))
        reference.append(hid._regularization)
        fast = hid.build(terms, refs).levels
        assert len(fast) == len(reference)
        for k, (a, b) in enumerate(zip(fast, reference, strict=True)):
            assert [t.name for t in a.equalities] == [t.name for t in b.equalities], k
            assert [t.name for t in a.inequalities] == [t.name for t in b.inequalities], k
            for x, y in zip(a.stacked, b.stacked, strict=True):
                np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12, err_msg=f"level {k}")
        result = hid.solve(terms, refs)
        x = result.cascade.x
        a, b = dynamics_rows(model, terms, model.v_index_actuated)
        expected_tau = np.clip(a @ x - b, -model.torque_limits, model.torque_limits)
        np.testing.assert_allclose(result.tau, expected_tau, rtol=1e-10, atol=1e-9)


def test_persistent_level_refuses_nan_with_the_task_name(model):
    hid = HierarchicalInverseDynamics(model, get_preset(model.spec.default_hierarchy))
    q, v = _random_state(model, 10)
    terms = model.compute(q, v)
    omega = np.sqrt(9.81 / model.spec.com_height_m)
    refs = TaskReferences(
        ("left", "right"), np.array([np.nan, 0.0]), model.spec.com_height_m, omega, q[7:]
    )
    hid.hierarchy = hid.hierarchy.with_task_at("com", 1)
    with pytest.raises(ValueError, match=r"level 2: task 'com'.*NaN"):
        hid.solve(terms, refs)


@pytest.mark.parametrize("sides", [("left",), ("right",), ("left", "right")])
def test_eliminated_rank0_equations_give_the_generic_solution(model, sides):
    """Rank 0's equations solved from their structure (controllers.hid.rank0_nullspace) start the
    cascade where its own rank-revealing QR would, and the torques agree."""
    fast = HierarchicalInverseDynamics(model, get_preset(model.spec.default_hierarchy))
    generic = HierarchicalInverseDynamics(model, get_preset(model.spec.default_hierarchy))
    generic.eliminate_rank0_equations = False
    omega = np.sqrt(9.81 / model.spec.com_height_m)
    for seed in (11, 12, 13):
        q, v = _random_state(model, seed)
        terms = model.compute(q, v)
        refs = TaskReferences(
            sides,
            terms.p_com_world[:2] + 0.01,
            model.spec.com_height_m,
            omega,
            q[7:],
            p_swing_world=np.array([0.1, 0.1, 0.05]),
            v_swing_world=np.zeros(3),
            a_swing_world=np.zeros(3),
        )
        a, b = fast.solve(terms, refs), generic.solve(terms, refs)
        assert a.cascade.levels[0].method == "eliminated"
        assert b.cascade.levels[0].method == "textbook"  # the cascade's own level
        assert a.cascade.levels[0].rank_consumed == b.cascade.levels[0].rank_consumed
        assert a.cascade.levels[0].equality_residual_norm < 1e-8
        # the cascade's own level trades eps ||z||^2 (1e-9) against its residual: rank 0's
        # equations met to 1e-5, its point a little apart from the eliminated one
        assert b.cascade.levels[0].equality_residual_norm < 1e-5
        # rank 0 holds at the end, but for the same trade against the inequalities' slack on
        # rows that barely move in z (measured: 0.019 N on a cone row of one random state)
        assert a.cascade.levels[1].inequality_slack_norm < 0.03
        if b.cascade.levels[1].inequality_slack_norm < 1e-5:
            # the same torques but for that start's bias (measured: at most 3e-3 N m); on a
            # random state of the passive robot rank 0 can be feasible only barely, and the
            # bias then leaves it some slack, which changes what rank 1 may do
            np.testing.assert_allclose(a.tau, b.tau, rtol=1e-4, atol=1e-2)


def test_equation_pattern_null_space_and_refusal():
    rng = np.random.default_rng(3)
    n = 9
    A = np.zeros((5, n))
    A[:4, :7] = rng.standard_normal((4, 7))  # rows 0-3 on columns 0-6
    A[4, 8] = 1.0  # column 8 fixed to 0 (like a swinging sole's wrench)
    b = np.concatenate([rng.standard_normal(4), [0.0]])
    pattern = EquationPattern(np.arange(4), np.arange(7), n)
    start = pattern.eliminate(A, b)
    assert start is not None and start.Z.shape == (n, 3)
    np.testing.assert_allclose(A @ start.x, b, atol=1e-12)
    np.testing.assert_allclose(A @ start.Z, 0.0, atol=1e-12)
    np.testing.assert_allclose(start.Z.T @ start.Z, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(start.x, np.linalg.pinv(A) @ b, atol=1e-12)  # min norm
    A[3, :7] = A[2, :7]  # dependent rows: no shortcut, the cascade's own QR decides
    assert pattern.eliminate(A, b) is None


def test_the_cop_margin_bounds_the_wrench_cone_and_the_projected_cop(model):
    # a CoP half a margin inside the sole's edge is refused by the cone rows and moved inside
    # the same rectangle by Eq. 13's projection: the ball shown is a CoP the QP may apply
    from dataclasses import replace

    from dcm_stepping.controllers.hid.contact_wrench_cone import (
        contact_wrench_rows,
        cop_half_sizes_m,
    )
    from dcm_stepping.controllers.planning.dcm_control import RectangleSupport, project_cop

    spec = replace(model.spec, cop_margin_m=0.01)
    foot = spec.feet[0]
    length, width = cop_half_sizes_m(spec)
    assert length == pytest.approx(foot.half_length_m - spec.cop_margin_m)
    g = contact_wrench_rows(foot.half_length_m, foot.half_width_m, 0.7, (length, width))
    fz = 100.0
    for x, y in ((length, 0.0), (0.0, -width)):  # on the rectangle's edge: allowed
        assert np.all(g @ np.array([0.0, 0.0, fz, y * fz, -x * fz, 0.0]) <= 1e-9)
    x_out = foot.half_length_m - 0.5 * spec.cop_margin_m  # inside the sole, outside its margin
    assert np.max(g @ np.array([0.0, 0.0, fz, 0.0, -x_out * fz, 0.0])) > 0.0
    shown = project_cop([x_out, 0.0], RectangleSupport(np.zeros(2), length, width))
    assert shown.cop_world[0] == pytest.approx(length)
