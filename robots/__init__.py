"""The bipeds: spec files (TOML) naming frames, joints and limits, and the MuJoCo and
Pinocchio models built from them (`robots.model.load_robot`; not imported here, so that the
controllers, which read specs, never load MuJoCo).
"""

from dcm_stepping.robots.spec import (
    FootSpec,
    RobotSpec,
)
from dcm_stepping.robots.spec_table import (
    SpecError,
)

__all__ = [
    "FootSpec",
    "RobotSpec",
    "SpecError",
]
