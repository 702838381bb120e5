"""The inequalities a level of the QP cascade inherits from the levels above (Sec. IV's HID).

Every inequality row of a higher level is *held* by the levels below with the slack it was
found to need: its interval [lower, upper] is widened to contain the value C_h x the levels
above achieved (plus a small margin), so z = 0 always satisfies every held row and no lower
level can increase a higher level's slack. The rows are kept in the reduced space of the
current null-space basis (G = C_h Z), with C_h x; their norms in x (which only a QP solve
needs) are computed when first asked for.
"""

from __future__ import annotations

import numpy as np

from dcm_stepping.controllers.qp.nullspace import row_norms

_EMPTY = np.zeros(0)


class HeldInequalities:
    """The held rows of the levels solved so far: G = C_h Z (h x r), v = C_h x and the widened
    intervals [lower, upper]."""

    __slots__ = ("G", "v", "lower", "upper", "_rows", "_norms")

    def __init__(self, n: int) -> None:
        self.G = np.zeros((0, n))
        self.v = self.lower = self.upper = _EMPTY
        self._rows: list[np.ndarray] = []  # the C of each level held, in order
        self._norms = _EMPTY

    @property
    def count(self) -> int:
        return self.v.shape[0]

    def norms(self) -> np.ndarray:
        """The held rows' norms in x."""
        if self._norms.shape[0] != self.v.shape[0]:
            self._norms = np.concatenate([self._norms, *map(row_norms, self._rows)])
            self._rows = []
        return self._norms

    def with_level(self, Gc: np.ndarray, vc: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        """A level's QP rows: the held rows, then its own (Gc = C Z, vc = C x), as
        (G, lower - v, upper - v) relative to the current x (z = 0)."""
        if not self.count:
            return Gc, lo - vc, hi - vc
        return (
            np.concatenate([self.G, Gc]),
            np.concatenate([self.lower - self.v, lo - vc]),
            np.concatenate([self.upper - self.v, hi - vc]),
        )

    def relative_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower - v, upper - v) of the held rows alone (a level without inequalities)."""
        return self.lower - self.v, self.upper - self.v

    def hold(
        self, C: np.ndarray, v_all: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float
    ) -> None:
        """After a level with inequalities C (bounds lo, hi): hold them below it, with the held
        rows; v_all = C x of all of them at the level's solution. Each interval is widened to
        contain C x, the new ones by ``tol`` more."""
        h = self.count
        v_own = v_all[h:]
        own_lo, own_hi = np.minimum(lo, v_own) - tol, np.maximum(hi, v_own) + tol
        if h:
            self.lower = np.concatenate([np.minimum(self.lower, v_all[:h]), own_lo])
            self.upper = np.concatenate([np.maximum(self.upper, v_all[:h]), own_hi])
        else:
            self.lower, self.upper = own_lo, own_hi
        self._rows.append(C)
        self.v = v_all

    def moved(self, v_all: np.ndarray) -> None:
        """A level without inequalities moved x: widen the held intervals to the new C x."""
        self.lower = np.minimum(self.lower, v_all)
        self.upper = np.maximum(self.upper, v_all)
        self.v = v_all
