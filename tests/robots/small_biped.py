"""A small biped URDF written for the tests, with the problems of published models on demand.

Base (a box) with two legs (hip roll, hip pitch, knee, ankle pitch, ankle roll, a foot, and a
sole link on a fixed joint under a fixed "foot_plate" link) and one arm whose shoulder has a
mimic "finger" joint. Options put in what published URDFs have: a link with mass and zero
inertia, a COLLADA visual mesh, a root frame facing -x.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

# a one-triangle-pair COLLADA square (what MuJoCo cannot read; trimesh can)
DAE_SQUARE = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <library_geometries><geometry id="sq" name="sq"><mesh>
    <source id="sq-pos"><float_array id="sq-pos-arr" count="12">
      0 0 0 0.05 0 0 0.05 0.05 0 0 0.05 0.01</float_array>
      <technique_common><accessor source="#sq-pos-arr" count="4" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="sq-vtx"><input semantic="POSITION" source="#sq-pos"/></vertices>
    <triangles count="2"><input semantic="VERTEX" source="#sq-vtx" offset="0"/>
      <p>0 1 2 0 2 3</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#sq"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


def _inertial(mass: float, inertia: float) -> str:
    return (
        f'<inertial><origin xyz="0 0 0"/><mass value="{mass}"/><inertia ixx="{inertia}" '
        f'ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial>'
    )


def _link(name: str, mass: float = 1.0, inertia: float = 0.01, visual: str = "") -> str:
    return f'<link name="{name}">{_inertial(mass, inertia) if mass else ""}{visual}</link>'


def _joint(name, kind, parent, child, xyz, axis="0 1 0", rpy="0 0 0", extra="") -> str:
    limit = '<limit lower="-2" upper="2" effort="100" velocity="10"/>' if kind != "fixed" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{limit}{extra}</joint>'
    )


def small_biped_urdf(
    zero_inertia_link: str | None = None, dae_mesh: bool = False, facing_minus_x: bool = False
) -> str:
    """The URDF text (module docstring); `facing_minus_x` turns the whole robot by pi in yaw
    under its base frame (the base's +x points to its back, its left leg at -y)."""
    visual = (
        '<visual><geometry><mesh filename="square.dae"/></geometry></visual>' if dae_mesh else ""
    )
    parts = [_link("base_link", 10.0, 0.1, visual)]
    sign = -1.0 if facing_minus_x else 1.0
    turn = f"0 0 {np.pi}" if facing_minus_x else "0 0 0"
    for side, y in (("left", 0.1), ("right", -0.1)):
        y *= sign
        chain = [
            ("hip_roll", "revolute", "base_link", "hip", f"0 {y} -0.1", "1 0 0", turn),
            ("hip_pitch", "revolute", "hip", "thigh", "0 0 0", "0 1 0", "0 0 0"),
            ("knee", "revolute", "thigh", "shank", "0 0 -0.3", "0 1 0", "0 0 0"),
            ("ankle_pitch", "revolute", "shank", "ankle", "0 0 -0.3", "0 1 0", "0 0 0"),
            ("ankle_roll", "revolute", "ankle", "foot", "0 0 0", "1 0 0", "0 0 0"),
        ]
        for joint, kind, parent, child, xyz, axis, rpy in chain:
            parts.append(_link(f"{side}_{child}", 1.0, 0.01))
            p = parent if parent == "base_link" else f"{side}_{parent}"
            parts.append(_joint(f"{side}_{joint}", kind, p, f"{side}_{child}", xyz, axis, rpy))
        parts.append(_link(f"{side}_foot_plate", 0.2, 0.001))
        parts.append(
            _joint(f"{side}_plate", "fixed", f"{side}_foot", f"{side}_foot_plate", "0.02 0 -0.04")
        )
        parts.append(_link(f"{side}_sole", 0.0))
        parts.append(
            _joint(f"{side}_sole_fix", "fixed", f"{side}_foot_plate", f"{side}_sole", "0 0 -0.02")
        )
    parts.append(_link("arm", 1.0, 0.01))
    parts.append(_joint("shoulder", "revolute", "base_link", "arm", f"0 {0.15 * sign} 0.1"))
    parts.append(_link("finger", 0.1, 0.001))
    parts.append(
        _joint("finger", "revolute", "arm", "finger", "0 0 -0.2", extra='<mimic joint="shoulder"/>')
    )
    text = "\n".join(parts)
    if zero_inertia_link is not None:
        name = f'<link name="{zero_inertia_link}">'
        start = text.index(name)
        end = text.index("</link>", start)
        text = text[:start] + name + _inertial(1.0, 0.0) + text[end:]
        text = text.replace(
            f"{name}{_inertial(1.0, 0.0)}{_inertial(1.0, 0.01)}", name + _inertial(1.0, 0.0)
        )
    return f'<?xml version="1.0"?>\n<robot name="small_biped">\n{text}\n</robot>\n'


SPEC = """name = "small-biped"
title = "a small biped written for the tests"

[model]
urdf = "small_biped.urdf"
base_body = "base_link"
locked_joints = {locked}

[posture.joint_positions_rad]
left_hip_pitch = -0.3
left_knee = 0.6
left_ankle_pitch = -0.3
right_hip_pitch = -0.3
right_knee = 0.6
right_ankle_pitch = -0.3

[feet]
contact = "flat"
half_length_m = 0.08
half_width_m = 0.04

[feet.left]
body = "left_foot"
sole_frame = "left_sole"

[feet.right]
body = "right_foot"
sole_frame = "right_sole"

[motors]
{motors}
"""
LEG_JOINTS = ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


def write_small_biped(
    folder: Path,
    spec_extra: str = "",
    replace: tuple[str, str] | None = None,
    locked: str = '["shoulder", "finger"]',
    motors: tuple[str, ...] = tuple(f"{s}_{j}" for s in ("left", "right") for j in LEG_JOINTS),
    **urdf_options,
) -> Path:
    """The URDF, its COLLADA mesh and a spec file in `folder`; the spec file's path."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "small_biped.urdf").write_text(small_biped_urdf(**urdf_options))
    (folder / "square.dae").write_text(DAE_SQUARE)
    text = SPEC.format(locked=locked, motors="\n".join(f"{j} = 50.0" for j in motors))
    if replace is not None:
        assert replace[0] in text, replace[0]
        text = text.replace(*replace)
    path = folder / "robot.toml"
    path.write_text(text + spec_extra)
    return path
