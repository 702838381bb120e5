"""The motion tasks of the HID (Sec. IV): each yields its affine map A x = b in x = [q'', lambda].

A task has a name and a fixed number of rows whatever the contact state (a swing task in double
support yields 0 = 0 rows), so a QP level keeps its shapes from tick to tick.

Each task's rows are written by one ``fill_*`` function into arrays it is given: the task
functions (``com_task``, ...) hand it fresh arrays and return a :class:`TaskMap`;
:class:`TaskLevels` hands it the persistent buffers of the cascade's levels (the controller's
fast path, no allocation and no copy per tick).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from dcm_stepping.controllers.hid.references import TaskGains, TaskReferences
from dcm_stepping.controllers.hid.whole_body import WholeBodyModel, WholeBodyTerms
from dcm_stepping.controllers.qp.problem import Level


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
    (x, y, z), v_z = terms.p_com_world.tolist(), float(terms.v_com_world[2])
    w2 = refs.omega_rad_s**2
    cop_x, cop_y = np.asarray(refs.cop_desired_world, dtype=float).tolist()
    vertical = gains.com_height_kp * (refs.com_height_m - z) - gains.com_height_kd * v_z
    return np.array([w2 * (x - cop_x), w2 * (y - cop_y), vertical])


def fill_com(a, b, model, terms, refs, gains) -> None:
    """Eq. 14 rows into a (3 x n), b (3)."""
    a[:, : model.nv] = terms.com_jacobian
    np.subtract(com_reference_acceleration(terms, refs, gains), terms.com_drift, out=b)


def com_task(
    model: WholeBodyModel, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> TaskMap:
    """Implements Eq. 14 (the DCM law of Eq. 13 enters through u_des): J_com q'' + J_com' q'."""
    a, b = np.zeros((3, model.n_variables)), np.zeros(3)
    fill_com(a, b, model, terms, refs, gains)
    return TaskMap("com", a, b)


def fill_com_height(a, b, model, terms, refs, gains) -> None:
    """Eq. 14's vertical row alone into a (1 x n), b (1): z''_com held by the height PD."""
    a[0, : model.nv] = terms.com_jacobian[2]
    v_z = float(terms.v_com_world[2])
    z = float(terms.p_com_world[2])
    vertical = gains.com_height_kp * (refs.com_height_m - z) - gains.com_height_kd * v_z
    b[0] = vertical - float(terms.com_drift[2])


