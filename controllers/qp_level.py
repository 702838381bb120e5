"""One level of the strict-priority QP cascade: a small dense QP behind a thin interface.

Part of the hierarchical inverse dynamics (HID) of Sec. IV of Khadiv et al. 2016, a cascade of
QPs in the style of Herzog et al. 2016 (:mod:`controllers.qp_cascade` gives the scheme). This
module knows nothing about priorities; for one level it solves

    minimise    1/2 z^T H z + g^T z + 1/2 sum_j slack_weight_j s_j^2
    subject to  lower <= G z + E s <= upper        (n_rows rows)

with E = [0; I]: the slacks s relax the *last* n_slack rows (the level's own inequalities), the
first rows (the held inequalities of the higher levels) are hard. z lives in the null space of
the levels above (n_z = its dimension), so these QPs are small and dense.

First the unconstrained optimum z = -H^-1 g, s = 0 (a Cholesky solve) is checked against every
row: if it satisfies them all it is the exact optimum (KKT with zero multipliers) and no QP
solver is called. Otherwise a back end solves the QP:

* ``osqp`` (the default, OSQP 1.x): one OSQP object per problem shape (n_z, n_slack, n_rows),
  set up once with every entry of H (upper triangle) and of G stored explicitly, so the pattern
  depends only on the shape; later solves only update the ``.data`` vectors and warm start.
* ``daqp`` (optional extra, ``pip install daqp``): DAQP's dual active-set method, exact to its
  active set, for these small dense problems.
* ``proxsuite`` (optional extra): ProxQP's dense back end, one object per shape, warm started.

:func:`available_backends` lists the installed ones.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg.lapack as lapack
import scipy.sparse as sp

LS_TOL = 1e-9
"""How far (absolute) the unconstrained optimum may overshoot a row and still be accepted."""

FROZEN_ROW_TOL = 1e-9
"""A row whose norm in z is below this fraction of its norm in x cannot move at this level."""

OSQP_INFTY = 1e30  # OSQP's infinity: bounds beyond it are one-sided

BACKENDS = ("osqp", "daqp", "proxsuite")


def available_backends() -> tuple[str, ...]:
    """The QP back ends importable here, the default (osqp) first."""
    out = []
    for name in BACKENDS:
        try:
            __import__(name)
        except ImportError:
            continue
        out.append(name)
    return tuple(out)


def check_backend(name: str) -> str:
    """`name` if it is a known, installed back end; else a ValueError saying what to do."""
    if name not in BACKENDS:
        raise ValueError(f"unknown QP solver {name!r}; known: {', '.join(BACKENDS)}")
    if name not in available_backends():
        raise ValueError(
            f"QP solver {name!r} is not installed: pip install {name} "
            "(or pip install 'dcm-stepping[qp]')"
        )
    return name


@dataclass(frozen=True)
class OsqpSettings:
    """Settings of every level's OSQP solver (tolerances also used by the other back ends).

    polishing: OSQP's active-set refinement, on by default: without it the held inequalities of
        higher levels drift by OSQP's primal tolerance (~1e-6) at every level that moves them.
        OSQP 1.1.3 prints "Polishing not needed" to stdout, even with verbose off, whenever no
        constraint is active (osqp/osqp#785); so with polishing on, each level gets a dummy
        variable with an always-active row and that message never comes.
    check_termination: iterations between convergence checks (OSQP's default of 25 makes every
        warm-started solve cost at least 25 iterations).
    accept_inaccurate: count OSQP's "solved inaccurate" as a success (default: a failure, like
        every status but "solved").
    rescue_after_iter: OSQP stops after this many iterations (at most max_iter); an unfinished
        solve is then finished by the checked active-set step of `_active_set_rescue`, and
        only if that fails does OSQP go on to max_iter. 0: no rescue, OSQP alone.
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
    rescue_after_iter: int = 50

    @property
    def first_max_iter(self) -> int:
        if self.rescue_after_iter <= 0:
            return self.max_iter
        return min(self.max_iter, self.rescue_after_iter)

    def as_kwargs(self) -> dict:
        return {
            "eps_abs": self.eps_abs,
            "eps_rel": self.eps_rel,
            "max_iter": self.first_max_iter,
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
    method: str  # "least squares" (OSQP skipped), "osqp polished", "osqp", "daqp", "proxsuite"
    iterations: int
    osqp_time_s: float  # the back end's solve (whichever back end), 0 when skipped


def _p_pattern(n_z: int, n_diag: int) -> tuple[np.ndarray, np.ndarray]:
    """CSC indices/indptr: a dense upper-triangular z-block, then n_diag diagonal entries."""
    counts = np.concatenate([np.arange(1, n_z + 1), np.ones(n_diag, dtype=np.int64)])
    indices = np.concatenate(
        [np.arange(j + 1) for j in range(n_z)] + [n_z + np.arange(n_diag)]
    ).astype(np.int64)
    return indices, np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


def _a_pattern(n_z: int, n_diag: int, n_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """CSC indices/indptr of [G (dense, n_rows x n_z), [0; I_{n_diag}]]."""
    indices = np.concatenate([np.tile(np.arange(n_rows), n_z), np.arange(n_rows - n_diag, n_rows)])
    counts = np.concatenate([np.full(n_z, n_rows), np.ones(n_diag, dtype=np.int64)])
    return indices.astype(np.int64), np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


class _OsqpProblem:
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
        self._p_indices, self._p_indptr = _p_pattern(n_z, self._n_diag)
        self._a_indices, self._a_indptr = _a_pattern(n_z, self._n_diag, self._m)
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
        np.clip(lower, -OSQP_INFTY, OSQP_INFTY, out=self._lower[:n_rows])
        np.clip(upper, -OSQP_INFTY, OSQP_INFTY, out=self._upper[:n_rows])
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


class _DenseProblem:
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


class _DaqpProblem(_DenseProblem):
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


class _ProxsuiteProblem(_DenseProblem):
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


RESCUED_STATUSES = ("maximum iterations reached", "solved inaccurate")
"""OSQP statuses after which its last iterate's active set is tried (`_active_set_rescue`)."""


def _active_set_rescue(H, g, slack_weights, G, lower, upper, slack_coefficients, y_guess):
    """The exact optimum from OSQP's unfinished iterate, or None: OSQP's polish, checked.

    ADMM converges slowly on a level whose objective is flat in some directions (in double
    support the internal contact forces are left to the regularisation level) while rows that
    involve those directions are active. Its last multipliers still name the active rows well:
    solve the KKT system of the QP with those rows as equalities, then check every KKT
    condition (each row within its bounds, each multiplier of the right sign). A failed check
    adds the most violated row or drops the multiplier of the wrong sign, and solves again (a
    few times at most). A result that passes the check is the QP's optimum, to rounding.
    """
    n_z, n_slack, n_rows = H.shape[0], slack_weights.shape[0], G.shape[0]
    n_w = n_z + n_slack
    P = np.zeros((n_w, n_w))
    P[:n_z, :n_z] = H
    P[np.arange(n_z, n_w), np.arange(n_z, n_w)] = slack_weights
    f = np.zeros(n_w)
    f[:n_z] = g
    A = np.zeros((n_rows, n_w))
    A[:, :n_z] = G
    A[np.arange(n_rows - n_slack, n_rows), np.arange(n_z, n_w)] = slack_coefficients
    scale_f = max(1.0, float(np.abs(f).max(initial=0.0)))
    y_tol = 1e-7 * scale_f
    # side: +1 at the upper bound, -1 at the lower, 0 free (equality rows sit at both)
    side = np.where(y_guess > y_tol, 1, np.where(y_guess < -y_tol, -1, 0))
    side[(lower == upper) & np.isfinite(lower)] = 1
    for iteration in range(1, 2 * n_rows + 2):
        active = np.flatnonzero(side)
        target = np.where(side[active] > 0, upper[active], lower[active])
        m = active.size
        K = np.zeros((n_w + m, n_w + m))
        K[:n_w, :n_w] = P
        K[:n_w, n_w:] = A[active].T
        K[n_w:, :n_w] = A[active]
        rhs = np.concatenate([-f, target])
        try:
            sol = np.linalg.solve(K, rhs)
        except np.linalg.LinAlgError:
            sol = np.linalg.lstsq(K, rhs, rcond=None)[0]
        if not np.isfinite(sol).all():
            return None
        w, nu = sol[:n_w], sol[n_w:]
        v = A @ w
        tol = 1e-8 * (1.0 + np.abs(v))
        violation = np.maximum(lower - v - tol, v - upper - tol)
        violation[active] = -np.inf
        eq = lower[active] == upper[active]
        wrong = np.where(eq, 0.0, -nu * side[active])  # > 0: multiplier of the wrong sign
        if wrong.max(initial=0.0) > y_tol:
            side[active[int(np.argmax(wrong))]] = 0
        elif violation.max(initial=-np.inf) > 0.0:
            j = int(np.argmax(violation))
            side[j] = 1 if v[j] > upper[j] else -1
        else:
            y = np.zeros(n_rows)
            y[active] = nu
            return w, y, iteration
    return None


_PROBLEMS = {"osqp": _OsqpProblem, "daqp": _DaqpProblem, "proxsuite": _ProxsuiteProblem}
_EMPTY = np.zeros(0)


class _Counted:
    """A back-end problem whose set-ups are counted by its LevelSolver."""

    __slots__ = ("owner", "problem")

    def __init__(self, owner: LevelSolver, problem) -> None:
        self.owner, self.problem = owner, problem

    def solve(self, *args) -> LevelSolution:
        solution, did_setup = self.problem.solve(*args)
        self.owner.setup_count += int(did_setup)
        return solution


class LevelSolver:
    """The QP solver of one level: one back-end problem per shape, set up once per shape.

    ``setup_count`` counts the set-ups (``osqp.OSQP.setup`` or the back end's equivalent) made
    by this object. A level whose shape comes back (e.g. an active set that toggles the
    freedom left to it) reuses its problem: no new setup.
    """

    def __init__(
        self,
        settings: OsqpSettings | None = None,
        try_least_squares: bool = True,
        backend: str = "osqp",
    ):
        self.settings = settings if settings is not None else OsqpSettings()
        self.try_least_squares = try_least_squares
        self.backend = check_backend(backend) if backend != "osqp" else backend
        self.setup_count = 0
        self.shape: tuple[int, int, int] | None = None
        self._problems: dict[tuple[int, int, int], object] = {}
        self._eye: dict[int, np.ndarray] = {}

    def solve(
        self,
        H: np.ndarray,
        g: np.ndarray,
        slack_weights: np.ndarray,
        G: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        warm: tuple[np.ndarray, np.ndarray] | None = None,
        row_norms: np.ndarray | None = None,
        feasibility_first: bool = False,
    ) -> LevelSolution:
        """Solve the level QP; H (n_z x n_z) symmetric positive definite, bounds may be +-inf.

        warm: a starting point (w = [z, s], row multipliers y) for the back end, or None.
        row_norms: the norms of the rows before their reduction to z (default: those of G);
            a row whose reduced norm is below ``FROZEN_ROW_TOL`` times it cannot move in z and
            is left out (its bounds contain the current value, 0, by construction).
        feasibility_first: the level has no equality rows (H and g are only the tie-breaker
            eps ||z||^2), so any point without slack is an optimum. The back end first looks
            for the nearest such point (||z||^2, hard rows: a well-conditioned projection, no
            multiplier that any row could owe to the level's objective, so y = 0); only when
            there is none does it solve the slack problem.

        The rows are scaled to unit norm before the back end sees them (the multipliers
        returned are those of the unscaled rows): a level's rows mix N m, N and m/s^2.
        """
        n_z, n_slack, n_rows = H.shape[0], slack_weights.shape[0], G.shape[0]
        if self.try_least_squares:
            z = self._least_squares(H, g)
            if z is not None:
                if n_rows == 0:
                    ok = True
                else:
                    v = G @ z
                    ok = bool((v >= lower - LS_TOL).all() and (v <= upper + LS_TOL).all())
                if ok:
                    w = np.concatenate([z, np.zeros(n_slack)]) if n_slack else z
                    y = np.zeros(n_rows)
                    return LevelSolution(w, y, True, "solved", "least squares", 0, 0.0)
        # Unit-norm rows; rows that cannot move are dropped (zero row, infinite bounds).
        norms = np.sqrt(np.einsum("ij,ij->i", G, G))
        reference = norms if row_norms is None else row_norms
        moving = norms > FROZEN_ROW_TOL * reference
        scale = np.divide(1.0, norms, out=np.ones(n_rows), where=moving)
        Gs = G * scale[:, None]
        lo_s, hi_s = lower * scale, upper * scale
        if not moving.all():
            frozen = ~moving
            Gs[frozen] = 0.0
            lo_s[frozen], hi_s[frozen], scale[frozen] = -np.inf, np.inf, 0.0
        y_warm = None
        if warm is not None:
            y_warm = np.divide(warm[1], scale, out=np.zeros(n_rows), where=moving)
        if feasibility_first and n_slack:
            eye = self._eye.get(n_z)
            if eye is None:
                eye = self._eye[n_z] = np.eye(n_z)
            sol = self._problem((n_z, 0, n_rows)).solve(
                eye,
                np.zeros(n_z),
                _EMPTY,
                Gs,
                lo_s,
                hi_s,
                None if warm is None else (warm[0][:n_z], y_warm),
                _EMPTY,
            )
            if sol.ok:
                w = np.concatenate([sol.w, np.zeros(n_slack)])
                return LevelSolution(
                    w,
                    np.zeros(n_rows),
                    True,
                    sol.status,
                    sol.method,
                    sol.iterations,
                    sol.osqp_time_s,
                )
        slack_coefficients = scale[n_rows - n_slack :]
        sol = self._problem((n_z, n_slack, n_rows)).solve(
            H,
            g,
            slack_weights,
            Gs,
            lo_s,
            hi_s,
            None if warm is None else (warm[0], y_warm),
            slack_coefficients,
        )
        rescue = self.backend == "osqp" and self.settings.rescue_after_iter > 0
        if not sol.ok and rescue and sol.status in RESCUED_STATUSES:
            rescued = _active_set_rescue(
                H, g, slack_weights, Gs, lo_s, hi_s, slack_coefficients, sol.y
            )
            if rescued is not None:
                sol = LevelSolution(
                    rescued[0],
                    rescued[1],
                    True,
                    "solved",
                    "osqp active set",
                    sol.iterations + rescued[2],
                    sol.osqp_time_s,
                )
            elif self.settings.max_iter > self.settings.first_max_iter:
                first = sol
                sol = self._problems[(n_z, n_slack, n_rows)].resume(
                    self.settings.max_iter - self.settings.first_max_iter
                )
                sol = LevelSolution(
                    sol.w,
                    sol.y,
                    sol.ok,
                    sol.status,
                    sol.method,
                    first.iterations + sol.iterations,
                    first.osqp_time_s + sol.osqp_time_s,
                )
        if not sol.ok and self.backend == "osqp":
            self._problems[(n_z, n_slack, n_rows)].forget()
        return LevelSolution(
            sol.w, sol.y * scale, sol.ok, sol.status, sol.method, sol.iterations, sol.osqp_time_s
        )

    def _problem(self, shape: tuple[int, int, int]):
        """The back-end problem of this shape (set up on its first solve)."""
        self.shape = shape
        problem = self._problems.get(shape)
        if problem is None:
            problem = self._problems[shape] = _PROBLEMS[self.backend](self.settings, *shape)
        return _Counted(self, problem)

    @staticmethod
    def _least_squares(H: np.ndarray, g: np.ndarray) -> np.ndarray | None:
        if not g.any():
            return np.zeros_like(g)
        factor, info = lapack.dpotrf(H)
        return -lapack.dpotrs(factor, g)[0] if info == 0 else None
