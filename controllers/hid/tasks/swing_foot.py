"""The swing foot task (Eq. 10): the foot follows its trajectory, re-targeted by step adjustment.

    Eq. 10   J_sw q'' + J_sw' q' = X''_d + Kd (X'_d - X') + Kp (X_d - X)

Position rows always; orientation rows (a level sole, the desired yaw) only when the robot can
orient its foot (active ankles). No swing foot (double support): the rows are 0 = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from dcm_stepping.controllers.hid.tasks.task import Task, orientation_error_world
from dcm_stepping.controllers.hid.whole_body import WholeBodyModel


def pd_acceleration(a_desired, v_desired, v, p_desired, p, kp: float, kd: float) -> np.ndarray:
    """The right-hand side of Eq. 10 before the drift: X''_d + Kd (X'_d - X') + Kp (X_d - X)."""
    return a_desired + kd * (v_desired - v) + kp * (p_desired - p)


@dataclass(frozen=True)
class SwingFootTask(Task):
    """Eq. 10 on the swing sole (active ankles) or on the swing ankle (passive ankles).

    A foot on passive ankles dangles: the point the legs control is the ankle, a lever r above
    the sole (world frame), sent to the ankle of a level foot on the desired sole position:
    v_a = v + w x r, J_a = J_v - [r]x J_w, drift_a = drift_v + drift_w x r + w x (w x r).
    """

    name = "swing_foot"
    equation = "Eq. 10"
    hint = "swing foot trajectory (Eq. 10)"

    def rows(self, model: WholeBodyModel) -> int:
        return 6 if model.spec.has_ankle_torque else 3

    def fill(self, A, b, model, terms, refs, gains) -> None:
        side = refs.swing_side
        if side is None:  # double support: 0 = 0
            A[:] = 0.0
            b[:] = 0.0
            return
        nv = model.nv
        foot = terms.feet[side]
        J_linear, J_angular = foot.jacobian[:3], foot.jacobian[3:]
        v_linear, w_angular = foot.twist_sole_world[:3], foot.twist_sole_world[3:]
        drift_linear, drift_angular = foot.drift[:3], foot.drift[3:]
        kp, kd = gains.swing_kp, gains.swing_kd
        if model.spec.has_ankle_torque:
            A[:3, :nv] = J_linear
            b[:3] = pd_acceleration(
                refs.a_swing_world,
                refs.v_swing_world,
                v_linear,
                refs.p_swing_world,
                foot.p_sole_world,
                kp,
                kd,
            )
            b[:3] -= drift_linear
            # refs.rotation_world_swing None: a level sole
            error = orientation_error_world(foot.rotation_world_sole, refs.rotation_world_swing)
            A[3:, :nv] = J_angular
            b[3:] = kp * error - kd * w_angular - drift_angular
            return
        height = model.spec.feet[0].ankle_height_m
        r = foot.rotation_world_sole[:, 2] * height
        r_cross = pin.skew(r)  # r_cross @ u = r x u
        w_angular_x_r = -r_cross @ w_angular
        A[:, :nv] = J_linear - r_cross @ J_angular
        b[:] = pd_acceleration(
            refs.a_swing_world,
            refs.v_swing_world,
            v_linear + w_angular_x_r,
            refs.p_swing_world + np.array([0.0, 0.0, height]),
            foot.p_sole_world + r,
            kp,
            kd,
        )
        b[:] -= drift_linear - r_cross @ drift_angular + pin.skew(w_angular) @ w_angular_x_r
