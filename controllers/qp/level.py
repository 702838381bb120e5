"""One level of the strict-priority QP cascade: a small dense QP behind a thin interface.

Part of the hierarchical inverse dynamics (HID) of Sec. IV of Khadiv et al. 2016, a cascade of
QPs in the style of Herzog et al. 2016 (:mod:`controllers.qp.cascade` gives the scheme). This
module knows nothing about priorities; for one level it solves

    minimise    1/2 z^T H z + g^T z + 1/2 sum_j slack_weight_j s_j^2
    subject to  lower <= G z + E s <= upper        (n_rows rows)

with E = [0; I]: the slacks s relax the *last* n_slack rows (the level's own inequalities), the
first rows (the held inequalities of the higher levels) are hard. z lives in the null space of
the levels above (n_z = its dimension), so these QPs are small and dense.

First the unconstrained optimum z = -H^-1 g, s = 0 (a Cholesky solve) is checked against every
row: if it satisfies them all it is the exact optimum (KKT with zero multipliers) and no QP
solver is called. A level without equality rows (rank 0's inequalities: H = eps I, g = 0) has
a QP that is a projection with soft rows, solved exactly by
:func:`controllers.qp.active_set.nearest_point`. Otherwise a back end
(:mod:`controllers.qp.backends.registry`; OSQP by default) solves the QP, and an unfinished OSQP
solve is finished by the checked active-set step of :mod:`controllers.qp.active_set`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg.lapack as lapack

from dcm_stepping.controllers.qp.active_set import (
    RESCUED_STATUSES,
    active_set_rescue,
    nearest_point,
    primal_active_set,
)
from dcm_stepping.controllers.qp.backends.registry import (
    available_backends,
    check_backend,
    problem_class,
)
from dcm_stepping.controllers.qp.nullspace import row_norms as _row_norms
from dcm_stepping.controllers.qp.results import LevelSolution
from dcm_stepping.controllers.qp.settings import OsqpSettings

__all__ = [
    "FROZEN_ROW_TOL",
    "LS_TOL",
    "LevelSolution",
    "LevelSolver",
    "OsqpSettings",
    "available_backends",
    "check_backend",
]

LS_TOL = 1e-9
"""How far (absolute) the unconstrained optimum may overshoot a row and still be accepted."""

FROZEN_ROW_TOL = 1e-9
"""A row whose norm in z is below this fraction of its norm in x cannot move at this level."""

_EMPTY = np.zeros(0)


def movable_bounds(G, lower, upper, norms_x) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) with the rows that cannot move in z left out (bounds -inf, inf): a row
    whose norm in z is below ``FROZEN_ROW_TOL`` times its norm in x, `norms_x` (its bounds
    contain the current value, 0, by construction; held to them, a tiny row would demand a
    huge z). The bounds themselves when every row can move."""
    frozen = _row_norms(G) <= FROZEN_ROW_TOL * norms_x
    if not np.count_nonzero(frozen):
        return lower, upper
    return np.where(frozen, -np.inf, lower), np.where(frozen, np.inf, upper)


