"""The live parameters of walking, with their ranges (what the web page's sliders change)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode

# name: (min, max, unit, when it takes effect)
PARAMETER_RANGES: dict[str, tuple[float, float, str, str]] = {
    "step_duration_s": (0.2, 1.5, "s", "next step"),
    "step_length_m": (-0.2, 0.35, "m", "next step"),
    "step_width_m": (0.1, 0.4, "m", "next step"),
    # a turn of rate x T per step: 20 deg/s is 10 deg a step at T = 0.5 s, within the hip yaw
    # and the reachable region of the robots here (docs/bolt.md has what was measured)
    "turn_rate_deg_per_s": (-20.0, 20.0, "deg/s", "next step"),
    "swing_apex_m": (0.01, 0.15, "m", "next step"),
    "dcm_gain_per_s": (0.0, 20.0, "1/s", "now"),
    "transfer_duration_s": (0.3, 3.0, "s", "next start"),
    "stand_before_walk_s": (0.0, 10.0, "s", "next start"),
}


@dataclass(frozen=True)
class GaitParameters:
    """Walking parameters. Step timing and geometry take effect at the next step start; the DCM
    gain and step adjustment take effect at once.

    step_duration_s: T of Eq. 3-7, the time from lift-off to the support switch.
    step_length_m: forward distance between successive footprints (0: stepping in place).
    step_width_m: lateral distance between the left and right footprints.
    turn_rate_deg_per_s: how fast the plan's heading turns (left positive): every step turns
        the footprints by this rate times the nominal step time T.
    swing_apex_m: height of the swing sole at mid-swing.
    dcm_gain_per_s: K_xi of Eq. 12-13.
    step_adjustment: off, location (Eq. 6-8) or timing (location and step time); a bool or
        "on" is read as off/location.
    two_step_capture: in the location mode, choose the landing point with the step after it
        (controllers.capture.two_step_capture) instead of Eq. 7's one step.
    walking: False: stand (finish the current step, then double support).
    stand_before_walk_s: standing time before the initial DCM transfer starts.
    transfer_duration_s: the initial double-support shift of the DCM onto the first stance foot.
    """

    step_duration_s: float = 0.5
    step_length_m: float = 0.0
    step_width_m: float = 0.2
    turn_rate_deg_per_s: float = 0.0
    swing_apex_m: float = 0.05
    dcm_gain_per_s: float = 3.0
    step_adjustment: StepAdjustmentMode = StepAdjustmentMode.LOCATION
    two_step_capture: bool = False
    walking: bool = True
    stand_before_walk_s: float = 0.5
    transfer_duration_s: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "step_adjustment", StepAdjustmentMode.parse(self.step_adjustment))
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "step_adjustment":
                continue
            if f.name in PARAMETER_RANGES:
                low, high, unit, _ = PARAMETER_RANGES[f.name]
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ValueError(f"{f.name} must be a number in [{low}, {high}] {unit}")
                if not (np.isfinite(value) and low <= value <= high):
                    raise ValueError(f"{f.name} must be in [{low}, {high}] {unit}, got {value}")
            elif not isinstance(value, bool):
                raise ValueError(f"{f.name} must be true or false, got {value!r}")

    @property
    def yaw_per_step_rad(self) -> float:
        """The plan's turn in one step: the turn rate times the nominal T."""
        return math.radians(self.turn_rate_deg_per_s) * self.step_duration_s

    def replaced(self, **changes) -> GaitParameters:
        """A validated copy with `changes`; an unknown name lists the known ones."""
        names = {f.name for f in fields(self)}
        unknown = set(changes) - names
        if unknown:
            raise ValueError(f"unknown gait parameter(s) {sorted(unknown)}; known: {sorted(names)}")
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return GaitParameters(**values)
