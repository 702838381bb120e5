"""The desired DCM in double support: a quintic from where it is to where it must go.

The paper's DCM plan (Eq. 3-5) has no double support. Standing, and in the transfer before the
first lift-off, the walking gait (:mod:`controllers.planning.gait`) moves the desired DCM along a
quintic with given end position, velocity and acceleration, so that the reference is smooth
into the first step's plan and back to rest between the feet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
