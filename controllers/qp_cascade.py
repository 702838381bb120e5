"""Strict-priority cascade of QPs on OSQP: the hierarchical inverse dynamics (HID) of Sec. IV.

Khadiv et al. 2016 (Sec. IV) compute joint torques with the hierarchical inverse dynamics of
Herzog et al. 2016: tasks and constraints are sorted into priority levels and each level is a
QP solved without disturbing the levels above. Rank 0 is the physical consistency of Eq. 9
(M q'' + N = S^T tau + Jc^T lambda with torque limits and contact constraints); it is a
:class:`Level` like any other, but when its inequalities cannot all be met the result says so
(``infeasible_level=0``, ``solved=False``). The cascade knows nothing about robots: it sees
levels of affine maps in a decision vector x in R^n.

Scheme, for level k = 0, 1, ... with x*_{-1} = 0 and Z_{-1} = I:

* Higher-level equalities are held by a null-space parameterisation x = x*_{k-1} + Z_{k-1} z,
  the columns of Z_{k-1} (n x r) an orthonormal basis of the null space of every row the
  levels above have *consumed* (column-pivoted QR with a rank tolerance). Each level is thus a
  QP in z in R^r only, r the freedom left to it: small, dense and well conditioned.
  Re-imposing a higher level's inexact optimum as an exact equality constraint instead makes
  a QP solver report false infeasibility.
* Higher-level inequalities are held with the slack they were found to need. Level k solves
  over w = [z, s]

      min  sum_i weight_i ||A_i x - b_i||^2 + sum_j weight_j s_j^2 + eps ||z||^2
      s.t. lower_k <= C_k x + s <= upper_k        (its own inequalities, relaxed by s)
           held_lower <= C_h x <= held_upper      (all higher inequalities, hard)

  where each held interval is the original one widened to contain the value C_h x the levels
  above achieved, plus ``hold_tol`` (1e-7) for solver accuracy. So z = 0 is always feasible:
  no false infeasibility, and no lower level can increase a higher level's slack.
* After level k, its equality rows are consumed (Z_k spans the null space of A_k too), so
  lower levels cannot change A_k x, hence its residual. Its strictly active inequality rows
  (|dual| above ``active_dual_tol``) are consumed as well: a row that needed slack, or whose
  multiplier balances level k's gradient, can only stay where it is without making level k
  worse (its optimum in (A_k x, s) is unique), so it is an implicit equality for every lower
  level. Leaving it as an inequality is exact in theory but makes the lower QPs degenerate
  (no interior), where OSQP stalls at max_iter; consuming it is exact and never unsafe (a
  frozen row cannot violate anything above).

One-sided inequalities use ``-np.inf`` / ``np.inf`` bounds. Each level owns a
:class:`controllers.qp_level.LevelSolver` (OSQP by default), which keeps one problem per shape
(r, slacks, rows), set up once and then only updated and warm started (from the level's
previous solution, projected on the current null space). A level whose unconstrained optimum
violates no row skips the QP solver (that optimum is exact), and a level left no freedom by
the levels above is not solved at all. With OSQP, rows hold to its primal tolerance
(eps_abs + eps_rel |C x|, 1e-6) unless its polish succeeds (then to ~1e-9). A level whose
solver status is not "solved" stops the cascade with ``solved=False`` and the status string;
the levels after it are "skipped". The caller picks the fallback; a failed solution is never
passed on as a solved one.

The per-level products (A Z, C Z, the held rows' C_h Z) are formed once per level in the
reduced space; when a level consumes rows, the new basis is Z_{k-1} Q_2 and the held rows'
products are updated by the same small Q_2 rather than recomputed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg.lapack as lapack

from controllers.qp_level import LS_TOL, LevelSolution, LevelSolver, OsqpSettings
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

    regularization: eps of eps ||z||^2, so each level's QP is strictly convex.
    rank_tol: rows to consume are normalised to unit norm and projected on the current null
        space; pivots of their rank-revealing QR below rank_tol count as dependent.
    active_dual_tol: an inequality row is strictly active (and consumed) when |dual| times its
        row norm exceeds active_dual_tol * max(1, ||q||_inf).
    hold_tol: margin added to each newly held inequality interval.
    physical_levels: how many leading levels are physical consistency (rank 0 of Eq. 9; more
        than one when rank 0 is split into several levels).
    infeasible_slack_tol: a physical level whose inequality violation (max abs) exceeds this
        plus the solver's primal tolerance (eps_abs + eps_rel * max |C x|) is reported
        infeasible.
    try_least_squares: first try each level's unconstrained optimum (one Cholesky solve); when
        it violates no row it is the exact optimum and the QP solver is skipped for that level.
    qp_solver: the back end of every level, "osqp" (default) or an optional extra ("daqp",
        "proxsuite"; see :func:`controllers.qp_level.available_backends`).
    """

    regularization: float = 1e-9
    rank_tol: float = 1e-9
    active_dual_tol: float = 1e-6
    hold_tol: float = 1e-7
    physical_levels: int = 1
    infeasible_slack_tol: float = 1e-6
    try_least_squares: bool = True
    osqp: OsqpSettings = field(default_factory=OsqpSettings)
    qp_solver: str = "osqp"


