"""What the gait asks of the whole-body controller at one tick (controllers.planning.gait)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.planning.dcm_control import SupportRegion
from dcm_stepping.controllers.planning.reachable_region import WorldRegion
from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentResult
from dcm_stepping.controllers.planning.swing import SwingState

__all__ = ["GaitReference"]


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass(eq=False)
class GaitReference:
    """What the gait asks of the whole-body controller at one tick, and why (world frame)."""

    phase: str
    step_index: int  # steps completed so far
    time_in_phase_s: float
    stance_sides: tuple[str, ...]
    dcm_desired_world: np.ndarray  # (2,)
    dcm_desired_velocity_world: np.ndarray  # (2,)
    support: SupportRegion
    swing_side: str | None = None
    swing: SwingState | None = None
    footprints_world: np.ndarray | None = None  # the previewed footprints u_0..u_n of this step
    adjustment: StepAdjustmentResult | None = None
    region: WorldRegion | None = None  # where the swing foot may land (single support)
    base_yaw_desired_rad: float = 0.0  # the heading the base follows (from world x)
    swing_yaw_desired_rad: float | None = None  # the swing foot's (single support)
    plan_yaw_rad: float = 0.0  # the heading of the stance footprint (the plan's, this step)
