"""What the tasks track at one tick: the contact schedule and the references of Eq. 10–16."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class TaskGains:
    """PD gains of the tasks (1/s^2 and 1/s) and the contact model of the QP."""

    swing_kp: float = 400.0  # Eq. 10, position and orientation
    swing_kd: float = 40.0
    com_height_kp: float = 100.0  # Eq. 14: vertical CoM acceleration kept at 0 by a PD
    com_height_kd: float = 20.0
    posture_kp: float = 100.0  # Eq. 15
    posture_kd: float = 20.0
    base_kp: float = 200.0  # Eq. 16
    base_kd: float = 30.0
    friction_coefficient: float = 0.7  # pyramid of the QP, below the simulation's friction 1
    stance_damping: float = 0.0  # 1/s: optional damping of a stance foot's residual velocity

    def __post_init__(self) -> None:
        for name, value in ((f.name, getattr(self, f.name)) for f in fields(self)):
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"gain {name} must be finite and >= 0, got {value}")
        if not 0 < self.friction_coefficient <= 2:
            raise ValueError(
                f"friction_coefficient must be in (0, 2], got {self.friction_coefficient}"
            )


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass
class TaskReferences:
    """References of one tick. Positions in the world frame (m), x forward, y left, z up.

    stance_sides: feet in contact (one or two of 'left', 'right'); a foot not listed swings.
    cop_desired_world: the desired CoP u_des of Eq. 13 (already projected if the caller wants).
    omega: natural frequency w0 of the LIPM (Eq. 1).
    """

    stance_sides: tuple[str, ...]
    cop_desired_world: np.ndarray  # (2,)
    com_height_m: float
    omega: float
    posture_joint_positions_rad: np.ndarray  # (n_joints,)
    p_swing_world: np.ndarray | None = None  # (3,) desired swing sole position
    v_swing_world: np.ndarray | None = None
    a_swing_world: np.ndarray | None = None
    rotation_world_swing: np.ndarray | None = None  # desired sole orientation; None = level
    rotation_world_base: np.ndarray | None = None  # desired base orientation; None = upright

    def __post_init__(self) -> None:
        if not self.stance_sides or set(self.stance_sides) - {"left", "right"}:
            raise ValueError(
                f"stance_sides must be a non-empty subset of left/right, got {self.stance_sides}"
            )
        if len(self.stance_sides) == 1 and self.p_swing_world is None:
            raise ValueError("single support needs the swing foot's desired position")

    @property
    def swing_side(self) -> str | None:
        if len(self.stance_sides) == 2:
            return None
        return "right" if self.stance_sides == ("left",) else "left"