@dataclass(frozen=True)
class LevelResult:
    """How one level went. The norms are evaluated at the cascade's final x.

    equality_residual_norm: ||A x - b|| over all equality rows of the level (unweighted).
    inequality_slack_norm: ||distance of C x to [lower, upper]|| (0 when every row holds).
    solve_time_s: the whole level (matrices, QP, null space); osqp_time_s: the QP solver's
        solve only (OSQP's or the chosen back end's).
    rank_consumed: rows this level added to the consumed set (equalities + strict inequalities).
    method: "least squares" (no row active: exact, QP solver skipped), "osqp polished", "osqp"
        (OSQP's polish did not apply), "daqp" or "proxsuite" (the optional back ends), "no
        freedom" (the levels above fixed x), "empty" or "skipped" (after a failed level).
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
    failed_level: the level whose solver status was not "solved" (the levels after it are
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


def _row_norms(M: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ij,ij->i", M, M))


_EMPTY = np.zeros(0)


class QPCascade:
    """Strict-priority cascade over x in R^n with one persistent QP solver per level."""

    def __init__(self, n: int, settings: CascadeSettings | None = None) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.n = n
        self.settings = settings if settings is not None else CascadeSettings()
        self._solvers: list[LevelSolver] = []
        # per level: (x after it, slacks, row multipliers) of its last QP-solver solve
        self._warm: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = []
        self._eps_eye: dict[int, np.ndarray] = {}

    @property
    def setup_counts(self) -> tuple[int, ...]:
        """How many times each level's QP solver has been set up so far."""
        return tuple(s.setup_count for s in self._solvers)

    def solve(self, levels: Sequence[Level]) -> CascadeResult:
        """Solve the levels in priority order, ``levels[0]`` first (rank 0)."""
        t_start = time.perf_counter()
        n, cfg = self.n, self.settings
        for k, level in enumerate(levels):
            level.check_columns(n, k)
            level.check_finite(k)
        while len(self._solvers) < len(levels):
            self._solvers.append(LevelSolver(cfg.osqp, cfg.try_least_squares, cfg.qp_solver))
            self._warm.append(None)
        del self._solvers[len(levels) :]
        del self._warm[len(levels) :]

        x = np.zeros(n)
        Z: np.ndarray | None = None  # None: the identity (nothing consumed yet)
        r = n  # dimension of the null space Z spans
        # The held inequalities: their row norms, [lo, hi], C_h Z and C_h x.
        held_norms = _EMPTY
        held_lo = held_hi = held_v = _EMPTY
        held_G = np.zeros((0, n))
        results: list[LevelResult] = []
        x_after: list[np.ndarray] = []
        infeasible_level = failed_level = None
        for k, level in enumerate(levels):
            t0 = time.perf_counter()
            A, b, w, C, lo, hi, sw = level.stacked
            m_eq, m_in = A.shape[0], C.shape[0]
            if m_eq == 0 and m_in == 0:
                results.append(LevelResult(True, "empty", 0, 0.0, 0.0, 0.0, method="empty"))
                x_after.append(x)
                continue
            h = held_lo.shape[0]
            vc = C @ x if m_in else _EMPTY
            own_norms = _row_norms(C) if m_in else _EMPTY
            g = None
            if r == 0:  # the levels above fixed x: nothing to solve
                sol, G = _fixed(m_in, h + m_in), None
                v_all = np.concatenate([held_v, vc])
            else:
                AZ = A if Z is None else A @ Z
                Gc = C if Z is None else C @ Z
                G = np.concatenate([held_G, Gc]) if h else Gc
                lower = np.concatenate([held_lo - held_v, lo - vc])
                upper = np.concatenate([held_hi - held_v, hi - vc])
                # The equality rows, unit norm, in z: their QR serves the exact solve below and
                # the null space of this level.
                eq_qr = _qr_rows(A, AZ, cfg.rank_tol) if m_eq else None
                sol = None
                if cfg.try_least_squares:
                    sol = _unconstrained(eq_qr, A, b, x, r, G, lower, upper, m_in)
                if sol is None:
                    if m_eq:
                        # Weighted least squares of the equalities in z, x = x*_{k-1} + Z z.
                        sqrt_w = np.sqrt(w)
                        Ab = sqrt_w[:, None] * AZ
                        H = Ab.T @ Ab
                        H.flat[:: r + 1] += cfg.regularization
                        g = -(Ab.T @ (sqrt_w * (b - A @ x)))
                    else:
                        H, g = self._eps_identity(r), np.zeros(r)
                    sol = self._solvers[k].solve(
                        H,
                        g,
                        sw,
                        G,
                        lower,
                        upper,
                        self._warm_start(k, x, Z, m_in, h + m_in),
                        np.concatenate([held_norms, own_norms]) if h else own_norms,
                        feasibility_first=m_eq == 0,
                    )
                if sol.ok:
                    z = sol.w[:r]
                    if z.any():
                        x = x + (z if Z is None else Z @ z)
                        v_all = np.concatenate([held_v, vc]) + G @ z
                    else:
                        v_all = np.concatenate([held_v, vc])
                    if sol.method != "least squares":
                        self._warm[k] = (x, sol.w[r:], sol.y)
                else:
                    self._warm[k] = None
            if not sol.ok:
                failed_level = k
                results.append(_level_result(sol, time.perf_counter() - t0, 0))
                break
            # Hold every inequality so far: widen its interval to contain the achieved C x.
            if m_in:
                v_own = v_all[h:]
                held_lo = np.concatenate(
                    [np.minimum(held_lo, v_all[:h]), np.minimum(lo, v_own) - cfg.hold_tol]
                )
                held_hi = np.concatenate(
                    [np.maximum(held_hi, v_all[:h]), np.maximum(hi, v_own) + cfg.hold_tol]
                )
                held_norms = np.concatenate([held_norms, own_norms]) if h else own_norms
                if k < cfg.physical_levels and infeasible_level is None:
                    tol = cfg.osqp.eps_abs + cfg.osqp.eps_rel * float(np.abs(v_own).max())
                    if _violation(v_own, lo, hi).max() > cfg.infeasible_slack_tol + tol:
                        infeasible_level = k
            else:
                held_lo, held_hi = np.minimum(held_lo, v_all), np.maximum(held_hi, v_all)
            held_v = v_all
            rank = 0
            if r:
                Z, held_G, rank = self._consume(Z, r, eq_qr, G, held_norms, sol, g)
                r -= rank
            results.append(_level_result(sol, time.perf_counter() - t0, rank))
            x_after.append(x)

        results = [_with_norms(res, lv, x) for res, lv in zip(results, levels, strict=False)]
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

    def _eps_identity(self, r: int) -> np.ndarray:
        eye = self._eps_eye.get(r)
        if eye is None:
            eye = self._eps_eye[r] = self.settings.regularization * np.eye(r)
        return eye

    def _warm_start(self, k: int, x: np.ndarray, Z: np.ndarray | None, n_slack: int, rows: int):
        """Level k's last solution, projected on the current affine space x + range(Z)."""
        warm = self._warm[k]
        if warm is None or warm[1].shape[0] != n_slack or warm[2].shape[0] != rows:
            return None
        dx = warm[0] - x
        z0 = dx if Z is None else Z.T @ dx
        return (np.concatenate([z0, warm[1]]) if n_slack else z0), warm[2]

    def _consume(
        self,
        Z: np.ndarray | None,
        r: int,
        eq_qr: _RowsQR | None,
        G: np.ndarray,
        g_norms: np.ndarray,
        sol: LevelSolution,
        g: np.ndarray | None,
    ) -> tuple[np.ndarray | None, np.ndarray, int]:
        """Remove the level's equality rows and strictly active inequality rows from Z.

        Returns the new basis, the held rows' product with it, and the rank consumed.
        """
        cfg = self.settings
        qr = eq_qr
        if sol.y.shape[0] and sol.y.any():
            g_inf = float(np.abs(g).max(initial=0.0)) if g is not None else 0.0
            dual_tol = cfg.active_dual_tol * max(1.0, g_inf)
            strict = (np.abs(sol.y) * g_norms > dual_tol) & (g_norms > 0.0)
            if strict.any():
                rows = G[strict] / g_norms[strict, None]
                if eq_qr is not None:
                    rows = np.concatenate([eq_qr.rows, rows])
                qr = _qr(rows, cfg.rank_tol)
        if qr is None or qr.rank == 0:
            return Z, G, 0
        n = Z.shape[0] if Z is not None else G.shape[1]
        if qr.rank >= r:
            return np.zeros((n, 0)), np.zeros((G.shape[0], 0)), r
        Q2 = qr.q_full(r)[:, qr.rank :]
        return (Q2 if Z is None else Z @ Q2), G @ Q2, qr.rank


