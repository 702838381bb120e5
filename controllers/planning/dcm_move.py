"""The desired DCM in double support: a quintic from where it is to where it must go, and the
settle after a closing step.

The paper's DCM plan (Eq. 3-5) has no double support. In the transfer before the first lift-off
the walking gait (:mod:`controllers.planning.gait`) moves the desired DCM along a quintic with
given end position, velocity and acceleration, so that the reference is smooth into the first
step's plan. After the closing step of a stop, :class:`DcmSettle` ends the plan as it was
previewed: one more step of Eq. 3 with the CoP on the foot that landed, the DCM ending midway
between the feet, then at rest there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.planning.dcm_plan import DcmPlan, plan_dcm
from dcm_stepping.controllers.planning.swing import POWERS, derivative_matrix, quintic_coefficients


@dataclass(frozen=True, eq=False)
class DcmMove:
    """A quintic of the desired DCM in double support (stand and transfer phases)."""

    start_s: float
    duration_s: float
    matrix: np.ndarray  # (6, 6): position, velocity, acceleration coefficients (derivative_matrix)
    goal_world: np.ndarray

    @classmethod
    def between(cls, start_s, duration_s, p0, v0, p1, v1, a1):
        zero = np.zeros(2)
        coefficients = quintic_coefficients(p0, v0, zero, p1, v1, a1, duration_s)
        matrix = derivative_matrix(coefficients, duration_s)
        return cls(start_s, duration_s, matrix, np.asarray(p1, dtype=float))

    def at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Desired DCM and its velocity at `t_s` (held at the goal, at rest, once done)."""
        s = min(max((t_s - self.start_s) / self.duration_s, 0.0), 1.0)
        state = (s ** POWERS[:6]).dot(self.matrix)
        return state[:2], (state[2:4] if s < 1.0 else np.zeros(2))

    def done(self, t_s: float) -> bool:
        return t_s >= self.start_s + self.duration_s


@dataclass(frozen=True, eq=False)
class DcmSettle:
    """The DCM after a closing step: Eq. 3 on the landed foot u_0 for one step duration,
    ending on u_1 midway between the feet (Eq. 4 with n = 1), then at rest there.

    This is the stopping preview's own last step (footprint 1 beside footprint 0, the DCM's end
    midway), planned again from the feet as they landed, as every step's plan is. A quintic that
    starts with the closing step's DCM velocity (still towards the landing foot) overshoots
    past that foot and asks for a CoP beyond its sole."""

    start_s: float
    plan: DcmPlan  # u_0: the landed foot, u_1: midway between the feet

    @classmethod
    def onto_middle(
        cls,
        start_s: float,
        landed_world: np.ndarray,
        middle_world: np.ndarray,
        step_duration_s: float,
        omega: float,
    ) -> DcmSettle:
        """Eq. 3-4 planned from the landed foot (2,) to the middle (2,), world frame, m, s."""
        footprints = np.array([landed_world, middle_world], dtype=float)
        return cls(start_s, plan_dcm(footprints, step_duration_s, omega))

    def at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Desired DCM and its velocity at `t_s` (held midway, at rest, once done)."""
        if self.done(t_s):
            return self.plan.footprints_world[1].copy(), np.zeros(2)
        reference = self.plan.desired(max(t_s - self.start_s, 0.0))
        return reference.dcm_world, reference.dcm_velocity_world

    def done(self, t_s: float) -> bool:
        return t_s >= self.start_s + self.plan.step_duration_s
