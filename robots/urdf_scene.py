"""The MuJoCo scene of a URDF robot, generated at run time with `mujoco.MjSpec`.

From the URDF: the links' inertias and visual meshes, the joints (locked ones welded at the
spec's positions), a free joint on the base body; what published URDFs need first (meshes
MuJoCo cannot read, invalid inertias, mimic joints, a base not facing +x) is done by
`robots.urdf_fixes`. Added from the spec: torque motors on the motor joints, no joint damping,
friction loss or armature but the spec's passive damping (the controller models exactly what is
simulated), the foot contact (spheres at a flat sole's corners, or one sphere under a point
foot, their lowest points on the sole frame; nothing else collides), the contact settings
(cone, impratio, friction), a 1 ms `implicitfast` step. The robot file is written as MJCF and
read by both MuJoCo (through the scene, which adds floor, light and the nominal keyframe) and
Pinocchio, so the two models read the very same numbers.
"""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np

from dcm_stepping.robots.spec import SIDES
from dcm_stepping.robots.spec_file import SpecError, SpecFile
from dcm_stepping.robots.urdf_fixes import (
    fix_inertias,
    lock_joint,
    prepare_meshes,
    remove_equalities,
    turn_base_frame,
)

_PACKAGE_URI = re.compile(r'filename="package://([^/"]+)/([^"]*)"')
_FILENAME = re.compile(r'filename="([^"]*)"')
_MUJOCO_EXTENSION = (
    '<mujoco><compiler discardvisual="false" strippath="false" fusestatic="false"'
    ' balanceinertia="false"/></mujoco>'
)
SCENE_TEMPLATE = """<mujoco model="{name} scene">
  <include file="{robot_file}"/>
  <statistic center="0 0 {center_z:.3f}" extent="{extent:.3f}"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>
  <asset>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"/>
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane" contype="1"
          conaffinity="1" condim="3" friction="{friction!r} 0.005 0.0001"/>
  </worldbody>
  <keyframe>
    <key name="home" qpos="{qpos}"/>
  </keyframe>
</mujoco>
"""


def urdf_text_for_mujoco(urdf: Path, package_roots: dict[str, Path]) -> str:
    """The URDF's text with every mesh path absolute (package://NAME/ URIs through
    `package_roots`, else the folder NAME above the URDF) and MuJoCo's compiler options that
    keep visuals, paths and static links."""
    text = urdf.read_text()

    def package(match: re.Match) -> str:
        name, rest = match.group(1), match.group(2)
        if name not in package_roots:  # ROS's layout: the package is a folder above the URDF
            for folder in urdf.resolve().parents:
                if folder.name == name:
                    return f'filename="{folder / rest}"'
            raise SpecError(
                f"{urdf}: mesh URI package://{name}/... names an unknown package; "
                f"known: {', '.join(package_roots) or 'none'}, and no folder {name} above the URDF"
            )
        return f'filename="{package_roots[name] / rest}"'

    def relative(match: re.Match) -> str:
        path = match.group(1)
        if path.endswith(".so") or Path(path).is_absolute():
            return match.group(0)
        return f'filename="{(urdf.parent / path).resolve()}"'

    text = _FILENAME.sub(relative, _PACKAGE_URI.sub(package, text))
    text, n = re.subn(r"(<robot\b[^>]*>)", r"\1" + _MUJOCO_EXTENSION, text, count=1)
    if n != 1:
        raise SpecError(f"{urdf}: no <robot> element")
    return text


def _body(spec: mujoco.MjSpec, name: str, where: str) -> mujoco.MjsBody:
    body = spec.body(name)
    if body is None:
        names = sorted(b.name for b in spec.bodies if b.name)
        raise SpecError(f"{where}: body {name!r} is not in the model; bodies: {', '.join(names)}")
    return body


def center_site_name(sole_frame: str) -> str:
    """The site at a sole rectangle's centre when `rectangle_center_m` moves it off the frame."""
    return f"{sole_frame}_center"


def _check_foot_body(sole: mujoco.MjsBody, body: str, where: str) -> None:
    """`[feet.*] body` must be the sole link or one of its parents."""
    parents = []
    link = sole
    while link is not None and link.name != "world":
        if link.name == body:
            return
        parents.append(link.name)
        link = link.parent
    raise SpecError(
        f"{where} body: {body!r} is not the sole link {sole.name!r} nor one of its parents "
        f"({', '.join(parents[1:]) or 'none'}); set body to the foot link among them"
    )


