"""The readable strict-priority cascade (`strict_priority`): the textbook's properties, checked
against closed forms, and the default cascade (`QPCascade`) checked against it."""

from __future__ import annotations

import numpy as np
import pytest
from qp_levels import eq_level, infeasible_first_level, random_hierarchy, violation
from qp_levels import weighted_residual as residual

from dcm_stepping.controllers.qp import CascadeSettings, QPCascade
from dcm_stepping.controllers.qp.nullspace import NullSpaceStart
from dcm_stepping.controllers.qp.problem import EqualityTask, InequalityTask, Level
from dcm_stepping.controllers.qp.strict_priority import (
    AboveLevel,
    StrictPriorityCascade,
    solve_level,
    strict_priority_cascade,
)


def regularization(n: int, weight: float = 1e-4) -> Level:
    return Level(equalities=(EqualityTask("regularization", np.eye(n), np.zeros(n), weight),))


@pytest.mark.parametrize("seed", range(4))
def test_equality_levels_are_the_null_space_projections_in_closed_form(seed):
    # x_k = x_{k-1} + pinv(W^1/2 A_k N) W^1/2 (b_k - A_k x), N the projector on what is left
    rng = np.random.default_rng(seed)
    n, spec = 8, []
    for m, rank in ((3, 3), (4, 2), (6, 6)):  # rank-deficient, weighted rows in the middle
        A = rng.standard_normal((m, rank)) @ rng.standard_normal((rank, n))
        spec.append((A, 3.0 * rng.standard_normal(m), rng.uniform(0.1, 10.0, m)))
    x, N = np.zeros(n), np.eye(n)
    for A, b, w in spec:
        sw, AN = np.sqrt(w), A @ N
        x = x + np.linalg.pinv(sw[:, None] * AN, rcond=1e-10) @ (sw * (b - A @ x))
        N = N - np.linalg.pinv(AN, rcond=1e-10) @ AN
    result = strict_priority_cascade([eq_level(t) for t in spec], n)
    assert result.solved and [lv.rank_consumed for lv in result.levels] == [3, 2, 3]
    np.testing.assert_allclose(result.x, x, atol=1e-7 * max(1.0, np.abs(x).max()))


def test_one_level_holds_what_the_levels_above_left():
    # x0 <= 1 held from above; the level wants x = (3, 2) and gets (1, 2): the held row wins,
    # its own inequality x1 <= 1 gives way (slack 1) to the equality that weighs more
    above = AboveLevel(np.zeros(2), np.eye(2), np.array([[1.0, 0.0]]), [-np.inf], [1.0])
    level = Level(
        (EqualityTask("target", np.eye(2), [3.0, 2.0], 10.0),),
        (InequalityTask("x1 <= 1", [[0.0, 1.0]], [-np.inf], [1.0], 1e-3),),
    )
    step = solve_level(level, above, CascadeSettings())
    assert step.solved
    np.testing.assert_allclose(step.below.x, [1.0, (2.0 * 10.0 + 1e-3) / (10.0 + 1e-3)], atol=1e-7)
    assert step.below.Z.shape == (2, 0) and step.rank_consumed == 2
    # both rows held below with what they needed: x1 <= 2 now, x0 <= 1 still
    assert step.below.held_upper[0] == pytest.approx(1.0)
    assert step.below.held_upper[1] == pytest.approx(step.below.x[1])


def test_a_level_with_nothing_left_to_choose_hands_on_what_the_level_qp_would():
    # no freedom left (Z is n x 0) and no inequality of its own: solve_level returns at once
    from dcm_stepping.controllers.qp.strict_priority import level_qp

    rows = np.array([[1.0, 0.0]])
    above = AboveLevel(np.array([1.0, 2.0]), np.zeros((2, 0)), rows, [-np.inf], [1.5])
    level = Level(equalities=(EqualityTask("target", np.eye(2), [3.0, 2.0]),))
    settings = CascadeSettings()
    step = solve_level(level, above, settings)
    arrays = (*level.stacked, above.x, above.Z, above.C_held, above.held_lower, above.held_upper)
    full = level_qp(
        *(np.ascontiguousarray(a, dtype=float) for a in arrays),
        settings.regularization,
        settings.rank_tol,
        settings.hold_tol,
    )
    below = step.below
    handed_on = (below.x, below.Z, below.C_held, below.held_lower, below.held_upper, step.w)
    for ours, theirs in zip(handed_on, full[:6], strict=True):
        np.testing.assert_array_equal(ours, theirs)
    assert (step.rank_consumed, step.solved, step.iterations) == tuple(full[6:])


