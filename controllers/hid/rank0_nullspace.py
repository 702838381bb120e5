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
below ``PIVOT_TOL`` (the rows of unit norm: a singular leg in double support) there is no
shortcut and the cascade solves the level itself, with its rank-revealing QR.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg.lapack as lapack

from dcm_stepping.controllers.qp.nullspace import NullSpaceStart, row_norms

PIVOT_TOL = 1e-4
"""Smallest |R_ii| (rows of unit norm) with which the rows count as independent."""


class EquationPattern:
    """The rows and columns of the first level that are active in one contact state.

    rows: indices of the level's equality rows that can be nonzero; cols: the columns of x
    (q'' and the stance wrenches) they act on. All other rows are 0 = 0 or fix a column
    outside `cols` to 0.
    """

    __slots__ = ("rows", "cols", "flat", "n", "prefix")

    def __init__(self, rows: np.ndarray, cols: np.ndarray, n: int) -> None:
        self.rows = np.asarray(rows, dtype=np.intp)
        self.cols = np.asarray(cols, dtype=np.intp)
        self.flat = (self.rows[:, None] * n + self.cols[None, :]).astype(np.intp)
        self.n = n
        # the columns are x[:k] (one stance sole first, or both): slices, no scatter
        k = len(self.cols)
        self.prefix = k if np.array_equal(self.cols, np.arange(k)) else None

    def eliminate(self, A: np.ndarray, b: np.ndarray) -> NullSpaceStart | None:
        """x0 and Z of A x = b (A: the level's C-contiguous rows, n columns), or None when
        the active rows are (nearly) dependent."""
        K = A.ravel().take(self.flat)  # (m0, n') of the active rows and columns
        e = b.take(self.rows)
        m0, n_sub = K.shape
        norms = row_norms(K)
        # K^T = Q R (K^T is F-ordered: no copy). The rows at unit norm would have the same Q
        # and R's columns over the row norms: the pivot test is |R_ii| against PIVOT_TOL
        # times the norm of row i, and x0 = Q_1 R^-T e is the same point.
        qr, householder, _, info = lapack.dgeqrf(K.T, overwrite_a=1)
        # (count_nonzero: numpy's reductions (all, any, max) cost several times more here)
        if info != 0 or np.count_nonzero(np.abs(qr.diagonal()) > PIVOT_TOL * norms) < m0:
            return None
        y, info = lapack.dtrtrs(qr, e, 0, 1)  # R^T y = e (upper R, transposed)
        if info != 0:
            return None
        full = np.empty((n_sub, n_sub), order="F")
        full[:, :m0] = qr
        q = lapack.dorgqr(full, householder, overwrite_a=1)[0]
        k = self.prefix
        if k == self.n:
            return NullSpaceStart(x=q[:, :m0].dot(y), Z=q[:, m0:])
        x = np.zeros(self.n)
        Z = np.zeros((self.n, n_sub - m0))
        if k is not None:
            q[:, :m0].dot(y, out=x[:k])
            Z[:k] = q[:, m0:]
        else:
            x[self.cols], Z[self.cols] = q[:, :m0].dot(y), q[:, m0:]
        return NullSpaceStart(x=x, Z=Z)