def robot_mjcf(
    source: SpecFile, urdf: Path, package_roots: dict[str, Path], mesh_folder: Path
) -> str:
    """The robot of `source` (a URDF spec file) as MJCF text, without floor or keyframe."""
    spec = mujoco.MjSpec.from_string(urdf_text_for_mujoco(urdf, package_roots))
    spec.modelname = source.name
    where = f"{source.path} [model]"
    joints = {j.name: j for j in spec.joints}
    remove_equalities(spec, set(source.locked_joints), where)
    for name, position in source.locked_joints.items():
        if name not in joints:
            raise SpecError(
                f"{where}: locked joint {name!r} is not a joint of {urdf.name}; "
                f"joints: {', '.join(joints)}"
            )
        lock_joint(spec, joints.pop(name), position)
    for name in (*source.motors_nm, *source.passive_damping_nms):
        if name not in joints:
            raise SpecError(
                f"{source.path}: joint {name!r} is not a (free) joint of {urdf.name}; "
                f"joints: {', '.join(joints)}"
            )
    for name, joint in joints.items():
        joint.damping = [source.passive_damping_nms.get(name, 0.0), 0.0, 0.0]
        joint.frictionloss = 0.0
        joint.armature = 0.0
    base = _body(spec, source.base_body, f"{where} base_body")
    if base.parent.name != "world":
        roots = [b.name for b in spec.worldbody.bodies]
        raise SpecError(
            f"{where} base_body: {base.name!r} is not a root link of {urdf.name} (the free joint "
            f"goes on the root): set base_body = {roots[0]!r}"
        )
    fix_inertias(spec, base, f"{where} urdf")
    turn_base_frame(base, source.forward_axis)
    base.add_freejoint(name="root")
    # visuals stay (group 1, no contact); the URDF's collision geometry goes
    for geom in list(spec.geoms):
        if geom.contype or geom.conaffinity:
            spec.delete(geom)
        else:
            geom.group = 1
    prepare_meshes(spec, source.visual_meshes, mesh_folder, where)
    friction = source.contact.friction
    for side in SIDES:
        foot = source.feet[side]
        where = f"{source.path} [feet.{side}]"
        offset = foot["sole_offset_m"]
        if offset is None:  # the sole frame is a link of the URDF
            sole, offset = _body(spec, foot["sole_frame"], f"{where} sole_frame"), (0.0, 0.0, 0.0)
            _check_foot_body(sole, foot["body"], where)
        else:  # a new site on the foot's body (Pinocchio reads MJCF sites as frames)
            sole = _body(spec, foot["body"], f"{where} body")
            sole.add_site(name=foot["sole_frame"], pos=list(offset))
        if foot["rectangle_center_m"] != (0.0, 0.0):  # the controller's sole frame: the centre
            offset = np.add(offset, (*foot["rectangle_center_m"], 0.0))
            sole.add_site(name=center_site_name(foot["sole_frame"]), pos=list(offset))
        r = foot["contact_radius_m"]
        for k, corner in enumerate(foot["corners_sole"]):
            sole.add_geom(
                name=f"{side}_contact{k}",
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[r, 0, 0],
                pos=np.add(np.add(corner, offset), (0.0, 0.0, r)),
                contype=1,
                conaffinity=1,
                condim=3,
                friction=[friction, 0.005, 0.0001],
                group=3,
                rgba=[0.1, 0.1, 0.1, 1.0],
            )
    for name, limit in source.motors_nm.items():
        spec.add_actuator(
            name=name,
            target=name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrllimited=True,
            ctrlrange=[-limit, limit],
        )
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, -9.81]
    cone = {
        "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL,
        "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC,
    }
    spec.option.cone = cone[source.contact.cone]
    spec.option.impratio = source.contact.impratio
    try:
        spec.compile()
    except ValueError as error:  # what MuJoCo still refuses in the URDF
        raise SpecError(
            f"{source.path} [model] urdf: MuJoCo cannot compile {urdf}: {error}"
        ) from None
    return spec.to_xml()


def scene_mjcf(
    name: str, robot_file: str, qpos: np.ndarray, friction: float, height_m: float
) -> str:
    """The scene that includes `robot_file`: floor, light, and the keyframe 'home' at `qpos`."""
    return SCENE_TEMPLATE.format(
        name=name,
        robot_file=robot_file,
        center_z=0.6 * height_m,
        extent=1.5 * height_m,
        friction=float(friction),
        qpos=" ".join(repr(float(x)) for x in qpos),
    )
