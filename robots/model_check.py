"""The model check: MuJoCo and Pinocchio compared on a spec's own model, at its nominal posture.

What is compared (each a `CheckItem` with both numbers, its tolerance, the spec field to look
at and a fix): the mass; the CoM; every sole frame's position and orientation; the feet on the
floor (the lowest point of each foot's contact geometry, MuJoCo) and the soles at zero height
(Pinocchio); the hip height against the usable leg length (`[reach] max_leg_extension`); which
joints have motors; which foot is left (the plans walk along +x with the left foot at +y) and,
for flat feet, that the toes point forward. `load_robot` runs it and stops on any problem;
`dcm-stepping robots --check` prints it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from dcm_stepping.robots.spec import SIDES, RobotSpec
from dcm_stepping.robots.spec_table import SpecError
from dcm_stepping.robots.state import pinocchio_to_mujoco

MASS_TOLERANCE_KG = 1e-6
POSITION_TOLERANCE_M = 1e-6  # CoM and sole frames, MuJoCo vs Pinocchio
ROTATION_TOLERANCE = 1e-6  # largest entry of the difference of the rotation matrices
FLOOR_TOLERANCE_M = 5e-3  # a foot's lowest point above (or in) the floor at the nominal posture:
# a tilted ball foot reaches below its sole frame by r (1 - cos tilt), 2.8 mm on Bolt
HIP_MARGIN_M = 0.0  # the hip must be below the usable leg length by more than this
TOE_ALIGNMENT = 0.7  # a flat sole's x axis . the forward axis (cos 45 deg)
LEFT_OF_RIGHT_M = 0.01  # the left sole at least this far to the left of the right one


@dataclass(frozen=True)
class CheckItem:
    """One compared quantity: MuJoCo's and Pinocchio's values (or the value and its bound)."""

    quantity: str
    mujoco_value: str
    pinocchio_value: str
    difference: float
    tolerance: float
    unit: str
    field: str  # the spec file's field to look at
    fix: str

    @property
    def ok(self) -> bool:
        return self.difference <= self.tolerance

    def line(self) -> str:
        status = "ok" if self.ok else "PROBLEM"
        return (
            f"  {status:<7} {self.quantity:<28} MuJoCo {self.mujoco_value:<24} "
            f"Pinocchio {self.pinocchio_value:<24} |diff| {self.difference:.2e} "
            f"(tolerance {self.tolerance:g} {self.unit})"
        )


@dataclass(frozen=True)
class ModelCheck:
    """Every item compared for one spec file."""

    spec_file: Path | str
    items: tuple[CheckItem, ...]

    @property
    def problems(self) -> tuple[CheckItem, ...]:
        return tuple(item for item in self.items if not item.ok)

    def report(self) -> str:
        lines = [f"model check of {self.spec_file}:", *(item.line() for item in self.items)]
        for item in self.problems:
            lines.append(f"{self.spec_file} {item.field}: {item.quantity}: {item.fix}")
        verdict = "passed" if not self.problems else f"{len(self.problems)} problem(s)"
        return "\n".join([*lines, f"  {verdict}"])

    def raise_on_problems(self) -> None:
        if self.problems:
            raise SpecError(
                "the model check failed (run `dcm-stepping robots --check` for every number):\n"
                + "\n".join(
                    f"{self.spec_file} {p.field}: {p.quantity}: {p.mujoco_value} (MuJoCo) vs "
                    f"{p.pinocchio_value} (Pinocchio): {p.fix}"
                    for p in self.problems
                )
            )


def _vector(x) -> str:
    return "[" + ", ".join(f"{v:.4f}" for v in np.ravel(x)) + "]"


def _sole_placement(mj_model, mj_data, name: str) -> tuple[np.ndarray, np.ndarray]:
    site = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, name)
    if site >= 0:
        return mj_data.site_xpos[site].copy(), mj_data.site_xmat[site].reshape(3, 3).copy()
    body = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, name)
    return mj_data.xpos[body].copy(), mj_data.xmat[body].reshape(3, 3).copy()


def _foot_height_above_floor(mj_model, mj_data, foot_body: str) -> float:
    """The least distance from the floor to the colliding geoms of the foot's subtree (m;
    negative: in the floor)."""
    root = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, foot_body)
    floors = [
        g
        for g in range(mj_model.ngeom)
        if mj_model.geom_bodyid[g] == 0 and mj_model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE
    ]
    heights = []
    for geom in range(mj_model.ngeom):
        body = mj_model.geom_bodyid[geom]
        while body not in (0, root):
            body = mj_model.body_parentid[body]
        collides = mj_model.geom_contype[geom] or mj_model.geom_conaffinity[geom]
        if body == root and collides:
            for floor in floors:
                heights.append(mujoco.mj_geomDistance(mj_model, mj_data, floor, geom, 1.0, None))
    return min(heights) if heights else np.inf


def check_models(spec: RobotSpec, mj_model, pin_model, q_nominal: np.ndarray) -> ModelCheck:
    """Compare the two models at the nominal posture `q_nominal` (Pinocchio's order)."""
    mj_data, pin_data = mujoco.MjData(mj_model), pin_model.createData()
    mj_data.qpos[:] = pinocchio_to_mujoco(q_nominal, np.zeros(pin_model.nv))[0]
    mujoco.mj_forward(mj_model, mj_data)
    com_pin = pin.centerOfMass(pin_model, pin_data, q_nominal)
    pin.updateFramePlacements(pin_model, pin_data)
    mass_mj = float(np.sum(mj_model.body_mass))
    mass_pin = float(sum(inertia.mass for inertia in pin_model.inertias))
    items = [
        CheckItem(
            "mass",
            f"{mass_mj:.4f}",
            f"{mass_pin:.4f}",
            abs(mass_mj - mass_pin),
            MASS_TOLERANCE_KG,
            "kg",
            "[model]",
            "the two readers of the model file disagree: report it with the model file",
        ),
        CheckItem(
            "CoM at the nominal posture",
            _vector(mj_data.subtree_com[0]),
            _vector(com_pin),
            float(np.max(np.abs(mj_data.subtree_com[0] - com_pin))),
            POSITION_TOLERANCE_M,
            "m",
            "[model]",
            "the two readers of the model file disagree: report it with the model file",
        ),
    ]
    for side in SIDES:
        foot = spec.foot(side)
        p_mj, r_mj = _sole_placement(mj_model, mj_data, foot.sole_frame)
        sole_pin = pin_data.oMf[pin_model.getFrameId(foot.sole_frame)]
        where = f"[feet.{side}]"
        disagree = "MuJoCo and Pinocchio place this frame differently: report it with the model"
        items += [
            CheckItem(
                f"{side} sole position",
                _vector(p_mj),
                _vector(sole_pin.translation),
                float(np.max(np.abs(p_mj - sole_pin.translation))),
                POSITION_TOLERANCE_M,
                "m",
                f"{where} sole_frame",
                disagree,
            ),
            CheckItem(
                f"{side} sole orientation",
                f"z axis {_vector(r_mj[:, 2])}",
                f"z axis {_vector(sole_pin.rotation[:, 2])}",
                float(np.max(np.abs(r_mj - sole_pin.rotation))),
                ROTATION_TOLERANCE,
                "",
                f"{where} sole_frame",
                disagree,
            ),
        ]
        floor_mj = _foot_height_above_floor(mj_model, mj_data, foot.body)
        items.append(
            CheckItem(
                f"{side} foot on the floor",
                f"lowest point {floor_mj:+.4f} m",
                f"sole z {sole_pin.translation[2]:+.4f} m",
                max(abs(floor_mj), abs(sole_pin.translation[2])),
                FLOOR_TOLERANCE_M,
                "m",
                f"{where} body, sole_frame, [posture] base_height_m",
                "at the nominal posture the foot must touch the floor: the contact geometry "
                "of `body` must reach the sole frame's plane (check sole_frame / sole_offset_m), "
                "and base_height_m must put the soles at z = 0 (leave it out to have it measured)",
            )
        )
    items += _hip_and_sides(spec, pin_model, pin_data)
    items.append(_motors(spec, mj_model))
    return ModelCheck(spec.model.spec_file if spec.model else spec.name, tuple(items))


def _hip_and_sides(spec: RobotSpec, pin_model, pin_data) -> list[CheckItem]:
    """The hip height against the usable leg length; the left foot at +y; the toes forward."""
    ids = {s: pin_model.getFrameId(spec.foot(s).sole_frame) for s in SIDES}
    base = pin_data.oMi[1]
    heights = []
    for frame_id in ids.values():
        joint = pin_model.frames[frame_id].parentJoint
        while pin_model.parents[joint] > 1:
            joint = pin_model.parents[joint]
        heights.append(pin_data.oMi[joint].translation[2] - pin_data.oMf[frame_id].translation[2])
    hip_m = float(np.mean(heights))
    reach_m = spec.reach.max_leg_extension * spec.leg_length_m
    needed = min(1.0, hip_m / spec.leg_length_m + 0.01)
    items = [
        CheckItem(
            "hip height < usable leg",
            f"hip {hip_m:.4f} m",
            f"usable {reach_m:.4f} m",
            max(0.0, hip_m - reach_m + HIP_MARGIN_M),
            0.0,
            "m",
            "[reach] max_leg_extension",
            f"the reachable region needs the hip below {spec.reach.max_leg_extension} x the leg "
            f"length {spec.leg_length_m:.3f} m: bend the knees more in [posture], or raise "
            f"[reach] max_leg_extension to {needed:.2f} (at most 1.0)",
        )
    ]
    in_base = {
        s: base.rotation.T @ (pin_data.oMf[ids[s]].translation - base.translation) for s in SIDES
    }
    lateral = float(in_base["left"][1] - in_base["right"][1])
    toe_x = [float((base.rotation.T @ pin_data.oMf[ids[s]].rotation[:, 0])[0]) for s in SIDES]
    facing_back = all(x < -TOE_ALIGNMENT for x in toe_x)  # both toes along the base's -x
    hint = ' (its toes point along -x: forward_axis = "-x")' if facing_back else ""
    items.append(
        CheckItem(
            "left foot at +y",
            f"left y {in_base['left'][1]:+.4f} m",
            f"right y {in_base['right'][1]:+.4f} m",
            max(0.0, LEFT_OF_RIGHT_M - lateral),  # short of the least separation
            0.0,
            "m",
            "[feet.left], [feet.right], [model] forward_axis",
            "the plans walk along +x with the left foot at +y: the foot named left is on the "
            "right; swap [feet.left] and [feet.right], or, if the robot faces another axis of its "
            'base frame, say which in [model] forward_axis (e.g. "-x"; URDF models)' + hint,
        )
    )
    if all(spec.foot(s).contact == "flat" for s in SIDES):
        toes = min(toe_x)
        items.append(
            CheckItem(
                "toes point forward (+x)",
                f"sole x . base x {toes:+.3f}",
                f"at least {TOE_ALIGNMENT}",
                max(0.0, TOE_ALIGNMENT - toes),
                0.0,
                "",
                "[model] forward_axis, [feet] sole_frame",
                "a flat sole's x axis (toe) must point along the base's +x, the walking "
                "direction: if the robot faces another axis of its base frame, say which in "
                "[model] forward_axis (URDF models), else pick sole frames aligned with the foot",
            )
        )
    return items


def _motors(spec: RobotSpec, mj_model) -> CheckItem:
    motor_joints = {
        mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_JOINT, j)
        for j in mj_model.actuator_trnid[:, 0]
    }
    spec_joints = set(spec.actuated_joints)
    differ = sorted(motor_joints ^ spec_joints)
    return CheckItem(
        "joints with motors",
        f"{len(motor_joints)} motors",
        f"{len(spec_joints)} in [motors]",
        float(len(differ)),
        0.0,
        "joints",
        "[motors]",
        f"these joints have a motor in one and not the other: {', '.join(differ)}; "
        "[motors] must name exactly the MJCF's motor joints",
    )
