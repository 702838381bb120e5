"""The strict-priority cascade of Sec. IV as the textbook states it (Herzog et al. 2016).

Level k inherits from the levels above a point x, a basis Z (n x r, orthonormal columns) of
the null space of every equality row above, and every inequality row above as a hard bound.
Over x = x_above + Z z and one slack s_j per row of its own inequalities it solves

    min_{z, s}  ||W_k^(1/2) (A_k x - b_k)||^2 + ||V_k^(1/2) s||^2 + eps ||z||^2
    s.t.        held_lower <= C_held x     <= held_upper     (every level above: hard)
                lower_k    <= C_k x + s    <= upper_k        (its own: relaxed by s)

and hands on x, Z shrunk to the null space of A_k Z (so no level below changes A_k x) and its
own rows held with the slack they needed (bounds widened to C_k x), so that no level below
makes them worse. z = 0 with the smallest slacks is always feasible: the held rows contain x.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.qp.active_set import primal_active_set
from dcm_stepping.controllers.qp.backends.registry import check_bounds
from dcm_stepping.controllers.qp.jit import compiled
from dcm_stepping.controllers.qp.nullspace import NullSpaceStart
from dcm_stepping.controllers.qp.problem import EqualityTask, InequalityTask, Level, check_levels
from dcm_stepping.controllers.qp.results import (
    CascadeResult,
    LevelRecord,
    LevelSolution,
    interval_violation,
)
from dcm_stepping.controllers.qp.settings import CascadeSettings

__all__ = [
    "AboveLevel",
    "StrictPriorityCascade",
    "level_qp",
    "solve_level",
    "strict_priority_cascade",
]


@dataclass
class AboveLevel:
    """What the levels above leave to the next one: the point x (n,), the basis Z (n x r) of
    the freedom left, and their inequality rows held as hard bounds on C_held x."""

    x: np.ndarray
    Z: np.ndarray
    C_held: np.ndarray
    held_lower: np.ndarray
    held_upper: np.ndarray

    @classmethod
    def start(cls, n: int) -> AboveLevel:
        """Nothing above: x = 0, all of R^n free, no held row."""
        return cls(np.zeros(n), np.eye(n), np.zeros((0, n)), np.zeros(0), np.zeros(0))


@dataclass
class LevelStep:
    """One level solved: what it hands on, its solution w = [z, s], and the consumed rank."""

    below: AboveLevel
    w: np.ndarray  # [z, s]: the step in the null space and the own rows' slacks
    rank_consumed: int
    solved: bool
    iterations: int


@compiled
def null_space_basis(rows, rank_tol):
    """An orthonormal basis of {z : rows z = 0} and the rank of rows (its singular values above
    rank_tol; the caller scales the rows to unit norm in x)."""
    if not rows.shape[0] or not rows.shape[1]:
        return np.eye(rows.shape[1]), 0
    if rows.shape[0] > rows.shape[1]:  # rows = Q R: R has the same singular values and vectors
        rows = np.linalg.qr(rows)[1]
    _, singular_values, vt = np.linalg.svd(rows)
    rank = np.count_nonzero(singular_values > rank_tol)
    return np.ascontiguousarray(vt[rank:].T), rank


def solve_level(level: Level, above: AboveLevel, settings: CascadeSettings) -> LevelStep:
    """Level k of the cascade, the module docstring's QP, solved exactly (primal active set)."""
    check_bounds(level.stacked[4], level.stacked[5])  # a QP that cannot be posed: say which row
    if not above.Z.shape[1] and not level.stacked[3].shape[0]:
        return LevelStep(above, np.zeros(0), 0, True, 0)  # nothing left to choose: x stays
    rows = (*level.stacked, above.x, above.Z, above.C_held, above.held_lower, above.held_upper)
    x, Z, C_held, held_lower, held_upper, w, rank, solved, iterations = level_qp(
        *(np.ascontiguousarray(a, dtype=float) for a in rows),  # one signature: one compile
        settings.regularization,
        settings.rank_tol,
        settings.hold_tol,
    )
    below = AboveLevel(x, Z, C_held, held_lower, held_upper) if solved else above
    return LevelStep(below, w, rank, solved, iterations)


