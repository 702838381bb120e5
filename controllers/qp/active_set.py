"""Active-set steps that solve or finish small QPs of one cascade level.

:func:`nearest_point` projects a point onto a polytope of rows exactly (strictly convex, one
optimum), rows with a compliance giving way at a quadratic cost: the cascade's levels whose
optimum is such a projection (task levels, :mod:`controllers.qp.cascade_level`; rank 0's
inequality level with its slack, :mod:`controllers.qp.level`) take it instead of OSQP.

ADMM converges slowly on a level whose objective is flat in some directions (in double support
the internal contact forces are left to the regularisation level) while rows that involve
those directions are active. Its last multipliers usually still name the active rows well:
:func:`active_set_rescue` solves the KKT system of the QP with those rows as equalities, then
checks every KKT condition. When they do not (a warm start from the previous tick far away
along the flat directions), :func:`primal_active_set` solves the small QP from a feasible
point, exactly.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg.lapack as lapack

from dcm_stepping.controllers.qp.jit import compiled

RESCUED_STATUSES = ("maximum iterations reached", "solved inaccurate")
"""OSQP statuses after which its last iterate's active set is tried (`active_set_rescue`)."""


@compiled
def stacked_problem(H, g, slack_weights, G, slack_coefficients):
    """The level's QP over w = [z, s] as (P, f, A): cost 1/2 w'Pw + f'w, rows A w. The last
    n_slack rows of G each own one slack, with coefficient ``slack_coefficients``."""
    n_z, n_slack, n_rows = H.shape[0], slack_weights.shape[0], G.shape[0]
    n_w = n_z + n_slack
    P = np.zeros((n_w, n_w))
    P[:n_z, :n_z] = H
    P[n_z:, n_z:] = np.diag(slack_weights)
    f = np.zeros(n_w)
    f[:n_z] = g
    A = np.zeros((n_rows, n_w))
    A[:, :n_z] = G
    A[n_rows - n_slack :, n_z:] = np.diag(slack_coefficients)
    return P, f, A


def active_set_rescue(H, g, slack_weights, G, lower, upper, slack_coefficients, y_guess):
    """The exact optimum from OSQP's unfinished iterate, or None: OSQP's polish, checked.

    The QP is the level's (min 1/2 w^T P w + f^T w, lower <= A w <= upper, w = [z, s]). With
    the rows OSQP's multipliers name as active held as equalities, the KKT system is solved;
    a failed check (a row out of its bounds, a multiplier of the wrong sign) adds the most
    violated row or drops the multiplier of the wrong sign, and solves again (a few times at
    most). A result that passes the check is the QP's optimum, to rounding.
    Returns (w, y, iterations) or None.
    """
    n_z, n_slack, n_rows = H.shape[0], slack_weights.shape[0], G.shape[0]
    n_w = n_z + n_slack
    P, f, A = stacked_problem(H, g, slack_weights, G, slack_coefficients)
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
        rows = A[active]
        K[:n_w, n_w:] = rows.T
        K[n_w:, :n_w] = rows
        sol = _solve_kkt(K, np.concatenate([-f, target]))
        if sol is None:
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


@compiled
def _solve_kkt(K, rhs):
    """K^-1 rhs by LU (least squares when K is singular: a dependent active row), or None
    when the result is not finite."""
    try:
        sol = np.linalg.solve(K, rhs)
    except Exception:  # singular
        sol = np.linalg.lstsq(K, rhs)[0]
    return sol if np.isfinite(sol).all() else None


