"""The strict-priority cascade of QPs (Sec. IV): equality and inequality tasks by level, each
level solved in the null space of the levels above it.

`problem` (tasks and levels), `cascade` (the cascade), `cascade_level`, `level`, `held`,
`nullspace`, `active_set` (one level and its pieces), `results`, `settings`, `backends`.
"""

from dcm_stepping.controllers.qp.cascade import (
    QPCascade,
    hierarchy_solver,
)
from dcm_stepping.controllers.qp.nullspace import (
    NullSpaceStart,
)
from dcm_stepping.controllers.qp.problem import (
    EqualityTask,
    InequalityTask,
    Level,
)
from dcm_stepping.controllers.qp.results import (
    CascadeResult,
    LevelResult,
)
from dcm_stepping.controllers.qp.settings import (
    CascadeSettings,
    OsqpSettings,
)

__all__ = [
    "CascadeResult",
    "CascadeSettings",
    "EqualityTask",
    "InequalityTask",
    "Level",
    "LevelResult",
    "NullSpaceStart",
    "OsqpSettings",
    "QPCascade",
    "hierarchy_solver",
]
