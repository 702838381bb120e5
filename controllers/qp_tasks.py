"""The data of the QP cascade: weighted equality tasks, inequality tasks, priority levels.

In the hierarchical inverse dynamics of Sec. IV (Khadiv et al. 2016, after Herzog et al.
2016) every task is an affine map in the decision vector x: an equality task asks A x = b in
the least-squares sense, an inequality task asks lower <= C x <= upper. Rank 0 holds the
physical consistency of Eq. 9 (dynamics, contacts, torque limits, friction). The cascade that
solves them is :mod:`controllers.qp_cascade`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


def _checked_weight(value: float | np.ndarray, m: int, name: str) -> np.ndarray:
    w = np.asarray(value, dtype=float)
    w = np.full(m, float(w)) if w.ndim == 0 else w.reshape(-1)
    if w.shape != (m,):
        raise ValueError(f"task {name!r}: weight has shape {w.shape}, expected () or ({m},)")
    if not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise ValueError(f"task {name!r}: weights must be finite and > 0, got {value!r}")
    return w


def _checked_matrix(value: np.ndarray, what: str, name: str) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.ndim != 2:
        raise ValueError(f"task {name!r}: {what} must be 2-D, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"task {name!r}: {what} contains NaN or inf")
    return a


def _checked_vector(value: np.ndarray, m: int, what: str, name: str, inf_ok: bool) -> np.ndarray:
    v = np.array(value, dtype=float).reshape(-1)
    if v.shape != (m,):
        raise ValueError(f"task {name!r}: {what} has shape {v.shape}, expected ({m},)")
    if np.any(np.isnan(v)) or (not inf_ok and np.any(np.isinf(v))):
        raise ValueError(f"task {name!r}: {what} contains NaN" + ("" if inf_ok else " or inf"))
    return v


@dataclass(frozen=True)
class EqualityTask:
    """Minimise sum_i weight_i (A x - b)_i^2 inside its level; ``weight`` scalar or per row."""

    name: str
    A: np.ndarray
    b: np.ndarray
    weight: float | np.ndarray = 1.0

    def __post_init__(self) -> None:
        A = _checked_matrix(self.A, "A", self.name)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "b", _checked_vector(self.b, A.shape[0], "b", self.name, False))
        object.__setattr__(self, "weight", _checked_weight(self.weight, A.shape[0], self.name))


@dataclass(frozen=True)
class InequalityTask:
    """lower <= C x <= upper, -np.inf / np.inf for a one-sided bound.

    In its own level each row j is relaxed by a slack s_j costing weight_j s_j^2 (same scale as
    the equality weights); the levels below hold it with the slack it needed.
    """

    name: str
    C: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    weight: float | np.ndarray = 1.0

    def __post_init__(self) -> None:
        C = _checked_matrix(self.C, "C", self.name)
        m = C.shape[0]
        lower = _checked_vector(self.lower, m, "lower", self.name, True)
        upper = _checked_vector(self.upper, m, "upper", self.name, True)
        if np.any(lower > upper):
            rows = np.flatnonzero(lower > upper).tolist()
            raise ValueError(f"task {self.name!r}: lower > upper in rows {rows}")
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "weight", _checked_weight(self.weight, m, self.name))


@dataclass(frozen=True)
class Level:
    """One priority level: weighted equality tasks and slack-relaxed inequality tasks."""

    equalities: tuple[EqualityTask, ...] = ()
    inequalities: tuple[InequalityTask, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "equalities", tuple(self.equalities))
        object.__setattr__(self, "inequalities", tuple(self.inequalities))

    def check_columns(self, n: int, index: int) -> None:
        """Raise a ValueError naming the task whose matrix does not have n columns."""
        tasks = [(t, "equality", "A", t.A) for t in self.equalities]
        tasks += [(t, "inequality", "C", t.C) for t in self.inequalities]
        for task, kind, what, matrix in tasks:
            if matrix.shape[1] != n:
                raise ValueError(
                    f"level {index}, {kind} task {task.name!r}: {what} has {matrix.shape[1]} "
                    f"columns, expected n = {n}"
                )

    @cached_property
    def stacked(self) -> tuple[np.ndarray, ...]:
        """(A, b, weight, C, lower, upper, slack_weight), the rows of all tasks stacked."""
        eq, iq = self.equalities, self.inequalities
        n = eq[0].A.shape[1] if eq else (iq[0].C.shape[1] if iq else 0)

        def cat(parts: list[np.ndarray], empty: tuple[int, ...]) -> np.ndarray:
            return np.concatenate(parts) if parts else np.zeros(empty)

        return (
            cat([t.A for t in eq], (0, n)),
            cat([t.b for t in eq], (0,)),
            cat([t.weight for t in eq], (0,)),
            cat([t.C for t in iq], (0, n)),
            cat([t.lower for t in iq], (0,)),
            cat([t.upper for t in iq], (0,)),
            cat([t.weight for t in iq], (0,)),
        )