@compiled
def working_set_step(H, slack_weights, A_active, gradient, residual):
    """The step p = [p_z, p_s] and multipliers nu of the equality QP on the working set:

        [P  A_a^T] [p ]   [-gradient]
        [A_a  0  ] [nu] = [ residual]    P = diag(H, V), A_a = [G_a  E_a] (E_a: slack columns)

    with the slacks eliminated in closed form (V is diagonal): p_s = -(gradient_s + E_a^T nu)/V
    leaves a system in [p_z, nu] of size n_z + m instead of n_z + n_slack + m. Or None."""
    n_z, m = H.shape[0], A_active.shape[0]
    G_a, E_a = A_active[:, :n_z], np.ascontiguousarray(A_active[:, n_z:])
    gradient_s_over_V = gradient[n_z:] / slack_weights
    K = np.zeros((n_z + m, n_z + m))
    K[:n_z, :n_z] = H
    K[:n_z, n_z:] = G_a.T
    K[n_z:, :n_z] = G_a
    K[n_z:, n_z:] = -E_a @ (E_a.T / slack_weights[:, None])
    rhs = np.concatenate((-gradient[:n_z], residual + E_a @ gradient_s_over_V))
    sol = _solve_kkt(K, rhs)
    if sol is None:
        return None
    nu = sol[n_z:]
    p_s = -gradient_s_over_V - (E_a.T @ nu) / slack_weights
    return np.concatenate((sol[:n_z], p_s)), nu


@compiled
def _largest(values, empty):
    """The largest entry of `values`, `empty` when it has none."""
    return values.max() if values.size else empty


@compiled
def _decrease(P, f, w, p):
    """How much the step p lowers the cost 1/2 w'Pw + f'w, relative to 1 + |cost|."""
    cost = f @ w + 0.5 * (w @ P @ w)
    return (-((P @ w + f) @ p) - 0.5 * (p @ P @ p)) / (1.0 + abs(cost))


@compiled
def primal_active_set(
    H, g, slack_weights, G, lower, upper, slack_coefficients, max_steps=0, decrease_tol=-np.inf
):
    """The QP's optimum by a primal active-set method from a feasible point, or None.

    The level's QP always has a feasible point: z = 0 (the held rows contain it) with each slack
    at the nearest value that meets its own row. From there, each step solves the equality
    QP on the working set; a step that would leave a row stops at it and adds it, a zero step
    drops the row whose multiplier has the wrong sign, and when none has, the KKT conditions
    hold: that is the optimum (convex QP, H positive definite). Returns (w, y, steps).
    max_steps: 0 for 4 (rows + variables). decrease_tol: a step that lowers the cost by less
    (relative) counts as zero too (an eps-regularised QP's flat directions, where the step is
    rounding).
    """
    n_z, n_slack, n_rows = H.shape[0], slack_weights.shape[0], G.shape[0]
    n_w = n_z + n_slack
    P, f, A = stacked_problem(H, g, slack_weights, G, slack_coefficients)
    own = slice(n_rows - n_slack, n_rows)
    w = np.zeros(n_w)
    c = slack_coefficients
    s_lo = np.where(c > 0, lower[own] / c, -np.inf)
    s_hi = np.where(c > 0, upper[own] / c, np.inf)
    w[n_z:] = np.minimum(np.maximum(0.0, s_lo), s_hi)
    v = A @ w
    tol = 1e-9 * (1.0 + np.abs(v))
    if np.any(v < lower - tol) or np.any(v > upper + tol):
        return None
    y_tol = 1e-9 * max(1.0, _largest(np.abs(f), 0.0))
    side = np.zeros(n_rows, dtype=np.int64)  # +1 at the upper bound, -1 at the lower
    equal = (lower == upper) & np.isfinite(lower)
    if not equal.any() and not (P @ w + f).any():
        return w, np.zeros(n_rows), 0  # a feasible start with zero gradient is the optimum
    side[equal] = 1
    for step in range(1, (max_steps if max_steps > 0 else 4 * (n_rows + n_w)) + 1):
        active = np.flatnonzero(side)
        A_active = A[active]
        target = np.where(side[active] > 0, upper[active], lower[active])
        residual = target - A_active @ w  # 0 on the working set, but keeps it exact
        found = working_set_step(H, slack_weights, A_active, P @ w + f, residual)
        if found is None:
            return None
        p, nu = found
        if np.abs(p).max() <= 1e-12 * (1.0 + np.abs(w).max()) or (
            _decrease(P, f, w, p) <= decrease_tol
        ):
            wrong = np.where(equal[active], 0.0, -nu * side[active])
            if _largest(wrong, 0.0) <= y_tol:
                y = np.zeros(n_rows)
                y[active] = nu
                return w + p, y, step
            side[active[np.argmax(wrong)]] = 0
            continue
        # the longest step along p that keeps every other row within its bounds
        Ap = A @ p
        v = A @ w
        alpha, blocking, block_side = 1.0, -1, 0
        free = side == 0
        up = np.where(free & (Ap > 1e-14), (upper - v) / Ap, np.inf)
        down = np.where(free & (Ap < -1e-14), (lower - v) / Ap, np.inf)
        if n_rows:
            j_up, j_down = np.argmin(up), np.argmin(down)
            if up[j_up] < alpha:
                alpha, blocking, block_side = max(up[j_up], 0.0), j_up, 1
            if down[j_down] < alpha:
                alpha, blocking, block_side = max(down[j_down], 0.0), j_down, -1
        w = w + alpha * p
        if blocking >= 0:
            side[blocking] = block_side
    return None


