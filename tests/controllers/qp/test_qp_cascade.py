"""Tests of the strict-priority QP cascade (the HID of Sec. IV, rank 0 = Eq. 9's constraints)."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
from qp_levels import (
    eq_level,
    infeasible_first_level,
    random_hierarchy,
    violation,
    weighted_residual,
)

from dcm_stepping.controllers.qp import (
    CascadeSettings,
    EqualityTask,
    InequalityTask,
    Level,
    QPCascade,
)
from dcm_stepping.controllers.qp.level import OsqpSettings

# --- equality hierarchies -------------------------------------------------------------------


@pytest.mark.parametrize("try_least_squares", [True, False])
@pytest.mark.parametrize("seed", range(5))
def test_conflicting_equalities_follow_priority_like_the_reference(
    seed, try_least_squares, reference_cascade
):
    rng = np.random.default_rng(seed)
    n = 8
    A0, A1, A2 = (rng.standard_normal((m, n)) for m in (3, 4, 5))
    A1[0] = A0[0]  # a row of level 1 fights level 0 ...
    b0, b1, b2 = (rng.standard_normal(m) for m in (3, 4, 5))
    b1[0] = b0[0] + 2.0  # ... with another target: level 0 must win
    w1 = rng.uniform(0.5, 3.0, 4)
    levels = [eq_level((A0, b0)), eq_level((A1, b1, w1)), eq_level((A2, b2, 0.1))]
    settings = CascadeSettings(try_least_squares=try_least_squares)
    result = QPCascade(n, settings).solve(levels)
    assert result.solved and result.status == "solved"
    expected_method = "least squares" if try_least_squares else "osqp polished"
    assert [lv.method for lv in result.levels] == [expected_method] * 3
    x_ref = reference_cascade(levels, n)
    np.testing.assert_allclose(result.x, x_ref, atol=1e-5 * max(1.0, np.abs(x_ref).max()))
    assert abs(A0[0] @ result.x - b0[0]) < 1e-6
    assert result.levels[0].equality_residual_norm < 1e-6
    assert result.levels[2].equality_residual_norm > 0.1  # 12 rows for 8 unknowns: conflict
    assert [lv.rank_consumed for lv in result.levels] == [3, 3, 2]
    # A fourth level finds x fixed by the three above (3 + 3 + 2 = n): it cannot move it.
    extra = eq_level((np.eye(n), np.ones(n)))
    more = QPCascade(n, settings).solve(levels + [extra])
    assert more.solved and more.levels[3].method == "no freedom"
    np.testing.assert_array_equal(more.x, more.x_after_level[2])
    assert more.levels[3].equality_residual_norm == pytest.approx(np.linalg.norm(more.x - 1.0))


@pytest.mark.parametrize("try_least_squares", [True, False])
def test_weights_inside_a_level_are_weighted_least_squares(try_least_squares):
    rng = np.random.default_rng(7)
    n = 4
    A1, A2 = rng.standard_normal((5, n)), rng.standard_normal((3, n))
    b1, b2 = rng.standard_normal(5), rng.standard_normal(3)
    w1 = np.array([1.0, 10.0, 0.1, 3.0, 0.5])
    w2 = 4.0
    level = Level(equalities=(EqualityTask("a", A1, b1, w1), EqualityTask("b", A2, b2, w2)))
    result = QPCascade(n, CascadeSettings(try_least_squares=try_least_squares)).solve([level])
    sw = np.sqrt(np.concatenate([w1, np.full(3, w2)]))
    x_ref = np.linalg.lstsq(sw[:, None] * np.vstack([A1, A2]), sw * np.concatenate([b1, b2]))[0]
    assert result.solved
    np.testing.assert_allclose(result.x, x_ref, atol=1e-5)
    # Equal weights give a different answer: the weights do act.
    x_plain = np.linalg.lstsq(np.vstack([A1, A2]), np.concatenate([b1, b2]))[0]
    assert np.linalg.norm(x_plain - x_ref) > 1e-2


# --- inequalities ---------------------------------------------------------------------------


def test_rank0_box_cuts_off_rank1_optimum():
    box = InequalityTask("box", np.eye(2), [-1.0, -1.0], [0.5, 10.0])
    target = EqualityTask("target", np.eye(2), [2.0, 3.0])
    result = QPCascade(2).solve([Level(inequalities=(box,)), Level(equalities=(target,))])
    assert result.solved
    np.testing.assert_allclose(result.x, [0.5, 3.0], atol=1e-5)
    assert result.levels[0].inequality_slack_norm < 1e-6
    assert result.levels[1].equality_residual_norm == pytest.approx(1.5, abs=1e-6)


def test_rank0_halfspace_projects_rank1_target():
    half = InequalityTask("half", [[1.0, 1.0]], [-np.inf], [1.0])  # one-sided: x0 + x1 <= 1
    target = EqualityTask("target", np.eye(2), [2.0, 2.0])
    result = QPCascade(2).solve([Level(inequalities=(half,)), Level(equalities=(target,))])
    assert result.solved
    np.testing.assert_allclose(result.x, [0.5, 0.5], atol=1e-5)


def test_lower_inequality_yields_to_higher_equality_and_holds_its_slack():
    # Level 0: x0 = 2. Level 1: x0 + x1 <= 0 (needs x1 <= -2). Level 2: x1 = 0, x0 = 5.
    levels = [
        eq_level(([[1.0, 0.0]], [2.0])),
        Level(inequalities=(InequalityTask("sum", [[1.0, 1.0]], [-np.inf], [0.0]),)),
        eq_level(([[0.0, 1.0], [1.0, 0.0]], [0.0, 5.0])),
    ]
    result = QPCascade(2).solve(levels)
    assert result.solved
    np.testing.assert_allclose(result.x, [2.0, -2.0], atol=1e-5)
    # Level 2 may not move x1 up to 0 (that would violate level 1) nor x0 (level 0).
    levels[2] = eq_level(([[0.0, 1.0]], [-5.0]))
    result = QPCascade(2).solve(levels)
    np.testing.assert_allclose(result.x, [2.0, -5.0], atol=1e-5)  # interior: level 2 is free


def test_inequality_that_needs_slack_keeps_it_at_lower_levels():
    # Level 0: x0 = 2. Level 1: x0 <= 1 cannot hold (slack 1). Level 2: x0 = -3, x1 = 4.
    levels = [
        eq_level(([[1.0, 0.0]], [2.0])),
        Level(inequalities=(InequalityTask("cap", [[1.0, 0.0]], [-np.inf], [1.0]),)),
        eq_level(([[1.0, 0.0], [0.0, 1.0]], [-3.0, 4.0])),
    ]
    result = QPCascade(2).solve(levels)
    assert result.solved  # only rank 0 must be feasible
    np.testing.assert_allclose(result.x, [2.0, 4.0], atol=1e-5)
    assert result.levels[1].inequality_slack_norm == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("slack_weight, expected", [(1.0, 2.0), (3.0, 1.5)])
def test_equality_and_inequality_in_one_level_trade_off_by_weight(slack_weight, expected):
    # min (x - 3)^2 + w s^2 with x + s <= 1: x = (3 + w) / (1 + w).
    level = Level(
        equalities=(EqualityTask("x=3", [[1.0]], [3.0]),),
        inequalities=(InequalityTask("x<=1", [[1.0]], [-np.inf], [1.0], slack_weight),),
    )
    result = QPCascade(1, CascadeSettings(physical_levels=0)).solve([level])
    assert result.solved
    assert result.x[0] == pytest.approx(expected, abs=1e-5)


def active_set_reference(A, b, C, upper):
    """min ||A x - b||^2 s.t. C x <= upper by enumerating active sets (A full column rank)."""
    n, m = A.shape[1], C.shape[0]
    best = None
    for mask in itertools.product([False, True], repeat=m):
        S = np.flatnonzero(mask)
        K = np.block([[2 * A.T @ A, C[S].T], [C[S], np.zeros((S.size, S.size))]])
        try:
            sol = np.linalg.solve(K, np.concatenate([2 * A.T @ b, upper[S]]))
        except np.linalg.LinAlgError:
            continue
        x, mult = sol[:n], sol[n:]
        if np.all(C @ x <= upper + 1e-9) and np.all(mult >= -1e-9):
            cost = np.sum((A @ x - b) ** 2)
            if best is None or cost < best[0] - 1e-12:
                best = (cost, x)
    return best[1]


@pytest.mark.parametrize("seed", range(4))
def test_rank0_polytope_then_least_squares_match_active_set_enumeration(seed):
    rng = np.random.default_rng(100 + seed)
    n, m = 5, 8
    C = rng.standard_normal((m, n))
    upper = rng.uniform(0.2, 1.0, m)  # x = 0 is feasible
    A, b = rng.standard_normal((7, n)), 3.0 * rng.standard_normal(7)
    levels = [
        Level(inequalities=(InequalityTask("poly", C, np.full(m, -np.inf), upper),)),
        eq_level((A, b)),
    ]
    result = QPCascade(n).solve(levels)
    assert result.solved
    x_ref = active_set_reference(A, b, C, upper)
    np.testing.assert_allclose(result.x, x_ref, atol=1e-5)
    assert np.all(C @ result.x <= upper + 1e-6)
    assert np.any(C @ x_ref > upper - 1e-6)  # some row is active: the bound matters


@pytest.mark.parametrize("try_least_squares", [True, False])
@pytest.mark.parametrize("seed", range(8))
def test_lower_levels_never_change_higher_residuals(seed, try_least_squares):
    rng = np.random.default_rng(seed)
    n = 16
    levels = random_hierarchy(rng, n)
    cascade = QPCascade(n, CascadeSettings(try_least_squares=try_least_squares))
    result = cascade.solve(levels)
    assert result.solved, result.status
    assert len(result.x_after_level) == len(levels)
    for k in range(len(levels) - 1):
        x_k = result.x_after_level[k]
        r_k = weighted_residual(levels[k], x_k)
        r_final = weighted_residual(levels[k], result.x)
        assert np.linalg.norm(r_final - r_k) <= 1e-6 * max(1.0, np.linalg.norm(r_k))
        # The slack each inequality needed never grows below its level.
        assert np.all(violation(levels[k], result.x) <= violation(levels[k], x_k) + 2e-7)
    assert result.levels[0].inequality_slack_norm < 1e-6  # rank 0 feasible (x = 0 is)
    # The same cascade cut after level k gives level k the same residual.
    alone = QPCascade(n).solve(levels[:2])
    r_alone = weighted_residual(levels[1], alone.x)
    assert np.linalg.norm(weighted_residual(levels[1], result.x) - r_alone) <= 1e-5 * max(
        1.0, np.linalg.norm(r_alone)
    )


@pytest.mark.parametrize("seed", range(4))
def test_least_squares_shortcut_agrees_with_osqp(seed):
    rng = np.random.default_rng(50 + seed)
    levels = random_hierarchy(rng, 16)
    fast = QPCascade(16).solve(levels)
    slow = QPCascade(16, CascadeSettings(try_least_squares=False)).solve(levels)
    assert fast.solved and slow.solved
    osqp_methods = ("osqp", "osqp polished", "osqp active set", "no freedom")
    assert all(lv.method in osqp_methods for lv in slow.levels)
    np.testing.assert_allclose(fast.x, slow.x, atol=1e-5 * max(1.0, np.abs(slow.x).max()))


@pytest.mark.parametrize("case", ["no held rows", "held rows", "active held rows"])
@pytest.mark.parametrize("seed", range(4))
def test_identity_last_level_shortcut_agrees_with_the_generic_path(seed, case):
    """A closing c ||x - b||^2 level is solved in closed form (Level.identity_weight); the
    same rows split into two tasks are not recognised and go the generic way."""
    rng = np.random.default_rng(70 + seed)
    n = 32  # freedom left after the random levels (14 equality, 11 inequality rows)
    levels = random_hierarchy(rng, n)
    if case == "no held rows":
        levels = [Level(level.equalities) for level in levels]
    x_above = QPCascade(n).solve(levels).x
    if case == "active held rows":  # a target far outside the held rows
        b = 50.0 * rng.standard_normal(n)
    else:  # a target near where the levels above left x
        b = x_above + 1e-4 * rng.standard_normal(n)
    closing = Level(equalities=(EqualityTask("reg", np.eye(n), b, 1e-4),))
    split = Level(
        equalities=(
            EqualityTask("reg_a", np.eye(n)[:5], b[:5], 1e-4),
            EqualityTask("reg_b", np.eye(n)[5:], b[5:], 1e-4),
        )
    )
    assert closing.identity_weight == 1e-4 and split.identity_weight is None
    fast = QPCascade(n).solve([*levels, closing])
    slow = QPCascade(n).solve([*levels, split])
    assert fast.solved and slow.solved
    if case == "no held rows":  # nothing to violate: the closed form is the answer
        assert fast.levels[-1].method == "least squares"
    if case == "active held rows":  # it violates a held row: projected on them, exactly
        assert fast.levels[-1].method == "nearest point"
        assert slow.levels[-1].method.startswith("osqp")
    # the closed form (or its exact projection) is at least as good as OSQP's answer, and
    # agrees with it to OSQP's accuracy on a level of weight 1e-4
    cost_fast, cost_slow = (float(np.sum((r.x - b) ** 2)) for r in (fast, slow))
    assert cost_fast <= cost_slow * (1.0 + 1e-9) + 1e-15
    np.testing.assert_allclose(fast.x, slow.x, atol=2e-4 * max(1.0, np.abs(slow.x).max()))
    for k in range(len(levels)):  # the closing level changes no higher residual or slack
        np.testing.assert_allclose(
            weighted_residual(levels[k], fast.x), weighted_residual(levels[k], slow.x), atol=1e-6
        )
        assert np.all(violation(levels[k], fast.x) <= violation(levels[k], slow.x) + 2e-7)


def test_equalities_met_within_held_rows_by_the_nearest_point():
    """x0 - x1 = 2 at level 1 has the min-norm solution (1, -1, 0), which breaks level 0's
    x1 >= 0: the level's optimum (eps -> 0) meets the equality within the held row and is
    otherwise as short as can be, (2, 0, 0); OSQP on the same level agrees."""
    held = Level(inequalities=(InequalityTask("x1>=0", [[0.0, 1.0, 0.0]], [0.0], [np.inf]),))
    task = Level(equalities=(EqualityTask("x0-x1", [[1.0, -1.0, 0.0]], [2.0]),))
    fast = QPCascade(3).solve([held, task])
    slow = QPCascade(3, CascadeSettings(try_least_squares=False)).solve([held, task])
    assert fast.solved and slow.solved
    assert fast.levels[1].method == "nearest point"
    np.testing.assert_allclose(fast.x, [2.0, 0.0, 0.0], atol=2e-7)  # held rows: hold_tol
    np.testing.assert_allclose(slow.x, fast.x, atol=1e-4)
    # no such point (x0 - x1 = 2 with x0 <= 1 and x1 >= 0): the QP weighs it instead
    boxed = Level(
        inequalities=(
            InequalityTask("x1>=0", [[0.0, 1.0, 0.0]], [0.0], [np.inf]),
            InequalityTask("x0<=1", [[1.0, 0.0, 0.0]], [-np.inf], [1.0]),
        )
    )
    result = QPCascade(3).solve([boxed, task])
    assert result.solved and result.levels[1].method.startswith("osqp")
    np.testing.assert_allclose(result.x, [1.0, 0.0, 0.0], atol=1e-5)


# --- infeasibility and failures -------------------------------------------------------------


def test_infeasible_rank0_is_reported():
    levels = infeasible_first_level()
    result = QPCascade(2).solve(levels)
    assert not result.solved
    assert result.infeasible_level == 0 and result.failed_level is None
    assert "infeasible" in result.status
    assert result.x[0] == pytest.approx(0.0, abs=1e-5)  # least violation, as a diagnostic
    assert result.levels[0].inequality_slack_norm == pytest.approx(np.sqrt(2.0), abs=1e-5)
    # The same infeasible set at rank 1 is an ordinary trade-off, not a failure ...
    relaxed = QPCascade(2).solve([eq_level(([[0.0, 1.0]], [2.0])), levels[0]])
    assert relaxed.solved and relaxed.infeasible_level is None
    # ... unless rank 0 is declared to span two levels.
    split = QPCascade(2, CascadeSettings(physical_levels=2))
    two = split.solve([eq_level(([[0.0, 1.0]], [2.0])), levels[0]])
    assert not two.solved and two.infeasible_level == 1


def test_osqp_failure_stops_the_cascade_and_says_why():
    # rescue_after_iter=0: OSQP alone (its checked active-set rescue would finish this solve)
    settings = CascadeSettings(
        osqp=OsqpSettings(max_iter=1, check_termination=1, rescue_after_iter=0)
    )
    box = InequalityTask("box", np.eye(3), -np.ones(3), np.ones(3))
    levels = [
        Level((EqualityTask("t", np.ones((1, 3)), [10.0]),), (box,)),
        eq_level((np.eye(3), np.arange(3.0))),
    ]
    result = QPCascade(3, settings).solve(levels)
    assert not result.solved
    assert result.failed_level == 0
    assert "maximum iterations" in result.status
    assert result.levels[0].solved is False
    assert result.levels[1].status == "skipped"


def test_unfinished_osqp_solve_is_rescued_to_the_exact_optimum():
    # Two iterations of OSQP cannot finish this; its active set, checked, gives the optimum.
    rng = np.random.default_rng(11)
    n, m = 5, 8
    C = rng.standard_normal((m, n))
    upper = rng.uniform(0.2, 1.0, m)
    A, b = rng.standard_normal((7, n)), 3.0 * rng.standard_normal(7)
    levels = [
        Level(inequalities=(InequalityTask("poly", C, np.full(m, -np.inf), upper),)),
        eq_level((A, b)),
    ]
    settings = CascadeSettings(osqp=OsqpSettings(max_iter=2, check_termination=1))
    result = QPCascade(n, settings).solve(levels)
    assert result.solved, result.status
    assert result.levels[1].method == "osqp active set"
    np.testing.assert_allclose(result.x, active_set_reference(A, b, C, upper), atol=1e-6)
    alone = QPCascade(n, replace(settings, osqp=OsqpSettings(max_iter=2, rescue_after_iter=0)))
    assert not alone.solve(levels).solved  # without the rescue, OSQP alone fails


def test_level_with_flat_directions_and_active_rows_solves_exactly():
    # Level 1 sees only x0 + x1 (x0 - x1 is flat for it, as internal contact forces are for a
    # task level in double support), while rank 0's rows on x0 and x1 alone are active.
    box = InequalityTask("box", np.eye(2), [-1.0, -1.0], [1.0, 0.2])
    levels = [
        Level(inequalities=(box,)),
        eq_level(([[1.0, 1.0]], [1.9])),
        eq_level((np.eye(2), [0.0, 0.0], 1e-4)),
    ]
    result = QPCascade(2).solve(levels)
    assert result.solved, result.status
    # level 1 reaches x0 + x1 = 1.9 only with x1 <= 0.2: x0 >= 1.7 is cut by x0 <= 1 -> 1.2
    assert levels[1].stacked[0] @ result.x == pytest.approx([1.2], abs=1e-6)  # hold_tol
    np.testing.assert_allclose(result.x, [1.0, 0.2], atol=1e-6)


# --- warm starts and re-setup ---------------------------------------------------------------
