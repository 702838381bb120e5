"""One level of the strict-priority QP cascade, solved in the null space the levels above left.

Part of the hierarchical inverse dynamics of Sec. IV (:mod:`controllers.qp.cascade` gives the
scheme). A :class:`CascadeLevel` keeps what persists from tick to tick for its level (its QP
solver, one problem per shape, and the warm start of its last QP solve); :meth:`solve` takes
the state the levels above handed down (:class:`CascadeState`: x, the basis Z of the freedom
left, the held inequalities) and hands it on:

1. its equality rows through Z, and their rank-revealing QR (:mod:`controllers.qp.nullspace`);
2. its inequality rows stacked under the held ones (:mod:`controllers.qp.held`);
3. the unconstrained optimum when it is exact and cheap (z = 0 without equalities that can
   move z, else the min-norm z meeting every equality row), kept if it violates no row; if it
   violates only held rows, the nearest point that meets the equalities within them (exact,
   :func:`controllers.qp.active_set.nearest_point`); otherwise the level's QP
   (:class:`controllers.qp.level.LevelSolver`);
4. x moved, the inequalities held with what they needed, rank 0's slack checked, and the rows
   consumed: Z shrunk to the null space of the equality rows and strictly active rows.
"""

from __future__ import annotations

import numpy as np

from dcm_stepping.controllers.qp.active_set import nearest_point
from dcm_stepping.controllers.qp.held import HeldInequalities
from dcm_stepping.controllers.qp.level import LS_TOL, LevelSolver, movable_bounds, within
from dcm_stepping.controllers.qp.nullspace import (
    NullSpaceStart,
    consume,
    equality_rows_qr,
    exact_equality_solution,
    row_norms,
    with_active_rows,
)
from dcm_stepping.controllers.qp.problem import Level
from dcm_stepping.controllers.qp.results import LevelSolution, interval_violation
from dcm_stepping.controllers.qp.settings import CascadeSettings

_EMPTY = np.zeros(0)
_ZERO = np.zeros(0)  # marks "z = 0 is the exact optimum" inside CascadeLevel.solve


class CascadeState:
    """Where one cascade solve stands: x, the basis Z (None: the identity) of the freedom r
    left, the held inequalities, and the first infeasible physical level."""

    __slots__ = ("x", "Z", "r", "held", "infeasible_level")

    def __init__(self, n: int) -> None:
        self.x = np.zeros(n)
        self.Z: np.ndarray | None = None
        self.r = n
        self.held = HeldInequalities(n)
        self.infeasible_level: int | None = None

    def start_from(self, start: NullSpaceStart, level: Level) -> int:
        """The first level solved by its caller (its equations eliminated): x = start.x,
        Z = start.Z. Returns the rank it consumed."""
        if level.stacked[3].shape[0]:
            raise ValueError("an eliminated first level must hold equalities only")
        n, r = self.x.shape[0], start.Z.shape[1]
        if start.x.shape != (n,) or start.Z.shape[0] != n:
            raise ValueError(f"start: x {start.x.shape}, Z {start.Z.shape} for n = {n}")
        self.x, self.Z, rank, self.r = start.x, start.Z, self.r - r, r
        self.held.G = np.zeros((0, r))
        return rank


