"""The base orientation task (Eq. 16): the upper body kept upright (or at a desired yaw).

The free flyer's angular rows of q'' are the base's angular acceleration in its own frame, so
J_base = [0 I 0] and J_base' q' = 0; the error is the rotation vector (quaternion log), taken
in the base frame.
"""

from __future__ import annotations

from dataclasses import dataclass

from dcm_stepping.controllers.hid.tasks.task import IDENTITY_3, Task, orientation_error_world
from dcm_stepping.controllers.hid.whole_body import WholeBodyModel


@dataclass(frozen=True)
class BaseOrientationTask(Task):
    """w'_base = Kp e_base - Kd w_base, in the base frame (Eq. 16)."""

    name = "base_orientation"
    equation = "Eq. 16"
    hint = "upright base (Eq. 16)"

    def rows(self, model: WholeBodyModel) -> int:
        return 3

    def fill_constant(self, A, model) -> None:
        A[:, 3:6] = IDENTITY_3  # J_base = [0 I 0]

    def fill(self, A, b, model, terms, refs, gains) -> None:
        # refs.rotation_world_base None: upright
        error_world = orientation_error_world(terms.rotation_world_base, refs.rotation_world_base)
        error_base = terms.rotation_world_base.T @ error_world
        b[:] = gains.base_kp * error_base - gains.base_kd * terms.omega_base_local
