"""One loader for both models: MuJoCo simulates the scene, Pinocchio models the same robot file.

A robot is a spec file (`robots.spec_file`) beside an MJCF robot file and its scene, or
pointing at a URDF, from which both are generated (`robots.urdf_scene`) into a cache folder.
Pinocchio's MJCF parser cannot follow `<include>`, so it reads the robot file (no floor) while
MuJoCo reads the scene, which includes that very file. The free joint becomes Pinocchio's free
flyer; MJCF sites become Pinocchio frames, placed as MuJoCo places them (Pinocchio's MJCF reader
misplaces a site on a body without a joint below another such body: `pinocchio_model`). The spec
is then completed from the model (`robots.model_numbers`): mass, CoM height, leg length, hip
width, ankle torque; `load_robot` runs the model check (`robots.model_check`).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from dcm_stepping.robots.model_check import ModelCheck, check_models
from dcm_stepping.robots.model_numbers import complete_spec
from dcm_stepping.robots.registry import distribution_file, package_roots, spec_path
from dcm_stepping.robots.spec import RobotSpec
from dcm_stepping.robots.spec_file import SpecError, SpecFile, read_spec_file
from dcm_stepping.robots.spec_table import SpecWarning
from dcm_stepping.robots.urdf_scene import robot_mjcf, scene_mjcf

GENERATOR_VERSION = "2"  # bump when robots.urdf_scene writes different files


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


def pinocchio_model(robot_file: Path, mj_model: mujoco.MjModel) -> pin.Model:
    """Pinocchio's model of the MJCF `robot_file`, every site frame placed as in `mj_model`
    (MuJoCo's model of the same file): the site's pose in its body composed with the body
    frame, which Pinocchio has right (it composes the site with the body's pose in its parent
    body only, wrong when that parent has no joint either)."""
    pin_model = pin.buildModelFromMJCF(str(robot_file))
    for site in range(mj_model.nsite):
        name = mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_SITE, site)
        body = mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_BODY, mj_model.site_bodyid[site])
        if not (pin_model.existFrame(name, pin.OP_FRAME) and pin_model.existFrame(body, pin.BODY)):
            continue
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, mj_model.site_quat[site])
        site_in_body = pin.SE3(rotation.reshape(3, 3), mj_model.site_pos[site].copy())
        frame_id = pin_model.getFrameId(name, pin.OP_FRAME)
        frame = pin_model.frames[frame_id]
        frame.placement = pin_model.frames[pin_model.getFrameId(body, pin.BODY)].placement * (
            site_in_body
        )
        pin_model.frames[frame_id] = frame
    return pin_model


def _model_file(source: SpecFile) -> Path:
    """The model file a spec file names: relative to the spec, or 'distribution:relative'."""
    text = source.model_file
    distribution, sep, relative = text.partition(":")
    if sep and len(distribution) > 1:  # not a Windows drive letter
        return distribution_file(distribution, relative)
    path = (source.path.parent / text).resolve()
    if not path.is_file():
        raise SpecError(f"{source.path} [model]: model file {path} does not exist")
    return path


def _cache_dir() -> Path:
    user = os.environ.get("USER") or str(os.getuid() if hasattr(os, "getuid") else "user")
    return Path(tempfile.gettempdir()) / f"dcm-stepping-{user}"


def _write_once(path: Path, text: str) -> None:
    if path.is_file() and path.read_text() == text:
        return
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(text)
    tmp.replace(path)


def _generated_files(source: SpecFile, urdf: Path) -> tuple[Path, Path | None]:
    """The robot MJCF generated from the URDF (cached by content) and its scene's path."""
    distribution, sep, relative = source.model_file.partition(":")
    roots = package_roots(distribution, relative) if sep and len(distribution) > 1 else {}
    texts = [GENERATOR_VERSION, mujoco.__version__, str(source.path), source.path.read_text()]
    key = hashlib.sha256("\n".join([*texts, urdf.read_text()]).encode()).hexdigest()[:16]
    folder = _cache_dir() / f"{source.name}-{key}"
    folder.mkdir(parents=True, exist_ok=True)
    robot_file, warnings_file = folder / "robot.xml", folder / "warnings.txt"
    if not robot_file.is_file():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", SpecWarning)
            text = robot_mjcf(source, urdf, roots, _cache_dir() / "meshes")
        _write_once(warnings_file, "".join(f"{w.message}\n" for w in caught))
        _write_once(robot_file, text)
    for message in warnings_file.read_text().splitlines():  # said at every load, not once
        warnings.warn(message, SpecWarning, stacklevel=4)
    return robot_file, folder / "scene.xml"


def _check_same_joints(name: str, mj_model: mujoco.MjModel, pin_model: pin.Model) -> tuple:
    if mj_model.njnt == 0 or mj_model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
        raise SpecError(f"{name}: the first joint must be the base's free joint")
    kinds = set(mj_model.jnt_type[1:].tolist())
    if not kinds <= {mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE}:
        raise SpecError(f"{name}: only hinge and slide joints are supported after the free joint")
    mj_names = tuple(
        mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(1, mj_model.njnt)
    )
    pin_names = tuple(pin_model.names[2:])
    if mj_names != pin_names or pin_model.nv != mj_model.nv:
        raise SpecError(f"{name}: joint order differs: MuJoCo {mj_names}, Pinocchio {pin_names}")
    return mj_names


@cache
def _load(path: Path, mtime_ns: int) -> tuple[RobotSpec, Path, Path]:
    source = read_spec_file(path)
    model_file = _model_file(source)
    if source.model_kind == "mjcf":
        robot_file = model_file
        scene_file = (source.path.parent / source.scene_file).resolve()
        if not scene_file.is_file():
            raise SpecError(f"{source.path} [model]: scene file {scene_file} does not exist")
        mj_model = mujoco.MjModel.from_xml_path(str(scene_file))
        pin_model = pinocchio_model(robot_file, mj_model)
    else:
        robot_file, scene_file = _generated_files(source, model_file)
        pin_model = pinocchio_model(robot_file, mujoco.MjModel.from_xml_path(str(robot_file)))
        mj_model = None
    joints = _check_same_joints(source.name, mj_model, pin_model) if mj_model else None
    spec = complete_spec(source, pin_model, mj_model, robot_file, scene_file, joints)
    if mj_model is None:  # a generated scene: its keyframe is the completed nominal posture
        base = [0.0, 0.0, spec.nominal_base_height_m, 1.0, 0.0, 0.0, 0.0]
        qpos = np.concatenate([base, spec.nominal_joint_positions_rad])
        height = spec.nominal_base_height_m + 0.5
        text = scene_mjcf(spec.name, robot_file.name, qpos, spec.contact.friction, height)
        _write_once(scene_file, text)
    return spec, robot_file, scene_file


def load_robot_spec(robot: str) -> RobotSpec:
    """The completed spec of `robot` (a built-in name or a spec file's path), cached."""
    path = spec_path(robot)
    return _load(path, path.stat().st_mtime_ns)[0]


def load_robot(robot: str) -> RobotModels:
    """Build the MuJoCo scene and the Pinocchio model of `robot` (name or spec file path);
    a model check that finds a problem stops it (`robots.model_check`)."""
    models = build_models(robot)
    check_robot_models(models).raise_on_problems()
    return models


def check_robot_models(models: RobotModels) -> ModelCheck:
    """The model check of built models (MuJoCo vs Pinocchio at the nominal posture)."""
    return check_models(models.spec, models.mj_model, models.pin_model, models.nominal_q_pin())


def build_models(robot: str) -> RobotModels:
    """The two models of `robot`, unchecked (`load_robot` checks them)."""
    spec = load_robot_spec(robot)
    mj_model = mujoco.MjModel.from_xml_path(str(spec.scene_xml))
    pin_model = pinocchio_model(spec.robot_xml, mj_model)
    where = str(spec.model.spec_file or spec.name)
    joints = _check_same_joints(where, mj_model, pin_model)
    if joints != spec.joints:
        raise SpecError(f"{where}: the model's joints changed since its spec was read")
    v_index = {j: 6 + k for k, j in enumerate(spec.joints)}
    actuator_of_joint = []
    for joint, limit in zip(spec.actuated_joints, spec.torque_limits_nm, strict=True):
        joint_id = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        matches = np.flatnonzero(mj_model.actuator_trnid[:, 0] == joint_id)
        if len(matches) != 1:
            raise SpecError(f"{where}: joint {joint} needs exactly one motor, has {len(matches)}")
        ctrl = mj_model.actuator_ctrlrange[matches[0]]
        if not (mj_model.actuator_ctrllimited[matches[0]] and np.allclose(ctrl, [-limit, limit])):
            raise SpecError(
                f"{where}: [motors] {joint} = {limit} N m, but its MuJoCo motor's ctrlrange "
                f"is {ctrl.tolist()}"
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
