"""The hierarchical inverse dynamics of Sec. IV: rank 0 (Eq. 9, 11), motion tasks (Eq. 10-16)
by priority, solved as a strict-priority QP cascade into joint torques.

`whole_body` (the rigid-body terms of a tick), `references` (what the tasks track), `physics`
(rank 0), `contact_wrench_cone` and `joint_limits` (its inequalities), `rank0_nullspace` (its
equations eliminated), `tasks` (one class per motion task), `hierarchy` (tasks by rank),
`inverse_dynamics` (`build()` the cascade, `solve()` it for torques).
"""

from dcm_stepping.controllers.hid.hierarchy import (
    PRESETS,
    Hierarchy,
    TaskEntry,
    get_preset,
)
from dcm_stepping.controllers.hid.inverse_dynamics import (
    HidProblem,
    HidResult,
    HierarchicalInverseDynamics,
)
from dcm_stepping.controllers.hid.physics import (
    PhysicsLevels,
    physics_levels,
)
from dcm_stepping.controllers.hid.references import (
    TaskGains,
    TaskReferences,
)
from dcm_stepping.controllers.hid.whole_body import (
    WholeBodyModel,
    WholeBodyTerms,
)

__all__ = [
    "HidProblem",
    "HidResult",
    "HierarchicalInverseDynamics",
    "Hierarchy",
    "PRESETS",
    "PhysicsLevels",
    "TaskEntry",
    "TaskGains",
    "TaskReferences",
    "WholeBodyModel",
    "WholeBodyTerms",
    "get_preset",
    "physics_levels",
]
