"""The OSQP back end of one cascade level (the default; OSQP 1.x).

One OSQP object per problem shape (n_z, n_slack, n_rows), set up once with every entry of H
(upper triangle) and of G stored explicitly, so the sparsity pattern depends only on the
shape; later solves only update the ``.data`` vectors (through OSQP's compiled solver, fewer
Python layers per call) and warm start.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from dcm_stepping.controllers.qp.backends.registry import OSQP_INFTY, check_bounds
from dcm_stepping.controllers.qp.results import LevelSolution
from dcm_stepping.controllers.qp.settings import OsqpSettings


def upper_triangle_pattern(n_z: int, n_diag: int) -> tuple[np.ndarray, np.ndarray]:
    """CSC indices/indptr: a dense upper-triangular z-block, then n_diag diagonal entries."""
    counts = np.concatenate([np.arange(1, n_z + 1), np.ones(n_diag, dtype=np.int64)])
    indices = np.concatenate(
        [np.arange(j + 1) for j in range(n_z)] + [n_z + np.arange(n_diag)]
    ).astype(np.int64)
    return indices, np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


def constraint_pattern(n_z: int, n_diag: int, n_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """CSC indices/indptr of [G (dense, n_rows x n_z), [0; I_{n_diag}]]."""
    indices = np.concatenate([np.tile(np.arange(n_rows), n_z), np.arange(n_rows - n_diag, n_rows)])
    counts = np.concatenate([np.full(n_z, n_rows), np.ones(n_diag, dtype=np.int64)])
    return indices.astype(np.int64), np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


class OsqpProblem:
    """One OSQP object for one shape (n_z, n_slack, n_rows), set up on its first solve."""

    name = "osqp"

    def __init__(self, settings: OsqpSettings, n_z: int, n_slack: int, n_rows: int) -> None:
        import osqp

        self._osqp = osqp
        self.settings = settings
        self.n_z, self.n_slack, self.n_rows = n_z, n_slack, n_rows
        dummy = 1 if settings.polishing else 0  # always-active row, see OsqpSettings
        self._n_diag = n_slack + dummy
        self._m = n_rows + dummy
        self._n_w = n_z + self._n_diag
        # Row-major lower triangle of a symmetric H == column-major upper triangle (CSC order).
        self._tril = np.tril_indices(n_z)
        self._p_indices, self._p_indptr = upper_triangle_pattern(n_z, self._n_diag)
        self._a_indices, self._a_indptr = constraint_pattern(n_z, self._n_diag, self._m)
        self._nz_p, self._nz_a = self._tril[0].size, self._m * n_z
        self._px = np.ones(self._nz_p + self._n_diag)
        # The [0; I] entries stay 1; the dummy row's z-entries stay explicit zeros.
        self._ax = np.concatenate([np.zeros(self._nz_a), np.ones(self._n_diag)])
        self._ax_z = self._ax[: self._nz_a].reshape(n_z, self._m)[:, :n_rows]
        self._q = np.zeros(self._n_w)
        self._q[n_z + n_slack :] = -1.0  # the dummy variable wants 1, its row holds it at 0
        self._lower = np.zeros(self._m)
        self._upper = np.zeros(self._m)
        self._x0 = np.zeros(self._n_w)
        self._y0 = np.zeros(self._m)
        self._y0[n_rows:] = 1.0  # the dummy row's multiplier at the optimum
        self._solver = None
        self._ext = None  # the compiled solver behind osqp.OSQP (fewer Python layers per call)

    def solve(self, H, g, slack_weights, G, lower, upper, warm, slack_coefficients):
        n_z, n_slack, n_rows = self.n_z, self.n_slack, self.n_rows
        self._px[: self._nz_p] = H[self._tril]
        self._px[self._nz_p : self._nz_p + n_slack] = slack_weights
        np.copyto(self._ax_z, G.T)
        self._ax[self._nz_a : self._nz_a + n_slack] = slack_coefficients
        self._q[:n_z] = g
        lo, hi = self._lower[:n_rows], self._upper[:n_rows]
        np.maximum(lower, -OSQP_INFTY, out=lo)  # clipped to OSQP's infinity (np.clip is slower)
        np.minimum(lo, OSQP_INFTY, out=lo)
        np.minimum(upper, OSQP_INFTY, out=hi)
        np.maximum(hi, -OSQP_INFTY, out=hi)
        check_bounds(lo, hi)  # OSQP would refuse it in its own words; say it in ours
        setup = self._solver is None
        if setup:
            P = sp.csc_matrix((self._px.copy(), self._p_indices, self._p_indptr), (self._n_w,) * 2)
            A = sp.csc_matrix(
                (self._ax.copy(), self._a_indices, self._a_indptr), (self._m, self._n_w)
            )
            self._solver = self._osqp.OSQP()
            self._solver.setup(
                P, self._q.copy(), A, self._lower, self._upper, **self.settings.as_kwargs()
            )
            self._ext = getattr(self._solver, "_solver", None)
            if not all(
                hasattr(self._ext, a) for a in ("update_data_vec", "update_data_mat", "solve")
            ):
                self._ext = None
        elif self._ext is not None:
            self._ext.update_data_vec(q=self._q, l=self._lower, u=self._upper)
            self._ext.update_data_mat(P_x=self._px, P_i=None, A_x=self._ax, A_i=None)
        else:
            self._solver.update(q=self._q, l=self._lower, u=self._upper, Px=self._px, Ax=self._ax)
        if warm is not None:
            w0, y0 = warm
            self._x0[: w0.size] = w0
            self._y0[:n_rows] = y0
            self._solver.warm_start(x=self._x0, y=self._y0)
        return self._run(), setup

    def forget(self) -> None:
        """Never warm start from a failed iterate: back to the cold start."""
        self._solver.warm_start(x=np.zeros(self._n_w), y=np.zeros(self._m))

    def resume(self, extra_iter: int) -> LevelSolution:
        """Go on from the last iterate for up to `extra_iter` more iterations."""
        self._solver.update_settings(max_iter=extra_iter)
        try:
            return self._run()
        finally:
            self._solver.update_settings(max_iter=self.settings.first_max_iter)

    def _run(self) -> LevelSolution:
        n_z, n_slack, n_rows = self.n_z, self.n_slack, self.n_rows
        t0 = time.perf_counter()
        if self._ext is not None:
            self._ext.solve()
            info, solution = self._ext.info, self._ext.solution
        else:
            res = self._solver.solve(raise_error=False)
            info, solution = res.info, res
        solve_time = time.perf_counter() - t0
        status = self._osqp.SolverStatus
        ok = info.status_val == status.OSQP_SOLVED or (
            self.settings.accept_inaccurate and info.status_val == status.OSQP_SOLVED_INACCURATE
        )
        w_full, y_full = np.array(solution.x, dtype=float), np.array(solution.y, dtype=float)
        ok = ok and bool(np.isfinite(w_full.sum() + y_full.sum()))
        return LevelSolution(
            w=w_full[: n_z + n_slack],
            y=y_full[:n_rows],
            ok=ok,
            status=str(info.status),
            method="osqp polished" if info.status_polish == 1 else "osqp",
            iterations=int(info.iter),
            osqp_time_s=solve_time,
        )
