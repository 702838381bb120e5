"""Typed robot specifications: the single place that names frames, joints and limits.

A `RobotSpec` tells the controller everything it must know about a biped that the rigid-body
model alone does not say: which frames are the soles and how each foot touches the ground
(a flat polygon with its corners, or a point), which joints carry a motor, their torque limits,
the viscous damping of unactuated joints (the controller models it, so there are no hidden
forces), the nominal standing posture and the robot-scaled gait defaults.

Specs are read from TOML spec files (`robots.spec_file`, format in the README) and completed
with the numbers measured on the model (`robots.model.load_robot`: mass, CoM height, whether
the ankles can exert a moment); nothing here is keyed on a joint's name.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SIDES = ("left", "right")
FOOT_CONTACTS = ("flat", "point")
FRICTION_CONES = ("pyramidal", "elliptic")


@dataclass(frozen=True)
class FootSpec:
    """One foot: its body, its sole frame and how it touches the ground.

    `contact` is "flat" (a sole polygon: the CoP may move inside it, Sec. IV-C) or "point"
    (a 3-D force in a friction cone, no moment). `corners_sole` are the contact points in the
    sole frame (m): four for a flat foot (toe-left, toe-right, heel-left, heel-right), one for a
    point foot (its origin). The sole frame sits on the sole surface, axes aligned with the foot,
    at the rectangle's centre: where the spec file's `rectangle_center_m` moves the rectangle off
    the named frame, `sole_frame` is a site generated at the centre.
    `ankle_height_m`: the ankle joints' axes above the sole frame (the lever a swinging foot on
    passive ankles is steered by; measured on the model unless the spec file gives it).
    """

    side: str
    body: str
    sole_frame: str
    corners_sole: tuple[tuple[float, float, float], ...]
    half_length_m: float
    half_width_m: float
    ankle_height_m: float = 0.06
    contact: str = "flat"
    contact_radius_m: float = 0.01  # radius of the contact spheres of a generated scene
    # URDF only: the sole frame is a new site on `body` at this offset (m, body frame)
    sole_offset_m: tuple[float, float, float] | None = None
    # the rectangle's centre in the spec file's sole frame (m): toe and heel may differ
    rectangle_center_m: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class GaitDefaults:
    """Robot-scaled gait numbers: the defaults of `GaitParameters` for this robot, the ranges the
    web page offers, and the double-support times (s, m)."""

    step_duration_s: float = 0.5
    walk_step_length_m: float = 0.15  # the `walk` scenarios' step length
    step_length_range_m: tuple[float, float] = (-0.2, 0.35)
    step_width_m: float = 0.2
    step_width_range_m: tuple[float, float] = (0.1, 0.4)
    swing_apex_m: float = 0.05
    dcm_gain_per_s: float = 3.0
    stand_before_walk_s: float = 0.5
    transfer_duration_s: float = 1.0
    start: str = "walk"  # what the web demo starts this robot with: "walk" or "step-in-place"


@dataclass(frozen=True)
class ReachRegion:
    """Where a swing foot may land, with the leg length, hip width and hip height of the model
    (controllers.planning.reachable_region): the least lateral distance from the stance foot (m;
    the feet never cross), and the share of the leg length the swing leg may stretch to at
    touch-down."""

    min_separation_m: float = 0.1
    max_leg_extension: float = 0.97
    # "heading": the region turns with the robot's base (its yaw at the step's start); "plan":
    # it stays in the frame of the footprint plan (world x forward), for a robot whose base
    # spins in yaw while the gait keeps planning straight (point feet cannot hold a yaw moment)
    frame: str = "heading"


@dataclass(frozen=True)
class SwingDefaults:
    """How this robot's swing foot lands: its downward speed at touch-down (m/s; feet on passive
    ankles land moving down) and the last fraction of the step without re-planning."""

    landing_speed_m_s: float = 0.0
    freeze_fraction: float = 0.1


@dataclass(frozen=True)
class StepTimingSpec:
    """The step timing QP's weights for this robot (controllers.planning.step_timing: landing
    point and DCM offset and its slack in 1/m^2, sigma dimensionless) and the bounds of its step
    time (s); None: the QP's default."""

    landing_per_m2: float | None = None
    step_time: float | None = None
    dcm_offset_per_m2: float | None = None
    dcm_offset_slack_per_m2: float | None = None
    min_duration_s: float | None = None
    max_duration_s: float | None = None

    def given(self, *names: str) -> dict[str, float]:
        """The fields among ``names`` that the spec gives, by name."""
        values = {name: getattr(self, name) for name in names}
        return {name: value for name, value in values.items() if value is not None}


