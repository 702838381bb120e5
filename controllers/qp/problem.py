"""The data of the QP cascade: weighted equality tasks, inequality tasks, priority levels.

In the hierarchical inverse dynamics of Sec. IV (Khadiv et al. 2016, after Herzog et al.
2016) every task is an affine map in the decision vector x: an equality task asks A x = b in
the least-squares sense, an inequality task asks lower <= C x <= upper. Rank 0 holds the
physical consistency of Eq. 9 (dynamics, contacts, torque limits, friction). The cascade that
solves them is :mod:`controllers.qp.cascade`.

Two ways to build them. The constructors (``EqualityTask(...)``, ``InequalityTask(...)``,
``Level(...)``) copy and check everything: shapes, NaN, weights, ``lower <= upper``. A
controller that rebuilds the same problem every tick instead keeps *persistent* tasks:
:meth:`Level.from_buffers` checks the shapes and weights once and keeps views into arrays the
caller overwrites in place each tick; the cascade then refuses NaN (and inf outside one-sided
bounds) with one cheap check of the stacked arrays per solve (:func:`check_levels`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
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

    def check_values(self) -> None:
        """Raise a ValueError naming this task if A or b holds NaN or inf."""
        _checked_matrix(self.A, "A", self.name)
        _checked_vector(self.b, self.A.shape[0], "b", self.name, False)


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

    def check_values(self) -> None:
        """Raise a ValueError naming this task if C holds NaN or inf, a bound NaN, or
        lower > upper."""
        _checked_matrix(self.C, "C", self.name)
        m = self.C.shape[0]
        _checked_vector(self.lower, m, "lower", self.name, True)
        _checked_vector(self.upper, m, "upper", self.name, True)
        if np.any(self.lower > self.upper):
            rows = np.flatnonzero(self.lower > self.upper).tolist()
            raise ValueError(f"task {self.name!r}: lower > upper in rows {rows}")


def _view_task(cls, **fields):
    """A task holding the given arrays as they are (views, no copy, no check)."""
    task = object.__new__(cls)
    for key, value in fields.items():
        object.__setattr__(task, key, value)
    return task


@dataclass(frozen=True, eq=False)
class LevelBuffers:
    """Where a persistent level's rows live (:meth:`Level.group_from_buffers`): `stacked` holds
    (A, b, weight, C, lower, upper, slack_weight) as views, `values` the level's A, b and C in
    its group's block, `bounds` its lower and upper bounds there (None without inequalities)."""

    stacked: tuple[np.ndarray, ...]
    values: np.ndarray
    bounds: np.ndarray | None
    group: BufferGroup
    n_columns: int


