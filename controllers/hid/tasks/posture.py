"""The joint posture task (Eq. 15): every actuated joint pulled to its nominal angle by a PD."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.hid.tasks.task import Task
from dcm_stepping.controllers.hid.whole_body import WholeBodyModel


@dataclass(frozen=True)
class PostureTask(Task):
    """q''_a = Kp (q_d - q_a) - Kd q'_a on the actuated joints a (Eq. 15)."""

    name = "posture"
    equation = "Eq. 15"
    hint = "joint posture (Eq. 15)"

    def rows(self, model: WholeBodyModel) -> int:
        return len(model.v_index_actuated)

    def fill_constant(self, A, model) -> None:
        A[:, : model.nv] = model.actuated_selection  # q''_a = S_a q''

    def fill(self, A, b, model, terms, refs, gains) -> None:
        S_a = model.actuated_selection  # A's constant entries (fill_constant)
        q_joint = terms.q.take(model.q_index_actuated)
        # refs hold every joint's desired position, in the order of q's joint part (q[7:])
        q_desired = np.asarray(refs.posture_joint_positions_rad).take(model.q_index_actuated - 7)
        b[:] = gains.posture_kp * (q_desired - q_joint) - gains.posture_kd * (S_a @ terms.v)
