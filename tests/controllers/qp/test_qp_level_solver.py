"""One level's solver inside the cascade: warm-started repeated solves and one set-up per
problem shape, a representative problem of the controller's size, refused inputs."""

from __future__ import annotations

import numpy as np
import pytest
from qp_levels import violation, weighted_residual

from dcm_stepping.controllers.qp import (
    CascadeSettings,
    EqualityTask,
    InequalityTask,
    Level,
    QPCascade,
)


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


def _random_projection(rng, n_z: int, n_rows: int):
    """Rows of unit norm whose polytope contains a random point away from the origin."""
    G = rng.normal(size=(n_rows, n_z))
    G /= np.linalg.norm(G, axis=1)[:, None]
    inside = G @ rng.normal(scale=2.0, size=n_z)
    lower = inside - rng.uniform(0.0, 1.0, n_rows)
    upper = inside + rng.uniform(0.0, 1.0, n_rows)
    lower[rng.random(n_rows) < 0.3] = -np.inf
    return G, lower, upper


@pytest.mark.parametrize("seed", range(6))
def test_nearest_point_meets_the_kkt_conditions_and_agrees_with_osqp(seed):
    from dcm_stepping.controllers.qp.active_set import nearest_point
    from dcm_stepping.controllers.qp.level import LevelSolver
    from dcm_stepping.controllers.qp.settings import OsqpSettings

    rng = np.random.default_rng(seed)
    G, lower, upper = _random_projection(rng, 12, 34)
    found = nearest_point(G, lower, upper)
    assert found is not None
    z, y, v, side, steps = found
    np.testing.assert_allclose(v, G @ z, atol=1e-12)
    assert np.all(v >= lower - 1e-9) and np.all(v <= upper + 1e-9)
    np.testing.assert_allclose(z, -G.T @ y, atol=1e-10)  # stationarity of 1/2 ||z||^2
    assert np.all(y[side > 0] >= -1e-9) and np.all(y[side < 0] <= 1e-9)  # dual feasibility
    np.testing.assert_allclose(y[side == 0], 0.0)
    at_upper, at_lower = side > 0, side < 0
    np.testing.assert_allclose(v[at_upper], upper[at_upper], atol=1e-9)  # complementarity
    np.testing.assert_allclose(v[at_lower], lower[at_lower], atol=1e-9)
    assert np.count_nonzero(side) >= 1  # the origin was outside: a row is active
    # OSQP (slack-free, tight tolerances) finds the same unique point
    tight = OsqpSettings(eps_abs=1e-10, eps_rel=1e-10, max_iter=100000, rescue_after_iter=0)
    problem = LevelSolver(tight)._problem((12, 0, 34))
    osqp_solution = problem.solve(
        np.eye(12), np.zeros(12), np.zeros(0), G, lower, upper, None, np.zeros(0)
    )
    np.testing.assert_allclose(osqp_solution.w, z, atol=1e-6)
    # from its own working set, one step
    again = nearest_point(G, lower, upper, side)
    assert again[4] == 1
    np.testing.assert_allclose(again[0], z, atol=1e-12)


def test_nearest_point_gives_up_on_an_empty_polytope():
    from dcm_stepping.controllers.qp.active_set import nearest_point

    G = np.array([[1.0, 0.0], [-1.0, 0.0]])
    assert nearest_point(G, np.array([1.0, 1.0]), np.array([np.inf, np.inf])) is None
    assert nearest_point(np.eye(2), np.array([1.0, 0.0]), np.array([0.5, 1.0])) is None  # crossed


def test_nearest_point_drops_a_warm_row_whose_bound_became_infinite():
    from dcm_stepping.controllers.qp.active_set import nearest_point

    G = np.eye(2)
    lower, upper = np.array([1.0, -np.inf]), np.array([np.inf, np.inf])
    warm = np.array([1, 1], dtype=np.int8)  # last tick: both rows at their upper bounds
    z, y, v, side, steps = nearest_point(G, lower, upper, warm)
    np.testing.assert_allclose(z, [1.0, 0.0])
    assert side.tolist() == [-1, 0] and np.isfinite(y).all()


@pytest.mark.parametrize("contradiction", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_feasibility_level_qp_solved_exactly_meets_its_kkt_conditions(seed, contradiction):
    """A level without equality rows (H = eps I, g = 0, rank 0's inequalities): its slack QP,
    solved exactly as a projection, meets the QP's own KKT conditions (eps z + G^T y = 0,
    w s + y = 0 on its rows, every row within bounds, complementarity) and costs no more than
    OSQP's answer to the same QP. With two contradicting rows it takes the slack they need."""
    from dcm_stepping.controllers.qp.level import LevelSolver
    from dcm_stepping.controllers.qp.settings import OsqpSettings

    rng = np.random.default_rng(seed)
    n_z, n_held, n_own, eps = 10, 6, 16, 1e-9
    G, lower, upper = _random_projection(rng, n_z, n_held + n_own)
    held = slice(0, n_held)
    lower[held], upper[held] = np.minimum(lower[held], 0.0), np.maximum(upper[held], 0.0)
    if contradiction:  # g z >= 1 and g z <= -1: only slack can meet both
        G[-2:] = G[-1]
        lower[-2:], upper[-2:] = [1.0, -np.inf], [np.inf, -1.0]
    weights = rng.uniform(0.5, 2.0, n_own)
    H, g = eps * np.eye(n_z), np.zeros(n_z)
    sol = LevelSolver().solve(H, g, weights, G, lower, upper, feasibility_first=True)
    assert sol.ok and sol.method == "nearest point"
    z, s, y = sol.w[:n_z], sol.w[n_z:], sol.y
    v = G @ z
    v[n_held:] += s
    # contradicting rows: eps = 1e-9 against unit slack weights leaves about 1e9 between the
    # largest and smallest pivots, and about 1e-6 of relative accuracy (300 random problems:
    # at most 3.3e-6 of violation, 5.2e-6 of cost above OSQP's at 1e-10 tolerances)
    rel = 1e-5 if contradiction else 1e-8
    tol = rel * (1.0 + np.abs(v))
    assert np.all(v >= lower - tol) and np.all(v <= upper + tol)
    np.testing.assert_allclose(eps * z + G.T @ y, 0.0, atol=1e-12)
    np.testing.assert_allclose(weights * s + y[n_held:], 0.0, atol=1e-12)
    # complementarity of the multipliers resolved next to the largest (contradicting rows
    # carry O(1) multipliers, the others O(eps))
    resolved = 1e-6 * np.abs(y).max()
    at_upper, at_lower = y > resolved, y < -resolved
    np.testing.assert_allclose(v[at_upper], upper[at_upper], rtol=rel, atol=rel)
    np.testing.assert_allclose(v[at_lower], lower[at_lower], rtol=rel, atol=rel)
    if contradiction:
        assert abs(s[-2]) + abs(s[-1]) > 1.9  # the two rows share about 2 of slack
    else:
        assert np.abs(s).max() < 1e-6  # meetable rows: slack O(eps)

    def cost(w):
        return 0.5 * eps * w[:n_z] @ w[:n_z] + 0.5 * weights @ w[n_z:] ** 2

    tight = OsqpSettings(eps_abs=1e-10, eps_rel=1e-10, max_iter=200000, rescue_after_iter=0)
    osqp_sol = LevelSolver(tight, try_least_squares=False).solve(
        H, g, weights, G, lower, upper, feasibility_first=False
    )
    assert osqp_sol.ok
    assert cost(sol.w) <= cost(osqp_sol.w) + rel * (1.0 + cost(osqp_sol.w))
