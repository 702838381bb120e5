"""`dcm-stepping robots`: the bipeds and their numbers, as a student would want them."""

from __future__ import annotations

import pinocchio as pin

from dcm_stepping.controllers.lipm.pendulum import natural_frequency
from dcm_stepping.robots.model import build_models, check_robot_models, load_robot
from dcm_stepping.robots.registry import ROBOTS, robot_available


def robot_summary(name: str) -> dict:
    """The numbers of robot `name`, measured on its Pinocchio model where they can be."""
    models = load_robot(name)
    spec = models.spec
    pd = models.pin_model.createData()
    com = pin.centerOfMass(models.pin_model, pd, models.nominal_q_pin())
    foot = spec.feet[0]
    return {
        "name": name,
        "title": spec.title,
        "description": spec.description,
        "mass_kg": float(sum(i.mass for i in models.pin_model.inertias)),
        "leg_length_m": spec.leg_length_m,
        "com_height_m": float(com[2]),
        "foot_contact": foot.contact,
        "foot_size_m": (2 * foot.half_length_m, 2 * foot.half_width_m),
        "ankle_torque": spec.has_ankle_torque,
        "omega": spec.pendulum_frequency_rad_s or natural_frequency(spec.com_height_m),
        "actuated_joints": dict(zip(spec.actuated_joints, spec.torque_limits_nm, strict=True)),
        "passive_joints": dict(
            zip(spec.passive_joints, spec.passive_joint_damping_nms, strict=True)
        ),
        "default_hierarchy": spec.default_hierarchy,
        "model_file": str(spec.robot_xml),
    }


def _robot_lines(name: str) -> list[str]:
    s = robot_summary(name)
    length_m, width_m = s["foot_size_m"]
    feet = (
        f"flat feet {length_m:.2f} m x {width_m:.2f} m"
        if s["foot_contact"] == "flat"
        else "point feet"
    )
    ankles = "ankle torque" if s["ankle_torque"] else "no ankle torque"
    lines = [
        f"{name}: {s['title']}",
        f"  {s['description']}" if s["description"] else None,
        f"  mass {s['mass_kg']:.2f} kg, leg length {s['leg_length_m']:.2f} m (hip to sole), "
        f"CoM height {s['com_height_m']:.3f} m, w {s['omega']:.2f} rad/s",
        f"  {feet}, {ankles}; default hierarchy: {s['default_hierarchy']}",
        f"  model: {s['model_file']}",
        f"  actuated joints ({len(s['actuated_joints'])}), torque limit in N m:",
    ]
    lines = [line for line in lines if line is not None]
    lines += [f"    {j:<18} {lim:6.0f}" for j, lim in s["actuated_joints"].items()]
    if s["passive_joints"]:
        lines.append(
            f"  passive joints ({len(s['passive_joints'])}), viscous damping in N m s/rad:"
        )
        lines += [f"    {j:<18} {d:6.2f}" for j, d in s["passive_joints"].items()]
    else:
        lines.append("  passive joints: none")
    return lines


def format_robot_table() -> str:
    """Every built-in robot: its numbers, or why it cannot be loaded here."""
    lines = []
    for name in ROBOTS:
        missing = robot_available(name)
        if missing is None:
            lines += _robot_lines(name)
        else:
            lines += [f"{name}: not available: {missing}"]
        lines.append("")
    lines.append("Any other robot: --robot PATH/robot.toml (spec file format: README).")
    return "\n".join(lines).rstrip() + "\n"


def model_check_report(robot: str) -> tuple[str, bool]:
    """`robots --check`: the model check's numbers for `robot`, and whether it passed."""
    check = check_robot_models(build_models(robot))
    return check.report(), not check.problems
