"""The null-space parametrisation of the QP cascade: x = x*_{k-1} + Z_{k-1} z (Sec. IV's HID).

A level's equality rows, and the inequality rows it leaves strictly active, are *consumed*:
the basis Z of the freedom left below is shrunk to their null space. Each function here does
one step of that on small dense arrays, in the reduced space of the level (r = columns of Z):

* :func:`equality_rows_qr`: the rank-revealing QR of a level's nonzero equality rows, each
  scaled to unit norm in x, as seen through Z;
* :func:`exact_equality_solution`: from that QR, the min-norm z that meets every equality row
  exactly (the level's unconstrained optimum whatever its weights, when the rows are
  independent and well conditioned);
* :func:`consume`: Z_k = Z_{k-1} Q_2 from the QR of the consumed rows, and the held
  inequalities' rows C_h Z_k by the same small Q_2.

Z always has orthonormal columns, so "min norm in z" is "min norm in x" within the affine set
the levels above left, and the result of the cascade does not depend on which basis of that
set it happens to use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg.lapack as lapack

INDEPENDENT_PIVOT = 1e-4
"""Unit-norm rows whose unpivoted QR has every |R_ii| above this are independent (row i that
far from the span of the rows before it): rank 0's elimination and the readable cascade's
null space take the QR then; otherwise the cascade's rank-revealing factorisation decides."""

EXACT_PIVOT_TOL = 1e-4
"""The unconstrained optimum of a level whose unit-norm equality rows are independent with
every pivot of their QR above this is solved from that QR directly (min-norm exact solution);
a worse conditioned level goes through the eps-regularised least squares instead."""


_ONES: dict[int, np.ndarray] = {}
_ONE = np.intp(1)


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass
class NullSpaceStart:
    """Where the cascade starts instead of solving its first level: x meets that level's
    equations exactly, the columns of Z (n x r, orthonormal) span their null space."""

    x: np.ndarray
    Z: np.ndarray


def row_norms(M: np.ndarray) -> np.ndarray:
    """Euclidean norm of each row of M (a dot product per row: fewer Python layers than
    einsum or linalg.norm for these small arrays)."""
    ones = _ONES.get(M.shape[1])
    if ones is None:
        ones = _ONES[M.shape[1]] = np.ones(M.shape[1])
    return np.sqrt(np.square(M).dot(ones))


class RowsQR:
    """Column-pivoted QR of (R Z)^T for unit-norm rows R Z (m x r): (R Z)^T P = Q R.

    rows: the unit-norm rows in z (m x r); rank: pivots above the rank tolerance; pivot_min:
    |R_mm| (0 when m > r); keep, norms: which of the level's rows were kept (None: all) and
    their norms in x.
    """

    __slots__ = ("rows", "qr", "pivots", "householder", "rank", "pivot_min", "keep", "norms", "_q")

    def __init__(
        self, rows, qr, pivots, householder, rank, pivot_min, keep=None, norms=None
    ) -> None:
        self.rows, self.qr, self.pivots, self.householder = rows, qr, pivots, householder
        self.rank, self.pivot_min = rank, pivot_min
        self.keep, self.norms = keep, norms
        self._q = None

    def q_full(self, r: int) -> np.ndarray:
        """The whole r x r orthogonal factor Q."""
        if self._q is None:
            k = self.householder.shape[0]
            if self.qr.shape[1] >= r:
                self._q = lapack.dorgqr(self.qr[:, :r], self.householder)[0]
            else:
                full = np.empty((r, r))
                full[:, :k] = self.qr[:, :k]
                self._q = lapack.dorgqr(full, self.householder)[0]
        return self._q


