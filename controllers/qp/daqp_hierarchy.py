"""The strict-priority hierarchy of Sec. IV's HID in one call of DAQP's hierarchical solver.

The same problem as :class:`controllers.qp.cascade.QPCascade` (levels of weighted equality
tasks and slack-relaxed inequality tasks, ``levels[0]`` first), solved by DAQP's hierarchical
mode (``daqp.solve(..., sense, break_points)``, Arnstrom et al.): each block of rows between two
break points is one priority level, DAQP minimises the violation of each block in turn and then
holds it, with the violation it needed, for the blocks below: one C call for the whole
hierarchy instead of one Python step per level.

How the levels become DAQP's rows (n_z = r unknowns z, x = x0 + Z z):

* rank 0's equations are eliminated first, as in the cascade (``eliminate``,
  :class:`controllers.hid.rank0_nullspace.NullSpaceStart`): x0 meets them, Z spans their null
  space;
* DAQP measures a block's violation row by row *after scaling each row to unit norm* (its
  rows are normalised in the metric of H), which would drop the task weights. So every
  weighted row gets an explicit residual variable: for an equality row, a hard row
  sqrt(w_i) a_i Z z - t_i = sqrt(w_i) (b_i - a_i x0) and, in its level, the soft row t_i = 0
  (unit rows of one norm: DAQP's cost of the level is sum_i t_i^2 = sum_i w_i (a_i x - b_i)^2);
  an inequality row of a task level likewise (lo <= c_j x - s_j <= hi hard, sqrt(sw_j) s_j = 0
  soft). Only the inequality rows of the physical levels (rank 0) are soft rows themselves:
  their violation decides infeasibility (then the HID applies the previous torques), and
  weighing it per row of unit norm changes nothing when it is zero;
* the closing level, when it holds equalities alone that fix every direction left (the HID's
  regularisation: smallest accelerations and forces), is DAQP's objective 1/2 z^T H z + f^T z
  itself, H = (sqrt(W) A Z)^T (sqrt(W) A Z) + eps I: DAQP's tie-breaker of every level, and the
  last thing it minimises. Otherwise H = (eps / rho_soft) I, the cascade's eps ||z||^2, and
  the closing level is a block like the others. The residual variables t carry a unit weight
  in H.

DAQP's soft rows cost 1/(2 rho_soft) times their squared violation against 1/2 ||.||_H^2, so a
level's optimum is exact up to a relative rho_soft (``DAQP_RHO_SOFT``): a level that can be met
is met to about rho_soft times the pull of what lies below (and the residuals of the levels
below, through H's unit weight on t, pull on it with that weight too). The tests state the
tolerance this gives against the cascade.

When DAQP does not return an optimum (exit flag other than 1 or 2), that tick is solved by the
Python cascade (``cascade_fallbacks`` counts them), so the HID's fallback logic sees the same
``failed_level`` / ``infeasible_level`` it would have seen.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
import scipy.linalg.lapack as lapack

from dcm_stepping.controllers.qp.backends.registry import OSQP_INFTY
from dcm_stepping.controllers.qp.level import FROZEN_ROW_TOL
from dcm_stepping.controllers.qp.nullspace import NullSpaceStart, row_norms
from dcm_stepping.controllers.qp.problem import Level, check_levels
from dcm_stepping.controllers.qp.results import CascadeResult, LevelRecord, interval_violation
from dcm_stepping.controllers.qp.settings import CascadeSettings

ENGINE_NAME = "daqp-hierarchy"
METHOD = "daqp hierarchy"  # LevelResult.method of the levels DAQP solved
DAQP_RHO_SOFT = 1e-8
"""DAQP's soft-row weight: a level's violation costs 1 / rho_soft against the tie-breaker.
1e-9 made DAQP fail on the random hierarchies of the tests. On `step-in-place` DAQP gives up
on about one tick in six at 1e-8 (the Python cascade solves those), one in thirty at 1e-5; but
at 1e-5 the levels are kept apart by only five orders of magnitude and the torques of some
ticks differed from the cascade's by up to 260 N m (at 1e-8: 0.01 N m on `walk`)."""

_SENSE_EQUALITY = 5  # DAQP: active + immutable
_SENSE_INEQUALITY = 0
_OK_FLAGS = (1, 2)  # optimal; optimal with soft rows violated


