"""Robot spec files (TOML): read and validated, every error naming its field and valid values.

A spec file sits beside its robot's model (or points at a URDF of an installed package) and
says what the model does not: sole frames and foot contact, motors and torque limits, the
nominal posture and the robot-scaled gait defaults. The format is in the README; the numbers
the model can give (mass, CoM height, leg length, hip width) are measured on it by
`robots.model`, unless the file gives them.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, fields
from pathlib import Path

from dcm_stepping.robots.spec import (
    FOOT_CONTACTS,
    FRICTION_CONES,
    SIDES,
    ContactSettings,
    GaitDefaults,
    ReachRegion,
    SwingDefaults,
)
from dcm_stepping.robots.spec_table import SpecError, SpecTable

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

HIERARCHIES = (
    "dcm-first",
    "posture-first",
    "point-feet",
)  # controllers.hid.hierarchy.PRESETS


@dataclass(frozen=True)
class SpecFile:
    """A validated spec file, before the model completes it (`robots.model.load_robot`)."""

    path: Path
    name: str
    title: str
    description: str
    default_hierarchy: str
    pendulum_frequency_rad_s: float | None
    model_kind: str  # "mjcf" or "urdf"
    model_file: str  # as written: a path relative to the spec, or "package-name:relative/path"
    scene_file: str | None
    base_body: str
    locked_joints: tuple[str, ...]
    feet: dict[str, dict]  # side -> body, sole_frame, contact, half sizes, corners, heights
    motors_nm: dict[str, float]
    passive_damping_nms: dict[str, float]
    keyframe: str | None
    posture_rad: dict[str, float]
    base_height_m: float | None
    limit_margin_rad: float
    geometry: dict[str, float]  # optional com_height_m, leg_length_m, hip_width_m
    contact: ContactSettings | None  # None: the MJCF scene's own
    gait: GaitDefaults
    reach: ReachRegion
    swing: SwingDefaults
    cop_margin_m: float
    double_support_com: str
    joint_limits_in_qp: bool


def _dataclass_from(table: SpecTable, cls, ranges: dict) -> object:
    """A frozen dataclass from a table: each field a number in its range (pairs for tuples)."""
    default = cls()
    values = {}
    for f in fields(cls):
        current = getattr(default, f.name)
        if isinstance(current, str):  # a choice: its options in place of the range
            values[f.name] = table.text(f.name, current, ranges[f.name])
            continue
        low, high, unit = ranges[f.name]
        if isinstance(current, tuple):
            values[f.name] = table.pair(f.name, current, low, high, unit)
        else:
            values[f.name] = table.number(f.name, current, low, high, unit)
    return cls(**values)


_GAIT_RANGES = {  # within controllers.planning.gait_parameters.PARAMETER_RANGES
    "step_duration_s": (0.2, 1.5, "s"),
    "walk_step_length_m": (-0.2, 0.35, "m"),
    "step_length_range_m": (-0.2, 0.35, "m"),
    "step_width_m": (0.1, 0.4, "m"),
    "step_width_range_m": (0.1, 0.4, "m"),
    "swing_apex_m": (0.01, 0.15, "m"),
    "dcm_gain_per_s": (0.0, 20.0, "1/s"),
    "stand_before_walk_s": (0.0, 10.0, "s"),
    "transfer_duration_s": (0.3, 3.0, "s"),
    "start": ("walk", "step-in-place"),
}
_REACH_RANGES = {
    "min_separation_m": (-1.0, 1.0, "m"),
    "max_leg_extension": (0.5, 1.0, ""),
    "frame": ("heading", "plan"),
}
_SWING_RANGES = {"landing_speed_m_s": (0.0, 2.0, "m/s"), "freeze_fraction": (0.0, 0.99, "")}
_FOOT_FIELDS = (
    "body",
    "sole_frame",
    "contact",
    "half_length_m",
    "half_width_m",
    "ankle_height_m",
    "contact_radius_m",
    "sole_offset_m",
)


def _offset(t: SpecTable) -> tuple[float, float, float] | None:
    value = t.data.get("sole_offset_m")
    if value is None:
        return None
    ok = isinstance(value, list) and len(value) == 3
    if not ok or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise SpecError(f"{t.where}: sole_offset_m must be [x, y, z] in m, got {value!r}")
    if not all(abs(v) <= 1.0 for v in value):
        raise SpecError(f"{t.where}: sole_offset_m must be within 1 m of the body, got {value}")
    return tuple(float(v) for v in value)


def _feet(top: SpecTable) -> dict[str, dict]:
    feet = top.table("feet", (*_FOOT_FIELDS, *SIDES), required=True)
    shared = {k: v for k, v in feet.data.items() if k not in SIDES}
    result = {}
    for side in SIDES:
        t = SpecTable(
            f"{feet.where} [{side}]",
            {**shared, **feet.table(side, _FOOT_FIELDS).data},
            _FOOT_FIELDS,
        )
        contact = t.text("contact", "flat", FOOT_CONTACTS)
        point = contact == "point"
        half_length = t.number("half_length_m", 0.0 if point else ..., 0.0, 1.0, "m")
        half_width = t.number("half_width_m", 0.0 if point else ..., 0.0, 1.0, "m")
        if point and (half_length or half_width):
            raise SpecError(f"{t.where}: a point foot has half_length_m = half_width_m = 0")
        corners = (
            ((0.0, 0.0, 0.0),)
            if point
            else tuple(
                (sx * half_length, sy * half_width, 0.0) for sx in (1.0, -1.0) for sy in (1.0, -1.0)
            )
        )
        result[side] = {
            "side": side,
            "body": t.text("body"),
            "sole_frame": t.text("sole_frame"),
            "contact": contact,
            "half_length_m": half_length,
            "half_width_m": half_width,
            "corners_sole": corners,
            "ankle_height_m": t.number("ankle_height_m", 0.0 if point else ..., 0.0, 1.0, "m"),
            "contact_radius_m": t.number("contact_radius_m", 0.01, 0.001, 0.1, "m"),
            "sole_offset_m": _offset(t),
        }
    return result


_TOP_FIELDS = (
    "name",
    "title",
    "description",
    "default_hierarchy",
    "pendulum_frequency_rad_s",
    "cop_margin_m",
    "double_support_com",
    "joint_limits_in_qp",
    "model",
    "feet",
    "motors",
    "passive_damping_nms",
    "posture",
    "geometry",
    "contact",
    "gait",
    "reach",
    "swing",
)


def read_spec_file(path: Path) -> SpecFile:
    """Read and validate the spec file at `path` (errors name the file and the field)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SpecError(f"robot spec file {path} does not exist") from None
    except tomllib.TOMLDecodeError as error:
        raise SpecError(f"{path}: not valid TOML: {error}") from None
    top = SpecTable(str(path), data, _TOP_FIELDS)
    model = top.table("model", ("mjcf", "scene", "urdf", "base_body", "locked_joints"), True)
    if ("mjcf" in model.data) == ("urdf" in model.data):
        raise SpecError(f"{model.where}: give exactly one of 'mjcf' (with 'scene') or 'urdf'")
    kind = "mjcf" if "mjcf" in model.data else "urdf"
    locked = model.data.get("locked_joints", [])
    if kind == "mjcf" and locked:
        raise SpecError(f"{model.where}: locked_joints is for URDF models only")
    if not (isinstance(locked, list) and all(isinstance(j, str) for j in locked)):
        raise SpecError(f"{model.where}: locked_joints must be a list of joint names")
    posture = top.table(
        "posture", ("keyframe", "joint_positions_rad", "base_height_m", "limit_margin_rad")
    )
    keyframe = posture.text("keyframe", None)
    joint_positions = posture.table(
        "joint_positions_rad", tuple(posture.data.get("joint_positions_rad", {}))
    )
    if keyframe is not None and joint_positions.data:
        raise SpecError(f"{posture.where}: give keyframe or joint_positions_rad, not both")
    contact_table = top.table("contact", ("cone", "impratio", "friction"))
    if kind == "mjcf" and contact_table.data:
        raise SpecError(f"{contact_table.where}: an MJCF robot's contact settings are its scene's")
    contact = None
    if kind == "urdf":
        contact = ContactSettings(
            cone=contact_table.text("cone", "pyramidal", FRICTION_CONES),
            impratio=contact_table.number("impratio", 1.0, 1.0, 100.0),
            friction=contact_table.number("friction", 1.0, 0.1, 2.0),
        )
    motors = top.table("motors", tuple(top.data.get("motors", {})), required=True)
    damping = top.table("passive_damping_nms", tuple(top.data.get("passive_damping_nms", {})))
    geometry = top.table("geometry", ("com_height_m", "leg_length_m", "hip_width_m"))
    gait = _dataclass_from(top.table("gait", tuple(_GAIT_RANGES)), GaitDefaults, _GAIT_RANGES)
    for value, span, what in (
        (gait.walk_step_length_m, gait.step_length_range_m, "walk_step_length_m"),
        (gait.step_width_m, gait.step_width_range_m, "step_width_m"),
    ):
        if not span[0] <= value <= span[1]:
            raise SpecError(f"{path} [gait]: {what} = {value} is outside its range {list(span)}")
    return SpecFile(
        path=path.resolve(),
        name=top.text("name"),
        title=top.text("title"),
        description=top.text("description", ""),
        default_hierarchy=top.text("default_hierarchy", "dcm-first", HIERARCHIES),
        pendulum_frequency_rad_s=top.number("pendulum_frequency_rad_s", None, 0.5, 50.0, "rad/s"),
        model_kind=kind,
        model_file=model.text(kind),
        scene_file=model.text("scene") if kind == "mjcf" else None,
        base_body=model.text("base_body"),
        locked_joints=tuple(locked),
        feet=_feet(top),
        motors_nm=motors.numbers_by_name(motors.where, 0.0, 1e5, "N m"),
        passive_damping_nms=damping.numbers_by_name(damping.where, 0.0, 1e3, "N m s/rad"),
        keyframe=keyframe,
        posture_rad=joint_positions.numbers_by_name(joint_positions.where, -10.0, 10.0, "rad"),
        base_height_m=posture.number("base_height_m", None, 0.01, 5.0, "m"),
        limit_margin_rad=posture.number("limit_margin_rad", 0.05, 0.0, 1.0, "rad"),
        geometry={k: geometry.number(k, low=0.01, high=5.0, unit="m") for k in geometry.data},
        contact=contact,
        gait=gait,
        reach=_dataclass_from(top.table("reach", tuple(_REACH_RANGES)), ReachRegion, _REACH_RANGES),
        swing=_dataclass_from(
            top.table("swing", tuple(_SWING_RANGES)), SwingDefaults, _SWING_RANGES
        ),
        cop_margin_m=top.number("cop_margin_m", 0.0, 0.0, 0.2, "m"),
        double_support_com=top.text("double_support_com", "own-rank", ("own-rank", "rank-1")),
        joint_limits_in_qp=top.flag("joint_limits_in_qp", True),
    )
