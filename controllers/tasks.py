"""The motion tasks of the HID (Sec. IV): each yields its affine map A x = b in x = [q'', lambda].

A task has a name and a fixed number of rows whatever the contact state (a swing task in double
support yields 0 = 0 rows), so a QP level keeps its sparsity pattern from tick to tick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from controllers.references import TaskGains, TaskReferences
from controllers.whole_body import WholeBodyModel, WholeBodyTerms


@dataclass(frozen=True)
class TaskMap:
    """The affine map of one task: A x = b, the rows the cascade weighs inside a level."""

    name: str
    A: np.ndarray
    b: np.ndarray


def com_reference_acceleration(
    terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> np.ndarray:
    """Implements Eq. 14: x''_ref = [w0^2 (x - u_des); 0], the vertical part held by a PD."""
    p, v = terms.p_com_world, terms.v_com_world
    horizontal = refs.omega_rad_s**2 * (p[:2] - refs.cop_desired_world)
    vertical = gains.com_height_kp * (refs.com_height_m - p[2]) - gains.com_height_kd * v[2]
    return np.array([horizontal[0], horizontal[1], vertical])


def com_task(
    model: WholeBodyModel, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> TaskMap:
    """Implements Eq. 14 (the DCM law of Eq. 13 enters through u_des): J_com q'' + J_com' q'."""
    a = np.zeros((3, model.n_variables))
    a[:, : model.nv] = terms.com_jacobian
    return TaskMap("com", a, com_reference_acceleration(terms, refs, gains) - terms.com_drift)


def orientation_error_world(
    rotation_world_current: np.ndarray, rotation_world_desired: np.ndarray
) -> np.ndarray:
    """Rotation vector (rad, world frame) turning the current orientation into the desired one."""
    return pin.log3(rotation_world_desired @ rotation_world_current.T)


def swing_foot_task(
    model: WholeBodyModel,
    terms: WholeBodyTerms,
    refs: TaskReferences,
    gains: TaskGains,
    with_orientation: bool,
) -> TaskMap:
    """Implements Eq. 10: J_sw q'' + J_sw' q' = X''_d + Kd (X'_d - X') + Kp (X_d - X).

    Position rows always; orientation rows (level sole, desired yaw) only when the robot can
    orient its foot (active ankles). No swing foot (double support): rows are 0 = 0.
    """
    n_rows = 6 if with_orientation else 3
    a = np.zeros((n_rows, model.n_variables))
    b = np.zeros(n_rows)
    side = refs.swing_side
    if side is None:
        return TaskMap("swing_foot", a, b)
    foot = terms.feet[side]
    v_lin, omega = foot.twist_sole_world[:3], foot.twist_sole_world[3:]
    a_lin_ref = (
        refs.a_swing_world
        + gains.swing_kd * (refs.v_swing_world - v_lin)
        + gains.swing_kp * (refs.p_swing_world - foot.p_sole_world)
    )
    a[:3, : model.nv] = foot.jacobian[:3]
    b[:3] = a_lin_ref - foot.drift[:3]
    if with_orientation:
        rotation_d = (
            refs.rotation_world_swing if refs.rotation_world_swing is not None else np.eye(3)
        )
        error = orientation_error_world(foot.rotation_world_sole, rotation_d)
        a[3:, : model.nv] = foot.jacobian[3:]
        b[3:] = gains.swing_kp * error - gains.swing_kd * omega - foot.drift[3:]
    return TaskMap("swing_foot", a, b)


def posture_task(
    model: WholeBodyModel, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> TaskMap:
    """Implements Eq. 15 on the actuated joints: q'' = Kp (q_d - q) - Kd q'."""
    rows = model.v_index_actuated
    a = np.zeros((len(rows), model.n_variables))
    a[np.arange(len(rows)), rows] = 1.0
    q_joint = terms.q[7:][rows - 6]
    q_desired = np.asarray(refs.posture_joint_positions_rad)[rows - 6]
    b = gains.posture_kp * (q_desired - q_joint) - gains.posture_kd * terms.v[rows]
    return TaskMap("posture", a, b)


def base_orientation_task(
    model: WholeBodyModel, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> TaskMap:
    """Implements Eq. 16 with the rotation-vector (quaternion log) error, in the base frame.

    The free flyer's angular rows of q'' are the base's angular acceleration in its own frame,
    so J_base = [0 I 0] and J_base' q' = 0.
    """
    a = np.zeros((3, model.n_variables))
    a[:, 3:6] = np.eye(3)
    rotation_d = refs.rotation_world_base if refs.rotation_world_base is not None else np.eye(3)
    error_world = orientation_error_world(terms.rotation_world_base, rotation_d)
    error_local = terms.rotation_world_base.T @ error_world
    b = gains.base_kp * error_local - gains.base_kd * terms.omega_base_local
    return TaskMap("base_orientation", a, b)