EXACT_PIVOT_TOL = 1e-4
"""The unconstrained optimum of a level whose unit-norm equality rows are independent with
every pivot of their QR above this is solved from that QR directly (min-norm exact solution);
a worse conditioned level goes through the eps-regularised least squares instead."""


class _RowsQR:
    """Column-pivoted QR of (R Z)^T for unit-norm rows R Z (m x r): (R Z)^T P = Q R."""

    __slots__ = ("rows", "qr", "pivots", "tau", "rank", "keep", "_q")

    def __init__(self, rows, qr, pivots, tau, rank, keep=None) -> None:
        self.rows, self.qr, self.pivots, self.tau, self.rank = rows, qr, pivots, tau, rank
        self.keep = keep
        self._q = None

    def q_full(self, r: int) -> np.ndarray:
        """The whole r x r orthogonal factor Q."""
        if self._q is None:
            k = self.tau.shape[0]
            if self.qr.shape[1] >= r:
                self._q = lapack.dorgqr(self.qr[:, :r], self.tau)[0]
            else:
                full = np.empty((r, r))
                full[:, :k] = self.qr[:, :k]
                self._q = lapack.dorgqr(full, self.tau)[0]
        return self._q


def _qr(rows: np.ndarray, rank_tol: float, keep=None) -> _RowsQR | None:
    # Column-pivoted QR of (R Z)^T: the leading columns of Q span the row space of R Z and
    # |diag(R)| decreases, so the rank is a count (the same as with the full projector:
    # Z has orthonormal columns, so (R Z)^T and Z (R Z)^T have the same R factor).
    qr, pivots, tau, _, info = lapack.dgeqp3(rows.T)
    if info != 0:
        return None
    rank = int(np.count_nonzero(np.abs(np.diagonal(qr)) > rank_tol))
    return _RowsQR(rows, qr, pivots, tau, rank, keep)


