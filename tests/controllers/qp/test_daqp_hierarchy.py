"""The whole hierarchy in one DAQP call (controllers.qp.daqp_hierarchy) against the Python
cascade and independent numpy references: the same lexicographic residuals per level.

Tolerance: DAQP weighs a level's violation 1 / rho_soft = 1e8 against its tie-breaker, so a
level is met to about 1e-8 of what pulls on it from below; residual norms agree with the
cascade's to RTOL (relative to 1 + the residual) and x to XTOL, where the cascade itself has
OSQP's 1e-6 tolerances on the levels it hands to OSQP.
"""

from __future__ import annotations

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
    NullSpaceStart,
    QPCascade,
    hierarchy_solver,
)
from dcm_stepping.controllers.qp.daqp_hierarchy import METHOD, DaqpHierarchy

pytest.importorskip("daqp")

RTOL = 1e-4
XTOL = 1e-3


def regularization(n: int, weight: float = 1e-4) -> Level:
    return Level(equalities=(EqualityTask("regularization", np.eye(n), np.zeros(n), weight),))


def assert_same_residuals(levels, a, b) -> None:
    """Per level: the weighted equality residual and the inequality violation agree."""
    for k, level in enumerate(levels):
        ra = np.linalg.norm(weighted_residual(level, a.x))
        rb = np.linalg.norm(weighted_residual(level, b.x))
        assert abs(ra - rb) <= RTOL * (1.0 + ra), (k, ra, rb)
        va, vb = np.linalg.norm(violation(level, a.x)), np.linalg.norm(violation(level, b.x))
        assert abs(va - vb) <= RTOL * (1.0 + va), (k, va, vb)


@pytest.mark.parametrize("closing", [True, False])
@pytest.mark.parametrize("seed", range(6))
def test_random_hierarchies_match_the_cascade_level_by_level(seed, closing):
    # Levels of equalities and inequalities, more rows than unknowns from level 1 on: every
    # lower level conflicts with the ones above (its residual stays > 0).
    rng = np.random.default_rng(seed)
    n = 10
    levels = random_hierarchy(rng, n) + ([regularization(n)] if closing else [])
    a = QPCascade(n).solve(levels)
    b = DaqpHierarchy(n).solve(levels)
    assert a.solved and b.solved, (a.status, b.status)
    assert [lv.method for lv in b.levels] == [METHOD] * len(levels)
    assert_same_residuals(levels, a, b)
    assert np.linalg.norm(weighted_residual(levels[2], b.x)) > 0.1  # a real conflict
    if closing:  # the closing level fixes the last freedom: one optimum
        np.testing.assert_allclose(b.x, a.x, atol=XTOL)


def nullspace_reference(levels, n: int) -> np.ndarray:
    """Independent numpy reference for equality hierarchies (weighted, rank-deficient rows
    allowed): x_k = x_{k-1} + pinv(W^1/2 A_k N) W^1/2 (b_k - A_k x), N the remaining
    null-space projector."""
    x, N = np.zeros(n), np.eye(n)
    for A, b, w in levels:
        sw = np.sqrt(w)
        AN = A @ N
        x = x + np.linalg.pinv(sw[:, None] * AN, rcond=1e-10) @ (sw * (b - A @ x))
        N = N - np.linalg.pinv(AN, rcond=1e-10) @ AN
    return x


@pytest.mark.parametrize("seed", range(4))
def test_rank_deficient_weighted_levels_are_weighted_least_squares(seed):
    # Each level's rows are dependent (3 rows of rank 2, then 4 of rank 2) and weighted
    # unevenly. DAQP scales every row to unit norm before it measures a violation, which would
    # make the weights (and the rows' own lengths) vanish; the residual variables keep them.
    rng = np.random.default_rng(50 + seed)
    n = 6
    spec = []
    for m, rank in ((3, 2), (4, 2), (6, 6)):
        A = rng.standard_normal((m, rank)) @ rng.standard_normal((rank, n))
        spec.append((A, 3.0 * rng.standard_normal(m), rng.uniform(0.1, 10.0, m)))
    levels = [eq_level((A, b, w)) for A, b, w in spec]
    x = DaqpHierarchy(n).solve(levels).x
    x_ref = nullspace_reference(spec, n)
    np.testing.assert_allclose(x, x_ref, atol=XTOL * max(1.0, np.abs(x_ref).max()))


def test_weights_decide_between_rows_that_conflict():
    # min (x - 1)^2 + 4 (2 x - 3)^2 over one x: x = (1 + 24) / (1 + 16) (unit-norm rows
    # weighed alike would give 1.25).
    level = eq_level(([[1.0], [2.0]], [1.0, 3.0], [1.0, 4.0]))
    result = DaqpHierarchy(1).solve([level])
    assert result.x[0] == pytest.approx(25.0 / 17.0, abs=1e-6)


@pytest.mark.parametrize("slack_weight, expected", [(1.0, 2.0), (3.0, 1.5)])
def test_equality_and_inequality_in_one_level_trade_off_by_weight(slack_weight, expected):
    # min (x - 3)^2 + w s^2 with x + s <= 1: x = (3 + w) / (1 + w).
    level = Level(
        equalities=(EqualityTask("x=3", [[1.0]], [3.0]),),
        inequalities=(InequalityTask("x<=1", [[1.0]], [-np.inf], [1.0], slack_weight),),
    )
    result = DaqpHierarchy(1, CascadeSettings(physical_levels=0)).solve([level])
    assert result.solved
    assert result.x[0] == pytest.approx(expected, abs=1e-5)


