"""Small cascade levels shared by the QP cascade tests."""

from __future__ import annotations

import numpy as np

from dcm_stepping.controllers.qp import EqualityTask, InequalityTask, Level


def eq_level(*tasks: tuple) -> Level:
    return Level(equalities=tuple(EqualityTask(f"eq{i}", *t) for i, t in enumerate(tasks)))


def random_hierarchy(rng: np.random.Generator, n: int) -> list[Level]:
    levels = []
    for k, (m_eq, m_in) in enumerate([(3, 6), (4, 3), (4, 2), (3, 0)]):
        A, b = rng.standard_normal((m_eq, n)), 3.0 * rng.standard_normal(m_eq)
        eq = (EqualityTask(f"eq{k}", A, b, rng.uniform(0.1, 10.0, m_eq)),)
        half = rng.uniform(0.1, 1.0, m_in)
        iq = (
            (InequalityTask(f"in{k}", rng.standard_normal((m_in, n)), -half, half),) if m_in else ()
        )
        levels.append(Level(eq, iq))
    return levels


def weighted_residual(level: Level, x: np.ndarray) -> np.ndarray:
    A, b, w, *_ = level.stacked
    return np.sqrt(w) * (A @ x - b)


def violation(level: Level, x: np.ndarray) -> np.ndarray:
    _, _, _, C, lo, hi, _ = level.stacked
    v = C @ x
    return np.maximum(lo - v, 0.0) + np.maximum(v - hi, 0.0)


def infeasible_first_level() -> list[Level]:
    """x0 >= 1 and x0 <= -1 in the first level (rank 0 cannot hold), then x1 = 2."""
    return [
        Level(
            inequalities=(
                InequalityTask("x0>=1", [[1.0, 0.0]], [1.0], [np.inf]),
                InequalityTask("x0<=-1", [[1.0, 0.0]], [-np.inf], [-1.0]),
            )
        ),
        eq_level(([[0.0, 1.0]], [2.0])),
    ]
