"""Numerical settings of the strict-priority QP cascade (Sec. IV's HID) and its QP back ends.

:class:`CascadeSettings` holds the tolerances of the cascade's scheme
(:mod:`controllers.qp.cascade`); :class:`OsqpSettings` those of every level's QP solver
(OSQP by default; the optional back ends use its tolerances too).
"""

from __future__ import annotations

from dataclasses import dataclass, field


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
        solve is then finished by the checked active-set step of
        :func:`controllers.qp.active_set.active_set_rescue`; failing that, OSQP runs as many
        iterations again from a cold start, with the same step after it; failing that, the
        primal active-set method :func:`controllers.qp.active_set.primal_active_set` solves
        the QP; only if that fails does OSQP go on to max_iter. 0: no rescue, OSQP alone.
    scaling: OSQP's Ruiz equilibration, off (OSQP's default is 10 passes): the cascade hands
        OSQP rows of unit norm over z in an orthonormal basis, already well scaled; scaling
        them again cost 15-20 % of each solve (measured on the QPs of `walk`) and made the
        solution depend on which orthonormal basis of the null space the level got (the
        unscaled ADMM iteration is invariant under a rotation of z). On the feasibility-only
        levels it also found points nearer the true nearest one.
    adaptive_rho_interval, rho, check_dualgap: OSQP's own settings (its defaults).
    """

    eps_abs: float = 1e-6
    eps_rel: float = 1e-6
    max_iter: int = 4000
    check_termination: int = 10
    polishing: bool = True
    polish_delta: float = 1e-6
    polish_refine_iter: int = 3
    adaptive_rho: bool = True
    adaptive_rho_interval: int = 50
    check_dualgap: bool = True
    rho: float = 0.1
    scaling: int = 0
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
            "adaptive_rho_interval": self.adaptive_rho_interval,
            "rho": self.rho,
            "scaling": self.scaling,
            "check_dualgap": self.check_dualgap,
            "verbose": False,
            "warm_starting": True,
        }


@dataclass(frozen=True)
class CascadeSettings:
    """Numerical settings of the cascade (:mod:`controllers.qp.cascade` gives the scheme).

    regularization: eps of eps ||z||^2, so each level's QP is strictly convex.
    rank_tol: rows to consume are normalised to unit norm and projected on the current null
        space; pivots of their rank-revealing QR below rank_tol count as dependent. A level
        whose equality rows all fall below it cannot move anything: its equalities are left
        out (z = 0 is their least squares solution to that tolerance).
    active_dual_tol: an inequality row is strictly active (and consumed) when |dual| times its
        row norm exceeds active_dual_tol * max(1, ||q||_inf).
    hold_tol: margin added to each newly held inequality interval.
    physical_levels: how many leading levels are physical consistency (rank 0 of Eq. 9; more
        than one when rank 0 is split into several levels).
    infeasible_slack_tol: a physical level whose inequality violation (max abs) exceeds this
        plus the solver's primal tolerance (eps_abs + eps_rel * max |C x|) is reported
        infeasible.
    try_least_squares: first try each level's unconstrained optimum (one QR or Cholesky
        solve); when it violates no row it is the exact optimum and the QP solver is skipped.
        Where the level's optimum is then a projection (a feasibility-only level, equalities
        that can be met within the held rows, the closing regularisation), it is found exactly
        by :func:`controllers.qp.active_set.nearest_point` before any QP solver is asked.
        False: every level through the QP back end (for tests and comparisons).
    qp_solver: the back end of every level, "osqp" (default) or an optional extra ("daqp",
        "proxsuite"; see :func:`controllers.qp.backends.registry.available_backends`).
    copy_rows: each result keeps a copy of the rows of the persistent levels it solved, so that
        its residual norms (built on demand) can be read at any time. False: no copy (about
        3 % of a walking control tick at 1 kHz, whose results nobody reads late); a result's
        residual norms can then be read until the same levels are solved again, and raise
        after that.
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
    copy_rows: bool = True
