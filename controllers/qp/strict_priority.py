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

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.qp.active_set import primal_active_set
from dcm_stepping.controllers.qp.backends.registry import check_bounds
from dcm_stepping.controllers.qp.jit import compiled
from dcm_stepping.controllers.qp.nullspace import INDEPENDENT_PIVOT, NullSpaceStart
from dcm_stepping.controllers.qp.problem import EqualityTask, InequalityTask, Level, check_levels
from dcm_stepping.controllers.qp.results import (
    CascadeResult,
    LevelRecord,
    interval_violation,
)
from dcm_stepping.controllers.qp.settings import CascadeSettings

__all__ = [
    "AboveLevel",
    "StrictPriorityCascade",
    "cascade_qp",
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
    def start(cls, n: int, x: np.ndarray | None = None, Z: np.ndarray | None = None) -> AboveLevel:
        """No inequality held yet, at x with freedom Z (nothing above: x = 0, all of R^n)."""
        x = np.zeros(n) if x is None else x
        Z = np.eye(n) if Z is None else Z
        return cls(x, Z, np.zeros((0, n)), np.zeros(0), np.zeros(0))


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
    """An orthonormal basis of {z : rows z = 0} and the rank of rows (the caller scales the
    rows to unit norm in x). A Householder QR of rows^T settles independent rows (every pivot
    above INDEPENDENT_PIVOT): Q's columns after the m-th span their null space. Otherwise the
    rank is the number of singular values above rank_tol, and the SVD gives the basis."""
    m, r = rows.shape
    if not m or not r:
        return np.eye(r), 0
    if m <= r:  # rows^T padded to r x r: its Q is the complete one
        padded = np.zeros((r, r))
        padded[:, :m] = rows.T
        Q, R = np.linalg.qr(padded)
        if np.abs(np.diag(R)[:m]).min() > INDEPENDENT_PIVOT:
            return np.ascontiguousarray(Q[:, m:]), m
    else:  # rows = Q R: R has the same singular values and vectors
        rows = np.linalg.qr(rows)[1]
        if np.abs(np.diag(rows)).min() > INDEPENDENT_PIVOT:
            return np.zeros((r, 0)), r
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


PROJECT_SOLVE_LEVEL = solve_level  # an exercise may put a student's in its place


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
    start = eliminate() if eliminate is not None and levels else None
    above = AboveLevel.start(n) if start is None else AboveLevel.start(n, start.x, start.Z)
    records, x_after = [], []
    failed_level = infeasible_level = None
    for k, level in enumerate(levels):
        t0 = time.perf_counter()
        rows = level.rows_snapshot(settings.copy_rows)
        if k == 0 and start is not None:
            rank = n - start.Z.shape[1]
            records.append(LevelRecord.of(level, rows, "eliminated", None, 0.0, rank))
            x_after.append(above.x)
            continue
        step = solve_level(level, above, settings)
        status = "solved" if step.solved else "active set failed"
        elapsed = time.perf_counter() - t0
        record = LevelRecord(
            level=level,
            rows=rows,
            ok=step.solved,
            status=status,
            method="textbook",
            iterations=step.iterations,
            osqp_time_s=0.0,
            solve_time_s=elapsed,
            rank_consumed=step.rank_consumed,
        )
        records.append(record)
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


@compiled
def cascade_qp(
    A, b, weight, C, lower, upper, slack_weight, row_counts,  # every level's rows, stacked
    x, Z, first, physical_levels,  # where the cascade starts: below levels[:first]
    regularization, rank_tol, hold_tol, infeasible_slack_tol,  # CascadeSettings
):  # fmt: skip
    """:func:`strict_priority_cascade`'s loop in one compiled call: :func:`level_qp` on each
    level in turn, as :func:`solve_level` calls it. row_counts[k]: level k's equality and
    inequality rows, stacked in that order in (A, b, weight) and (C, lower, upper,
    slack_weight). Returns x, x after each level (one row each), the ranks consumed, the active
    set's iterations, the failed and the infeasible level (-1: none)."""
    n, n_levels = x.shape[0], row_counts.shape[0]
    equality_rows = np.zeros(n_levels + 1, dtype=np.int64)
    inequality_rows = np.zeros(n_levels + 1, dtype=np.int64)
    equality_rows[1:] = np.cumsum(row_counts[:, 0])
    inequality_rows[1:] = np.cumsum(row_counts[:, 1])
    C_held, held_lower, held_upper = np.zeros((0, n)), np.zeros(0), np.zeros(0)
    x_after = np.zeros((n_levels, n))
    ranks = np.zeros(n_levels, dtype=np.int64)
    iterations = np.zeros(n_levels, dtype=np.int64)
    failed = infeasible = -1
    x_after[:first] = x
    for k in range(first, n_levels):
        e0, e1 = equality_rows[k], equality_rows[k + 1]
        i0, i1 = inequality_rows[k], inequality_rows[k + 1]
        if Z.shape[1] or i1 > i0:  # else nothing left to choose: x stays
            A_k, b_k, weight_k = A[e0:e1], b[e0:e1], weight[e0:e1]
            C_k, lower_k, upper_k = C[i0:i1], lower[i0:i1], upper[i0:i1]
            below = level_qp(
                A_k, b_k, weight_k, C_k, lower_k, upper_k, slack_weight[i0:i1],
                x, Z, C_held, held_lower, held_upper, regularization, rank_tol, hold_tol,
            )  # fmt: skip
            ranks[k], iterations[k] = below[6], below[8]
            if not below[7]:
                failed = k
                break
            x, Z, C_held, held_lower, held_upper = below[:5]
            if k < physical_levels and infeasible < 0 and i1 > i0:
                v = C_k @ x
                violation = np.maximum(lower_k - v, 0.0) + np.maximum(v - upper_k, 0.0)
                if violation.max() > infeasible_slack_tol:
                    infeasible = k
        x_after[k] = x
    return x, x_after, ranks, iterations, failed, infeasible


def compiled_cascade(
    levels: Sequence[Level],
    n: int,
    settings: CascadeSettings,
    eliminate: Callable[[], NullSpaceStart | None] | None = None,
) -> CascadeResult:
    """:func:`strict_priority_cascade` with its loop compiled (:func:`cascade_qp`): the same
    levels solved in the same order, the same result (a test), no Python between the levels.
    Every level's bounds are checked before the first is solved; a level's own solve time is
    not measured (nan), the cascade's is."""
    if not levels:
        return strict_priority_cascade(levels, n, settings, eliminate)  # x = 0
    t_start = time.perf_counter()
    check_levels(levels, n)
    start = eliminate() if eliminate is not None and levels else None
    x, Z, first = (np.zeros(n), np.eye(n), 0) if start is None else (start.x, start.Z, 1)
    stacked = [level.stacked for level in levels]
    cat = [np.concatenate(part, dtype=float) for part in zip(*stacked, strict=True)]
    if np.count_nonzero(cat[4] > cat[5]):  # a QP that cannot be posed: say which row
        for rows in stacked:
            check_bounds(rows[4], rows[5])
    row_counts = np.array([(rows[0].shape[0], rows[3].shape[0]) for rows in stacked])
    x, x_after, ranks, iterations, failed, infeasible = cascade_qp(
        *cat[:3], *cat[3:], row_counts,
        x, np.ascontiguousarray(Z), first, settings.physical_levels,
        settings.regularization, settings.rank_tol, settings.hold_tol,
        settings.infeasible_slack_tol,
    )  # fmt: skip
    records = []
    for k in range(len(levels) if failed < 0 else failed + 1):
        rows = levels[k].rows_snapshot(settings.copy_rows)
        if k < first:
            rank = n - start.Z.shape[1]
            records.append(LevelRecord.of(levels[k], rows, "eliminated", None, 0.0, rank))
            continue
        status = "active set failed" if k == failed else "solved"
        record = LevelRecord(
            level=levels[k],
            rows=rows,
            ok=k != failed,
            status=status,
            method="textbook",
            iterations=int(iterations[k]),
            osqp_time_s=0.0,
            solve_time_s=math.nan,
            rank_consumed=int(ranks[k]),
        )
        records.append(record)
    solved_levels = len(levels) if failed < 0 else failed
    return CascadeResult.of_levels(
        x,
        records,
        list(x_after[:solved_levels]),
        None if failed < 0 else failed,
        None if infeasible < 0 else infeasible,
        t_start,
        len(levels),
    )


class StrictPriorityCascade:
    """:func:`strict_priority_cascade` behind the solver interface of
    :func:`controllers.qp.cascade.hierarchy_solver` (``solve(levels, eliminate)``), its loop
    compiled (:func:`compiled_cascade`) unless `solve_level` has been replaced."""

    def __init__(self, n: int, settings: CascadeSettings | None = None) -> None:
        self.n = n
        self.settings = settings if settings is not None else CascadeSettings()
        # compile (or load from numba's cache) now, so the first tick is as long as any other
        compiled_cascade([_TINY_LEVEL], 2, self.settings)

    def solve(self, levels: Sequence[Level], eliminate=None) -> CascadeResult:
        if solve_level is PROJECT_SOLVE_LEVEL:  # the same loop, compiled
            return compiled_cascade(levels, self.n, self.settings, eliminate)
        # a solve_level of a student's (exercise 6) runs in the loop that calls it
        return strict_priority_cascade(levels, self.n, self.settings, eliminate)


_TINY_LEVEL = Level(  # two variables, an equality and a bound: every compiled function runs
    equalities=(EqualityTask("compile", np.eye(2), np.ones(2)),),
    inequalities=(InequalityTask("compile", np.eye(2), -np.ones(2), np.zeros(2)),),
)