def _qr_rows(A: np.ndarray, AZ: np.ndarray, rank_tol: float = 1e-9) -> _RowsQR | None:
    """QR of the level's nonzero equality rows, each scaled to unit norm in x."""
    norms = _row_norms(A)
    keep = norms > 0.0
    if keep.all():
        return _qr(AZ / norms[:, None], rank_tol, (None, norms))
    if not keep.any():
        return None
    return _qr(AZ[keep] / norms[keep, None], rank_tol, (keep, norms[keep]))


def _unconstrained(
    eq_qr: _RowsQR | None,
    A: np.ndarray,
    b: np.ndarray,
    x: np.ndarray,
    r: int,
    G: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    n_slack: int,
) -> LevelSolution | None:
    """The level's unconstrained optimum when it is cheap and exact, if it meets every row.

    No equality rows: z = 0. Independent, well-conditioned equality rows: they can all be met,
    whatever their weights, and the min-norm z that meets them comes from their QR. Else None
    (the level solver's least squares, or its QP, decides).
    """
    if eq_qr is None:
        if A.shape[0] and A.any():
            return None
        z = np.zeros(r)
        ok = bool((lower <= LS_TOL).all() and (upper >= -LS_TOL).all())
    else:
        m = eq_qr.rows.shape[0]
        if eq_qr.rank != m or m > r:
            return None
        R = eq_qr.qr[:m, :m]
        if np.abs(np.diagonal(R)).min() < EXACT_PIVOT_TOL:
            return None
        keep, norms = eq_qr.keep
        e = b - A @ x
        e = (e if keep is None else e[keep]) / norms
        # (R Z)[P] = R^T Q^T: R^T (Q1^T z) = e[P], z = Q1 y is the min-norm solution.
        y, info = lapack.dtrtrs(R, e[eq_qr.pivots - 1], lower=0, trans=1)
        if info != 0:
            return None
        z = eq_qr.q_full(r)[:, :m] @ y
        if G.shape[0]:
            v = G @ z
            ok = bool((v >= lower - LS_TOL).all() and (v <= upper + LS_TOL).all())
        else:
            ok = True
    if not ok:
        return None
    w = np.concatenate([z, np.zeros(n_slack)]) if n_slack else z
    return LevelSolution(w, np.zeros(G.shape[0]), True, "solved", "least squares", 0, 0.0)


def _fixed(n_slack: int, n_rows: int) -> LevelSolution:
    return LevelSolution(np.zeros(n_slack), np.zeros(n_rows), True, "solved", "no freedom", 0, 0.0)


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
    if A.shape[0]:
        e = A @ x - b
        eq = math.sqrt(float(e @ e))
    else:
        eq = 0.0
    if C.shape[0]:
        s = _violation(C @ x, lo, hi)
        iq = math.sqrt(float(s @ s))
    else:
        iq = 0.0
    return LevelResult(
        result.solved,
        result.status,
        result.iterations,
        result.solve_time_s,
        eq,
        iq,
        result.osqp_time_s,
        result.rank_consumed,
        result.method,
    )
