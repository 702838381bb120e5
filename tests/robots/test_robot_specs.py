"""Robot spec files: clear errors naming the field, robots from outside the repository, Talos.

A spec file written in a temporary folder, pointing at the Talos URDF of the installed
example-robot-data, loads, stands and walks with no code change; the built-in `talos` walks and
survives the paper's push (10 % of its own weight), and falls without step adjustment.
"""

import importlib.metadata
import re
import time
from pathlib import Path

import numpy as np
import pytest
from spec_copy import active_spec_copy

from dcm_stepping.demo.experiments.metrics import scenario_metrics
from dcm_stepping.demo.experiments.scenarios import body_weight_n, run_scenario, scenario_config
from dcm_stepping.robots import registry
from dcm_stepping.robots.model import load_robot, load_robot_spec
from dcm_stepping.robots.registry import ROBOTS, distribution_file
from dcm_stepping.robots.spec_file import SpecError

TALOS = ROBOTS["talos"]
TALOS_URDF = "robots/talos_data/robots/talos_reduced.urdf"


def _talos_copy(tmp_path: Path, replace: tuple[str, str] | None = None) -> Path:
    """Talos's spec file in tmp_path, its URDF named by an absolute path."""
    urdf = distribution_file("example-robot-data", TALOS_URDF)
    text = TALOS.read_text().replace(f'"example-robot-data:{TALOS_URDF}"', f'"{urdf}"')
    text = text.replace('name = "talos"', 'name = "my-talos"')
    if replace is not None:
        assert replace[0] in text
        text = text.replace(*replace)
    path = tmp_path / "my_robot.toml"
    path.write_text(text)
    return path


def test_a_copy_of_a_spec_file_gives_the_same_robot(tmp_path):
    copy = load_robot_spec(str(active_spec_copy(tmp_path)))
    builtin = load_robot_spec("active")
    assert copy.mass_kg == builtin.mass_kg == 55.0
    assert copy.nominal_joint_positions_rad == builtin.nominal_joint_positions_rad
    assert copy.torque_limits_nm == builtin.torque_limits_nm and copy.has_ankle_torque


@pytest.mark.parametrize(
    ("replace", "append", "message"),
    [
        (None, "\n[gait]\nstep_duration_s = 3.0\n", None),  # a second [gait]: TOML error
        (
            ("step_duration_s = 0.5", "step_duration_s = 3.0"),
            "",
            r"\[gait\]: step_duration_s "
            r"must be in \[0.2, 1.5\] s, got 3.0",
        ),
        (('contact = "flat"', 'contact = "ball"'), "", "contact must be one of flat, point"),
        (
            ("left_knee = 250.0", "left_kneee = 250.0"),
            "",
            r"\[motors\]: \['left_kneee'\] are "
            "not joints; joints: left_hip_yaw",
        ),
        (
            ("left_knee = 250.0", "left_knee = 200.0"),
            "",
            "left_knee = 200.0 N m, but its "
            r"MuJoCo motor's ctrlrange is \[-250.0, 250.0\]",
        ),
        (
            ('title = "', 'colour = "red"\ntitle = "'),
            "",
            r"unknown field\(s\) \['colour'\]; "
            "valid: name, title",
        ),
        (
            ("max_leg_extension = 0.97", "max_leg_extension = 1.5"),
            "",
            r"\[reach\]: max_leg_extension must be in "
            r"\[0.5, 1.0\]",
        ),
        (
            ('sole_frame = "left_sole"', 'sole_frame = "left_heel"'),
            "",
            "sole_frame 'left_heel' is not a frame of the model; frames:",
        ),
        (
            ('default_hierarchy = "dcm-first"', 'default_hierarchy = "dcm"'),
            "",
            "default_hierarchy must be one of dcm-first, posture-first",
        ),
    ],
)
def test_a_wrong_field_is_an_error_that_names_it(tmp_path, replace, append, message):
    path = active_spec_copy(tmp_path, replace, append)
    with pytest.raises(SpecError, match=message or "not valid TOML") as error:
        load_robot(str(path))
    assert str(path) in str(error.value)


def test_a_missing_spec_file_and_an_unknown_name_are_clear(tmp_path):
    with pytest.raises(SpecError, match="does not exist"):
        load_robot_spec(str(tmp_path / "nothing.toml"))
    with pytest.raises(SpecError, match="known robots: active, bolt, passive, talos"):
        load_robot_spec("atlas")


