"""Strict-priority cascade of QPs: the hierarchical inverse dynamics (HID) of Sec. IV.

Khadiv et al. 2016 (Sec. IV) compute joint torques with the hierarchical inverse dynamics of
Herzog et al. 2016: tasks and constraints are sorted into priority levels and each level is a
QP solved without disturbing the levels above. Rank 0 is the physical consistency of Eq. 9
(M q'' + N = S^T tau + Jc^T lambda with torque limits and contact constraints); it is a
:class:`Level` like any other, but when its inequalities cannot all be met the result says so
(``infeasible_level=0``, ``solved=False``). The cascade knows nothing about robots: it sees
levels of affine maps in a decision vector x in R^n.

Scheme, for level k = 0, 1, ... with x*_{-1} = 0 and Z_{-1} = I:

* Higher-level equalities are held by a null-space parameterisation x = x*_{k-1} + Z_{k-1} z
  (:mod:`controllers.qp.nullspace`), the columns of Z_{k-1} (n x r) an orthonormal basis of
  the null space of every row the levels above have *consumed*. Each level is thus a QP in
  z in R^r only, r the freedom left to it: small, dense and well conditioned.
* Higher-level inequalities are held with the slack they were found to need
  (:mod:`controllers.qp.held`). Level k solves over w = [z, s]

      min  sum_i weight_i ||A_i x - b_i||^2 + sum_j weight_j s_j^2 + eps ||z||^2
      s.t. lower_k <= C_k x + s <= upper_k        (its own inequalities, relaxed by s)
           held_lower <= C_h x <= held_upper      (all higher inequalities, hard)

  so z = 0 is always feasible: no false infeasibility, and no lower level can increase a
  higher level's slack.
* After level k, its equality rows are consumed (Z_k spans the null space of A_k too), so
  lower levels cannot change A_k x, hence its residual. Its strictly active inequality rows
  (|dual| above ``active_dual_tol``) are consumed as well: a row that needed slack, or whose
  multiplier balances level k's gradient, can only stay where it is without making level k
  worse, so it is an implicit equality for every lower level (leaving it as an inequality
  makes the lower QPs degenerate, where OSQP stalls).

Each level first tries its unconstrained optimum: with independent, well-conditioned equality
rows the min-norm z that meets them all (from their QR, which also gives the null space);
when it violates no row it is exact and no QP solver is called. When it violates a held row
and the level has no inequalities of its own, the level's optimum (eps -> 0) is the shortest z
that still meets every equality row within the held rows: a projection, solved exactly by
:func:`controllers.qp.active_set.nearest_point` (in double support the CoP rows of the soles
are often active while the CoM and base tasks can still be met exactly). The closing
regularisation level is solved the same way (closed form, projected when it must be), and
so is a level of inequalities alone (rank 0's: its QP, eps ||z||^2 and the squared slack of
its rows, is a projection too; :class:`controllers.qp.level.LevelSolver`). Only
when none of this applies (equalities that cannot all be met within the held rows, a level
with its own inequalities, dependent rows) does the level's
:class:`controllers.qp.level.LevelSolver` (OSQP by default; one problem per shape, set up once,
then only updated and warm started) solves it. A level left no freedom by the levels above is
not solved at all. A level whose solver status is not "solved" stops the cascade with
``solved=False`` and the status string; the levels after it are "skipped". The caller picks
the fallback; a failed solution is never passed on as a solved one.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from dcm_stepping.controllers.qp.cascade_level import CascadeLevel, CascadeState
from dcm_stepping.controllers.qp.nullspace import NullSpaceStart
from dcm_stepping.controllers.qp.problem import Level, check_levels
from dcm_stepping.controllers.qp.results import CascadeResult, LevelRecord
from dcm_stepping.controllers.qp.settings import CascadeSettings

__all__ = ["QPCascade", "hierarchy_solver"]


class QPCascade:
    """Strict-priority cascade over x in R^n with one persistent QP solver per level."""

    def __init__(self, n: int, settings: CascadeSettings | None = None) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.n = n
        self.settings = settings if settings is not None else CascadeSettings()
        self._levels: list[CascadeLevel] = []

    @property
    def setup_counts(self) -> tuple[int, ...]:
        """How many times each level's QP solver has been set up so far."""
        return tuple(level.solver.setup_count for level in self._levels)

    def solve(
        self,
        levels: Sequence[Level],
        eliminate: Callable[[], NullSpaceStart | None] | None = None,
    ) -> CascadeResult:
        """Solve the levels in priority order, ``levels[0]`` first (rank 0).

        eliminate: solves ``levels[0]`` (equations only) from a structure its caller knows
            (:mod:`controllers.hid.rank0_nullspace`); the cascade then starts from its x in the
            null space Z and reports that level as "eliminated". When it returns None the
            cascade solves the level itself.
        """
        t_start = time.perf_counter()
        n, cfg = self.n, self.settings
        check_levels(levels, n)
        n_levels = len(levels)
        while len(self._levels) < n_levels:
            self._levels.append(CascadeLevel(cfg))
        del self._levels[n_levels:]

        state = CascadeState(n)
        records: list[LevelRecord] = []
        x_after: list[np.ndarray] = []
        failed_level = None
        perf = time.perf_counter
        for k, level in enumerate(levels):
            t0 = perf()
            start = eliminate() if k == 0 and eliminate is not None else None
            if start is not None:
                method, sol, rank = "eliminated", None, state.start_from(start, level)
            else:
                method, sol, rank = self._levels[k].solve(k, level, state, k == n_levels - 1)
            rows = None if method == "empty" else level.rows_snapshot(cfg.copy_rows)
            records.append(LevelRecord.of(level, rows, method, sol, perf() - t0, rank))
            if sol is not None and not sol.ok:
                failed_level = k
                break
            x_after.append(state.x)

        return CascadeResult.of_levels(
            state.x, records, x_after, failed_level, state.infeasible_level, t_start, n_levels
        )


def hierarchy_solver(name: str, n: int, settings: CascadeSettings | None = None):
    """The solver of a hierarchy over x in R^n called `name`: this cascade with the per-level
    back end "osqp", "daqp" or "proxsuite", or "textbook", the readable cascade alone
    (:class:`controllers.qp.strict_priority.StrictPriorityCascade`). Both have
    ``solve(levels, eliminate) -> CascadeResult``, ``n`` and ``settings``."""
    from dataclasses import replace

    from dcm_stepping.controllers.qp.backends.registry import TEXTBOOK, check_solver
    from dcm_stepping.controllers.qp.strict_priority import StrictPriorityCascade

    settings = settings if settings is not None else CascadeSettings()
    if check_solver(name) == TEXTBOOK:
        return StrictPriorityCascade(n, settings)
    return QPCascade(n, replace(settings, qp_solver=name))
