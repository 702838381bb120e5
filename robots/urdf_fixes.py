"""What published URDFs need before MuJoCo compiles them, done on the parsed `mujoco.MjSpec`.

- meshes MuJoCo cannot read (COLLADA .dae): converted to STL with trimesh, or the visuals left
  out (`[model] visual_meshes`); otherwise an error naming that field;
- links with mass and an inertia that is not positive definite (or breaks the triangle
  inequality): given the inertia of a sphere of water density of the same mass, with a warning
  naming the link (MuJoCo refuses them; Pinocchio then reads the same fixed numbers);
- equality constraints (URDF mimic joints): removed, since the controller models none; a warning
  names those whose joints stay free;
- locked joints: welded at the spec's position (default zero) by moving the child body;
- a root frame that does not face +x: the base's frame turned in yaw (`[model] forward_axis`).
"""

from __future__ import annotations

import hashlib
import warnings
from pathlib import Path

import mujoco
import numpy as np

from dcm_stepping.robots.spec_table import SpecError, SpecWarning

MUJOCO_MESH_SUFFIXES = (".stl", ".obj", ".msh")
WATER_DENSITY_KG_M3 = 1000.0
FORWARD_AXIS_YAW_RAD = {"+x": 0.0, "-x": np.pi, "+y": np.pi / 2, "-y": -np.pi / 2}


def prepare_meshes(spec: mujoco.MjSpec, mode: str, mesh_folder: Path, where: str) -> None:
    """Visual meshes per `[model] visual_meshes`: "keep", "convert" (trimesh -> STL in
    `mesh_folder`) or "none" (no visual geometry)."""
    if mode == "none":
        for geom in list(spec.geoms):
            spec.delete(geom)
    used = {g.meshname for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH}
    for mesh in list(spec.meshes):
        if mesh.name not in used:
            spec.delete(mesh)
            continue
        if Path(mesh.file).suffix.lower() in MUJOCO_MESH_SUFFIXES:
            continue
        if mode == "keep":
            raise SpecError(
                f"{where} visual_meshes: MuJoCo cannot read the mesh {mesh.file}; set "
                'visual_meshes = "convert" (trimesh converts it) or "none" (no visuals) in [model]'
            )
        mesh.file = str(_converted_mesh(Path(mesh.file), mesh_folder, where))


def _converted_mesh(path: Path, mesh_folder: Path, where: str) -> Path:
    """`path` converted to STL once (cached by its content)."""
    import trimesh

    if not path.is_file():
        raise SpecError(f"{where}: mesh file {path} does not exist")
    key = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    target = mesh_folder / f"{path.stem}-{key}.stl"
    if target.is_file():
        return target
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except ImportError as error:  # trimesh needs pycollada for COLLADA
        raise SpecError(f"{where} visual_meshes: converting {path.name}: {error}") from None
    mesh_folder.mkdir(parents=True, exist_ok=True)
    tmp = target.with_suffix(".tmp.stl")
    mesh.export(str(tmp))
    tmp.replace(target)
    return target


def _inertia_matrix(body: mujoco.MjsBody) -> np.ndarray:
    full = np.asarray(body.fullinertia)
    if np.all(np.isfinite(full)):
        ixx, iyy, izz, ixy, ixz, iyz = full
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return np.diag(body.inertia)


def _inertia_is_valid(inertia: np.ndarray, moving: bool) -> bool:
    """MuJoCo's compiler tests: the principal moments obey A + B >= C, and on a moving link
    (not on a welded one) they are positive."""
    moments = np.linalg.eigvalsh(inertia)
    if not moving and np.all(np.abs(moments) <= mujoco.mjMINVAL):
        return True
    return bool(moments[0] > mujoco.mjMINVAL and moments[0] + moments[1] >= moments[2] * 0.9999)