def com_height_task(
    model: WholeBodyModel, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> TaskMap:
    """Implements the vertical row of Eq. 14 (J_com,z q'' + J_com,z' q' = PD on the height),
    for robots whose CoP cannot move (point feet): no horizontal CoM acceleration asked."""
    a, b = np.zeros((1, model.n_variables)), np.zeros(1)
    fill_com_height(a, b, model, terms, refs, gains)
    return TaskMap("com_height", a, b)


def orientation_error_world(
    rotation_world_current: np.ndarray, rotation_world_desired: np.ndarray
) -> np.ndarray:
    """Rotation vector (rad, world frame) turning the current orientation into the desired one."""
    return pin.log3(rotation_world_desired.dot(rotation_world_current.T))


_EYE3 = np.eye(3)


def swing_rows(with_orientation: bool) -> int:
    return 6 if with_orientation else 3


def fill_swing(a, b, model, terms, refs, gains, with_orientation: bool) -> None:
    """Eq. 10 rows into a (3 or 6 x n), b; 0 = 0 without a swing foot."""
    side = refs.swing_side
    nv = model.nv
    if side is None:
        a[:, :nv] = 0.0
        b[:] = 0.0
        return
    foot = terms.feet[side]
    twist, drift = foot.twist_sole_world, foot.drift
    if with_orientation:
        p_world, v_world, p_desired = foot.p_sole_world, twist[:3], refs.p_swing_world
        a[:3, :nv] = foot.jacobian[:3]
        drift_lin = drift[:3]
    else:
        # A foot on passive ankles dangles: the point the legs control is the ankle, a lever r
        # above the sole (world frame), and it is sent to the ankle of a level foot on the
        # desired sole position. v_a = v + w x r, J_a = J_v - [r]x J_w and
        # drift_a = drift_v + drift_w x r + w x (w x r).
        # (Cross products as skew matrices: np.cross costs ~20 us a call, pin.skew ~1 us.)
        height = model.spec.feet[0].ankle_height_m
        r = foot.rotation_world_sole[:, 2] * height
        omega = twist[3:]
        r_cross = pin.skew(r)  # r_cross @ u = r x u = -(u x r)
        omega_x_r = -r_cross @ omega
        p_world = foot.p_sole_world + r
        v_world = twist[:3] + omega_x_r
        p_desired = refs.p_swing_world + np.array([0.0, 0.0, height])
        a[:3, :nv] = foot.jacobian[:3] - r_cross @ foot.jacobian[3:]
        drift_lin = drift[:3] - r_cross @ drift[3:] + pin.skew(omega) @ omega_x_r
    kp, kd = gains.swing_kp, gains.swing_kd
    # per axis on floats (cheaper than numpy on 3-vectors, the same numbers)
    b[0], b[1], b[2] = [
        a_d + kd * (v_d - v) + kp * (p_d - p) - j_dot_v
        for a_d, v_d, v, p_d, p, j_dot_v in zip(
            refs.a_swing_world.tolist(),
            refs.v_swing_world.tolist(),
            v_world.tolist(),
            np.asarray(p_desired, dtype=float).tolist(),
            p_world.tolist(),
            drift_lin.tolist(),
            strict=True,
        )
    ]
    if with_orientation:
        rotation_d = refs.rotation_world_swing if refs.rotation_world_swing is not None else _EYE3
        error = orientation_error_world(foot.rotation_world_sole, rotation_d)
        a[3:, :nv] = foot.jacobian[3:]
        b[3], b[4], b[5] = [
            kp * e - kd * w - j_dot_w
            for e, w, j_dot_w in zip(
                error.tolist(), twist[3:].tolist(), drift[3:].tolist(), strict=True
            )
        ]


def swing_foot_task(
    model: WholeBodyModel,
    terms: WholeBodyTerms,
    refs: TaskReferences,
    gains: TaskGains,
    with_orientation: bool,
) -> TaskMap:
    """Implements Eq. 10: J_sw q'' + J_sw' q' = X''_d + Kd (X'_d - X') + Kp (X_d - X).

    Position rows always; orientation rows (level sole, desired yaw) only when the robot can
    orient its foot (active ankles). A foot on passive ankles is steered by its ankle point
    instead of its sole (see `fill_swing`). No swing foot (double support): rows are 0 = 0.
    """
    n_rows = swing_rows(with_orientation)
    a, b = np.zeros((n_rows, model.n_variables)), np.zeros(n_rows)
    fill_swing(a, b, model, terms, refs, gains, with_orientation)
    return TaskMap("swing_foot", a, b)


def fill_posture_rows(a, model) -> None:
    """Eq. 15's rows of a (n_actuated x n): q'' of each actuated joint (the same every tick)."""
    rows = model.v_index_actuated
    a[np.arange(len(rows)), rows] = 1.0


def fill_posture_targets(a, b, model, terms, refs, gains) -> None:
    """Eq. 15's b (n_actuated); a is left as :func:`fill_posture_rows` wrote it."""
    rows = model.v_index_actuated
    joints = rows - 6
    q_joint = terms.q[7:].take(joints)
    q_desired = np.asarray(refs.posture_joint_positions_rad).take(joints)
    b[:] = gains.posture_kp * (q_desired - q_joint) - gains.posture_kd * terms.v.take(rows)


def fill_posture(a, b, model, terms, refs, gains) -> None:
    """Eq. 15 rows into a (n_actuated x n), b."""
    fill_posture_rows(a, model)
    fill_posture_targets(a, b, model, terms, refs, gains)


def posture_task(
    model: WholeBodyModel, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> TaskMap:
    """Implements Eq. 15 on the actuated joints: q'' = Kp (q_d - q) - Kd q'."""
    rows = len(model.v_index_actuated)
    a, b = np.zeros((rows, model.n_variables)), np.zeros(rows)
    fill_posture(a, b, model, terms, refs, gains)
    return TaskMap("posture", a, b)


def fill_base_orientation_rows(a, model) -> None:
    """Eq. 16's rows of a (3 x n): the base's angular acceleration (the same every tick)."""
    a[:, 3:6] = _EYE3


def fill_base_orientation_targets(a, b, model, terms, refs, gains) -> None:
    """Eq. 16's b (3); a is left as :func:`fill_base_orientation_rows` wrote it."""
    rotation_d = refs.rotation_world_base if refs.rotation_world_base is not None else _EYE3
    error_world = orientation_error_world(terms.rotation_world_base, rotation_d)
    error_local = terms.rotation_world_base.T.dot(error_world)
    kp, kd = gains.base_kp, gains.base_kd
    b[0], b[1], b[2] = [
        kp * e - kd * w
        for e, w in zip(error_local.tolist(), terms.omega_base_local.tolist(), strict=True)
    ]


def fill_base_orientation(a, b, model, terms, refs, gains) -> None:
    """Eq. 16 rows into a (3 x n), b."""
    fill_base_orientation_rows(a, model)
    fill_base_orientation_targets(a, b, model, terms, refs, gains)


def base_orientation_task(
    model: WholeBodyModel, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> TaskMap:
    """Implements Eq. 16 with the rotation-vector (quaternion log) error, in the base frame.

    The free flyer's angular rows of q'' are the base's angular acceleration in its own frame,
    so J_base = [0 I 0] and J_base' q' = 0.
    """
    a, b = np.zeros((3, model.n_variables)), np.zeros(3)
    fill_base_orientation(a, b, model, terms, refs, gains)
    return TaskMap("base_orientation", a, b)


def task_rows(model: WholeBodyModel, name: str) -> int:
    """Rows of the task `name` for this robot (fixed whatever the contact state)."""
    return {
        "com": 3,
        "com_height": 1,
        "swing_foot": swing_rows(model.spec.has_ankle_torque),
        "posture": len(model.v_index_actuated),
        "base_orientation": 3,
    }[name]


def task_filler(model: WholeBodyModel, name: str) -> Callable:
    """The fill function of task `name`: f(a, b, model, terms, refs, gains)."""
    if name == "swing_foot":
        with_orientation = model.spec.has_ankle_torque

        def swing(a, b, model, terms, refs, gains):
            fill_swing(a, b, model, terms, refs, gains, with_orientation)

        return swing
    return {
        "com": fill_com,
        "com_height": fill_com_height,
        "posture": fill_posture,
        "base_orientation": fill_base_orientation,
    }[name]


# tasks whose A does not change: (its rows, written once, and the fill of b every tick)
_CONSTANT_ROWS = {
    "posture": (fill_posture_rows, fill_posture_targets),
    "base_orientation": (fill_base_orientation_rows, fill_base_orientation_targets),
}


class TaskLevels:
    """The ranks of one hierarchy as persistent cascade levels, refilled every tick.

    ``levels`` is a sequence of ranks, each a sequence of (task name, weight); the tasks are
    those of this module, their rows and weights as :func:`task_rows` and the hierarchy say.
    """

    def __init__(self, model: WholeBodyModel, levels) -> None:
        self.model = model
        specs = [
            [(name, task_rows(model, name), weight) for name, weight in entries]
            for entries in levels
        ]
        self.levels: list[Level] = list(
            Level.group_from_buffers(model.n_variables, [(spec,) for spec in specs])
        )
        self._fills: list[tuple[Callable, np.ndarray, np.ndarray]] = []
        for spec, level in zip(specs, self.levels, strict=True):
            for (name, _, _), task in zip(spec, level.equalities, strict=True):
                if name in _CONSTANT_ROWS:  # its A once, here; only b every tick
                    rows, targets = _CONSTANT_ROWS[name]
                    rows(task.A, model)
                    self._fills.append((targets, task.A, task.b))
                else:
                    self._fills.append((task_filler(model, name), task.A, task.b))

    def update(self, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains) -> list[Level]:
        model = self.model
        for fill, a, b in self._fills:
            fill(a, b, model, terms, refs, gains)
        return self.levels