@dataclass(frozen=True)
class ContactSettings:
    """The simulated contact: MuJoCo's friction cone, impratio, and the friction coefficient
    (also the controller's)."""

    cone: str = "pyramidal"
    impratio: float = 1.0
    friction: float = 1.0


@dataclass(frozen=True)
class ModelSource:
    """Where the robot's model comes from: an MJCF robot file (what Pinocchio reads) with its
    MuJoCo scene, or a URDF from which both are generated (`robots.urdf_scene`)."""

    robot_file: Path
    scene_file: Path | None = None  # MJCF only: the scene that includes robot_file
    kind: str = "mjcf"  # "mjcf" or "urdf"
    locked_joints: tuple[str, ...] = ()  # URDF only: joints welded (at the spec's positions)
    spec_file: Path | None = None  # the spec file it was read from


@dataclass(frozen=True)
class RobotSpec:
    """Everything the controller needs to know about one biped (units in the names)."""

    name: str
    title: str
    base_body: str
    feet: tuple[FootSpec, FootSpec]
    joints: tuple[str, ...]
    actuated_joints: tuple[str, ...]
    torque_limits_nm: tuple[float, ...]
    passive_joint_damping_nms: tuple[float, ...]
    nominal_joint_positions_rad: tuple[float, ...]
    nominal_base_height_m: float
    com_height_m: float
    mass_kg: float
    leg_length_m: float
    hip_width_m: float
    default_hierarchy: str
    # w of the LIPM (Eq. 1-8, 12-14) when sqrt(g / com_height_m) does not describe the robot as
    # it is controlled; None: sqrt(g / com_height_m)
    pendulum_frequency_rad_s: float | None = None
    # True when every joint between the base and each sole has a motor and the feet are flat:
    # the foot can be oriented and its CoP moved (measured on the model, not read from names)
    has_ankle_torque: bool = True
    model: ModelSource | None = None
    gait: GaitDefaults = field(default_factory=GaitDefaults)
    reach: ReachRegion = field(default_factory=ReachRegion)
    swing: SwingDefaults = field(default_factory=SwingDefaults)
    step_timing: StepTimingSpec = field(default_factory=StepTimingSpec)
    contact: ContactSettings = field(default_factory=ContactSettings)
    cop_margin_m: float = 0.0  # the CoP stays this far inside the sole (wrench cone, Eq. 13)
    # a hierarchy without the CoM task gets it in double support (controllers.walking): in a
    # rank of its own above the others ("own-rank") or in rank 1 ("rank-1")
    double_support_com: str = "own-rank"
    # the actuated joints' position limits as velocity-damped acceleration bounds in rank 0
    joint_limits_in_qp: bool = True
    description: str = ""  # what differs about this robot, for the Learn tab

    def __post_init__(self) -> None:
        if len(self.torque_limits_nm) != len(self.actuated_joints):
            raise ValueError(f"{self.name}: one torque limit per actuated joint is required")
        if len(self.passive_joint_damping_nms) != len(self.passive_joints):
            raise ValueError(f"{self.name}: one damping value per passive joint is required")
        if len(self.nominal_joint_positions_rad) != len(self.joints):
            raise ValueError(f"{self.name}: one nominal position per joint is required")
        unknown = set(self.actuated_joints) - set(self.joints)
        if unknown:
            raise ValueError(f"{self.name}: actuated joints {sorted(unknown)} are not joints")

    @property
    def passive_joints(self) -> tuple[str, ...]:
        """Joints without a motor, in model order."""
        return tuple(j for j in self.joints if j not in self.actuated_joints)

    @property
    def robot_xml(self) -> Path:
        """The robot MJCF (no floor): what Pinocchio reads."""
        return self.model.robot_file

    @property
    def scene_xml(self) -> Path:
        """The scene MJCF (robot, floor, lights): what MuJoCo simulates."""
        return self.model.scene_file

    @property
    def point_feet(self) -> bool:
        return all(f.contact == "point" for f in self.feet)

    def foot(self, side: str) -> FootSpec:
        """The foot on `side` ('left' or 'right')."""
        for foot in self.feet:
            if foot.side == side:
                return foot
        raise ValueError(f"unknown side {side!r}; valid sides: {', '.join(SIDES)}")

    def torque_limit_vector(self) -> np.ndarray:
        return np.asarray(self.torque_limits_nm, dtype=float)


def get_robot_spec(name: str) -> RobotSpec:
    """The spec of robot `name` (a built-in name or a spec file's path), completed from its
    model; an unknown name is an error that lists the known ones."""
    from dcm_stepping.robots.model import load_robot_spec

    return load_robot_spec(name)
