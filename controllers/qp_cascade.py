"""Strict-priority cascade of QPs on OSQP: the hierarchical inverse dynamics (HID) of Sec. IV.

Khadiv et al. 2016 (Sec. IV) compute joint torques with the hierarchical inverse dynamics of
Herzog et al. 2016: tasks and constraints are sorted into priority levels and each level is a
QP solved without disturbing the levels above. Rank 0 is the physical consistency of Eq. 9
(M q'' + N = S^T tau + Jc^T lambda with torque limits and contact constraints); it is a
:class:`Level` like any other, but when its inequalities cannot all be met the result says so
(``infeasible_level=0``, ``solved=False``). The cascade knows nothing about robots: it sees
levels of affine maps in a decision vector x in R^n.

Scheme, for level k = 0, 1, ... with x*_{-1} = 0 and N_{-1} = I:

* Higher-level equalities are held by a null-space parameterisation x = x*_{k-1} + N_{k-1} z,
  N_{k-1} the n x n orthogonal projector onto the null space of every row the levels above
  have *consumed* (rank-revealing QR with a rank tolerance). Re-imposing a higher level's
  inexact optimum as an exact equality constraint instead makes OSQP report false
  infeasibility. The projector (not a basis) keeps z in R^n whatever the ranks, so the OSQP
  sparsity pattern never changes. The directions N z = 0 do not move x; they get unit
  curvature, the others a tiny regulariser eps, so P is positive definite.
* Higher-level inequalities are held with the slack they were found to need. Level k solves
  over w = [z, s]

      min  sum_i weight_i ||A_i x - b_i||^2 + sum_j weight_j s_j^2 + eps ||N z||^2 + ||z - N z||^2
      s.t. lower_k <= C_k x + s <= upper_k        (its own inequalities, relaxed by s)
           held_lower <= C_h x <= held_upper      (all higher inequalities, hard)

  where each held interval is the original one widened to contain the value C_h x the levels
  above achieved, plus ``hold_tol`` (1e-7) for OSQP accuracy. So z = 0 is always feasible:
  no false infeasibility, and no lower level can increase a higher level's slack.
* After level k, its equality rows are consumed (N_k projects out A_k too), so lower levels
  cannot change A_k x, hence its residual. Its strictly active inequality rows (|OSQP dual|
  above ``active_dual_tol``) are consumed as well: a row that needed slack, or whose
  multiplier balances level k's gradient, can only stay where it is without making level k
  worse (its optimum in (A_k x, s) is unique), so it is an implicit equality for every lower
  level. Leaving it as an inequality is exact in theory but makes the lower QPs degenerate
  (no interior), where OSQP stalls at max_iter; consuming it is exact and never unsafe (a
  frozen row cannot violate anything above).

One-sided inequalities use ``-np.inf`` / ``np.inf`` bounds. Each level owns one OSQP object
(:class:`controllers.qp_level.LevelSolver`), set up once with a fixed dense pattern, then only
updated and warm started; set up again only when the level's shapes (inequality rows) change.
A level whose unconstrained optimum violates no row skips OSQP (that optimum is exact), and a
level left no freedom by the levels above is not solved at all. With OSQP, rows hold to its
primal tolerance (eps_abs + eps_rel |C x|, 1e-6) unless its polish succeeds (then to ~1e-9).
A level whose OSQP status is not "solved" stops the cascade with ``solved=False`` and the
status string; the levels after it are "skipped". The caller picks the fallback; a failed
solution is never passed on as a solved one.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg.lapack as lapack

from controllers.qp_level import LevelSolution, LevelSolver, OsqpSettings
from controllers.qp_tasks import EqualityTask, InequalityTask, Level

__all__ = [
    "CascadeResult",
    "CascadeSettings",
    "EqualityTask",
    "InequalityTask",
    "Level",
    "LevelResult",
    "OsqpSettings",
    "QPCascade",
]


@dataclass(frozen=True)
class CascadeSettings:
    """Numerical settings of the cascade (the module docstring gives the scheme).

    regularization: eps of eps ||N z||^2, so each level's P is positive definite.
    rank_tol: rows to consume are normalised to unit norm and projected with N_{k-1}; pivots of
        their rank-revealing QR below rank_tol count as dependent.
    active_dual_tol: an inequality row is strictly active (and consumed) when |dual| times its
        row norm exceeds active_dual_tol * max(1, ||q||_inf).
    hold_tol: margin added to each newly held inequality interval.
    physical_levels: how many leading levels are physical consistency (rank 0 of Eq. 9; more
        than one when rank 0 is split into several levels).
    infeasible_slack_tol: a physical level whose inequality violation (max abs) exceeds this
        plus OSQP's primal tolerance (eps_abs + eps_rel * max |C x|) is reported infeasible.
    try_least_squares: first try each level's unconstrained optimum (one Cholesky solve); when
        it violates no row it is the exact optimum and OSQP is skipped for that level.
    """

    regularization: float = 1e-9
    rank_tol: float = 1e-9
    active_dual_tol: float = 1e-6
    hold_tol: float = 1e-7
    physical_levels: int = 1
    infeasible_slack_tol: float = 1e-6
    try_least_squares: bool = True
    osqp: OsqpSettings = field(default_factory=OsqpSettings)


@dataclass(frozen=True)
class LevelResult:
    """How one level went. The norms are evaluated at the cascade's final x.

    equality_residual_norm: ||A x - b|| over all equality rows of the level (unweighted).
    inequality_slack_norm: ||distance of C x to [lower, upper]|| (0 when every row holds).
    solve_time_s: the whole level (matrices, OSQP, projector); osqp_time_s: OSQP's solve only.
    rank_consumed: rows this level added to the consumed set (equalities + strict inequalities).
    method: "least squares" (no row active: exact, OSQP skipped), "osqp polished", "osqp"
        (OSQP's polish did not apply), "no freedom" (the levels above fixed x), "empty" or
        "skipped" (after a failed level).
    """

    solved: bool
    status: str
    iterations: int
    solve_time_s: float
    equality_residual_norm: float
    inequality_slack_norm: float
    osqp_time_s: float = 0.0
    rank_consumed: int = 0
    method: str = ""


@dataclass(frozen=True)
class CascadeResult:
    """One cascade solve. Use ``x`` only when ``solved`` is True.

    infeasible_level: the first physical level whose inequalities needed slack, else None.
    failed_level: the level whose OSQP status was not "solved" (the levels after it are
        "skipped" and ``x`` is what the levels above it found), else None.
    x_after_level: x as each solved level left it (what each priority adds, for diagnostics).
    """

    x: np.ndarray
    solved: bool
    status: str
    levels: tuple[LevelResult, ...]
    infeasible_level: int | None
    failed_level: int | None
    solve_time_s: float
    x_after_level: tuple[np.ndarray, ...] = ()


def _violation(v: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    return np.maximum(lower - v, 0.0) + np.maximum(v - upper, 0.0)


class QPCascade:
    """Strict-priority cascade over x in R^n with one persistent OSQP object per level."""

    def __init__(self, n: int, settings: CascadeSettings | None = None) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.n = n
        self.settings = settings if settings is not None else CascadeSettings()
        self._solvers: list[LevelSolver] = []
        self._eye = np.eye(n)

    @property
    def setup_counts(self) -> tuple[int, ...]:
        """How many times each level's OSQP object has been set up so far."""
        return tuple(s.setup_count for s in self._solvers)

    def solve(self, levels: Sequence[Level]) -> CascadeResult:
        """Solve the levels in priority order, ``levels[0]`` first (rank 0)."""
        t_start = time.perf_counter()
        n, cfg = self.n, self.settings
        for k, level in enumerate(levels):
            level.check_columns(n, k)
        while len(self._solvers) < len(levels):
            self._solvers.append(LevelSolver(cfg.osqp, cfg.try_least_squares))
        del self._solvers[len(levels) :]

        x, N = np.zeros(n), self._eye.copy()
        held_C, held_lo, held_hi = np.zeros((0, n)), np.zeros(0), np.zeros(0)
        results: list[LevelResult] = []
        x_after: list[np.ndarray] = []
        infeasible_level = failed_level = None
        free = n  # dimension of the null space N projects onto
        for k, level in enumerate(levels):
            t0 = time.perf_counter()
            A, b, w, C, lo, hi, sw = level.stacked
            if A.shape[0] == 0 and C.shape[0] == 0:
                results.append(LevelResult(True, "empty", 0, 0.0, 0.0, 0.0, method="empty"))
                x_after.append(x)
                continue
            # Rows: the held higher inequalities (hard), then the level's own (with slack).
            C_all = np.concatenate([held_C, C])
            if free == 0:  # the levels above fixed x: nothing to solve
                sol, g = _fixed(n + C.shape[0], C_all.shape[0]), np.zeros(n)
            else:
                # Weighted least squares of the equalities in z, with x = x*_{k-1} + N z.
                sqrt_w = np.sqrt(w)
                Ab = sqrt_w[:, None] * (A @ N)
                H = Ab.T @ Ab + cfg.regularization * N + (self._eye - N)
                g = -Ab.T @ (sqrt_w * (b - A @ x))
                Cx = C_all @ x
                lower = np.concatenate([held_lo, lo]) - Cx
                upper = np.concatenate([held_hi, hi]) - Cx
                sol = self._solvers[k].solve(H, g, sw, C_all @ N, lower, upper)
                if sol.ok:
                    x = x + N @ sol.w[:n]
            if not sol.ok:
                failed_level = k
                results.append(_level_result(sol, time.perf_counter() - t0, 0))
                break
            # Hold every inequality so far: widen its interval to contain the achieved C x.
            v = C_all @ x
            m = held_C.shape[0]
            held_lo = np.concatenate(
                [np.minimum(held_lo, v[:m]), np.minimum(lo, v[m:]) - cfg.hold_tol]
            )
            held_hi = np.concatenate(
                [np.maximum(held_hi, v[:m]), np.maximum(hi, v[m:]) + cfg.hold_tol]
            )
            held_C = C_all
            if k < cfg.physical_levels and C.shape[0] and infeasible_level is None:
                osqp_tol = cfg.osqp.eps_abs + cfg.osqp.eps_rel * float(np.abs(v[m:]).max())
                if _violation(v[m:], lo, hi).max() > cfg.infeasible_slack_tol + osqp_tol:
                    infeasible_level = k
            rank = 0
            if free:
                N, rank = self._consume(N, A, C_all, sol, g)
                free -= rank
            results.append(_level_result(sol, time.perf_counter() - t0, rank))
            x_after.append(x)

        results = [_with_norms(r, lv, x) for r, lv in zip(results, levels, strict=False)]
        results += [LevelResult(False, "skipped", 0, 0.0, np.nan, np.nan, method="skipped")] * (
            len(levels) - len(results)
        )
        if failed_level is not None:
            status = f"level {failed_level} failed: {results[failed_level].status}"
        elif infeasible_level is not None:
            status = f"level {infeasible_level} (physical consistency) infeasible: needed slack"
        else:
            status = "solved"
        return CascadeResult(
            x=x,
            solved=failed_level is None and infeasible_level is None,
            status=status,
            levels=tuple(results),
            infeasible_level=infeasible_level,
            failed_level=failed_level,
            solve_time_s=time.perf_counter() - t_start,
            x_after_level=tuple(x_after),
        )

    def _consume(
        self, N: np.ndarray, A: np.ndarray, C_all: np.ndarray, sol: LevelSolution, g: np.ndarray
    ) -> tuple[np.ndarray, int]:
        """Project the level's equality rows and strictly active inequality rows out of N."""
        cfg = self.settings
        c_norms = np.linalg.norm(C_all, axis=1)
        dual_tol = cfg.active_dual_tol * max(1.0, float(np.abs(g).max(initial=0.0)))
        strict = np.abs(sol.y) * c_norms > dual_tol
        R = np.concatenate([A, C_all[strict]])
        norms = np.concatenate([np.linalg.norm(A, axis=1), c_norms[strict]])
        keep = norms > 0.0
        if not keep.any():
            return N, 0
        RN = (R[keep] / norms[keep, None]) @ N
        # Column-pivoted QR of (R N)^T: the leading columns of Q span the row space of R N and
        # |diag(R)| decreases, so the rank is a count.
        qr, _, tau, _, info = lapack.dgeqp3(RN.T)
        rank = int(np.count_nonzero(np.abs(np.diag(qr)) > cfg.rank_tol)) if info == 0 else 0
        if rank:
            Q = lapack.dorgqr(qr[:, :rank], tau[:rank])[0]
            N = N - Q @ Q.T
        return N, rank


def _fixed(n_w: int, n_rows: int) -> LevelSolution:
    return LevelSolution(np.zeros(n_w), np.zeros(n_rows), True, "solved", "no freedom", 0, 0.0)


def _level_result(sol: LevelSolution, time_s: float, rank: int) -> LevelResult:
    return LevelResult(
        solved=sol.ok,
        status=sol.status,
        iterations=sol.iterations,
        solve_time_s=time_s,
        equality_residual_norm=np.nan,
        inequality_slack_norm=np.nan,
        osqp_time_s=sol.osqp_time_s,
        rank_consumed=rank,
        method=sol.method,
    )


def _with_norms(result: LevelResult, level: Level, x: np.ndarray) -> LevelResult:
    A, b, _, C, lo, hi, _ = level.stacked
    eq = float(np.linalg.norm(A @ x - b)) if A.shape[0] else 0.0
    iq = float(np.linalg.norm(_violation(C @ x, lo, hi))) if C.shape[0] else 0.0
    return replace(result, equality_residual_norm=eq, inequality_slack_norm=iq)