def fix_inertias(spec: mujoco.MjSpec, base: mujoco.MjsBody, where: str) -> tuple[str, ...]:
    """Give every link with mass and an inertia MuJoCo refuses (`_inertia_is_valid`) that of a
    water sphere of its mass; the names of the links fixed (each also a warning)."""
    fixed = []
    for body in spec.bodies:
        moving = body.name == base.name or len(body.joints) > 0
        if body.mass <= 0.0 or _inertia_is_valid(_inertia_matrix(body), moving):
            if not moving and np.all(np.abs(_inertia_matrix(body)) <= mujoco.mjMINVAL):
                body.fullinertia, body.inertia = [np.nan] * 6, [0.0, 0.0, 0.0]  # round-off
            continue
        radius = (3.0 * body.mass / (4.0 * np.pi * WATER_DENSITY_KG_M3)) ** (1.0 / 3.0)
        moment = 0.4 * body.mass * radius**2
        warnings.warn(
            f"{where}: link {body.name!r} has mass {body.mass:g} kg and an invalid inertia "
            f"{_inertia_matrix(body).diagonal().tolist()} kg m^2 (MuJoCo refuses it); it gets "
            f"that of a water sphere of its mass, {moment:.3g} kg m^2; give the link its real "
            "inertia in the URDF to silence this",
            SpecWarning,
            stacklevel=2,
        )
        body.fullinertia = [np.nan] * 6
        body.inertia = [moment, moment, moment]
        body.iquat = [1.0, 0.0, 0.0, 0.0]
        fixed.append(body.name)
    return tuple(fixed)


def remove_equalities(spec: mujoco.MjSpec, locked: set[str], where: str) -> None:
    """Remove the equality constraints (mimic joints); warn for those whose joints stay free."""
    for equality in list(spec.equalities):
        free = sorted({equality.name1, equality.name2} - locked - {""})
        if free and equality.type == mujoco.mjtEq.mjEQ_JOINT:
            warnings.warn(
                f"{where} locked_joints: the URDF couples {equality.name1} to {equality.name2} "
                f"(a mimic joint); the controller models no coupling, so it is removed and "
                f"{', '.join(free)} move(s) freely; lock them in [model] locked_joints",
                SpecWarning,
                stacklevel=2,
            )
        spec.delete(equality)


def lock_joint(spec: mujoco.MjSpec, joint: mujoco.MjsJoint, position: float) -> None:
    """Weld `joint` at `position` (rad or m): its body moved to where the joint puts it."""
    body = joint.parent
    pos0, quat0 = np.asarray(body.pos, float), np.asarray(body.quat, float)
    rot0 = np.zeros(9)
    mujoco.mju_quat2Mat(rot0, quat0)
    rot0 = rot0.reshape(3, 3)
    axis = np.asarray(joint.axis, float) / np.linalg.norm(joint.axis)
    if joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
        body.pos = pos0 + rot0 @ (axis * position)
    else:
        turn_quat, turn = np.zeros(4), np.zeros(9)
        mujoco.mju_axisAngle2Quat(turn_quat, axis, position)
        mujoco.mju_quat2Mat(turn, turn_quat)
        anchor = np.asarray(joint.pos, float)
        body.pos = pos0 + rot0 @ (anchor - turn.reshape(3, 3) @ anchor)
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, quat0, turn_quat)
        body.quat = quat
    spec.delete(joint)


def turn_base_frame(base: mujoco.MjsBody, forward_axis: str) -> None:
    """Turn the base's frame in yaw so that its +x is the robot's `forward_axis`: every child
    (bodies, geoms, sites, the inertia) re-expressed in the turned frame."""
    yaw = FORWARD_AXIS_YAW_RAD[forward_axis]
    if yaw == 0.0:
        return
    inverse = np.zeros(4)
    mujoco.mju_axisAngle2Quat(inverse, np.array([0.0, 0.0, 1.0]), -yaw)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, inverse)
    rot = rot.reshape(3, 3)

    def turned(quat) -> np.ndarray:
        out = np.zeros(4)
        mujoco.mju_mulQuat(out, inverse, np.asarray(quat, float))
        return out

    for child in (*base.bodies, *base.geoms, *base.sites):
        child.pos = rot @ np.asarray(child.pos, float)
        child.quat = turned(child.quat)
    base.ipos = rot @ np.asarray(base.ipos, float)
    full = np.asarray(base.fullinertia)
    if np.all(np.isfinite(full)):
        inertia = rot @ _inertia_matrix(base) @ rot.T
        base.fullinertia = [*inertia.diagonal(), inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    else:
        base.iquat = turned(base.iquat)
