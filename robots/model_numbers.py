"""A spec file completed from its model: what the model can say is measured on it.

- joints, their order and limits: the model's (the same in MuJoCo and Pinocchio);
- motors and passive damping: the spec file's, checked against the joints;
- mass: the sum of the model's link masses (the push forces are fractions of its weight);
- nominal posture: the spec's keyframe or joint positions, the base put so that the soles rest
  on the ground; checked to lie inside the joint limits with a margin (room for the weight
  shift), and to hold both soles level at the same height;
- CoM height (above the soles, nominal posture), leg length (first joint of a sole's chain to
  the sole, all joints at zero) and hip width (between the two chains' first joints): measured
  unless the spec file gives them;
- ankle torque: True when both feet are flat and every joint between the base and each sole
  has a motor (then the CoP can move in the sole and the foot can be oriented).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from dcm_stepping.robots.spec import SIDES, ContactSettings, FootSpec, ModelSource, RobotSpec
from dcm_stepping.robots.spec_file import SpecError, SpecFile

LEVEL_TOLERANCE_RAD = 0.01
HEIGHT_TOLERANCE_M = 1e-3


def _sole_ids(source: SpecFile, pin_model: pin.Model) -> dict[str, int]:
    ids = {}
    for side in SIDES:
        name = source.feet[side]["sole_frame"]
        if not pin_model.existFrame(name):
            frames = sorted({f.name for f in pin_model.frames})
            raise SpecError(
                f"{source.path} [feet.{side}]: sole_frame {name!r} is not a frame of the model; "
                f"frames: {', '.join(frames)}"
            )
        ids[side] = pin_model.getFrameId(name)
    return ids


def _posture(source, pin_model, mj_model, joints, sole_ids) -> tuple[np.ndarray, float]:
    """The nominal joint positions and base height."""
    if source.keyframe is not None:
        if mj_model is None:
            raise SpecError(f"{source.path} [posture]: keyframe is for MJCF robots only")
        key = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_KEY, source.keyframe)
        if key < 0:
            raise SpecError(f"{source.path} [posture]: no keyframe named {source.keyframe!r}")
        qpos = mj_model.key_qpos[key]
        return np.array(qpos[7:]), float(qpos[2])
    unknown = sorted(set(source.posture_rad) - set(joints))
    if unknown:
        raise SpecError(
            f"{source.path} [posture.joint_positions_rad]: {unknown} are not joints; "
            f"joints: {', '.join(joints)}"
        )
    q_joints = np.array([source.posture_rad.get(j, 0.0) for j in joints])
    q = pin.neutral(pin_model)
    q[7:] = q_joints
    data = pin_model.createData()
    pin.framesForwardKinematics(pin_model, data, q)
    heights = [data.oMf[sole_ids[s]].translation[2] for s in SIDES]
    if abs(heights[0] - heights[1]) > HEIGHT_TOLERANCE_M:
        raise SpecError(
            f"{source.path} [posture]: the nominal posture puts the soles at different heights "
            f"(z = {heights[0]:.4f} m and {heights[1]:.4f} m in the base frame)"
        )
    for side in SIDES:
        tilt = np.arccos(np.clip(data.oMf[sole_ids[side]].rotation[2, 2], -1.0, 1.0))
        if tilt > LEVEL_TOLERANCE_RAD and source.feet[side]["contact"] == "flat":
            raise SpecError(
                f"{source.path} [posture]: the nominal posture tilts the {side} sole by "
                f"{tilt:.3f} rad (at most {LEVEL_TOLERANCE_RAD} rad)"
            )
    measured = -float(np.mean(heights))
    return q_joints, source.base_height_m if source.base_height_m is not None else measured


def _check_limits(source, pin_model, joints, q_joints) -> None:
    margin = source.limit_margin_rad
    for k, name in enumerate(joints):
        low, high = pin_model.lowerPositionLimit[7 + k], pin_model.upperPositionLimit[7 + k]
        if not low + margin <= q_joints[k] <= high - margin:
            raise SpecError(
                f"{source.path} [posture]: joint {name} at {q_joints[k]:.4f} rad is within "
                f"{margin} rad (limit_margin_rad) of its limits [{low:.4f}, {high:.4f}]: no room "
                "for the weight shift; bend the nominal posture away from the limit"
            )


def _chain(pin_model: pin.Model, frame_id: int) -> list[int]:
    """The joints from the base (excluded) to the frame, by id."""
    joint = pin_model.frames[frame_id].parentJoint
    return [j for j in pin_model.supports[joint] if j > 1]


def complete_spec(
    source: SpecFile,
    pin_model: pin.Model,
    mj_model: mujoco.MjModel | None,
    robot_file: Path,
    scene_file: Path,
    joints: tuple[str, ...] | None,
) -> RobotSpec:
    """The RobotSpec of `source` with every number the model gives (module docstring)."""
    if pin_model.nq < 7 or pin_model.joints[1].shortname() != "JointModelFreeFlyer":
        raise SpecError(f"{source.path}: the model's first joint must be the base's free joint")
    joints = joints if joints is not None else tuple(pin_model.names[2:])
    for table, names in (
        ("motors", source.motors_nm),
        ("passive_damping_nms", source.passive_damping_nms),
    ):
        unknown = sorted(set(names) - set(joints))
        if unknown:
            raise SpecError(
                f"{source.path} [{table}]: {unknown} are not joints; joints: {', '.join(joints)}"
            )
    actuated = tuple(j for j in joints if j in source.motors_nm)
    passive = tuple(j for j in joints if j not in source.motors_nm)
    both = sorted(set(source.passive_damping_nms) & set(actuated))
    if both:
        raise SpecError(f"{source.path} [passive_damping_nms]: {both} have motors")
    damping = tuple(source.passive_damping_nms.get(j, 0.0) for j in passive)
    if mj_model is not None:
        dof = mj_model.jnt_dofadr[1:]
        for j, d in zip(passive, damping, strict=True):
            simulated = float(mj_model.dof_damping[dof[joints.index(j)]])
            if simulated != d:
                raise SpecError(
                    f"{source.path} [passive_damping_nms]: {j} = {d}, but the MJCF says {simulated}"
                )
    sole_ids = _sole_ids(source, pin_model)
    q_joints, base_height = _posture(source, pin_model, mj_model, joints, sole_ids)
    _check_limits(source, pin_model, joints, q_joints)
    data = pin_model.createData()
    q = pin.neutral(pin_model)
    q[2], q[7:] = base_height, q_joints
    com = pin.centerOfMass(pin_model, data, q)
    pin.updateFramePlacements(pin_model, data)
    sole_z = float(np.mean([data.oMf[sole_ids[s]].translation[2] for s in SIDES]))
    q0 = pin.neutral(pin_model)
    pin.framesForwardKinematics(pin_model, data, q0)
    chains = {s: _chain(pin_model, sole_ids[s]) for s in SIDES}
    hips = {s: data.oMi[chains[s][0]].translation for s in SIDES if chains[s]}
    if len(hips) != 2:
        raise SpecError(f"{source.path} [feet]: a sole frame is on the base itself")
    leg = float(np.linalg.norm(data.oMf[sole_ids["left"]].translation - hips["left"]))
    geometry = {
        "com_height_m": float(com[2]) - sole_z,
        "leg_length_m": leg,
        "hip_width_m": float(abs(hips["left"][1] - hips["right"][1])),
        **source.geometry,
    }
    flat = all(source.feet[s]["contact"] == "flat" for s in SIDES)
    all_motors = all(pin_model.names[j] in source.motors_nm for s in SIDES for j in chains[s])
    if mj_model is not None:
        cone = "elliptic" if mj_model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC else "pyramidal"
        contact = ContactSettings(cone=cone, impratio=float(mj_model.opt.impratio))
    else:
        contact = source.contact
    return RobotSpec(
        name=source.name,
        title=source.title,
        base_body=source.base_body,
        feet=tuple(FootSpec(**source.feet[s]) for s in SIDES),
        joints=joints,
        actuated_joints=actuated,
        torque_limits_nm=tuple(source.motors_nm[j] for j in actuated),
        passive_joint_damping_nms=damping,
        nominal_joint_positions_rad=tuple(float(x) for x in q_joints),
        nominal_base_height_m=base_height,
        com_height_m=geometry["com_height_m"],
        mass_kg=sum(pin_model.inertias[i].mass for i in range(pin_model.njoints)),
        leg_length_m=geometry["leg_length_m"],
        hip_width_m=geometry["hip_width_m"],
        default_hierarchy=source.default_hierarchy,
        pendulum_frequency_rad_s=source.pendulum_frequency_rad_s,
        has_ankle_torque=flat and all_motors,
        model=ModelSource(
            robot_file, scene_file, source.model_kind, source.locked_joints, source.path
        ),
        gait=source.gait,
        reach=source.reach,
        swing=source.swing,
        step_timing=source.step_timing,
        contact=contact,
        cop_margin_m=source.cop_margin_m,
        double_support_com=source.double_support_com,
        joint_limits_in_qp=source.joint_limits_in_qp,
        description=source.description,
    )