@pytest.mark.parametrize("seed", range(6))
def test_lower_levels_never_change_higher_residuals(seed):
    rng = np.random.default_rng(seed)
    n = 10
    levels = random_hierarchy(rng, n) + [regularization(n)]
    full = strict_priority_cascade(levels, n)
    assert full.solved
    for k in range(1, len(levels)):
        upto = strict_priority_cascade(levels[:k], n)
        for level in levels[:k]:
            assert np.linalg.norm(residual(level, full.x)) == pytest.approx(
                np.linalg.norm(residual(level, upto.x)), abs=1e-6
            )
            assert (
                np.linalg.norm(violation(level, full.x))
                <= np.linalg.norm(violation(level, upto.x)) + 1e-6
            )
    assert np.linalg.norm(residual(levels[2], full.x)) > 0.1  # a real conflict


@pytest.mark.parametrize("try_least_squares", [True, False])
@pytest.mark.parametrize("seed", range(6))
def test_the_default_cascade_equals_the_readable_one(seed, try_least_squares, reference_cascade):
    rng = np.random.default_rng(seed)
    n = 10
    levels = random_hierarchy(rng, n) + [regularization(n)]
    settings = CascadeSettings(try_least_squares=try_least_squares)
    result = QPCascade(n, settings).solve(levels)
    assert result.solved
    np.testing.assert_allclose(result.x, reference_cascade(levels, n), atol=1e-4)


def test_an_eliminated_first_level_starts_the_cascade_below_it(reference_cascade):
    rng = np.random.default_rng(300)
    n = 16
    A0, b0 = rng.standard_normal((6, n)), rng.standard_normal(6)
    _, s, vt = np.linalg.svd(A0)
    start = NullSpaceStart(np.linalg.pinv(A0) @ b0, vt[len(s) :].T.copy())
    levels = [eq_level((A0, b0))] + random_hierarchy(rng, n)[1:] + [regularization(n)]
    result = strict_priority_cascade(levels, n, eliminate=lambda: start)
    assert result.solved and result.levels[0].method == "eliminated"
    assert result.levels[0].rank_consumed == 6
    np.testing.assert_allclose(result.x, reference_cascade(levels, n), atol=1e-7)