def rows_qr(rows: np.ndarray, rank_tol: float, keep=None, norms=None) -> RowsQR | None:
    """Rank-revealing QR of unit-norm rows in z (m x r); None if LAPACK refuses."""
    # Column-pivoted QR of (R Z)^T: the leading columns of Q span the row space of R Z and
    # |diag(R)| does not increase, so the rank is a count (the same as with the full
    # projector: Z has orthonormal columns, so (R Z)^T and Z (R Z)^T have the same R factor).
    qr, pivots, householder, _, info = lapack.dgeqp3(rows.T)
    if info != 0:
        return None
    m, k = rows.shape[0], householder.shape[0]
    last = abs(float(qr[k - 1, k - 1])) if k else 0.0
    if last > rank_tol:
        rank = k
    else:
        rank = int(np.count_nonzero(np.abs(qr.diagonal()) > rank_tol))
    return RowsQR(rows, qr, pivots, householder, rank, last if k == m else 0.0, keep, norms)


def equality_rows_qr(A: np.ndarray, AZ: np.ndarray, rank_tol: float) -> RowsQR | None:
    """QR of the level's nonzero equality rows A Z, each scaled to unit norm in x.

    None when no row can move z: every row zero (a task switched off by the contact state
    yields 0 = 0 rows) or every pivot below ``rank_tol``.
    """
    norms = row_norms(A)
    keep = None
    if np.count_nonzero(norms) == norms.shape[0]:
        rows = AZ / norms[:, None]
    else:
        keep = norms > 0.0
        if not np.count_nonzero(keep):
            return None
        norms = norms[keep]
        rows = AZ[keep] / norms[:, None]
    # rows that all but vanish in z (a task the levels above left no say) have no pivot above
    # rank_tol: rank 0, None
    qr = rows_qr(rows, rank_tol, keep, norms)
    return qr if qr is not None and qr.rank else None


def exact_equality_solution(
    qr: RowsQR, A: np.ndarray, b: np.ndarray, x: np.ndarray, r: int
) -> np.ndarray | None:
    """The min-norm z with A (x + Z z) = b, when the rows are independent and well conditioned.

    Independent rows can all be met, whatever their weights; then that z is the level's
    unconstrained optimum. None otherwise (the weighted least squares decides).
    """
    m = qr.rows.shape[0]
    if qr.rank != m or qr.pivot_min < EXACT_PIVOT_TOL:
        return None
    e = b - A.dot(x)
    e = (e if qr.keep is None else e[qr.keep]) / qr.norms
    # (R Z)[P] = R^T Q^T: R^T (Q1^T z) = e[P], z = Q1 y is the min-norm solution.
    # (LAPACK's pivots count from 1.)
    y, info = lapack.dtrtrs(qr.qr, e[qr.pivots.astype(np.intp) - _ONE], 0, 1)
    if info != 0:
        return None
    q = qr.q_full(r)
    return (q if m == r else q[:, :m]).dot(y)


def consume(
    Z: np.ndarray | None,
    r: int,
    qr: RowsQR | None,
    G: np.ndarray,
) -> tuple[np.ndarray | None, np.ndarray, int]:
    """Z_k = Z_{k-1} Q_2 (None: the identity), the held rows G Q_2, and the rank consumed.

    Q = [Q_1 Q_2] from the QR of the consumed rows in z; Q_2 spans their null space in R^r.
    """
    if qr is None or qr.rank == 0:
        return Z, G, 0
    n = Z.shape[0] if Z is not None else qr.rows.shape[1]
    if qr.rank >= r:
        return np.zeros((n, 0)), np.zeros((G.shape[0], 0)), r
    Q2 = qr.q_full(r)[:, qr.rank :]
    G_new = G.dot(Q2) if G.shape[0] else np.zeros((0, r - qr.rank))
    return (Q2 if Z is None else Z.dot(Q2)), G_new, qr.rank


def with_active_rows(
    qr: RowsQR | None, G: np.ndarray, g_norms: np.ndarray, strict: np.ndarray, rank_tol: float
) -> RowsQR | None:
    """The QR of the level's consumed rows: its equality rows and its strictly active
    inequality rows (``strict``, a mask over the rows of G), each at unit norm in x."""
    rows = G[strict] / g_norms[strict, None]
    if qr is not None:
        rows = np.concatenate([qr.rows, rows])
    return rows_qr(rows, rank_tol)