def within(v: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """Every v_i in [lower_i - LS_TOL, upper_i + LS_TOL]."""
    n = v.shape[0]  # (count_nonzero: numpy's all() costs several times more here)
    return np.count_nonzero(v >= lower - LS_TOL) == n and np.count_nonzero(v <= upper + LS_TOL) == n


def _with_totals(sol: LevelSolution, iterations: int, osqp_time_s: float) -> LevelSolution:
    return LevelSolution(sol.w, sol.y, sol.ok, sol.status, sol.method, iterations, osqp_time_s)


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
        # imported now, not at the first active row in the middle of a control loop
        self._problem_class = problem_class(self.backend)
        self.setup_count = 0
        self.shape: tuple[int, int, int] | None = None
        self._problems: dict[tuple[int, int, int], object] = {}
        self._eye: dict[int, np.ndarray] = {}
        self._nearest_sides: dict[tuple[int, int], np.ndarray] = {}  # nearest_point's

    def solve(
        self,
        H: np.ndarray,
        g: np.ndarray,
        slack_weights: np.ndarray,
        G: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        warm: tuple[np.ndarray, np.ndarray] | None = None,
        row_norms: np.ndarray | Callable[[], np.ndarray] | None = None,
        feasibility_first: bool = False,
    ) -> LevelSolution:
        """Solve the level QP; H (n_z x n_z) symmetric positive definite, bounds may be +-inf.

        warm: a starting point (w = [z, s], row multipliers y) for the back end, or None.
        row_norms: the norms of the rows before their reduction to z (default: those of G;
            a function: called only when the QP solver is needed);
            a row whose reduced norm is below ``FROZEN_ROW_TOL`` times it cannot move in z and
            is left out (its bounds contain the current value, 0, by construction).
        feasibility_first: the level has no equality rows that move z, so H = eps I and g = 0
            (only the tie-breaker) and any point without slack is an optimum as eps -> 0. Its
            QP is then a projection (``_slack_projection``), solved exactly first
            (``try_least_squares``): where the rows can be met the slack is O(eps) and the
            point is the nearest one without slack; the multipliers are the QP's own, eps
            times the projection's, so rows that rank 0 has to move x far to meet pass the
            cascade's dual tolerance and are pinned for the levels below (docs/speed.md: the
            nearest point without slack and y = 0, pinning nothing, lowered the push map). When
            the exact step gives up, the back end: first the
            nearest point without slack (hard rows, y = 0), then the slack problem.

        The rows are scaled to unit norm before the back end sees them (the multipliers
        returned are those of the unscaled rows): a level's rows mix N m, N and m/s^2.
        """
        n_z, n_slack, n_rows = H.shape[0], slack_weights.shape[0], G.shape[0]
        if self.try_least_squares:
            if feasibility_first:  # H = eps I, g = 0: z = 0, if no row excludes it
                feasible = not n_rows or (
                    max(lower.tolist()) <= LS_TOL and min(upper.tolist()) >= -LS_TOL
                )
                z = np.zeros(n_z) if feasible else None
            else:
                z = self._least_squares(H, g)
                if z is not None and n_rows and not within(G @ z, lower, upper):
                    z = None
            if z is not None:
                w = np.concatenate([z, np.zeros(n_slack)]) if n_slack else z
                return LevelSolution(w, np.zeros(n_rows), True, "solved", "least squares", 0, 0.0)
        # Unit-norm rows; rows that cannot move are dropped (zero row, infinite bounds).
        norms = np.sqrt(np.einsum("ij,ij->i", G, G))
        if callable(row_norms):
            row_norms = row_norms()
        reference = norms if row_norms is None else row_norms
        moving = norms > FROZEN_ROW_TOL * reference
        scale = np.divide(1.0, norms, out=np.ones(n_rows), where=moving)
        Gs = G * scale[:, None]
        lo_s, hi_s = lower * scale, upper * scale
        if np.count_nonzero(moving) < n_rows:
            frozen = ~moving
            Gs[frozen] = 0.0
            lo_s[frozen], hi_s[frozen], scale[frozen] = -np.inf, np.inf, 0.0
        if feasibility_first and n_slack and self.try_least_squares:
            exact = self._slack_projection(float(H[0, 0]), slack_weights, Gs, lo_s, hi_s, scale)
            if exact is not None:
                return exact
        y_warm = None  # the back end's warm start, for the scaled rows
        if warm is not None:
            y_warm = np.divide(warm[1], scale, out=np.zeros(n_rows), where=moving)
        if feasibility_first and n_slack:
            sol = self._nearest_feasible(n_z, n_rows, Gs, lo_s, hi_s, warm, y_warm)
            if sol is not None:
                w = np.concatenate([sol.w, np.zeros(n_slack)])
                y = np.zeros(n_rows)
                return LevelSolution(
                    w, y, True, sol.status, sol.method, sol.iterations, sol.osqp_time_s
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
        if not sol.ok:
            sol = self._finish(sol, (H, g, slack_weights, Gs, lo_s, hi_s, slack_coefficients))
        if not sol.ok and self.backend == "osqp":
            self._problems[(n_z, n_slack, n_rows)].forget()
        return LevelSolution(
            sol.w, sol.y * scale, sol.ok, sol.status, sol.method, sol.iterations, sol.osqp_time_s
        )

    def _slack_projection(self, eps, slack_weights, Gs, lo_s, hi_s, scale):
        """A feasibility-only level's QP, exactly: min eps/2 ||z||^2 + 1/2 sum_j w_j s_j^2 over
        lo_s <= Gs z + E (c s) <= hi_s (c: the own rows' scale, E = [0; I]). Divided by eps,
        with t = sqrt(w / eps) s, it is 1/2 ||z||^2 + 1/2 ||t||^2 over rows Gs z + D t, D =
        c sqrt(eps / w) on the own rows: :func:`controllers.qp.active_set.nearest_point` with
        the compliance D^2 finds it exactly (warm started from the working set last kept for
        this shape). Its multipliers times eps are the QP's, those of the unscaled rows times
        c; s = -c eps y / w. Returns the LevelSolution, or None when it gives up.
        """
        n_rows, n_slack = Gs.shape[0], slack_weights.shape[0]
        own = scale[n_rows - n_slack :]
        compliance = np.zeros(n_rows)
        compliance[n_rows - n_slack :] = own * own * (eps / slack_weights)
        key = Gs.shape
        exact = nearest_point(Gs, lo_s, hi_s, self._nearest_sides.get(key), None, compliance)
        if exact is None:
            self._nearest_sides.pop(key, None)
            return None
        z, y, _, self._nearest_sides[key], steps = exact
        y *= eps  # the QP's multipliers of the scaled rows
        slack = -own * y[n_rows - n_slack :] / slack_weights
        w = np.concatenate([z, slack])
        return LevelSolution(w, y * scale, True, "solved", "nearest point", steps, 0.0)

    def _nearest_feasible(self, n_z, n_rows, Gs, lo_s, hi_s, warm, y_warm):
        """min ||z||^2 with every row hard (no slack), or None when no such z exists."""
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
        return sol if sol.ok else None

    def _finish(self, sol: LevelSolution, qp: tuple) -> LevelSolution:
        """An unfinished OSQP solve: the checked active-set step from its iterate; failing
        that, OSQP again from a cold start (a warm start from a neighbouring tick can be far
        from this optimum along the level's flat directions) and the active-set step from
        that iterate; failing that, more OSQP iterations up to max_iter."""
        cfg = self.settings
        if self.backend != "osqp" or cfg.rescue_after_iter <= 0:
            return sol
        if sol.status not in RESCUED_STATUSES:
            return sol
        problem = self._problems[(qp[0].shape[0], qp[2].shape[0], qp[3].shape[0])]
        iterations, osqp_time = sol.iterations, sol.osqp_time_s
        for attempt in range(2):
            rescued = active_set_rescue(*qp, sol.y)
            if rescued is not None:
                w, y, steps = rescued
                method = "osqp active set"
                return LevelSolution(w, y, True, "solved", method, iterations + steps, osqp_time)
            if attempt == 0:
                problem.forget()
                sol = problem.resume(cfg.first_max_iter)
                iterations, osqp_time = iterations + sol.iterations, osqp_time + sol.osqp_time_s
                if sol.ok or sol.status not in RESCUED_STATUSES:
                    return _with_totals(sol, iterations, osqp_time)
        exact = primal_active_set(*qp)
        if exact is not None:
            w, y, steps = exact
            method = "active set"
            return LevelSolution(w, y, True, "solved", method, iterations + steps, osqp_time)
        if cfg.max_iter <= iterations:
            return sol
        more = problem.resume(cfg.max_iter - iterations)
        return _with_totals(more, iterations + more.iterations, osqp_time + more.osqp_time_s)

    def _problem(self, shape: tuple[int, int, int]):
        """The back-end problem of this shape (set up on its first solve)."""
        self.shape = shape
        problem = self._problems.get(shape)
        if problem is None:
            problem = self._problems[shape] = self._problem_class(self.settings, *shape)
        return _Counted(self, problem)

    @staticmethod
    def _least_squares(H: np.ndarray, g: np.ndarray) -> np.ndarray | None:
        if not np.count_nonzero(g):
            return np.zeros_like(g)
        factor, info = lapack.dpotrf(H)
        return -lapack.dpotrs(factor, g)[0] if info == 0 else None