def test_lower_inequality_that_cannot_be_met_keeps_the_higher_levels():
    # Level 0 fixes x0 = 2; level 1 wants x0 <= 1 (infeasible below level 0) and x1 = 4;
    # level 2 wants x1 = 0 and cannot move it.
    levels = [
        eq_level(([[1.0, 0.0]], [2.0])),
        Level(
            equalities=(EqualityTask("x1=4", [[0.0, 1.0]], [4.0]),),
            inequalities=(InequalityTask("x0<=1", [[1.0, 0.0]], [-np.inf], [1.0]),),
        ),
        eq_level(([[0.0, 1.0]], [0.0])),
    ]
    a = QPCascade(2).solve(levels)
    b = DaqpHierarchy(2).solve(levels)
    assert a.solved and b.solved
    np.testing.assert_allclose(b.x, [2.0, 4.0], atol=1e-6)
    assert b.levels[1].inequality_slack_norm == pytest.approx(1.0, abs=1e-6)
    assert_same_residuals(levels, a, b)


def test_infeasible_physical_level_is_reported_like_the_cascade():
    levels = infeasible_first_level()
    result = DaqpHierarchy(2).solve(levels)
    assert not result.solved and result.infeasible_level == 0 and result.failed_level is None
    assert "infeasible" in result.status
    assert result.x[1] == pytest.approx(2.0, abs=1e-6)  # the levels below still solved
    # the same rows below a task level are an ordinary trade-off
    relaxed = DaqpHierarchy(2).solve([eq_level(([[0.0, 1.0]], [2.0])), levels[0]])
    assert relaxed.solved and relaxed.infeasible_level is None


@pytest.mark.parametrize("seed", range(3))
def test_eliminated_first_level_matches_the_cascade(seed):
    rng = np.random.default_rng(300 + seed)
    n = 16
    A0, b0 = rng.standard_normal((6, n)), rng.standard_normal(6)
    u, s, vt = np.linalg.svd(A0)
    start = NullSpaceStart(np.linalg.pinv(A0) @ b0, vt[len(s) :].T.copy())
    levels = [eq_level((A0, b0))] + random_hierarchy(rng, n)[1:] + [regularization(n)]
    a = QPCascade(n).solve(levels, lambda: start)
    b = DaqpHierarchy(n).solve(levels, lambda: start)
    assert a.solved and b.solved
    assert b.levels[0].method == "eliminated" and b.levels[0].rank_consumed == 6
    np.testing.assert_array_equal(b.x_after_level[0], start.x)
    assert b.levels[0].equality_residual_norm < 1e-9
    assert_same_residuals(levels, a, b)
    np.testing.assert_allclose(b.x, a.x, atol=XTOL)


def test_a_tick_daqp_does_not_solve_goes_to_the_python_cascade(monkeypatch):
    rng = np.random.default_rng(1)
    n = 10
    levels = random_hierarchy(rng, n) + [regularization(n)]
    engine = DaqpHierarchy(n)
    real = engine._daqp

    class Failing:
        @staticmethod
        def solve(*args, **kwargs):
            y, fval, _, info = real.solve(*args, **kwargs)
            return y, fval, -4, info  # DAQP's iteration limit

    monkeypatch.setattr(engine, "_daqp", Failing)
    result = engine.solve(levels)
    expected = QPCascade(n).solve(levels)
    assert engine.cascade_fallbacks == 1
    assert result.solved
    assert all(lv.method != METHOD for lv in result.levels)
    np.testing.assert_allclose(result.x, expected.x, atol=1e-12)


def test_levels_without_rows_or_freedom():
    levels = [eq_level((np.eye(2), [1.0, 2.0])), Level(), eq_level(([[1.0, 1.0]], [0.0]))]
    result = DaqpHierarchy(2).solve(levels)
    assert result.solved
    np.testing.assert_allclose(result.x, [1.0, 2.0], atol=1e-6)
    assert result.levels[1].method == "empty"
    start = NullSpaceStart(np.array([1.0, 2.0]), np.zeros((2, 0)))
    fixed = DaqpHierarchy(2).solve(levels, lambda: start)
    assert [lv.method for lv in fixed.levels] == ["eliminated", "empty", "no freedom"]
    np.testing.assert_array_equal(fixed.x, [1.0, 2.0])


def test_solver_names():
    assert isinstance(hierarchy_solver("daqp-hierarchy", 3), DaqpHierarchy)
    cascade = hierarchy_solver("daqp", 3)
    assert isinstance(cascade, QPCascade) and cascade.settings.qp_solver == "daqp"
    with pytest.raises(ValueError, match="unknown QP solver 'cvx'.*daqp-hierarchy"):
        hierarchy_solver("cvx", 3)


@pytest.mark.parametrize("seed", range(3))
def test_closing_level_shortcut_agrees_with_the_generic_objective(seed):
    # c ||x - b||^2 as c I (Level.identity_weight, H = c I in closed form) and as the same
    # cost written (c / 4) ||2 x - 2 b||^2 (the generic H = (sqrt(W) A Z)^T (sqrt(W) A Z)).
    rng = np.random.default_rng(400 + seed)
    n = 10
    b = rng.standard_normal(n)
    shortcut = Level(equalities=(EqualityTask("reg", np.eye(n), b, 1e-3),))
    generic = Level(equalities=(EqualityTask("reg", 2.0 * np.eye(n), 2.0 * b, 2.5e-4),))
    assert shortcut.identity_weight == 1e-3 and generic.identity_weight is None
    levels = random_hierarchy(rng, n)[:2]
    x_short = DaqpHierarchy(n).solve(levels + [shortcut]).x
    x_generic = DaqpHierarchy(n).solve(levels + [generic]).x
    np.testing.assert_allclose(x_short, x_generic, atol=1e-6)
    # and both are the cascade's
    np.testing.assert_allclose(x_short, QPCascade(n).solve(levels + [shortcut]).x, atol=XTOL)