@compiled
def level_qp(
    A, b, weight, C, lower, upper, slack_weight,  # level k's rows (Level.stacked)
    x, Z, C_held, held_lower, held_upper,  # what the levels above hand on (AboveLevel)
    regularization, rank_tol, hold_tol,  # CascadeSettings
):  # fmt: skip
    """:func:`solve_level` on arrays: (x, Z, C_held, held_lower, held_upper) handed on, the
    solution w = [z, s], the consumed rank, solved, the active set's iterations."""
    r, m_in = Z.shape[1], C.shape[0]
    # The cost over w = [z, s]: H = (A Z)^T W (A Z) + eps I, g = -(A Z)^T W (b - A x).
    AZ = A @ Z
    H = AZ.T @ (weight[:, None] * AZ) + regularization * np.eye(r)
    g = -AZ.T @ (weight * (b - A @ x))
    # The rows in z, relative to x: the held ones hard, then the level's own with their slack.
    G = np.vstack((C_held @ Z, C @ Z))
    v = np.concatenate((C_held @ x, C @ x))
    lower_z = np.concatenate((held_lower, lower)) - v
    upper_z = np.concatenate((held_upper, upper)) - v
    if r:
        found = primal_active_set(H, g, slack_weight, G, lower_z, upper_z, np.ones(m_in), 0, 1e-13)
    else:  # the levels above fixed x: only the own rows' slacks are left to choose
        own = slice(G.shape[0] - m_in, G.shape[0])
        found = (np.minimum(np.maximum(0.0, lower_z[own]), upper_z[own]), np.zeros(0), 0)
    if found is None:
        return x, Z, C_held, held_lower, held_upper, np.zeros(r + m_in), 0, False, 0
    w_found, _, iterations = found
    x_below = x + Z @ w_found[:r]
    # Consume the equality rows (unit norm in x, zero rows skipped), hold the inequalities.
    norms = np.sqrt((A * A).sum(axis=1))
    moving = norms > 0.0
    Z_null, rank = null_space_basis(AZ[moving] / norms[moving][:, None], rank_tol)
    # Every row held with what it needed at x_below (the held ones met to rounding).
    C_held_below = np.vstack((C_held, C))
    v_held = C_held_below @ x_below
    held_lower_below = np.concatenate((held_lower, lower - hold_tol))
    held_upper_below = np.concatenate((held_upper, upper + hold_tol))
    return (
        x_below,
        Z @ Z_null,
        C_held_below,
        np.minimum(held_lower_below, v_held),
        np.maximum(held_upper_below, v_held),
        w_found,
        rank,
        True,
        iterations,
    )


def strict_priority_cascade(
    levels: Sequence[Level],
    n: int,
    settings: CascadeSettings | None = None,
    eliminate: Callable[[], NullSpaceStart | None] | None = None,
) -> CascadeResult:
    """Solve `levels` in priority order, levels[0] first, each by :func:`solve_level`.

    eliminate: x and Z of levels[0] (equations only) from a structure its caller knows; the
        cascade starts below it. A physical level (index below ``settings.physical_levels``)
        whose own rows needed slack marks the result infeasible; a level whose QP fails stops
        the cascade (the levels after it are "skipped").
    """
    settings = settings if settings is not None else CascadeSettings()
    t_start = time.perf_counter()
    check_levels(levels, n)
    above, records, x_after = AboveLevel.start(n), [], []
    failed_level = infeasible_level = None
    for k, level in enumerate(levels):
        t0 = time.perf_counter()
        start = eliminate() if k == 0 and eliminate is not None else None
        if start is not None:
            rank = n - start.Z.shape[1]
            above = AboveLevel(start.x, start.Z, above.C_held, above.held_lower, above.held_upper)
            rows = level.rows_snapshot(settings.copy_rows)
            records.append(LevelRecord.of(level, rows, "eliminated", None, 0.0, rank))
            x_after.append(above.x)
            continue
        step = solve_level(level, above, settings)
        status = "solved" if step.solved else "active set failed"
        solution = LevelSolution(
            step.w, np.zeros(0), step.solved, status, "textbook", step.iterations, 0.0
        )
        rows = level.rows_snapshot(settings.copy_rows)
        elapsed = time.perf_counter() - t0
        records.append(LevelRecord.of(level, rows, "", solution, elapsed, step.rank_consumed))
        if not step.solved:
            failed_level = k
            break
        if k < settings.physical_levels and infeasible_level is None:
            _, _, _, C, lower, upper, _ = level.stacked
            violation = interval_violation(C @ step.below.x, lower, upper)
            if violation.max(initial=0.0) > settings.infeasible_slack_tol:
                infeasible_level = k
        above = step.below
        x_after.append(above.x)
    return CascadeResult.of_levels(
        above.x, records, x_after, failed_level, infeasible_level, t_start, len(levels)
    )


class StrictPriorityCascade:
    """:func:`strict_priority_cascade` behind the solver interface of
    :func:`controllers.qp.cascade.hierarchy_solver` (``solve(levels, eliminate)``)."""

    def __init__(self, n: int, settings: CascadeSettings | None = None) -> None:
        self.n = n
        self.settings = settings if settings is not None else CascadeSettings()
        # compile (or load from numba's cache) now, so the first tick is as long as any other;
        # level_qp itself, not solve_level, which an exercise may replace with a student's
        start = AboveLevel.start(2)
        above = (start.x, start.Z, start.C_held, start.held_lower, start.held_upper)
        level_qp(
            *(np.ascontiguousarray(a, dtype=float) for a in (*_TINY_LEVEL.stacked, *above)),
            self.settings.regularization,
            self.settings.rank_tol,
            self.settings.hold_tol,
        )

    def solve(self, levels: Sequence[Level], eliminate=None) -> CascadeResult:
        return strict_priority_cascade(levels, self.n, self.settings, eliminate)


_TINY_LEVEL = Level(  # two variables, an equality and a bound: every compiled function runs
    equalities=(EqualityTask("compile", np.eye(2), np.ones(2)),),
    inequalities=(InequalityTask("compile", np.eye(2), -np.ones(2), np.zeros(2)),),
)