def test_without_example_robot_data_naming_talos_gives_the_install_command(tmp_path, monkeypatch):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    registry._distribution_files.cache_clear()
    monkeypatch.setattr(importlib.metadata, "files", missing)
    try:
        path = tmp_path / "talos.toml"
        path.write_text(TALOS.read_text())  # a new path: not in the loader's cache
        with pytest.raises(SpecError, match=re.escape('pip install -e ".[robots]"')):
            load_robot_spec(str(path))
        assert "pip install example-robot-data" in registry.robot_available("talos")
    finally:
        registry._distribution_files.cache_clear()


def test_a_nominal_posture_at_a_joint_limit_is_refused(tmp_path):
    """Straight knees sit on their lower limit: no room for the weight shift."""
    text = TALOS.read_text()
    posture = re.search(r"^joint_positions_rad = .*$", text, re.MULTILINE).group(0)
    path = _talos_copy(tmp_path, (posture, "joint_positions_rad = {}"))
    with pytest.raises(SpecError, match=r"joint leg_left_4_joint at 0.0000 rad is within 0.05"):
        load_robot_spec(str(path))


def test_talos_is_measured_on_its_model():
    spec = load_robot_spec("talos")
    assert spec.mass_kg == pytest.approx(90.27, abs=0.01)  # legs, torso, arms and head
    assert spec.has_ankle_torque  # all 12 leg joints have motors: measured, not named
    assert spec.hip_width_m == pytest.approx(0.17, abs=1e-6)
    assert 0.8 < spec.com_height_m < 0.95 and len(spec.actuated_joints) == 12
    assert body_weight_n("talos") == pytest.approx(spec.mass_kg * 9.81)


def test_a_robot_from_a_spec_file_outside_the_repository_stands_and_walks(tmp_path):
    path = str(_talos_copy(tmp_path))
    models = load_robot(path)
    assert models.spec.name == "my-talos" and models.mj_model.nmesh > 10  # drawn with meshes
    stand = scenario_metrics(run_scenario(scenario_config("stand", robot=path, duration_s=2.0)))
    assert not stand["fell"] and stand["max_dcm_error_m"] < 0.005
    walk = scenario_metrics(run_scenario(scenario_config("walk", robot=path, duration_s=5.0)))
    assert not walk["fell"], walk["fall_reason"]
    assert walk["steps_taken"] >= 6 and walk["max_dcm_error_m"] < 0.03
    assert walk["qp_failures"] == 0


def test_talos_recovers_from_the_papers_push_only_with_step_adjustment():
    """10 % of Talos's weight (89 N) for 0.3 s to the side in step 7, as in walk-push."""
    on = scenario_metrics(run_scenario(scenario_config("walk-push", robot="talos", duration_s=8.0)))
    assert on["push_force_n"] == pytest.approx(0.1 * body_weight_n("talos"))
    assert not on["fell"], on["fall_reason"]
    assert on["dcm_error_two_steps_after_push_m"] < 0.02
    off = scenario_metrics(
        run_scenario(
            scenario_config("walk-push", robot="talos", step_adjustment=False, duration_s=8.0)
        )
    )
    assert off["fell"]


def test_the_learn_tab_says_what_differs_about_each_robot():
    from dcm_stepping.demo.web.teaching import load_topic

    text = load_topic("robots")
    assert (
        "| **talos** (Talos legs (example-robot-data)) | flat, 0.20 x 0.13 m | ankle torque" in text
    )
    assert "| **passive** (passive ankles (Athena role)) | flat, 0.20 x 0.10 m | no ankle" in text
    assert "| 55.0 kg | 0.767 m | 3.43 rad/s |" in text


