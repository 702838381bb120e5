"""Named results of the QP cascade (Sec. IV's HID): one level's solve, one level, the cascade.

A result says whether it was solved, how well and how long it took. The residual norms of a
level are evaluated at the cascade's final x when first asked for (a controller at 1 kHz
rarely reads them; a test or a plot does).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from dcm_stepping.controllers.qp.problem import Level


# a per-solve record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass
class LevelSolution:
    """One solve of a level: w = [z, s], y the row multipliers (copies, OSQP's sign)."""

    w: np.ndarray
    y: np.ndarray
    ok: bool
    status: str
    method: str  # "least squares" (QP solver skipped), "osqp polished", "osqp", "daqp", ...
    iterations: int
    osqp_time_s: float  # the back end's solve (whichever back end), 0 when skipped


def interval_violation(v: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Distance of each v_i to [lower_i, upper_i] (0 inside)."""
    return np.maximum(lower - v, 0.0) + np.maximum(v - upper, 0.0)


class ResidualNorms:
    """||A x - b|| and ||distance of C x to [lower, upper]|| of one level's rows at x, computed
    when first asked for."""

    __slots__ = ("_snapshot", "_x", "__dict__")

    def __init__(self, snapshot: tuple, x: np.ndarray) -> None:
        self._snapshot = snapshot  # see Level.rows_snapshot
        self._x = x

    @cached_property
    def _level(self) -> tuple[np.ndarray, ...]:
        return Level.snapshot_rows(self._snapshot)

    @cached_property
    def equality(self) -> float:
        A, b = self._level[0], self._level[1]
        if not A.shape[0]:
            return 0.0
        e = A @ self._x - b
        return math.sqrt(float(e @ e))

    @cached_property
    def inequality(self) -> float:
        _, _, C, lo, hi = self._level
        if not C.shape[0]:
            return 0.0
        s = interval_violation(C @ self._x, lo, hi)
        return math.sqrt(float(s @ s))


@dataclass(frozen=True)
class LevelResult:
    """How one level went. The norms are evaluated at the cascade's final x.

    equality_residual_norm: ||A x - b|| over all equality rows of the level (unweighted).
    inequality_slack_norm: ||distance of C x to [lower, upper]|| (0 when every row holds).
    solve_time_s: the whole level (matrices, QP, null space; nan where the levels ran in one
        compiled call); osqp_time_s: the QP solver's solve only (OSQP's or the chosen back
        end's).
    rank_consumed: rows this level added to the consumed set (equalities + strict inequalities).
    method: "least squares" (no row active: exact, QP solver skipped), "osqp polished", "osqp"
        (OSQP's polish did not apply), "osqp active set" (OSQP's unfinished iterate finished
        by the checked active-set step), "active set" (OSQP unfinished twice: the primal
        active-set method of :mod:`controllers.qp.active_set`), "daqp" or "proxsuite" (the
        optional back ends),
        "eliminated" (a first level of equations its caller solved, see
        :class:`controllers.hid.rank0_nullspace.NullSpaceStart`), "no freedom" (the levels above
        fixed x), "empty" or "skipped" (after a failed level).
    """

    solved: bool
    status: str
    iterations: int
    solve_time_s: float
    osqp_time_s: float = 0.0
    rank_consumed: int = 0
    method: str = ""
    residuals: ResidualNorms | None = field(default=None, repr=False, compare=False)

    @property
    def equality_residual_norm(self) -> float:
        if self.method == "empty":
            return 0.0
        return math.nan if self.residuals is None else self.residuals.equality

    @property
    def inequality_slack_norm(self) -> float:
        if self.method == "empty":
            return 0.0
        return math.nan if self.residuals is None else self.residuals.inequality


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass
class CascadeResult:
    """One cascade solve. Use ``x`` only when ``solved`` is True.

    infeasible_level: the first physical level whose inequalities needed slack, else None.
    failed_level: the level whose solver status was not "solved" (the levels after it are
        "skipped" and ``x`` is what the levels above it found), else None.
    x_after_level: x as each solved level left it (what each priority adds, for diagnostics).
    levels: one :class:`LevelResult` per level (built when first asked for).
    """

    x: np.ndarray
    solved: bool
    status: str
    infeasible_level: int | None
    failed_level: int | None
    solve_time_s: float
    x_after_level: tuple[np.ndarray, ...] = ()
    level_records: tuple[LevelRecord, ...] = field(default=(), repr=False, compare=False)
    n_levels: int = 0

    @classmethod
    def of_levels(cls, x, records, x_after, failed_level, infeasible_level, t_start_s, n_levels):
        """The result of a cascade that solved `records` (one per level reached) and left x;
        its status names the failed or infeasible level, if any."""
        if failed_level is not None:
            status = f"level {failed_level} failed: {records[failed_level].status}"
        elif infeasible_level is not None:
            status = f"level {infeasible_level} (physical consistency) infeasible: needed slack"
        else:
            status = "solved"
        return cls(
            x=x,
            solved=failed_level is None and infeasible_level is None,
            status=status,
            infeasible_level=infeasible_level,
            failed_level=failed_level,
            solve_time_s=time.perf_counter() - t_start_s,
            x_after_level=tuple(x_after),
            level_records=tuple(records),
            n_levels=n_levels,
        )

    @cached_property
    def levels(self) -> tuple[LevelResult, ...]:
        out = [record.result(self.x) for record in self.level_records]
        skipped = LevelResult(False, "skipped", 0, 0.0, method="skipped")
        return tuple(out + [skipped] * (self.n_levels - len(out)))


class LevelRecord(NamedTuple):
    """What the cascade notes of one level while it solves (cheap), for its LevelResult."""

    level: Level
    rows: tuple | None  # Level.rows_snapshot at the solve (None: an empty level)
    ok: bool
    status: str
    method: str
    iterations: int
    osqp_time_s: float
    solve_time_s: float
    rank_consumed: int

    @classmethod
    def of(cls, level, rows, method: str, sol: LevelSolution | None, time_s: float, rank: int):
        """The record of a level solved by `method`; `sol` the QP solver's solution (None
        when it was not called)."""
        if sol is None:
            status = "empty" if method == "empty" else "solved"
            return cls(level, rows, True, status, method, 0, 0.0, time_s, rank)
        return cls(
            level,
            rows,
            sol.ok,
            sol.status,
            sol.method,
            sol.iterations,
            sol.osqp_time_s,
            time_s,
            rank,
        )

    def result(self, x: np.ndarray) -> LevelResult:
        return LevelResult(
            solved=self.ok,
            status=self.status,
            iterations=self.iterations,
            solve_time_s=self.solve_time_s,
            osqp_time_s=self.osqp_time_s,
            rank_consumed=self.rank_consumed,
            method=self.method,
            residuals=None if self.rows is None else ResidualNorms(self.rows, x),
        )
