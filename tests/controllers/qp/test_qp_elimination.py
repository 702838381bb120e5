"""The cascade's newer parts: rank 0's equations eliminated from their structure, levels
that cannot move, residual norms of the results, and the exact primal active-set rescue."""

from __future__ import annotations

import numpy as np
import pytest
from qp_levels import eq_level, random_hierarchy

from dcm_stepping.controllers.qp import (
    CascadeSettings,
    EqualityTask,
    InequalityTask,
    Level,
    NullSpaceStart,
    QPCascade,
)
from dcm_stepping.controllers.qp.active_set import primal_active_set, working_set_step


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


def test_without_copied_rows_residual_norms_hold_until_the_next_solve():
    # copy_rows=False (the 1 kHz controller): the result reads the live buffers, so it refuses
    # once the same levels have been solved again instead of giving another tick's norms
    level = Level.from_buffers(2, [("t", 2, 1.0)])
    A, b = level.buffers[:2]
    A[:] = np.eye(2)
    b[:] = [1.0, 2.0]
    cascade = QPCascade(2, CascadeSettings(copy_rows=False))
    closing = eq_level((np.eye(2), np.zeros(2), 1e-3))
    first = cascade.solve([level, closing])
    assert first.levels[0].equality_residual_norm == pytest.approx(0.0, abs=1e-12)
    stale = cascade.solve([level, closing]).levels  # residuals of the first not read yet
    b[:] = [3.0, 4.0]
    second = cascade.solve([level, closing])
    assert second.levels[1].equality_residual_norm == pytest.approx(5.0)
    with pytest.raises(RuntimeError, match="solved again"):
        _ = stale[0].equality_residual_norm
    assert first.levels[0].equality_residual_norm == pytest.approx(0.0, abs=1e-12)  # cached


def test_levels_built_together_are_checked_together_and_named():
    # one fast test for the group; a NaN still names its level and task
    first, second = Level.group_from_buffers(2, [([("a", 1, 1.0)],), ([("b", 2, 1.0)],)])
    first.buffers[0][:] = [[1.0, 0.0]]
    second.buffers[0][:] = np.eye(2)
    cascade = QPCascade(2)
    assert cascade.solve([first, second]).solved
    second.buffers[1][1] = np.nan
    with pytest.raises(ValueError, match=r"level 1: task 'b'.*NaN"):
        cascade.solve([first, second])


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


@pytest.mark.parametrize("seed", range(4))
def test_the_working_set_step_solves_the_whole_kkt_system(seed):
    # the slacks eliminated in closed form: the same step and multipliers as the full system
    rng = np.random.default_rng(500 + seed)
    n_z, n_slack, m = 6, 5, 4  # m working rows: two hard, two with a slack each
    root = rng.standard_normal((n_z, n_z))
    H = root @ root.T + 1e-3 * np.eye(n_z)
    V = rng.uniform(0.5, 20.0, n_slack)
    A_active = np.hstack((rng.standard_normal((m, n_z)), np.zeros((m, n_slack))))
    A_active[2, n_z + 1] = A_active[3, n_z + 4] = 1.0
    gradient, residual = rng.standard_normal(n_z + n_slack), rng.standard_normal(m)
    P = np.diag(np.concatenate((np.zeros(n_z), V)))
    P[:n_z, :n_z] = H
    K = np.block([[P, A_active.T], [A_active, np.zeros((m, m))]])
    whole = np.linalg.solve(K, np.concatenate((-gradient, residual)))
    p, nu = working_set_step(H, V, A_active, gradient, residual)
    np.testing.assert_allclose(p, whole[: n_z + n_slack], atol=1e-10)
    np.testing.assert_allclose(nu, whole[n_z + n_slack :], atol=1e-10)
