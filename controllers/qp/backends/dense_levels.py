"""The optional dense QP back ends of one cascade level: DAQP and ProxSuite (extra ``qp``).

Both see the level's QP over w = [z, s] as dense arrays (:class:`DenseProblem`), one object
per shape, and use the tolerances of :class:`controllers.qp.settings.OsqpSettings`.
"""

from __future__ import annotations

import time

import numpy as np

from dcm_stepping.controllers.qp.backends.registry import OSQP_INFTY
from dcm_stepping.controllers.qp.results import LevelSolution
from dcm_stepping.controllers.qp.settings import OsqpSettings


class DenseProblem:
    """The level QP as dense arrays over w = [z, s] (for the dense back ends)."""

    def __init__(self, n_z: int, n_slack: int, n_rows: int) -> None:
        self.n_z, self.n_slack, self.n_rows = n_z, n_slack, n_rows
        n_w = n_z + n_slack
        self.H = np.zeros((n_w, n_w))
        self.f = np.zeros(n_w)
        self.A = np.zeros((n_rows, n_w))
        self._slack_diag = (np.arange(n_z, n_w), np.arange(n_z, n_w))
        self._slack_rows = (np.arange(n_rows - n_slack, n_rows), np.arange(n_z, n_w))

    def fill(self, H, g, slack_weights, G, slack_coefficients) -> None:
        n_z = self.n_z
        self.H[:n_z, :n_z] = H
        self.H[self._slack_diag] = slack_weights
        self.f[:n_z] = g
        self.A[:, :n_z] = G
        self.A[self._slack_rows] = slack_coefficients


class DaqpProblem(DenseProblem):
    name = "daqp"

    def __init__(self, settings: OsqpSettings, n_z: int, n_slack: int, n_rows: int) -> None:
        import daqp

        super().__init__(n_z, n_slack, n_rows)
        self._daqp = daqp
        self.settings = settings
        self._sense = np.zeros(n_rows, dtype=np.int32)
        self._lower = np.zeros(n_rows)
        self._upper = np.zeros(n_rows)
        self._new = True

    def solve(self, H, g, slack_weights, G, lower, upper, warm, slack_coefficients):
        self.fill(H, g, slack_weights, G, slack_coefficients)
        np.clip(lower, -OSQP_INFTY, OSQP_INFTY, out=self._lower)
        np.clip(upper, -OSQP_INFTY, OSQP_INFTY, out=self._upper)
        self._sense[:] = 0
        if warm is not None:  # start from the previous active set (sign of the multipliers)
            self._sense[np.abs(warm[1]) > 0.0] = 1
        t0 = time.perf_counter()
        w, _, flag, info = self._daqp.solve(
            self.H,
            self.f,
            self.A,
            self._upper,
            self._lower,
            self._sense,
            primal_tol=self.settings.eps_abs,
            iter_limit=self.settings.max_iter,
        )
        solve_time = time.perf_counter() - t0
        w = np.array(w, dtype=float)
        y = np.array(info["lam"], dtype=float)
        ok = flag == 1 and bool(np.isfinite(w.sum() + y.sum()))
        status = "solved" if ok else f"daqp exit flag {flag}"
        new, self._new = self._new, False
        return LevelSolution(w, y, ok, status, "daqp", int(info["iterations"]), solve_time), new


class ProxsuiteProblem(DenseProblem):
    name = "proxsuite"

    def __init__(self, settings: OsqpSettings, n_z: int, n_slack: int, n_rows: int) -> None:
        import proxsuite

        super().__init__(n_z, n_slack, n_rows)
        self._px = proxsuite.proxqp
        self.settings = settings
        self._qp = None

    def solve(self, H, g, slack_weights, G, lower, upper, warm, slack_coefficients):
        self.fill(H, g, slack_weights, G, slack_coefficients)
        lo = np.clip(lower, -OSQP_INFTY, OSQP_INFTY)
        hi = np.clip(upper, -OSQP_INFTY, OSQP_INFTY)
        setup = self._qp is None
        if setup:
            self._qp = self._px.dense.QP(self.H.shape[0], 0, self.n_rows)
            s = self._qp.settings
            s.eps_abs, s.eps_rel, s.verbose = self.settings.eps_abs * 1e-3, 0.0, False
            s.max_iter = self.settings.max_iter
            s.initial_guess = self._px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._qp.init(self.H, self.f, None, None, self.A, lo, hi)
        else:
            self._qp.update(self.H, self.f, None, None, self.A, lo, hi)
        t0 = time.perf_counter()
        self._qp.solve()
        solve_time = time.perf_counter() - t0
        res = self._qp.results
        w, y = np.array(res.x, dtype=float), np.array(res.z, dtype=float)
        ok = res.info.status == self._px.QPSolverOutput.PROXQP_SOLVED and bool(
            np.isfinite(w.sum() + y.sum())
        )
        status = "solved" if ok else str(res.info.status)
        return LevelSolution(w, y, ok, status, "proxsuite", int(res.info.iter), solve_time), setup