def test_an_infeasible_physical_level_is_reported_and_the_levels_below_still_solve():
    result = strict_priority_cascade(infeasible_first_level(), 2)
    assert not result.solved and result.infeasible_level == 0 and result.failed_level is None
    assert "infeasible" in result.status
    assert result.x[1] == pytest.approx(2.0, abs=1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_the_compiled_levels_equal_their_python_source(seed):
    # level_qp runs compiled (numba); `py_func` is the same source run by the interpreter
    from dcm_stepping.controllers.qp.strict_priority import level_qp

    rng = np.random.default_rng(400 + seed)
    n, settings = 10, CascadeSettings()
    above = AboveLevel.start(n)
    for level in random_hierarchy(rng, n) + [regularization(n)]:
        arrays = (*level.stacked, above.x, above.Z, above.C_held, above.held_lower)
        arrays = tuple(np.asarray(a, dtype=float) for a in (*arrays, above.held_upper))
        tolerances = (settings.regularization, settings.rank_tol, settings.hold_tol)
        with np.errstate(divide="ignore", invalid="ignore"):
            python = level_qp.py_func(*arrays, *tolerances)
        compiled = level_qp(*arrays, *tolerances)
        assert compiled[6:] == python[6:]  # rank, solved, iterations
        np.testing.assert_allclose(compiled[5], python[5], atol=1e-9)  # w = [z, s]
        x, Z, C_held, held_lower, held_upper = compiled[:5]
        np.testing.assert_allclose(x, python[0], atol=1e-9)
        np.testing.assert_allclose(Z @ Z.T, python[1] @ python[1].T, atol=1e-9)  # the same span
        for ours, theirs in zip((C_held, held_lower, held_upper), python[2:5], strict=True):
            np.testing.assert_allclose(ours, theirs, atol=1e-9)
        above = solve_level(level, above, settings).below


def _same_cascade(compiled, readable) -> None:
    """Bit for bit the same x, the same level records (but the levels' own times), the same
    x after each level and the same verdict."""
    np.testing.assert_array_equal(compiled.x, readable.x)
    assert (compiled.status, compiled.failed_level, compiled.infeasible_level) == (
        readable.status,
        readable.failed_level,
        readable.infeasible_level,
    )

    def fields(record):
        return (record.ok, record.status, record.method, record.iterations, record.rank_consumed)

    assert list(map(fields, compiled.level_records)) == list(map(fields, readable.level_records))
    assert len(compiled.x_after_level) == len(readable.x_after_level)
    for ours, theirs in zip(compiled.x_after_level, readable.x_after_level, strict=True):
        np.testing.assert_array_equal(ours, theirs)


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_loop_is_the_readable_one(seed):
    # StrictPriorityCascade runs strict_priority_cascade's loop compiled (compiled_cascade)
    rng = np.random.default_rng(500 + seed)
    n, settings = 10, CascadeSettings()
    levels = random_hierarchy(rng, n) + [regularization(n)]
    A0, b0 = rng.standard_normal((3, n)), rng.standard_normal(3)
    _, s, vt = np.linalg.svd(A0)
    start = NullSpaceStart(np.linalg.pinv(A0) @ b0, vt[len(s) :].T.copy())
    cascade = StrictPriorityCascade(n, settings)
    for these, eliminate in ((levels, None), ([eq_level((A0, b0)), *levels], lambda: start)):
        _same_cascade(
            cascade.solve(these, eliminate),
            strict_priority_cascade(these, n, settings, eliminate),
        )
    _same_cascade(cascade.solve([]), strict_priority_cascade([], n, settings))
    infeasible = infeasible_first_level()
    _same_cascade(
        StrictPriorityCascade(2, settings).solve(infeasible),
        strict_priority_cascade(infeasible, 2, settings),
    )


def test_a_replaced_solve_level_runs_in_the_readable_loop(monkeypatch):
    # an exercise puts a student's solve_level in the module: the robot must run it
    from dcm_stepping.controllers.qp import strict_priority

    calls = []

    def student(level, above, settings):
        calls.append(level)
        return solve_level(level, above, settings)

    monkeypatch.setattr(strict_priority, "solve_level", student)
    rng = np.random.default_rng(7)
    levels = random_hierarchy(rng, 10) + [regularization(10)]
    result = StrictPriorityCascade(10).solve(levels)
    assert result.solved and calls == levels


def test_the_robot_walks_on_the_compiled_loop_as_on_the_readable_one():
    # every tick of a second of walking (double and single support), compared in the loop
    from dcm_stepping.demo.experiments.bench import bench_config
    from dcm_stepping.demo.experiments.scenarios import build_simulation

    sim = build_simulation(bench_config("walk", 3.0))
    cascade = sim.controller.hid.cascade
    assert isinstance(cascade, StrictPriorityCascade)
    phases, compiled_solve = set(), cascade.solve

    def both(levels, eliminate=None):
        result = compiled_solve(levels, eliminate)
        _same_cascade(
            result, strict_priority_cascade(levels, cascade.n, cascade.settings, eliminate)
        )
        phases.add(sim.controller.gait.phase)
        return result

    cascade.solve = both
    after = 0
    for _ in range(3000):
        sim.step()
        after += "single_support" in phases
        if after == 200:  # 0.2 s into the first step
            break
    assert after == 200 and {"stand", "transfer"} <= phases  # both contact states compared


def test_the_null_space_basis_has_the_svds_rank_and_span():
    # a QR settles independent rows; dependent ones go to the SVD: either way the SVD's answer
    from dcm_stepping.controllers.qp.strict_priority import null_space_basis

    rng = np.random.default_rng(9)
    for trial in range(300):
        m, r = rng.integers(1, 25, size=2)
        rows = rng.standard_normal((m, r))
        if trial % 2 and m > 1:  # a row that the others span
            rows[-1] = 0.7 * rows[0] + 0.2 * rows[m // 2]
        rows /= np.linalg.norm(rows, axis=1)[:, None]
        Z, rank = null_space_basis(np.ascontiguousarray(rows), 1e-9)
        _, s, vt = np.linalg.svd(rows)
        expected = int(np.count_nonzero(s > 1e-9))
        assert rank == expected and Z.shape == (r, r - expected)
        np.testing.assert_allclose(Z @ Z.T, vt[expected:].T @ vt[expected:], atol=1e-10)
        np.testing.assert_allclose(Z.T @ Z, np.eye(r - expected), atol=1e-12)