@dataclass(frozen=True)
class Level:
    """One priority level: weighted equality tasks and slack-relaxed inequality tasks.

    `persistent` is set on a level built on buffers (:meth:`group_from_buffers`): its tasks'
    arrays are views that the caller overwrites before every solve."""

    equalities: tuple[EqualityTask, ...] = ()
    inequalities: tuple[InequalityTask, ...] = ()
    persistent: LevelBuffers | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "equalities", tuple(self.equalities))
        object.__setattr__(self, "inequalities", tuple(self.inequalities))

    @classmethod
    def from_buffers(
        cls,
        n: int,
        equalities: Sequence[tuple[str, int, float | np.ndarray]] = (),
        inequalities: Sequence[tuple[str, int, float | np.ndarray]] = (),
    ) -> Level:
        """A persistent level over x in R^n: (name, rows, weight) per task, its arrays views
        into buffers (A, b, C = 0, bounds infinite) to overwrite before every solve."""
        return cls.group_from_buffers(n, [(equalities, inequalities)])[0]

    @classmethod
    def group_from_buffers(
        cls,
        n: int,
        levels: Sequence[tuple[Sequence[tuple[str, int, float | np.ndarray]], ...]],
    ) -> tuple[Level, ...]:
        """Persistent levels (each (equalities, inequalities) as in :meth:`from_buffers`, or
        (equalities,)) whose buffers are cut from one block: one fast test per solve checks
        them all (:func:`check_levels`)."""
        specs = [(tuple(lv[0]), tuple(lv[1]) if len(lv) > 1 else ()) for lv in levels]
        sizes = []
        for equalities, inequalities in specs:
            m_eq = sum(rows for _, rows, _ in equalities)
            m_in = sum(rows for _, rows, _ in inequalities)
            sizes.append((m_eq, m_in))
        # A, b and C of every level share one block (one sum checks them all), the bounds
        # another (one count finds a NaN among them; they may be infinite).
        block = np.zeros(sum(m_eq * (n + 1) + m_in * n for m_eq, m_in in sizes))
        bounds_block = np.zeros(2 * sum(m_in for _, m_in in sizes))
        group = BufferGroup(block, bounds_block)
        out, at, at_bounds = [], 0, 0
        for (equalities, inequalities), (m_eq, m_in) in zip(specs, sizes, strict=True):
            size = m_eq * (n + 1) + m_in * n
            values = block[at : at + size]
            bounds = bounds_block[at_bounds : at_bounds + 2 * m_in]
            at, at_bounds = at + size, at_bounds + 2 * m_in
            out.append(cls._on_buffers(n, equalities, inequalities, values, bounds, group))
        return tuple(out)

    @classmethod
    def _on_buffers(cls, n, equalities, inequalities, values, bounds, group) -> Level:
        m_eq = sum(rows for _, rows, _ in equalities)
        m_in = sum(rows for _, rows, _ in inequalities)
        A = values[: m_eq * n].reshape(m_eq, n)
        b = values[m_eq * n : m_eq * (n + 1)]
        C = values[m_eq * (n + 1) :].reshape(m_in, n)
        bounds[:m_in], bounds[m_in:] = -np.inf, np.inf
        lo, hi = bounds[:m_in], bounds[m_in:]
        w, sw = np.zeros(m_eq), np.zeros(m_in)
        eq_tasks, in_tasks, start = [], [], 0
        for name, rows, weight in equalities:
            s = slice(start, start + rows)
            w[s] = _checked_weight(weight, rows, name)
            eq_tasks.append(_view_task(EqualityTask, name=name, A=A[s], b=b[s], weight=w[s]))
            start += rows
        start = 0
        for name, rows, weight in inequalities:
            s = slice(start, start + rows)
            sw[s] = _checked_weight(weight, rows, name)
            in_tasks.append(
                _view_task(
                    InequalityTask, name=name, C=C[s], lower=lo[s], upper=hi[s], weight=sw[s]
                )
            )
            start += rows
        buffers = LevelBuffers((A, b, w, C, lo, hi, sw), values, bounds if m_in else None, group, n)
        return cls(tuple(eq_tasks), tuple(in_tasks), buffers)

    @property
    def buffers(self) -> tuple[np.ndarray, ...]:
        """(A, b, weight, C, lower, upper, slack_weight): for a persistent level, the arrays
        to overwrite; for any other level, the stacked copies (``stacked``)."""
        return self.stacked

    def task(self, name: str) -> EqualityTask | InequalityTask:
        """The task called `name`; an unknown name lists this level's tasks."""
        for t in self.equalities + self.inequalities:
            if t.name == name:
                return t
        names = [t.name for t in self.equalities + self.inequalities]
        raise ValueError(f"no task {name!r} in this level; tasks: {', '.join(names)}")

    def check_columns(self, n: int, index: int) -> None:
        """Raise a ValueError naming the task whose matrix does not have n columns."""
        if n in self._column_counts:
            return
        tasks = [(t, "equality", "A", t.A) for t in self.equalities]
        tasks += [(t, "inequality", "C", t.C) for t in self.inequalities]
        for task, kind, what, matrix in tasks:
            if matrix.shape[1] != n:
                raise ValueError(
                    f"level {index}, {kind} task {task.name!r}: {what} has {matrix.shape[1]} "
                    f"columns, expected n = {n}"
                )

    @cached_property
    def _column_counts(self) -> frozenset[int]:
        """The column counts of the level's matrices (one for a well-formed level)."""
        if self.persistent is not None:
            return frozenset((self.persistent.n_columns,))
        counts = {t.A.shape[1] for t in self.equalities} | {t.C.shape[1] for t in self.inequalities}
        return frozenset(counts) if len(counts) == 1 else frozenset()

    def check_finite(self, index: int) -> None:
        """A ValueError naming the task when a persistent level's A, b or C hold NaN or inf
        or a bound is NaN (lower > upper too, once the group's fast test has failed)."""
        if self.persistent is not None and not self.persistent.group.finite():
            self._check_values(index)

    def _check_values(self, index: int) -> None:
        """The exact test of :meth:`check_finite`, task by task."""
        try:
            for task in self.equalities + self.inequalities:
                task.check_values()
        except ValueError as error:
            raise ValueError(f"level {index}: {error}") from None

    def rows_snapshot(self, copy: bool = True) -> tuple:
        """The level's rows as they are now, for :meth:`snapshot_rows` later: a persistent
        level's buffers change before its next solve, so copies of its two blocks (copy=False:
        no copy, and the rows can be read back only until the level is solved again); a
        constructed level's own (immutable) arrays otherwise."""
        buffers = self.persistent
        if buffers is None:
            return (self, None, None, None)
        if not copy:
            return (self, None, None, buffers.group.generation)
        bounds = buffers.bounds
        return (self, buffers.values.copy(), None if bounds is None else bounds.copy(), None)

    @staticmethod
    def snapshot_rows(snapshot: tuple) -> tuple[np.ndarray, ...]:
        """(A, b, C, lower, upper) of a :meth:`rows_snapshot`."""
        level, values, bounds, generation = snapshot
        A, b, _, C, lo, hi, _ = level.stacked
        if values is None:
            if generation is not None and generation != level.persistent.group.generation:
                raise RuntimeError(
                    "this persistent level has been solved again since (a cascade with "
                    "copy_rows=False keeps no copy of its rows): read a result's residual "
                    "norms before the next solve"
                )
            return A, b, C, lo, hi
        m_eq, m_in, n = A.shape[0], C.shape[0], A.shape[1]
        if bounds is None:
            bounds = np.zeros(0)
        return (
            values[: m_eq * n].reshape(m_eq, n),
            values[m_eq * n : m_eq * (n + 1)],
            values[m_eq * (n + 1) :].reshape(m_in, n),
            bounds[:m_in],
            bounds[m_in:],
        )

    @cached_property
    def identity_weight(self) -> float | None:
        """c when this level is c ||x - b||^2 alone (one equality task, A = I, one weight for
        every row, no inequality; e.g. a regularisation), else None. Only for a constructed
        level: a persistent level's rows may change after it is built."""
        if self.persistent is not None or self.inequalities or len(self.equalities) != 1:
            return None
        task = self.equalities[0]
        n = task.A.shape[1]
        w = task.weight
        if task.A.shape != (n, n) or not np.array_equal(task.A, np.eye(n)) or np.ptp(w) != 0:
            return None
        return float(w[0])

    @cached_property
    def stacked(self) -> tuple[np.ndarray, ...]:
        """(A, b, weight, C, lower, upper, slack_weight), the rows of all tasks stacked: a
        persistent level's buffers (views), a constructed level's copies."""
        if self.persistent is not None:
            return self.persistent.stacked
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