def test_a_point_foot_in_stance_transmits_no_moment_and_does_not_accelerate():
    """Rank 0 for Bolt standing: Eq. 11 on the contact point's linear rows, zero moment."""
    from dcm_stepping.controllers.hid.physics import stance_contact
    from dcm_stepping.controllers.hid.references import TaskGains
    from dcm_stepping.controllers.walking import WalkingController

    models = load_robot("bolt")
    assert models.spec.point_feet and not models.spec.has_ankle_torque
    controller = WalkingController(models.pin_model, models.spec)
    q = models.nominal_q_pin()
    v = np.zeros(models.nv)
    controller.reset(q, v)
    output = controller.compute(0.0, q, v)
    assert output.hid.solved
    np.testing.assert_allclose(output.hid.contact_wrenches[:, 3:], 0.0, atol=1e-9)
    weight = models.spec.mass_kg * 9.81
    assert np.sum(output.hid.contact_wrenches[:, 2]) == pytest.approx(weight, rel=1e-3)
    model, terms = controller.model, controller.model.compute(q, v)
    refs = type("Refs", (), {"stance_sides": ("left", "right")})()
    task = stance_contact(model, terms, refs, TaskGains())
    for k, side in enumerate(("left", "right")):
        rows = task.A[6 * k : 6 * k + 6]
        np.testing.assert_array_equal(rows[:3, : model.nv], terms.feet[side].jacobian[:3])
        moment_columns = np.arange(
            model.wrench_slice(side).start + 3, model.wrench_slice(side).stop
        )
        np.testing.assert_array_equal(rows[3:][:, moment_columns], np.eye(3))


def test_bolt_steps_in_place_with_step_adjustment_and_falls_without():
    """Point feet: the landing point is Bolt's only means of balance (Eq. 6-8)."""
    on = scenario_metrics(
        run_scenario(
            scenario_config("step-in-place", robot="bolt", step_adjustment=True, duration_s=6.0)
        )
    )
    assert not on["fell"], on["fall_reason"]
    assert on["steps_taken"] >= 20 and on["max_dcm_error_m"] < 0.1 and on["qp_failures"] == 0
    off = scenario_metrics(
        run_scenario(
            scenario_config("step-in-place", robot="bolt", step_adjustment=False, duration_s=6.0)
        )
    )
    assert off["fell"] and off["time_to_fall_s"] < 3.0


def test_the_web_loop_switches_to_talos_with_its_own_gait_and_weight():
    from dcm_stepping.demo.sim import commands as cmd
    from dcm_stepping.demo.sim.thread import SimThread

    thread = SimThread("active", preset="walk")
    thread.start()
    try:
        assert thread.submit(cmd.SetPaused(True)).accepted
        assert thread.submit(cmd.SwitchRobot("talos")).accepted
        deadline = time.monotonic() + 30.0
        while thread.latest().robot != "talos" and time.monotonic() < deadline:
            time.sleep(0.05)
        s = thread.latest()
        assert s.robot == "talos" and s.robot_title == "Talos legs (example-robot-data)"
        assert s.parameters.step_width_m == pytest.approx(0.18)  # Talos's spec, not active's
        assert s.hierarchy.name == "dcm-first"
    finally:
        thread.stop()


@pytest.mark.parametrize("in_qp", [True, False])
def test_a_joint_moving_into_its_limit_is_braked_in_rank_0(tmp_path, in_qp):
    """Talos's knee 0.05 rad above its lower limit (0), closing at 3 rad/s: with the limits in
    the QP its acceleration is at least Kp (0 - 0.05) - Kd (-3) = 100 rad/s^2 (velocity-damped
    bound); without, nothing asks for it and the controller lets it close."""
    from dcm_stepping.controllers.hid.joint_limits import JOINT_LIMIT_KD, JOINT_LIMIT_KP
    from dcm_stepping.controllers.walking import WalkingController

    path = _talos_copy(
        tmp_path,
        ('name = "my-talos"', f'name = "my-talos"\njoint_limits_in_qp = {str(in_qp).lower()}'),
    )
    models = load_robot(str(path))
    assert models.spec.joint_limits_in_qp is in_qp
    controller = WalkingController(models.pin_model, models.spec)
    q, v = models.nominal_q_pin(), np.zeros(models.nv)
    controller.reset(q, v)
    knee = models.spec.joints.index("leg_left_4_joint")
    q[7 + knee], v[6 + knee] = 0.05, -3.0
    output = controller.compute(0.0, q, v)
    assert output.hid.solved
    bound = JOINT_LIMIT_KP * (0.0 - 0.05) - JOINT_LIMIT_KD * (-3.0)
    assert bound == pytest.approx(100.0)
    if in_qp:
        assert output.hid.qdd[6 + knee] >= bound - 1e-6
    else:
        assert output.hid.qdd[6 + knee] < 0.5 * bound