def _movable(MZ: np.ndarray, M: np.ndarray) -> np.ndarray | None:
    """The rows of M that can move z (their norm in z above ``FROZEN_ROW_TOL`` times their norm
    in x; zero rows cannot), as a mask; None when all can."""
    keep = row_norms(MZ) > FROZEN_ROW_TOL * row_norms(M)
    return None if np.count_nonzero(keep) == keep.shape[0] else keep


class _Rows:
    """DAQP's rows, gathered level by level: the hard block (the definitions of the residual
    variables t) and one soft block per level, with the count of t."""

    __slots__ = ("hard", "soft", "n_t", "m_hard", "m_soft")

    def __init__(self) -> None:
        self.hard: list[tuple] = []  # (z rows, t coefficients, t index, lower, upper, sense)
        self.soft: list[list[tuple]] = []  # per level: (z rows or None, t range, lower, upper)
        self.n_t = self.m_hard = self.m_soft = 0

    def residual(self, M, coef, lower, upper, sense) -> tuple[int, int]:
        """Hard rows M z + coef t = [lower, upper] over new t; returns their t range."""
        m = M.shape[0]
        self.hard.append((M, coef, self.n_t, lower, upper, sense))
        self.n_t += m
        self.m_hard += m
        return self.n_t - m, self.n_t

    def level(self, entries: list[tuple]) -> None:
        self.soft.append(entries)
        self.m_soft += sum(b - a if M is None else M.shape[0] for M, (a, b), _, _ in entries)


