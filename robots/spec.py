"""Typed robot specifications: the single place that names frames, joints and limits.

A `RobotSpec` tells the controller everything it must know about a biped that the rigid-body
model alone does not say: which frames are the soles, where the contact corners are, which
joints carry a motor, their torque limits, the viscous damping of unactuated joints (the
controller models it, so there are no hidden forces) and the nominal standing posture.
The numbers are checked against the MJCF files by the tests.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROBOTS_DIR = Path(__file__).resolve().parent
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
SIDES = ("left", "right")


@dataclass(frozen=True)
class FootSpec:
    """One foot: its body, its sole frame (an MJCF site) and its contact corners.

    `corners_sole` are the four contact points in the sole frame (m), toe-left, toe-right,
    heel-left, heel-right; the sole frame sits under the ankle, on the sole surface, axes
    aligned with the foot body.
    """

    side: str
    body: str
    sole_frame: str
    corners_sole: tuple[tuple[float, float, float], ...]
    half_length_m: float
    half_width_m: float
    ankle_height_m: float = 0.06  # the ankle joints' axes above the sole frame


@dataclass(frozen=True)
class RobotSpec:
    """Everything the controller needs to know about one biped (units in the names)."""

    name: str
    title: str
    folder: str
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
        return ROBOTS_DIR / self.folder / "biped.xml"

    @property
    def scene_xml(self) -> Path:
        """The scene MJCF (robot, floor, lights): what MuJoCo simulates."""
        return ROBOTS_DIR / self.folder / "scene.xml"

    @property
    def has_ankle_torque(self) -> bool:
        return all(
            f"{s}_ankle_{a}" in self.actuated_joints for s in SIDES for a in ("pitch", "roll")
        )

    def foot(self, side: str) -> FootSpec:
        """The foot on `side` ('left' or 'right')."""
        for foot in self.feet:
            if foot.side == side:
                return foot
        raise ValueError(f"unknown side {side!r}; valid sides: {', '.join(SIDES)}")

    def torque_limit_vector(self) -> np.ndarray:
        return np.asarray(self.torque_limits_nm, dtype=float)


def _foot(side: str) -> FootSpec:
    half_length_m, half_width_m = 0.10, 0.05
    corners = tuple(
        (sx * half_length_m, sy * half_width_m, 0.0) for sx in (1.0, -1.0) for sy in (1.0, -1.0)
    )
    return FootSpec(
        side=side,
        body=f"{side}_foot",
        sole_frame=f"{side}_sole",
        corners_sole=corners,
        half_length_m=half_length_m,
        half_width_m=half_width_m,
    )


_JOINTS = tuple(f"{side}_{j}" for side in SIDES for j in LEG_JOINTS)
_LEG_TORQUE_NM = {
    "hip_yaw": 80.0,
    "hip_roll": 150.0,
    "hip_pitch": 200.0,
    "knee": 250.0,
    "ankle_pitch": 100.0,
    "ankle_roll": 60.0,
}
_KNEE_BEND_RAD = 0.421442  # hip pitch -a, knee 2a, ankle pitch -a: soles flat under the hips
_NOMINAL_LEG = (0.0, 0.0, -_KNEE_BEND_RAD, 2 * _KNEE_BEND_RAD, -_KNEE_BEND_RAD, 0.0)


# The passive robot pivots on its ankle, 6 cm above the sole, and its legs weigh 11 kg each:
# identified from its own stepping in place (`python -m demo.identify_pendulum`: least squares of
# the lateral CoM acceleration against the CoM's offset from the stance ankle, single support).
# sqrt(g / z) would say 3.58 (z from the sole) or 3.72 (z from the ankle).
PASSIVE_PENDULUM_FREQUENCY_RAD_S = 3.43


def _spec(
    name: str,
    title: str,
    folder: str,
    ankle_motors: bool,
    hierarchy: str,
    pendulum_frequency_rad_s: float | None = None,
) -> RobotSpec:
    actuated = tuple(j for j in _JOINTS if ankle_motors or "ankle" not in j)
    n_passive = len(_JOINTS) - len(actuated)
    return RobotSpec(
        name=name,
        title=title,
        folder=folder,
        base_body="pelvis",
        feet=(_foot("left"), _foot("right")),
        joints=_JOINTS,
        actuated_joints=actuated,
        torque_limits_nm=tuple(_LEG_TORQUE_NM[j.split("_", 1)[1]] for j in actuated),
        passive_joint_damping_nms=(0.3,) * n_passive,
        nominal_joint_positions_rad=_NOMINAL_LEG * 2,
        nominal_base_height_m=0.84,
        com_height_m=0.7672,
        mass_kg=55.0,
        leg_length_m=0.86,
        hip_width_m=0.20,
        default_hierarchy=hierarchy,
        pendulum_frequency_rad_s=pendulum_frequency_rad_s,
    )


ROBOTS: dict[str, RobotSpec] = {
    "active": _spec("active", "active ankles (Hermes role)", "active_ankles", True, "dcm-first"),
    "passive": _spec(
        "passive",
        "passive ankles (Athena role)",
        "passive_ankles",
        False,
        "posture-first",
        PASSIVE_PENDULUM_FREQUENCY_RAD_S,
    ),
}


def get_robot_spec(name: str) -> RobotSpec:
    """The spec of robot `name`; an unknown name is an error that lists the known ones."""
    try:
        return ROBOTS[name]
    except KeyError:
        raise ValueError(
            f"unknown robot {name!r}; known robots: {', '.join(sorted(ROBOTS))}"
        ) from None