class CascadeLevel:
    """One level's persistent QP solver and warm start, and its solve in the null space."""

    def __init__(self, settings: CascadeSettings) -> None:
        self.settings = settings
        self.solver = LevelSolver(settings.osqp, settings.try_least_squares, settings.qp_solver)
        # (x after it, slacks, row multipliers) of the last QP-solver solve
        self.warm: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._eps_eye: dict[int, np.ndarray] = {}
        self._sides: dict[tuple, np.ndarray] = {}  # nearest_point's working sets

    def solve(
        self, k: int, level: Level, st: CascadeState, last: bool
    ) -> tuple[str, LevelSolution | None, int]:
        """Level k in the null space the levels above left; updates `st`. Returns the method,
        the QP solver's solution (None when it was not called) and the rank consumed."""
        cfg = self.settings
        A, b, w, C, lo, hi, sw = level.stacked
        m_eq, m_in = A.shape[0], C.shape[0]
        if m_eq == 0 and m_in == 0:
            return "empty", None, 0
        x, Z, r, held = st.x, st.Z, st.r, st.held
        if r == 0:  # the levels above fixed x: nothing to solve, nothing to hold below
            if m_in:
                self._check_physical(k, C.dot(x), lo, hi, st)
            return "no freedom", None, 0
        h = held.count
        if last and cfg.try_least_squares and level.identity_weight is not None:
            closed_form = self._identity_level(level, st)
            if closed_form is not None:
                return closed_form[1], None, closed_form[0]
        # The equality rows, unit norm, in z: their QR gives the exact solve and the null
        # space; None when no row can move z.
        eq_qr = None
        if m_eq:
            AZ = A if Z is None else A.dot(Z)
            eq_qr = equality_rows_qr(A, AZ, cfg.rank_tol)
        moving_eq = eq_qr is not None
        if m_in:
            vc = C.dot(x)
            G, lower, upper = held.with_level(C if Z is None else C.dot(Z), vc, lo, hi)
        elif h:
            vc = _EMPTY
            G, (lower, upper) = held.G, held.relative_bounds()
        else:
            vc = _EMPTY
            G, lower, upper = np.zeros((0, r)), _EMPTY, _EMPTY
        n_rows = G.shape[0]

        # The unconstrained optimum, if exact and cheap and it violates no row.
        z = v = None
        method = "least squares"
        if cfg.try_least_squares:
            if not moving_eq:
                if not n_rows or (max(lower.tolist()) <= LS_TOL and min(upper.tolist()) >= -LS_TOL):
                    z = _ZERO
            else:
                z = exact_equality_solution(eq_qr, A, b, x, r)
                if z is not None and n_rows:
                    v = G.dot(z)
                    if max(np.maximum(lower - v, v - upper).tolist()) > LS_TOL:
                        # only held rows: the equalities met exactly within them, if they can be
                        z, v = self._within_held(eq_qr, z, v, G, lower, upper, r, m_in, held)
                        if z is not None:
                            method = "nearest point"
        sol = g = None
        if z is None:
            sol, g = self._qp(k, level, st, AZ if m_eq else None, moving_eq, G, lower, upper)
            if not sol.ok:
                return sol.method, sol, 0
            z = sol.w[:r]
            if not np.count_nonzero(z):
                z = None
            elif n_rows:
                v = G.dot(z)
        elif z is _ZERO:
            z = None

        # Move x, hold the inequalities, check rank 0, consume the rows.
        if z is not None:
            x = st.x = x + (z if Z is None else Z.dot(z))
        if m_in:
            v_all = np.concatenate([held.v, vc]) if h else vc
            if v is not None:
                v_all = v_all + v
            held.hold(C, v_all, lo, hi, cfg.hold_tol)
            if sol is not None:  # the exact path met every row within LS_TOL: feasible
                self._check_physical(k, v_all[h:], lo, hi, st)
        elif v is not None:
            held.moved(held.v + v)
        qr = eq_qr
        if sol is not None and np.count_nonzero(sol.y):
            g_norms = held.norms()
            g_inf = float(np.abs(g).max(initial=0.0)) if g is not None else 0.0
            dual_tol = cfg.active_dual_tol * max(1.0, g_inf)
            strict = (np.abs(sol.y) * g_norms > dual_tol) & (g_norms > 0.0)
            if np.count_nonzero(strict):
                qr = with_active_rows(eq_qr, G, g_norms, strict, cfg.rank_tol)
        if last:  # nothing below: the rank it consumes, without the new basis
            rank = 0 if qr is None else qr.rank
        else:
            st.Z, held.G, rank = consume(Z, r, qr, G)
        st.r = r - rank
        return method if sol is None else sol.method, sol, rank

    def _within_held(self, eq_qr, z, v, G, lower, upper, r: int, m_in: int, held):
        """A level whose equality rows can all be met (min-norm z, independent rows) but whose
        z violates a held row, and that has no inequalities of its own: the point nearest to z
        among those that still meet every equality row and every held row. As eps -> 0 this
        is the level's optimum (residual 0 and the smallest ||z||: z is orthogonal to the
        equalities' null space N, so ||z + N u||^2 = ||z||^2 + ||u||^2), and it has one; found
        exactly by :func:`controllers.qp.active_set.nearest_point` over u. Returns (z, G z),
        or (None, None) when there is no such point (the QP weighs residual against the held
        rows) or the level has inequalities of its own."""
        m = eq_qr.rows.shape[0]
        if m_in or m >= r:
            return None, None
        N = eq_qr.q_full(r)[:, m:]
        GN = G.dot(N)
        # rows that cannot move at this level at all (in G) are left out; a row that only the
        # equalities pin (zero in G N) stays: violated, it leaves no such point
        found = self._project(("held",) + GN.shape, GN, G, lower - v, upper - v, held)
        if found is None:
            return None, None
        u, v_u = found
        return z + N.dot(u), v + v_u

    def _project(self, key, P, G, lower, upper, held):
        """u nearest to 0 with lower <= P u <= upper, the held rows that cannot move in z (their
        rows G in z tiny against their norms in x) left out, as the QP back ends leave them
        out; warm started from the working set last kept under `key`. Returns (u, P u) or
        None (:func:`controllers.qp.active_set.nearest_point` gave up)."""
        lower, upper = movable_bounds(G, lower, upper, held.norms())
        found = nearest_point(P, lower, upper, self._sides.get(key))
        if found is None:
            self._sides.pop(key, None)
            return None
        u, _, v_u, self._sides[key], _ = found
        return u, v_u

    def _identity_level(self, level: Level, st: CascadeState) -> tuple[int, str] | None:
        """The last level when it is c ||x - b||^2 (``Level.identity_weight``): with Z
        orthonormal, its eps-regularised least squares is z = c / (c + eps) Z^T (b - x), the
        same point the generic path finds through H = (c + eps) I. When it violates a held
        row, the level's optimum is that point's projection on the held rows' polytope
        (H is a multiple of I: min ||z - z*||^2 over them), found exactly by the dual active set
        of :func:`controllers.qp.active_set.nearest_point`. Returns (the rank it consumes, all
        of r; the method), or None when the projection gives up (the generic path decides)."""
        c = level.identity_weight
        x, Z, held = st.x, st.Z, st.held
        e = level.stacked[1] - x
        z = (c / (c + self.settings.regularization)) * (e if Z is None else Z.T.dot(e))
        method = "least squares"
        if held.count:
            v = held.G.dot(z)
            lower, upper = held.relative_bounds()
            if not within(v, lower, upper):
                found = self._project(held.G.shape, held.G, held.G, lower - v, upper - v, held)
                if found is None:
                    return None
                z, v, method = z + found[0], v + found[1], "nearest point"
            held.moved(held.v + v)
        st.x = x + (z if Z is None else Z.dot(z))
        rank, st.r = st.r, 0
        return rank, method

    def _qp(self, k, level, st: CascadeState, AZ, moving_eq: bool, G, lower, upper):
        """Level k through its LevelSolver (least squares of the equalities, then the QP);
        returns the solution and the QP's linear term g."""
        A, b, w, _, _, _, sw = level.stacked
        x, Z, r = st.x, st.Z, st.r
        if moving_eq:
            # Weighted least squares of the equalities in z, x = x*_{k-1} + Z z.
            sqrt_w = np.sqrt(w)
            Ab = sqrt_w[:, None] * AZ
            H = Ab.T.dot(Ab)
            H += self._eps_identity(r)  # eps on the diagonal (a flat-iterator slice costs more)
            g = -Ab.T.dot(sqrt_w * (b - A.dot(x)))
        else:
            H, g = self._eps_identity(r), np.zeros(r)
        n_rows = G.shape[0]
        m_in = sw.shape[0]
        held = st.held

        def norms() -> np.ndarray:  # the rows' norms in x, for rows that cannot move in z
            if m_in:
                return np.concatenate([held.norms(), row_norms(level.stacked[3])])
            return held.norms()

        sol = self.solver.solve(
            H,
            g,
            sw,
            G,
            lower,
            upper,
            self._warm_start(x, Z, m_in, n_rows),
            norms,
            feasibility_first=not moving_eq,
        )
        if sol.ok:
            if sol.method != "least squares":
                z = sol.w[:r]
                x_new = x + (z if Z is None else Z @ z) if np.count_nonzero(z) else x
                self.warm = (x_new, sol.w[r:], sol.y)
        else:
            self.warm = None
        return sol, g

    def _check_physical(self, k, v_own, lo, hi, st: CascadeState) -> None:
        """Mark level k infeasible when it is physical and its rows needed slack."""
        cfg = self.settings
        if k >= cfg.physical_levels or st.infeasible_level is not None:
            return
        tol = cfg.osqp.eps_abs + cfg.osqp.eps_rel * float(np.abs(v_own).max())
        if interval_violation(v_own, lo, hi).max() > cfg.infeasible_slack_tol + tol:
            st.infeasible_level = k

    def _eps_identity(self, r: int) -> np.ndarray:
        eye = self._eps_eye.get(r)
        if eye is None:
            eye = self._eps_eye[r] = self.settings.regularization * np.eye(r)
        return eye

    def _warm_start(self, x: np.ndarray, Z: np.ndarray | None, n_slack: int, rows: int):
        """The level's last QP solution, projected on the current affine space x + range(Z)."""
        warm = self.warm
        if warm is None or warm[1].shape[0] != n_slack or warm[2].shape[0] != rows:
            return None
        dx = warm[0] - x
        z0 = dx if Z is None else Z.T @ dx
        return (np.concatenate([z0, warm[1]]) if n_slack else z0), warm[2]
