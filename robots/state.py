"""State conversion between MuJoCo's and Pinocchio's free-joint conventions, in one place.

MuJoCo free joint: qpos = [p_world, quat wxyz], qvel = [linear velocity in the world frame,
angular velocity in the body frame]. Pinocchio free flyer: q = [p_world, quat xyzw],
v = [linear, angular], both in the body (local) frame. The joints after the free joint are the
same in both models, in the same order.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin


def _rotation_from_wxyz(quat_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = quat_wxyz.tolist()
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


@functools.cache
def _pinocchio_order(nq: int) -> np.ndarray:
    """The indices of qpos that make q: the quaternion wxyz -> xyzw, the rest in place."""
    return np.r_[0:3, 4:7, 3, 7:nq]


def mujoco_to_pinocchio(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) in Pinocchio's convention from MuJoCo's (qpos, qvel)."""
    qpos = np.asarray(qpos, dtype=float)
    q = qpos.take(_pinocchio_order(qpos.shape[0]))
    v = np.array(qvel, dtype=float)
    w, x, y, z = qpos[3:7].tolist()
    rotation_world_base = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
    v[0:3] = qvel[0:3].dot(rotation_world_base)  # R^T v
    return q, v


def pinocchio_to_mujoco(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) in MuJoCo's convention from Pinocchio's (q, v)."""
    qpos = np.array(q, dtype=float)
    qvel = np.array(v, dtype=float)
    qpos[3:7] = q[[6, 3, 4, 5]]
    rotation_world_base = _rotation_from_wxyz(qpos[3:7])
    qvel[0:3] = rotation_world_base @ v[0:3]
    return qpos, qvel


def velocity_map_pinocchio_to_mujoco(q: np.ndarray) -> np.ndarray:
    """T with qvel_mujoco = T v_pinocchio (identity but for the base's linear block, R_world_base).

    Generalised forces map the other way by power: f_pinocchio = T^T f_mujoco.
    """
    nv = len(q) - 1
    t = np.eye(nv)
    t[0:3, 0:3] = pin.Quaternion(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix()
    return t