class BufferGroup:
    """The blocks that persistent levels built together (:meth:`Level.group_from_buffers`)
    are cut from: their A, b and C in `values`, their bounds in `bounds`."""

    __slots__ = ("values", "ones", "bounds", "generation")

    def __init__(self, values: np.ndarray, bounds: np.ndarray) -> None:
        self.values, self.bounds = values, bounds
        self.ones = np.ones(values.shape[0])
        self.generation = 0  # solves over these levels so far (:func:`check_levels` counts)

    def finite(self) -> bool:
        """Whether every value of the group may be valid: one sum over A, b and C (NaN or inf
        makes it non-finite) and no NaN among the bounds (which may be infinite)."""
        if not math.isfinite(self.values.dot(self.ones)):
            return False
        return not self.bounds.shape[0] or not np.count_nonzero(np.isnan(self.bounds))


def check_levels(levels: Sequence[Level], n: int) -> None:
    """:meth:`Level.check_columns` and :meth:`Level.check_finite` of every level (index k in
    `levels`) before a solve, with one fast test per buffer group: a ValueError names the task
    at fault. Counts the solve in each group's generation."""
    group = None
    for k, level in enumerate(levels):
        if n not in level._column_counts:
            level.check_columns(n, k)  # raises, naming the task
        if level.persistent is None or level.persistent.group is group:
            continue
        group = level.persistent.group
        group.generation += 1
        if not group.finite():  # find the task (a finite sum that overflowed: none)
            for j, other in enumerate(levels):
                if other.persistent is not None and other.persistent.group is group:
                    other._check_values(j)
