"""The linear inverted pendulum model and its divergent component of motion (Eq. 1-2).

`pendulum`: Eq. 1-2 and their exact solution; `pendulum_fit`: w identified from a robot's own
motion; `closed_loop`: the robot's gait scheduler and DCM law closed around a LIPM (teaching, tests;
imported on its own, since it uses `controllers.planning`).
"""

from dcm_stepping.controllers.lipm.pendulum import (
    LipmState,
    com_acceleration,
    com_velocity_from_dcm,
    dcm_at,
    dcm_from_com,
    dcm_velocity,
    natural_frequency,
    propagate,
)
from dcm_stepping.controllers.lipm.pendulum_fit import (
    PendulumFit,
    fit_pendulum_frequency,
)

__all__ = [
    "LipmState",
    "PendulumFit",
    "com_acceleration",
    "com_velocity_from_dcm",
    "dcm_at",
    "dcm_from_com",
    "dcm_velocity",
    "fit_pendulum_frequency",
    "natural_frequency",
    "propagate",
]
