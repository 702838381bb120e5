"""One loader for both models: MuJoCo simulates the scene, Pinocchio models the same robot file.

Pinocchio's MJCF parser cannot follow `<include>`, so it reads the robot file (`biped.xml`,
no floor) while MuJoCo reads `scene.xml`, which includes that very file. The free joint becomes
Pinocchio's free flyer; MJCF sites (the soles) become Pinocchio frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from robots.spec import RobotSpec, get_robot_spec


@dataclass(frozen=True)
class RobotModels:
    """The two models of one robot and the index maps between them."""

    spec: RobotSpec
    mj_model: mujoco.MjModel
    pin_model: pin.Model
    v_index_actuated: np.ndarray  # indices in the (shared) velocity vector of the motors' joints
    v_index_passive: np.ndarray  # indices of the unactuated joints (ankles of the passive robot)
    actuator_of_joint: np.ndarray  # actuator_of_joint[k]: MuJoCo actuator of actuated joint k

    @property
    def nv(self) -> int:
        return self.pin_model.nv

    @property
    def nq(self) -> int:
        return self.pin_model.nq

    def nominal_q_pin(self) -> np.ndarray:
        """Pinocchio configuration of the nominal standing posture (base at the origin in x, y)."""
        q = pin.neutral(self.pin_model)
        q[2] = self.spec.nominal_base_height_m
        q[7:] = self.spec.nominal_joint_positions_rad
        return q

    def sole_frame_id(self, side: str) -> int:
        return self.pin_model.getFrameId(self.spec.foot(side).sole_frame)


def _check_same_joints(spec: RobotSpec, mj_model: mujoco.MjModel, pin_model: pin.Model) -> None:
    mj_names = [
        mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(1, mj_model.njnt)
    ]
    pin_names = list(pin_model.names[2:])
    if mj_names != list(spec.joints) or pin_names != list(spec.joints):
        raise ValueError(
            f"{spec.name}: joint order differs: spec {spec.joints}, MuJoCo {mj_names}, "
            f"Pinocchio {pin_names}"
        )
    if mj_model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or pin_model.nv != mj_model.nv:
        raise ValueError(f"{spec.name}: the first joint must be a free joint")


def load_robot(name: str) -> RobotModels:
    """Build the MuJoCo scene and the Pinocchio model of robot `name` from the same MJCF file."""
    spec = get_robot_spec(name)
    mj_model = mujoco.MjModel.from_xml_path(str(spec.scene_xml))
    pin_model = pin.buildModelFromMJCF(str(spec.robot_xml))
    _check_same_joints(spec, mj_model, pin_model)
    v_index = {j: 6 + k for k, j in enumerate(spec.joints)}
    actuator_of_joint = []
    for joint in spec.actuated_joints:
        joint_id = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        matches = np.flatnonzero(mj_model.actuator_trnid[:, 0] == joint_id)
        if len(matches) != 1:
            raise ValueError(
                f"{spec.name}: joint {joint} needs exactly one motor, has {len(matches)}"
            )
        actuator_of_joint.append(int(matches[0]))
    return RobotModels(
        spec=spec,
        mj_model=mj_model,
        pin_model=pin_model,
        v_index_actuated=np.array([v_index[j] for j in spec.actuated_joints]),
        v_index_passive=np.array([v_index[j] for j in spec.passive_joints], dtype=int),
        actuator_of_joint=np.array(actuator_of_joint, dtype=int),
    )