def nearest_point(G, lower, upper, side=None, max_steps=None, compliance=None):
    """min 1/2 ||z||^2 + 1/2 ||t||^2 s.t. lower <= G z + D t <= upper, exactly, by a dual
    active-set method; D = diag(sqrt(compliance)), t = 0 without `compliance` (then the
    projection of z = 0 onto the rows' polytope).

    Strictly convex, so its optimum is unique and a checked result is the same point any
    solver converges to. From the working set `side` (+1: the row at its upper bound, -1: at
    its lower, 0: free; e.g. the last tick's), z = G_W^T mu and t_W = D_W mu with
    (G_W G_W^T + D_W^2) mu = the bounds of the working rows; the row whose multiplier y = -mu
    has the wrong sign leaves the set, else the most violated row joins it, until both KKT
    checks pass. A row's compliance lets it give (t = -D y, the slack of a soft row at cost
    1/2 t^2) and keeps dependent working rows apart. The rows need not have unit norm.
    Returns (z, y, v = G z + D t, side, steps), or None: (nearly) dependent working rows
    without compliance, which is also where an empty polytope leads, crossed bounds, or no
    convergence within `max_steps`.
    """
    n_rows, n_z = G.shape
    # (count_nonzero: numpy's any() costs several times more on these small arrays)
    if np.count_nonzero(lower > upper):  # not a QP: the back end says why
        return None
    side = np.zeros(n_rows, dtype=np.int8) if side is None else side.copy()
    equal = lower == upper
    if np.count_nonzero(equal):
        equal &= np.isfinite(lower)
        side[equal] = 1
    else:
        equal = None
    for step in range(1, (max_steps or 2 * n_rows + 4) + 1):
        active = np.flatnonzero(side)
        m = active.size
        if m > n_z and compliance is None:
            return None
        if m:
            rows = G[active]
            target = np.where(side > 0, upper, lower)[active]
            infinite = ~np.isfinite(target)
            if np.count_nonzero(infinite):  # a (warm) working row whose bound is now infinite
                side[active[infinite]] = 0
                continue
            gram = rows.dot(rows.T)
            if compliance is not None:
                gram.flat[:: m + 1] += compliance[active]
            factor, info = lapack.dpotrf(gram)
            # R_ii: how far row i is from the span of the rows before it, against its norm
            if info != 0 or np.count_nonzero(factor.diagonal() ** 2 < 1e-12 * gram.diagonal()):
                return None
            mu = lapack.dpotrs(factor, target)[0]
            wrong = mu * side[active]  # > 0: y = -mu of the wrong sign
            if equal is not None:
                wrong[equal[active]] = 0.0
            j = int(wrong.argmax())
            if wrong[j] > 1e-9 * float(np.abs(mu).max()):  # relative: rows may be scaled
                side[active[j]] = 0
                continue
            z = rows.T.dot(mu)
            v = G.dot(z)
            if compliance is not None:
                v[active] += compliance[active] * mu
        else:
            mu = z = np.zeros(n_z)
            v = np.zeros(n_rows)
        tol = 1e-9 * (1.0 + np.abs(v))
        below, above = lower - v, v - upper
        violation = np.maximum(below, above) - tol
        if m:
            violation[active] = -np.inf
        j = int(violation.argmax())
        if violation[j] <= 0.0:
            y = np.zeros(n_rows)
            if m:
                y[active] = -mu
            return z, y, v, side, step
        side[j] = 1 if above[j] > below[j] else -1
    return None
