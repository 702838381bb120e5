"""Tests of the strict-priority QP cascade (the HID of Sec. IV, rank 0 = Eq. 9's constraints)."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from controllers.qp_active_set import primal_active_set
from controllers.qp_cascade import (
    CascadeSettings,
    EqualityTask,
    InequalityTask,
    Level,
    NullSpaceStart,
    QPCascade,
)
from controllers.qp_level import OsqpSettings


def eq_level(*tasks: tuple) -> Level:
    return Level(equalities=tuple(EqualityTask(f"eq{i}", *t) for i, t in enumerate(tasks)))


def nullspace_reference(levels: list[tuple[np.ndarray, np.ndarray, np.ndarray]], n: int):
    """Independent numpy reference: x_k = x_{k-1} + pinv(W^1/2 A_k N) W^1/2 (b_k - A_k x)."""
    x, N = np.zeros(n), np.eye(n)
    for A, b, w in levels:
        sw = np.sqrt(w)
        AN = A @ N
        x = x + np.linalg.pinv(sw[:, None] * AN, rcond=1e-10) @ (sw * (b - A @ x))
        N = N - np.linalg.pinv(AN, rcond=1e-10) @ AN
    return x


def weighted_residual(level: Level, x: np.ndarray) -> np.ndarray:
    A, b, w, *_ = level.stacked
    return np.sqrt(w) * (A @ x - b)


def violation(level: Level, x: np.ndarray) -> np.ndarray:
    _, _, _, C, lo, hi, _ = level.stacked
    v = C @ x
    return np.maximum(lo - v, 0.0) + np.maximum(v - hi, 0.0)


# --- equality hierarchies -------------------------------------------------------------------


@pytest.mark.parametrize("try_least_squares", [True, False])
@pytest.mark.parametrize("seed", range(5))
def test_conflicting_equalities_follow_priority_like_nullspace_reference(seed, try_least_squares):
    rng = np.random.default_rng(seed)
    n = 8
    A0, A1, A2 = (rng.standard_normal((m, n)) for m in (3, 4, 5))
    A1[0] = A0[0]  # a row of level 1 fights level 0 ...
    b0, b1, b2 = (rng.standard_normal(m) for m in (3, 4, 5))
    b1[0] = b0[0] + 2.0  # ... with another target: level 0 must win
    w1 = rng.uniform(0.5, 3.0, 4)
    spec = [(A0, b0, np.ones(3)), (A1, b1, w1), (A2, b2, np.full(5, 0.1))]
    levels = [eq_level((A0, b0)), eq_level((A1, b1, w1)), eq_level((A2, b2, 0.1))]
    settings = CascadeSettings(try_least_squares=try_least_squares)
    result = QPCascade(n, settings).solve(levels)
    assert result.solved and result.status == "solved"
    expected_method = "least squares" if try_least_squares else "osqp polished"
    assert [lv.method for lv in result.levels] == [expected_method] * 3
    x_ref = nullspace_reference(spec, n)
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


def random_hierarchy(rng: np.random.Generator, n: int) -> list[Level]:
    levels = []
    for k, (m_eq, m_in) in enumerate([(3, 6), (4, 3), (4, 2), (3, 0)]):
        A, b = rng.standard_normal((m_eq, n)), 3.0 * rng.standard_normal(m_eq)
        eq = (EqualityTask(f"eq{k}", A, b, rng.uniform(0.1, 10.0, m_eq)),)
        half = rng.uniform(0.1, 1.0, m_in)
        iq = (
            (InequalityTask(f"in{k}", rng.standard_normal((m_in, n)), -half, half),) if m_in else ()
        )
        levels.append(Level(eq, iq))
    return levels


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


# --- infeasibility and failures -------------------------------------------------------------


def test_infeasible_rank0_is_reported():
    levels = [
        Level(
            inequalities=(
                InequalityTask("x0>=1", [[1.0, 0.0]], [1.0], [np.inf]),
                InequalityTask("x0<=-1", [[1.0, 0.0]], [-np.inf], [-1.0]),
            )
        ),
        eq_level(([[0.0, 1.0]], [2.0])),
    ]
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


def box_problem(target: np.ndarray, c: float, d: float) -> list[Level]:
    box = InequalityTask("box", np.eye(4), -np.ones(4), np.ones(4))
    track = EqualityTask("track", np.eye(4)[:2], target)
    mix = EqualityTask("mix", [[0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 1.0, -1.0]], [c, d])
    return [Level(inequalities=(box,)), Level(equalities=(track,)), Level(equalities=(mix,))]


@pytest.mark.parametrize("try_least_squares", [False, True])
def test_warm_started_repeated_solves_stay_right_with_one_setup(try_least_squares):
    cascade = QPCascade(4, CascadeSettings(try_least_squares=try_least_squares))
    methods = set()
    rng = np.random.default_rng(3)
    for tick in range(60):
        target = 1.5 * np.array([np.sin(0.2 * tick), np.cos(0.3 * tick)])
        c, d = 2.5 * np.sin(0.1 * tick), 0.7 + 0.05 * tick * (tick % 7 == 0)
        if tick == 40:
            target = target + rng.uniform(-3, 3, 2)  # a jump
        result = cascade.solve(box_problem(target, c, d))
        # (x2 + x3 - c)^2 + (x2 - x3 - d)^2 is separable: each component is clipped alone.
        expected = np.clip(np.concatenate([target, [(c + d) / 2, (c - d) / 2]]), -1.0, 1.0)
        assert result.solved, (tick, result.status)
        np.testing.assert_allclose(result.x, expected, atol=1e-6, err_msg=f"tick {tick}")
        methods |= {lv.method for lv in result.levels}
    if try_least_squares:  # OSQP only where a bound is active; at most one setup each
        assert "least squares" in methods and "osqp polished" in methods
        assert methods <= {"least squares", "osqp polished", "osqp active set"}
        assert max(cascade.setup_counts) == 1
    else:
        assert methods <= {"osqp", "osqp polished", "osqp active set"}
        assert cascade.setup_counts == (1, 1, 1)


def test_reshaped_level_triggers_a_new_setup_and_only_where_needed():
    cascade = QPCascade(4, CascadeSettings(try_least_squares=False))
    levels = box_problem(np.array([2.0, 0.0]), 0.0, 0.0)
    cascade.solve(levels)
    cascade.solve(levels)
    assert cascade.setup_counts == (1, 1, 1)
    # More equality rows change only P and q (n x n): same OSQP shapes, no new setup.
    grown = Level(equalities=levels[2].equalities + (EqualityTask("x0", np.eye(4)[:1], [0.3]),))
    result = cascade.solve(levels[:2] + [grown])
    assert cascade.setup_counts == (1, 1, 1)
    assert result.solved and result.x[0] == pytest.approx(1.0, abs=1e-6)  # level 1 holds x0
    # A new rank-0 inequality row changes the rows of every level: each sets up again.
    box5 = InequalityTask("box", np.vstack([np.eye(4), np.ones((1, 4))]), -np.ones(5), np.ones(5))
    result = cascade.solve([Level(inequalities=(box5,))] + levels[1:])
    assert cascade.setup_counts == (2, 2, 2)
    assert result.solved and np.sum(result.x) <= 1.0 + 1e-6
    np.testing.assert_allclose(result.x, [1.0, 0.0, 0.0, 0.0], atol=1e-6)
    # An inequality added at level 1 re-sets levels 1 and 2 only.
    band = InequalityTask("band", np.eye(4)[1:2], [-0.5], [0.5])
    rank0 = Level(inequalities=(box5,))
    result = cascade.solve([rank0, Level(levels[1].equalities, (band,)), levels[2]])
    assert cascade.setup_counts == (2, 3, 3)
    assert result.solved
    # Dropping a level drops its solver.
    cascade.solve([rank0, Level(levels[1].equalities, (band,))])
    assert cascade.setup_counts == (2, 3)


def representative_levels(base: list[np.ndarray]) -> list[Level]:
    """n = 42: 12 eq + 40 ineq, then 15 eq + 10 ineq, then 20 eq (the benchmark's shape)."""
    A0, b0, C0, A1, b1, C1, A2, b2 = base
    lim = InequalityTask("lim", C0, -np.ones(40), np.ones(40))
    band = InequalityTask("band", C1, -0.5 * np.ones(10), 0.5 * np.ones(10))
    return [
        Level((EqualityTask("dyn", A0, b0),), (lim,)),
        Level((EqualityTask("t1", A1, 3.0 * b1, 2.0),), (band,)),
        Level((EqualityTask("t2", A2, 3.0 * b2, 0.1),)),
    ]


def test_representative_n42_problem_solves_every_tick(capfd):
    rng = np.random.default_rng(0)
    shapes = [(12, 42), 12, (40, 42), (15, 42), 15, (10, 42), (20, 42), 20]
    base = [rng.standard_normal(s) for s in shapes]
    cascade = QPCascade(42)
    for _ in range(20):
        levels = representative_levels([a + 1e-3 * rng.standard_normal(a.shape) for a in base])
        result = cascade.solve(levels)
        assert result.solved, result.status
        assert result.levels[0].equality_residual_norm < 1e-6
        assert result.levels[0].inequality_slack_norm < 1e-6
        x1 = result.x_after_level[1]
        r1 = weighted_residual(levels[1], x1)
        assert np.linalg.norm(weighted_residual(levels[1], result.x) - r1) <= 1e-6 * max(
            1.0, np.linalg.norm(r1)
        )
        assert np.all(violation(levels[1], result.x) <= violation(levels[1], x1) + 2e-7)
    assert max(cascade.setup_counts) == 1  # warm-started updates only
    assert capfd.readouterr().out == ""  # OSQP prints nothing (see OsqpSettings.polishing)


# --- input checks ---------------------------------------------------------------------------


def test_wrong_column_count_names_task_and_expected_n():
    level = Level(equalities=(EqualityTask("com", np.ones((3, 5)), np.zeros(3)),))
    with pytest.raises(ValueError, match=r"'com'.*expected n = 6"):
        QPCascade(6).solve([level])
    level = Level(inequalities=(InequalityTask("friction", np.ones((2, 5)), [0, 0], [1, 1]),))
    with pytest.raises(ValueError, match=r"'friction'.*expected n = 6"):
        QPCascade(6).solve([level])


def test_nan_and_bad_bounds_are_refused_with_task_name():
    A = np.eye(2)
    A[0, 1] = np.nan
    with pytest.raises(ValueError, match="'posture'.*NaN"):
        EqualityTask("posture", A, np.zeros(2))
    with pytest.raises(ValueError, match="'posture'.*b.*NaN"):
        EqualityTask("posture", np.eye(2), [0.0, np.nan])
    with pytest.raises(ValueError, match="'lim'.*lower > upper"):
        InequalityTask("lim", np.eye(2), [0.0, 2.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="'lim'.*lower.*NaN"):
        InequalityTask("lim", np.eye(2), [0.0, np.nan], [1.0, 1.0])
    with pytest.raises(ValueError, match="'w'.*weight"):
        EqualityTask("w", np.eye(2), np.zeros(2), [1.0, -1.0])


# --- a first level eliminated by its caller, frozen rows, result snapshots -----------------


def _null_space_start(A: np.ndarray, b: np.ndarray) -> NullSpaceStart:
    """Reference elimination of A x = b (full row rank): min-norm x and an orthonormal Z."""
    u, s, vt = np.linalg.svd(A)
    return NullSpaceStart(np.linalg.pinv(A) @ b, vt[len(s) :].T.copy())


@pytest.mark.parametrize("seed", range(4))
def test_eliminated_first_level_gives_the_cascade_its_own_solution(seed):
    rng = np.random.default_rng(200 + seed)
    n = 16
    A0, b0 = rng.standard_normal((6, n)), rng.standard_normal(6)
    levels = [eq_level((A0, b0))] + random_hierarchy(rng, n)[1:]
    generic = QPCascade(n).solve(levels)
    start = _null_space_start(A0, b0)
    eliminated = QPCascade(n).solve(levels, lambda: start)
    assert generic.solved and eliminated.solved
    assert eliminated.levels[0].method == "eliminated"
    assert eliminated.levels[0].rank_consumed == 6
    assert eliminated.levels[0].equality_residual_norm < 1e-9
    np.testing.assert_allclose(eliminated.x_after_level[0], generic.x_after_level[0], atol=1e-9)
    np.testing.assert_allclose(eliminated.x, generic.x, atol=1e-6)
    # None: the cascade solves the first level itself
    fallback = QPCascade(n).solve(levels, lambda: None)
    assert fallback.levels[0].method == "least squares"
    np.testing.assert_allclose(fallback.x, generic.x, atol=1e-9)


def test_eliminated_level_must_hold_equations_only():
    box = InequalityTask("box", np.eye(2), -np.ones(2), np.ones(2))
    level = Level((EqualityTask("x0", [[1.0, 0.0]], [0.5]),), (box,))
    start = NullSpaceStart(np.array([0.5, 0.0]), np.array([[0.0], [1.0]]))
    with pytest.raises(ValueError, match="equalities only"):
        QPCascade(2).solve([level], lambda: start)


def test_rows_that_cannot_move_z_leave_x_where_it_is():
    # Level 1 asks x0 = 3, but level 0 fixed x0: its rows are zero in z, so z = 0 (not a
    # regularised least squares that would amplify rounding), and nothing is consumed.
    levels = [
        eq_level(([[1.0, 0.0, 0.0]], [1.0])),
        eq_level(([[2.0, 0.0, 0.0]], [6.0])),
        eq_level((np.eye(3)[1:], [2.0, -1.0])),
    ]
    result = QPCascade(3).solve(levels)
    assert result.solved
    assert [lv.rank_consumed for lv in result.levels] == [1, 0, 2]
    np.testing.assert_array_equal(result.x_after_level[1], result.x_after_level[0])
    np.testing.assert_allclose(result.x, [1.0, 2.0, -1.0], atol=1e-12)
    assert result.levels[1].equality_residual_norm == pytest.approx(4.0)


def test_residual_norms_are_those_of_the_solved_rows():
    # A persistent level is overwritten after the solve: the result keeps what was solved.
    level = Level.from_buffers(2, [("t", 2, 1.0)])
    A, b = level.buffers[:2]
    A[:] = np.eye(2)
    b[:] = [1.0, 2.0]
    result = QPCascade(2).solve([level, eq_level((np.eye(2), np.zeros(2), 1e-3))])
    A[:] = 0.0
    b[:] = 100.0
    assert result.levels[0].equality_residual_norm == pytest.approx(0.0, abs=1e-12)
    assert result.levels[1].equality_residual_norm == pytest.approx(np.sqrt(5.0))


@pytest.mark.parametrize("seed", range(6))
def test_primal_active_set_finds_the_qp_optimum(seed):
    # min ||A x - b||^2 + eps ||x||^2 over a polytope that contains 0, with flat directions
    # (A has fewer rows than x has entries): the last resort of an unfinished OSQP solve.
    rng = np.random.default_rng(300 + seed)
    n, m = 5, 8
    A = rng.standard_normal((3, n))
    b = 3.0 * rng.standard_normal(3)
    C = rng.standard_normal((m, n))
    upper = rng.uniform(0.2, 1.0, m)
    H = A.T @ A + 1e-9 * np.eye(n)
    g = -(A.T @ b)
    result = primal_active_set(H, g, np.zeros(0), C, np.full(m, -np.inf), upper, np.zeros(0))
    assert result is not None
    x, y, _ = result
    assert np.all(C @ x <= upper + 1e-9)
    np.testing.assert_allclose(H @ x + g + C.T @ y, 0.0, atol=1e-8)  # stationarity
    assert np.all(y >= -1e-9) and np.all(np.abs(y * (C @ x - upper)) < 1e-8)
    reference = QPCascade(n).solve(
        [
            Level(inequalities=(InequalityTask("poly", C, np.full(m, -np.inf), upper),)),
            eq_level((A, b)),
        ]
    )
    np.testing.assert_allclose(A @ x, A @ reference.x, atol=1e-5)  # the same task residual
