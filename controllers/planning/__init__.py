"""What the robot should do: footprints, the DCM plan (Eq. 3-5), DCM tracking (Eq. 12-13),
step adjustment (Eq. 6-8) and step timing, swing-foot trajectories, and the gait that
schedules them tick by tick.

`footsteps` (footprints), `dcm_plan` (Eq. 3-5), `dcm_move` (the DCM in double support),
`dcm_control` (Eq. 12-13 and the support polygon), `step_adjustment` (Eq. 6-8),
`step_timing` (where and when to land, T-RO 2020), `reachable_region` (where a foot can land),
`swing` (Eq. 10's trajectory), `gait_parameters`, `gait` (the schedule).
"""

from dcm_stepping.controllers.planning.dcm_control import (
    CopCommand,
    PointSupport,
    PolygonSupport,
    RectangleSupport,
    dcm_control,
    desired_cop,
    project_cop,
)
from dcm_stepping.controllers.planning.dcm_move import (
    DcmMove,
    DcmSettle,
)
from dcm_stepping.controllers.planning.dcm_plan import (
    DcmPlan,
    DcmPlanner,
    DcmReference,
    plan_dcm,
)
from dcm_stepping.controllers.planning.footsteps import (
    Footprint,
    FootstepPlan,
    GaitPattern,
    in_place_plan,
    walking_plan,
)
from dcm_stepping.controllers.planning.gait import (
    GaitReference,
    GaitScheduler,
)
from dcm_stepping.controllers.planning.gait_parameters import (
    GaitParameters,
)
from dcm_stepping.controllers.planning.reachable_region import (
    ReachableRegion,
    WorldRegion,
)
from dcm_stepping.controllers.planning.step_adjustment import (
    StepAdjustmentMode,
    StepAdjustmentParameters,
    StepAdjustmentResult,
    adjust_step,
    adjust_step_and_timing,
    predict_end_of_step_dcm,
)
from dcm_stepping.controllers.planning.step_timing import (
    StepTimingLimits,
    StepTimingQP,
    StepTimingWeights,
)
from dcm_stepping.controllers.planning.swing import (
    SwingParameters,
    SwingTrajectory,
)

__all__ = [
    "CopCommand",
    "DcmMove",
    "DcmSettle",
    "DcmPlan",
    "DcmPlanner",
    "DcmReference",
    "Footprint",
    "FootstepPlan",
    "GaitParameters",
    "GaitPattern",
    "GaitReference",
    "GaitScheduler",
    "PointSupport",
    "PolygonSupport",
    "ReachableRegion",
    "RectangleSupport",
    "StepAdjustmentMode",
    "StepAdjustmentParameters",
    "StepAdjustmentResult",
    "StepTimingLimits",
    "StepTimingQP",
    "StepTimingWeights",
    "SwingParameters",
    "SwingTrajectory",
    "WorldRegion",
    "adjust_step",
    "adjust_step_and_timing",
    "dcm_control",
    "desired_cop",
    "in_place_plan",
    "plan_dcm",
    "predict_end_of_step_dcm",
    "project_cop",
    "walking_plan",
]