class DaqpHierarchy:
    """Solves a hierarchy of :class:`Level` in one DAQP call; QPCascade's interface."""

    name = ENGINE_NAME

    def __init__(self, n: int, settings: CascadeSettings | None = None) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        import daqp

        self._daqp = daqp
        self.n = n
        self.settings = settings if settings is not None else CascadeSettings()
        self.cascade_fallbacks = 0  # ticks DAQP did not solve, handed to the Python cascade
        self._cascade = None
        self._eye: dict[int, np.ndarray] = {}

    @property
    def setup_counts(self) -> tuple[int, ...]:
        """DAQP is set up inside every call: no persistent set-ups to count."""
        return ()

    def solve(
        self,
        levels: Sequence[Level],
        eliminate: Callable[[], NullSpaceStart | None] | None = None,
    ) -> CascadeResult:
        """Solve the levels in priority order, ``levels[0]`` first, as QPCascade.solve does.

        Per level (``CascadeResult.levels``): "eliminated" for a first level solved by
        `eliminate`, "empty" for a level without rows, "no freedom" when nothing is left to
        move, else "daqp hierarchy". The one DAQP call's time and iterations are on the first
        level it solved (0 on the others); ``rank_consumed`` is known only for the eliminated
        level (DAQP's working set does not come back through its Python API: 0 elsewhere).
        ``x_after_level`` holds x0 after an eliminated level, then the final x.
        """
        t_start = time.perf_counter()
        n, cfg = self.n, self.settings
        check_levels(levels, n)
        n_levels = len(levels)
        x0, Z, first, rank0 = np.zeros(n), None, 0, 0
        if n_levels and eliminate is not None:
            start = eliminate()
            if start is not None:
                if levels[0].stacked[3].shape[0]:
                    raise ValueError("an eliminated first level must hold equalities only")
                if start.x.shape != (n,) or start.Z.shape[0] != n:
                    raise ValueError(f"start: x {start.x.shape}, Z {start.Z.shape} for n = {n}")
                x0, Z, first, rank0 = start.x, start.Z, 1, n - start.Z.shape[1]
        r = n if Z is None else Z.shape[1]
        t_setup = time.perf_counter()

        objective = None
        if r and n_levels > first:
            objective = self._objective(levels[-1], x0, Z, r)
        solved_to = n_levels - 1 if objective is not None else n_levels
        rows, owners = self._rows(levels, first, solved_to, x0, Z, r)
        z, flag, iterations, daqp_s = self._call(rows, objective, r)
        if flag not in _OK_FLAGS:
            return self._python_cascade(levels, eliminate)
        x = x0 if z is None else x0 + (z if Z is None else Z.dot(z))

        # The records, the physical levels' feasibility, the status.
        end = time.perf_counter()
        records, copy, first_daqp = [], cfg.copy_rows, True
        infeasible_level = None
        for k, level in enumerate(levels):
            A, _, _, C, lo, hi, _ = level.stacked
            if k < first:
                rows_k = level.rows_snapshot(copy)
                records.append(
                    LevelRecord(level, rows_k, True, "solved", "eliminated", 0, 0.0, 0.0, rank0)
                )
                continue
            if not (A.shape[0] or C.shape[0]):
                records.append(LevelRecord(level, None, True, "empty", "empty", 0, 0.0, 0.0, 0))
                continue
            if k < cfg.physical_levels and C.shape[0] and infeasible_level is None:
                v = C.dot(x)
                tol = cfg.osqp.eps_abs + cfg.osqp.eps_rel * float(np.abs(v).max())
                if interval_violation(v, lo, hi).max() > cfg.infeasible_slack_tol + tol:
                    infeasible_level = k
            method = METHOD if r else "no freedom"
            if method == METHOD and first_daqp and (k in owners or k == n_levels - 1):
                first_daqp = False
                record = LevelRecord(
                    level,
                    level.rows_snapshot(copy),
                    True,
                    "solved",
                    METHOD,
                    iterations,
                    daqp_s,
                    end - t_setup,
                    0,
                )
            else:
                record = LevelRecord(
                    level, level.rows_snapshot(copy), True, "solved", method, 0, 0.0, 0.0, 0
                )
            records.append(record)
        if infeasible_level is not None:
            status = f"level {infeasible_level} (physical consistency) infeasible: needed slack"
        else:
            status = "solved"
        x_after = (x0, x) if first and n_levels > 1 else ((x0,) if first else (x,))
        return CascadeResult(
            x=x,
            solved=infeasible_level is None,
            status=status,
            infeasible_level=infeasible_level,
            failed_level=None,
            solve_time_s=time.perf_counter() - t_start,
            x_after_level=x_after if n_levels else (),
            level_records=tuple(records),
            n_levels=n_levels,
        )

    def _objective(self, level: Level, x0, Z, r: int):
        """(H_z, f_z) of the closing level when it is equalities alone whose rows fix every
        direction of z (its weighted least squares, + eps I); else None."""
        A, b, w, C, _, _, _ = level.stacked
        if C.shape[0] or A.shape[0] < r:
            return None
        eps = self.settings.regularization
        c = level.identity_weight
        if c is not None:  # c ||x - b||^2 with Z orthonormal: H = c I
            e = b - x0
            return (c + eps) * self._identity(r), -c * (e if Z is None else Z.T.dot(e))
        sqrt_w = np.sqrt(w)
        AZ = A if Z is None else A.dot(Z)
        Ws = sqrt_w[:, None] * AZ
        H = Ws.T.dot(Ws)
        H += eps * self._identity(r)
        _, info = lapack.dpotrf(H)
        if info != 0:
            return None
        return H, -Ws.T.dot(sqrt_w * (b - A.dot(x0)))

    def _rows(self, levels, first: int, stop: int, x0, Z, r: int):
        """The rows of levels first .. stop-1, and the levels that own DAQP rows."""
        cfg = self.settings
        out = _Rows()
        owners = set()
        for k in range(first, stop):
            A, b, w, C, lo, hi, sw = levels[k].stacked
            entries: list[tuple] = []
            if A.shape[0]:
                AZ = A if Z is None else A.dot(Z)
                e = b - A.dot(x0)
                keep = _movable(AZ, A)
                if keep is not None:
                    AZ, e, w = AZ[keep], e[keep], w[keep]
                if e.shape[0]:
                    sqrt_w = np.sqrt(w)
                    e *= sqrt_w
                    t = out.residual(sqrt_w[:, None] * AZ, -1.0, e, e, _SENSE_EQUALITY)
                    entries.append((None, t, 0.0, 0.0))
            if C.shape[0]:
                CZ = C if Z is None else C.dot(Z)
                v = C.dot(x0)
                lower, upper = lo - v, hi - v
                keep = _movable(CZ, C)
                if keep is not None:
                    CZ, lower, upper, sw = CZ[keep], lower[keep], upper[keep], sw[keep]
                if lower.shape[0]:
                    if k < cfg.physical_levels:  # soft rows themselves (see the module)
                        entries.append((CZ, (0, 0), lower, upper))
                    else:  # lo <= c z - s <= hi hard, sqrt(sw) s = 0 soft
                        coef = -1.0 / np.sqrt(sw)
                        t = out.residual(CZ, coef, lower, upper, _SENSE_INEQUALITY)
                        entries.append((None, t, 0.0, 0.0))
            if entries:
                owners.add(k)
                out.level(entries)
        return out, owners

    def _call(self, rows: _Rows, objective, r: int):
        """One daqp.solve over y = [z, t]; (z or None, exit flag, iterations, DAQP's time)."""
        if r == 0:
            return None, 1, 0, 0.0
        if not rows.soft:  # nothing but the objective (or nothing): its minimiser
            if objective is None:
                return np.zeros(r), 1, 0, 0.0
            factor, info = lapack.dpotrf(objective[0])
            return -lapack.dpotrs(factor, objective[1])[0], (1 if info == 0 else -1), 0, 0.0
        n_t = rows.n_t
        n_y = r + n_t
        H = np.zeros((n_y, n_y))
        f = np.zeros(n_y)
        if objective is not None:
            H[:r, :r], f[:r] = objective
            h_t = float(np.trace(objective[0])) / r
        else:
            H[:r, :r] = self._identity(r)
            h_t = 1.0
        diagonal = H.reshape(-1)[:: n_y + 1]
        diagonal[r:] = h_t  # t weighed like z in H (DAQP fails when the two differ by orders)
        m = rows.m_hard + rows.m_soft
        A = np.zeros((m, n_y))
        flat = A.reshape(-1)
        lower, upper = np.zeros(m), np.zeros(m)
        sense = np.full(m, _SENSE_EQUALITY, dtype=np.intc)
        at = 0
        for M, coef, t0, lo, hi, sense_k in rows.hard:
            k = M.shape[0]
            A[at : at + k, :r] = M
            # row at + i, column r + t0 + i: a stride of n_y + 1 in the flat array
            start = at * n_y + r + t0
            flat[start : start + k * (n_y + 1) : n_y + 1] = coef
            lower[at : at + k], upper[at : at + k] = lo, hi
            sense[at : at + k] = sense_k
            at += k
        break_points = [at]
        for entries in rows.soft:
            for M, (a, b), lo, hi in entries:
                if M is None:  # t = 0 over t[a:b]
                    k = b - a
                    start = at * n_y + r + a
                    flat[start : start + k * (n_y + 1) : n_y + 1] = 1.0
                else:
                    k = M.shape[0]
                    A[at : at + k, :r] = M
                    lower[at : at + k], upper[at : at + k] = lo, hi
                    sense[at : at + k] = _SENSE_INEQUALITY
                at += k
            break_points.append(at)
        np.clip(upper, -OSQP_INFTY, OSQP_INFTY, out=upper)
        np.clip(lower, -OSQP_INFTY, OSQP_INFTY, out=lower)
        cfg = self.settings.osqp
        t0 = time.perf_counter()
        y, _, flag, info = self._daqp.solve(
            H,
            f,
            A,
            upper,
            lower,
            sense,
            break_points=np.asarray(break_points, dtype=np.intc),
            primal_tol=cfg.eps_abs,
            iter_limit=cfg.max_iter,
            rho_soft=DAQP_RHO_SOFT,
        )
        daqp_s = time.perf_counter() - t0
        z = np.array(y[:r], dtype=float)
        if not np.isfinite(z.sum()):
            flag = -100
        return z, int(flag), int(info["iterations"]), daqp_s

    def _python_cascade(self, levels, eliminate) -> CascadeResult:
        """A tick DAQP did not solve, solved by the Python cascade instead."""
        from dcm_stepping.controllers.qp.cascade import QPCascade

        self.cascade_fallbacks += 1
        if self._cascade is None:
            self._cascade = QPCascade(self.n, self.settings)
        return self._cascade.solve(levels, eliminate)

    def _identity(self, r: int) -> np.ndarray:
        eye = self._eye.get(r)
        if eye is None:
            eye = self._eye[r] = np.eye(r)
        return eye
