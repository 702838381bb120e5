"""One level of the strict-priority QP cascade: an OSQP problem with a fixed sparsity pattern.

Part of the hierarchical inverse dynamics (HID) of Sec. IV of Khadiv et al. 2016, a cascade of
QPs in the style of Herzog et al. 2016 (:mod:`controllers.qp_cascade` gives the scheme). This
module knows nothing about priorities; for one level it solves

    minimise    1/2 z^T H z + g^T z + 1/2 sum_j slack_weight_j s_j^2
    subject to  lower <= G z + E s <= upper        (n_rows rows)

with E = [0; I]: the slacks s relax the *last* n_slack rows (the level's own inequalities), the
first rows (the held inequalities of the higher levels) are hard.

First the unconstrained optimum z = -H^-1 g, s = 0 (a Cholesky solve) is checked against every
row: if it satisfies them all it is the exact optimum (KKT with zero multipliers) and OSQP is
not called. Otherwise OSQP solves the QP. Every entry of H (upper triangle) and of G is stored
explicitly, even when zero, so the pattern depends only on the shapes (n_z, n_slack, n_rows):
OSQP is set up once per shape, and every later solve only calls
``update(Px=..., q=..., Ax=..., l=..., u=...)`` with the ``.data`` vectors filled through
precomputed index arrays, then warm starts from the previous solution.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import osqp
import scipy.linalg.lapack as lapack
import scipy.sparse as sp

LS_TOL = 1e-9
"""How far (absolute) the unconstrained optimum may overshoot a row and still be accepted."""


@dataclass(frozen=True)
class OsqpSettings:
    """Settings of every level's OSQP solver.

    polishing: OSQP's active-set refinement, on by default: without it the held inequalities of
        higher levels drift by OSQP's primal tolerance (~1e-6) at every level that moves them.
        OSQP 1.1.3 prints "Polishing not needed" to stdout, even with verbose off, whenever no
        constraint is active (osqp/osqp#785); so with polishing on, each level gets a dummy
        variable with an always-active row and that message never comes.
    check_termination: iterations between convergence checks (OSQP's default of 25 makes every
        warm-started solve cost at least 25 iterations).
    accept_inaccurate: count OSQP's "solved inaccurate" as a success (default: a failure, like
        every status but "solved").
    """

    eps_abs: float = 1e-6
    eps_rel: float = 1e-6
    max_iter: int = 4000
    check_termination: int = 10
    polishing: bool = True
    polish_delta: float = 1e-6
    polish_refine_iter: int = 3
    adaptive_rho: bool = True
    accept_inaccurate: bool = False

    def as_kwargs(self) -> dict:
        return {
            "eps_abs": self.eps_abs,
            "eps_rel": self.eps_rel,
            "max_iter": self.max_iter,
            "check_termination": self.check_termination,
            "polishing": self.polishing,
            "delta": self.polish_delta,
            "polish_refine_iter": self.polish_refine_iter,
            "adaptive_rho": self.adaptive_rho,
            "verbose": False,
            "warm_starting": True,
        }


@dataclass(frozen=True)
class LevelSolution:
    """One solve of a level: w = [z, s], y the row multipliers (copies, OSQP's sign)."""

    w: np.ndarray
    y: np.ndarray
    ok: bool
    status: str
    method: str  # "least squares" (no row active, OSQP skipped), "osqp polished" or "osqp"
    iterations: int
    osqp_time_s: float


def _p_pattern(n_z: int, n_diag: int) -> tuple[np.ndarray, np.ndarray]:
    """CSC indices/indptr: a dense upper-triangular z-block, then n_diag diagonal entries."""
    counts = np.concatenate([np.arange(1, n_z + 1), np.ones(n_diag, dtype=np.int64)])
    indices = np.concatenate([np.arange(j + 1) for j in range(n_z)] + [n_z + np.arange(n_diag)])
    return indices.astype(np.int64), np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


def _a_pattern(n_z: int, n_diag: int, n_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """CSC indices/indptr of [G (dense, n_rows x n_z), [0; I_{n_diag}]]."""
    indices = np.concatenate([np.tile(np.arange(n_rows), n_z), np.arange(n_rows - n_diag, n_rows)])
    counts = np.concatenate([np.full(n_z, n_rows), np.ones(n_diag, dtype=np.int64)])
    return indices.astype(np.int64), np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


class LevelSolver:
    """The OSQP object of one level, set up again only when the level's shapes change.

    ``setup_count`` counts the calls to ``osqp.OSQP.setup`` made by this object.
    """

    def __init__(self, settings: OsqpSettings | None = None, try_least_squares: bool = True):
        self.settings = settings if settings is not None else OsqpSettings()
        self.try_least_squares = try_least_squares
        self.setup_count = 0
        self.shape: tuple[int, int, int] | None = None
        self._solver: osqp.OSQP | None = None
        self._warm: tuple[np.ndarray, np.ndarray] | None = None

    def _allocate(self, n_z: int, n_slack: int, n_rows: int) -> None:
        self.shape = (n_z, n_slack, n_rows)
        dummy = 1 if self.settings.polishing else 0  # always-active row, see OsqpSettings
        self._n_diag = n_slack + dummy
        self._m = n_rows + dummy
        # Row-major lower triangle of a symmetric H == column-major upper triangle (CSC order).
        self._tril = np.tril_indices(n_z)
        self._p_indices, self._p_indptr = _p_pattern(n_z, self._n_diag)
        self._a_indices, self._a_indptr = _a_pattern(n_z, self._n_diag, self._m)
        self._nz_p, self._nz_a = self._tril[0].size, self._m * n_z
        self._px = np.ones(self._nz_p + self._n_diag)
        # The [0; I] entries stay 1; the dummy row's z-entries stay explicit zeros.
        self._ax = np.concatenate([np.zeros(self._nz_a), np.ones(self._n_diag)])
        self._q = np.zeros(n_z + self._n_diag)
        self._q[n_z + n_slack :] = -1.0  # the dummy variable wants 1, its row holds it at 0
        self._lower = np.zeros(self._m)
        self._upper = np.zeros(self._m)
        self._solver = None
        self._warm = None

    def solve(
        self,
        H: np.ndarray,
        g: np.ndarray,
        slack_weights: np.ndarray,
        G: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> LevelSolution:
        """Solve the level QP; H (n_z x n_z) symmetric positive definite, bounds may be +-inf."""
        n_z, n_slack, n_rows = H.shape[0], slack_weights.shape[0], G.shape[0]
        if self.try_least_squares:
            factor, info = lapack.dpotrf(H)
            z = -lapack.dpotrs(factor, g)[0] if info == 0 else None
            v = None if z is None else G @ z
            if z is not None and np.all(v >= lower - LS_TOL) and np.all(v <= upper + LS_TOL):
                w = np.concatenate([z, np.zeros(n_slack)])
                y = np.zeros(n_rows)
                if self._warm is not None and self.shape == (n_z, n_slack, n_rows):
                    self._warm = (np.concatenate([w, self._warm[0][w.size :]]), self._warm[1])
                return LevelSolution(w, y, True, "solved", "least squares", 0, 0.0)
        if self.shape != (n_z, n_slack, n_rows):
            self._allocate(n_z, n_slack, n_rows)
        self._px[: self._nz_p] = H[self._tril]
        self._px[self._nz_p : self._nz_p + n_slack] = slack_weights
        np.copyto(self._ax[: self._nz_a].reshape(n_z, self._m)[:, :n_rows], G.T)
        self._q[:n_z] = g
        self._lower[:n_rows], self._upper[:n_rows] = lower, upper
        if self._solver is None:
            n_w = n_z + self._n_diag
            P = sp.csc_matrix((self._px.copy(), self._p_indices, self._p_indptr), shape=(n_w, n_w))
            A = sp.csc_matrix((self._ax.copy(), self._a_indices, self._a_indptr), (self._m, n_w))
            self._solver = osqp.OSQP()
            self._solver.setup(
                P, self._q.copy(), A, self._lower, self._upper, **self.settings.as_kwargs()
            )
            self.setup_count += 1
        else:
            self._solver.update(q=self._q, l=self._lower, u=self._upper, Px=self._px, Ax=self._ax)
            if self._warm is not None:
                self._solver.warm_start(x=self._warm[0], y=self._warm[1])
        t0 = time.perf_counter()
        res = self._solver.solve(raise_error=False)
        osqp_time = time.perf_counter() - t0
        ok = res.info.status_val == osqp.SolverStatus.OSQP_SOLVED or (
            self.settings.accept_inaccurate
            and res.info.status_val == osqp.SolverStatus.OSQP_SOLVED_INACCURATE
        )
        w_full, y_full = np.array(res.x, dtype=float), np.array(res.y, dtype=float)
        ok = ok and bool(np.all(np.isfinite(w_full)) and np.all(np.isfinite(y_full)))
        if ok:
            self._warm = (w_full, y_full)
        else:  # never warm start from a failed iterate: back to the cold start
            self._warm = (np.zeros_like(self._q), np.zeros(self._m))
        return LevelSolution(
            w=w_full[: n_z + n_slack],
            y=y_full[:n_rows],
            ok=ok,
            status=str(res.info.status),
            method="osqp polished" if res.info.status_polish == 1 else "osqp",
            iterations=int(res.info.iter),
            osqp_time_s=osqp_time,
        )
