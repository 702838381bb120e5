"""Rank 0's equations eliminated: every x that meets them is x0 + Z z (Sec. IV's HID).

The first cascade level of the HID holds only equations: the unactuated and passive rows of
Eq. 9 (M q'' + N = S^T tau + Jc^T lambda), Eq. 11 (the stance soles do not accelerate) and a
zero wrench on a swinging sole. Their structure is known from the contact state alone: a
swinging sole's wrench is zero, so its columns drop out, and with them its rows; what is
left, K x' = e over x' = [q'', lambda of the stance soles], has full row rank (6 base rows
with the stance wrenches through the invertible base block of the sole Jacobian, 6 rows per
stance sole, the passive joints' rows).

One unpivoted QR of K^T (small: 24 x 12 in single support) gives both what the cascade
needs: x0 = Q_1 R^-T e, the min-norm solution (the same point the generic level would
find), and Z = Q_2, an orthonormal basis of the null space (the freedom r left to the tasks:
the actuated joints' accelerations, less one per passive joint). When a pivot of R falls
below ``INDEPENDENT_PIVOT`` (the rows of unit norm: a singular leg in double support) there
is no shortcut and the cascade solves the level itself, with its rank-revealing QR.
"""

from __future__ import annotations

import numpy as np

from dcm_stepping.controllers.qp.jit import compiled
from dcm_stepping.controllers.qp.nullspace import INDEPENDENT_PIVOT, NullSpaceStart


class EquationPattern:
    """The rows and columns of the first level that are active in one contact state.

    rows: indices of the level's equality rows that can be nonzero; cols: the columns of x
    (q'' and the stance wrenches) they act on. All other rows are 0 = 0 or fix a column
    outside `cols` to 0.
    """

    __slots__ = ("rows", "cols", "n")

    def __init__(self, rows: np.ndarray, cols: np.ndarray, n: int) -> None:
        self.rows = np.asarray(rows, dtype=np.intp)
        self.cols = np.asarray(cols, dtype=np.intp)
        self.n = n
        # compile (or load from numba's cache) now, not on the first tick
        first = np.zeros(1, dtype=np.intp)
        eliminate_equations(np.ones((1, 1)), np.ones(1), first, first, 1, INDEPENDENT_PIVOT)

    def eliminate(self, A: np.ndarray, b: np.ndarray) -> NullSpaceStart | None:
        """x0 and Z of A x = b (A: the level's C-contiguous rows, n columns), or None when
        the active rows are (nearly) dependent."""
        rows, cols, n = self.rows, self.cols, self.n
        independent, x, Z = eliminate_equations(A, b, rows, cols, n, INDEPENDENT_PIVOT)
        return NullSpaceStart(x=x, Z=Z) if independent else None


@compiled
def eliminate_equations(A, b, rows, cols, n, pivot_tol):
    """The module docstring's K x' = e (rows `rows`, columns `cols` of A x = b): from
    K^T = Q R, x0 = Q_1 R^-T e and Z = Q_2 on the n columns of x. independent is False when a
    pivot |R_ii| is below pivot_tol times the norm of row i (then x0 and Z are zeros)."""
    K = A[rows][:, cols]
    m0, n_sub = K.shape
    norms = np.sqrt((K * K).sum(axis=1))
    padded = np.zeros((n_sub, n_sub))  # K^T padded to square: its Q is the complete one
    padded[:, :m0] = K.T
    Q, R = np.linalg.qr(padded)
    x, Z = np.zeros(n), np.zeros((n, n_sub - m0))
    if np.any(np.abs(np.diag(R)[:m0]) < pivot_tol * norms):
        return False, x, Z
    e, y = b[rows], np.zeros(m0)
    for i in range(m0):  # R^T y = e, forward substitution (R^T is lower triangular)
        y[i] = (e[i] - R[:i, i] @ y[:i]) / R[i, i]
    x_sub = np.ascontiguousarray(Q[:, :m0]) @ y
    for i in range(n_sub):
        x[cols[i]] = x_sub[i]
        Z[cols[i]] = Q[i, m0:]
    return True, x, Z
