"""The grader's inputs for the cascade exercise (`solve_level`): levels over random decision
variables, below levels solved by the project's own `solve_level`."""

from __future__ import annotations

import numpy as np

from dcm_stepping.controllers.qp.problem import EqualityTask, InequalityTask, Level
from dcm_stepping.controllers.qp.settings import CascadeSettings
from dcm_stepping.controllers.qp.strict_priority import AboveLevel, solve_level
from dcm_stepping.demo.exercise.cases import Check

N_X = 6  # decision variables


def _level(rng, m_eq: int, m_in: int, n: int = N_X) -> Level:
    eq = (EqualityTask("eq", rng.standard_normal((m_eq, n)), 3 * rng.standard_normal(m_eq)),)
    half = rng.uniform(0.1, 1.0, m_in)
    C = rng.standard_normal((m_in, n))
    iq = (InequalityTask("in", C, -half, half, rng.uniform(1.0, 100.0, m_in)),) if m_in else ()
    return Level(eq if m_eq else (), iq)


def _above(rng, settings: CascadeSettings, m_eq: int = 2, m_in: int = 3) -> AboveLevel:
    """What a random level solved first (by the project) hands on."""
    return solve_level(_level(rng, m_eq, m_in), AboveLevel.start(N_X), settings).below


def _bound_active(settings: CascadeSettings) -> tuple:
    """The level above holds x_0 <= 0.2; this level asks x_0 = 1: the bound must win."""
    first = Level(inequalities=(InequalityTask("x0<=0.2", np.eye(N_X)[:1], [-np.inf], [0.2]),))
    above = solve_level(first, AboveLevel.start(N_X), settings).below
    ask = Level(equalities=(EqualityTask("x0=1", np.eye(N_X)[:1], [1.0]),))
    return (ask, above, settings)


def checks(rng) -> list[Check]:
    settings = CascadeSettings()
    rand = [(_level(rng, 3, 2), _above(rng, settings), settings) for _ in range(40)]
    start = [(_level(rng, 3, 2), AboveLevel.start(N_X), settings) for _ in range(10)]
    fixed = [(_level(rng, 2, 2), _above(rng, settings, N_X, 0), settings) for _ in range(5)]
    return [
        Check("random levels below a solved one", tuple(rand), "x + Z z, every row above held"),
        Check("nothing above (AboveLevel.start)", tuple(start), "Z = I, no held rows"),
        Check("a bound from above active", (_bound_active(settings),), "held rows are hard"),
        Check("nothing left to move (r = 0)", tuple(fixed), "only the own slacks remain"),
    ]
