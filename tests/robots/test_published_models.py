"""Models as published: small URDFs written for the tests (`small_biped`) with the problems of
published humanoids, each loading with a warning or stopping with a message that names the spec
file, the field and the fix; the model check (MuJoCo vs Pinocchio) on every built-in robot."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from small_biped import write_small_biped

from dcm_stepping.demo.cli.main import main
from dcm_stepping.robots import spec_table
from dcm_stepping.robots.model import build_models, check_robot_models, load_robot
from dcm_stepping.robots.model_check import FLOOR_TOLERANCE_M, POSITION_TOLERANCE_M
from dcm_stepping.robots.registry import available_robots
from dcm_stepping.robots.spec_table import SpecError, SpecWarning

MODEL = ('base_body = "base_link"', 'base_body = "base_link"\n{}')


def _model_field(line: str) -> tuple[str, str]:
    return (MODEL[0], MODEL[1].format(line))


@pytest.mark.parametrize("name", available_robots())
def test_the_model_check_passes_on_every_built_in_robot(name):
    check = check_robot_models(build_models(name))
    assert not check.problems, check.report()
    quantities = {item.quantity for item in check.items}
    assert {"mass", "CoM at the nominal posture", "left sole position", "joints with motors"} <= (
        quantities
    )
    assert {"left foot on the floor", "hip height < usable leg", "left foot at +y"} <= quantities


def test_robots_check_prints_the_numbers_compared(capsys):
    assert main(["robots", "--check", "talos"]) == 0
    out = capsys.readouterr().out
    assert "MuJoCo 90.27" in out and "left sole position" in out and "passed" in out


def test_the_small_biped_loads_and_measures_its_ankle_height(tmp_path):
    models = load_robot(str(write_small_biped(tmp_path)))
    assert models.spec.has_ankle_torque
    # ankle_height_m left out: the ankle axes 0.04 + 0.02 m above the sole (plate and sole link)
    assert models.spec.foot("left").ankle_height_m == pytest.approx(0.06, abs=1e-9)
    # shoulder and finger locked; the mimic coupling between them removed without a word
    assert "finger" not in models.spec.joints and models.mj_model.neq == 0


def test_a_site_on_a_jointless_body_below_another_is_placed_as_mujoco_places_it(tmp_path):
    """Pinocchio's MJCF reader misplaces it (the issue saw 5.5 cm); the loader corrects it."""
    # a site on the sole link, itself on a fixed joint below the fixed foot plate
    extra = 'body = "left_sole"\nsole_frame = "left_tip"\nsole_offset_m = [0.05, 0.0, 0.0]'
    path = write_small_biped(
        tmp_path, replace=('body = "left_foot"\nsole_frame = "left_sole"', extra)
    )
    models = load_robot(str(path))  # the model check passes: both place left_tip alike
    raw = pin.buildModelFromMJCF(str(models.spec.robot_xml))
    data_raw, data = raw.createData(), models.pin_model.createData()
    q = models.nominal_q_pin()
    pin.framesForwardKinematics(raw, data_raw, q)
    pin.framesForwardKinematics(models.pin_model, data, q)
    frame = models.pin_model.getFrameId("left_tip")
    mj_data = mujoco.MjData(models.mj_model)
    mj_data.qpos[:] = models.mj_model.key_qpos[0]
    mujoco.mj_forward(models.mj_model, mj_data)
    site = mujoco.mj_name2id(models.mj_model, mujoco.mjtObj.mjOBJ_SITE, "left_tip")
    error = np.abs(data.oMf[frame].translation - mj_data.site_xpos[site]).max()
    raw_error = np.abs(
        data_raw.oMf[raw.getFrameId("left_tip")].translation - mj_data.site_xpos[site]
    )
    assert error < POSITION_TOLERANCE_M and raw_error.max() > 0.01


def test_a_link_with_mass_and_zero_inertia_is_fixed_with_a_warning(tmp_path):
    path = write_small_biped(tmp_path, zero_inertia_link="left_shank")
    with pytest.warns(SpecWarning, match=r"\[model\] urdf: link 'left_shank' has mass 1 kg"):
        models = load_robot(str(path))
    body = mujoco.mj_name2id(models.mj_model, mujoco.mjtObj.mjOBJ_BODY, "left_shank")
    assert np.all(models.mj_model.body_inertia[body] > 1e-4)


def test_a_collada_mesh_is_refused_with_the_field_converted_or_left_out(tmp_path):
    with pytest.raises(SpecError, match=r'robot.toml \[model\] visual_meshes: .*"convert"'):
        load_robot(str(write_small_biped(tmp_path / "a", dae_mesh=True)))
    for mode, meshes in (("convert", 1), ("none", 0)):
        path = write_small_biped(
            tmp_path / mode, dae_mesh=True, replace=_model_field(f'visual_meshes = "{mode}"')
        )
        assert load_robot(str(path)).mj_model.nmesh == meshes


def test_a_mimic_joint_left_free_is_uncoupled_with_a_warning(tmp_path):
    path = write_small_biped(tmp_path, locked='["shoulder"]')
    with pytest.warns(SpecWarning, match=r"couples finger to shoulder.*lock them"):
        models = load_robot(str(path))
    assert models.mj_model.neq == 0 and "finger" in models.spec.passive_joints


def test_a_locked_joint_is_held_at_the_spec_position(tmp_path):
    at_zero = load_robot(str(write_small_biped(tmp_path / "zero")))
    locked = "{shoulder = 1.2, finger = 0.0}"
    turned = load_robot(str(write_small_biped(tmp_path / "turned", locked=locked)))
    for models, angle in ((at_zero, 0.0), (turned, 1.2)):
        finger = models.pin_model.getFrameId("finger", pin.BODY)
        data = models.pin_model.createData()
        pin.framesForwardKinematics(models.pin_model, data, pin.neutral(models.pin_model))
        arm = (
            data.oMf[finger].translation - data.oMf[models.pin_model.getFrameId("arm")].translation
        )
        # the finger hangs 0.2 m below the shoulder, turned about y by the locked angle
        np.testing.assert_allclose(
            arm, 0.2 * np.array([-np.sin(angle), 0, -np.cos(angle)]), atol=1e-6
        )


def test_a_robot_facing_minus_x_is_refused_or_turned(tmp_path):
    hint = r"robot.toml \[feet.left\].*toes point along -x: forward_axis = \"-x\""
    with pytest.raises(SpecError, match=hint):
        load_robot(str(write_small_biped(tmp_path / "a", facing_minus_x=True)))
    path = write_small_biped(
        tmp_path / "b", facing_minus_x=True, replace=_model_field('forward_axis = "-x"')
    )
    models = load_robot(str(path))
    data = models.pin_model.createData()
    pin.framesForwardKinematics(models.pin_model, data, models.nominal_q_pin())
    left = data.oMf[models.sole_frame_id("left")]
    assert left.translation[1] > 0.05 and left.rotation[0, 0] > 0.99  # at +y, toes along +x


def test_a_leg_joint_left_out_of_motors_warns_that_the_ankles_are_passive(tmp_path):
    motors = tuple(f"{s}_{j}" for s in ("left", "right") for j in ("hip_roll", "hip_pitch", "knee"))
    path = write_small_biped(tmp_path, motors=(*motors, "right_ankle_pitch", "right_ankle_roll"))
    with pytest.warns(SpecWarning, match=r"\[motors\]: the left leg's joint\(s\) left_ankle_pitch"):
        models = load_robot(str(path))
    assert not models.spec.has_ankle_torque


def test_a_foot_body_that_is_not_a_parent_of_its_sole_link_is_refused(tmp_path):
    path = write_small_biped(tmp_path, replace=('body = "left_foot"', 'body = "right_foot"'))
    with pytest.raises(SpecError, match=r"\[feet.left\] body: 'right_foot' is not the sole link"):
        load_robot(str(path))


def test_a_sole_rectangle_with_its_own_centre(tmp_path):
    center = ("half_width_m = 0.04", "half_width_m = 0.04\nrectangle_center_m = [0.03, 0.0]")
    models = load_robot(str(write_small_biped(tmp_path, replace=center)))
    foot = models.spec.foot("left")
    assert foot.sole_frame == "left_sole_center" and foot.rectangle_center_m == (0.03, 0.0)
    data = models.pin_model.createData()
    pin.framesForwardKinematics(models.pin_model, data, models.nominal_q_pin())
    centre = data.oMf[models.sole_frame_id("left")].translation
    sole = data.oMf[models.pin_model.getFrameId("left_sole")].translation
    np.testing.assert_allclose(centre - sole, [0.03, 0.0, 0.0], atol=1e-9)
    # the contact spheres sit around the centre: toe 0.11 m, heel 0.05 m from the sole link
    spheres = [
        g for g in range(models.mj_model.ngeom) if "left_contact" in (models.mj_model.geom(g).name)
    ]
    xs = sorted({round(float(models.mj_model.geom_pos[g][0]), 6) for g in spheres})
    assert xs == [-0.05, 0.11]


def test_a_hip_too_high_for_the_reach_names_max_leg_extension(tmp_path):
    straight = ("left_knee = 0.6", "left_knee = 0.3")
    path = write_small_biped(tmp_path, replace=straight)
    text = path.read_text().replace("right_knee = 0.6", "right_knee = 0.3")
    text = text.replace("= -0.3", "= -0.15")
    path.write_text(text)
    with pytest.raises(SpecError, match=r"\[reach\] max_leg_extension.*raise \[reach\]"):
        load_robot(str(path))


def test_a_foot_in_the_floor_stops_the_load(tmp_path):
    path = write_small_biped(tmp_path)
    text = path.read_text().replace(
        "[posture.joint_positions_rad]\n",
        "[posture]\nbase_height_m = 0.6\n[posture.joint_positions_rad]\n",
    )
    path.write_text(text)
    with pytest.raises(SpecError, match=r"foot on the floor.*base_height_m"):
        load_robot(str(path))
    assert FLOOR_TOLERANCE_M < 0.01


def test_a_renamed_field_names_the_new_one(tmp_path, monkeypatch):
    monkeypatch.setitem(spec_table.RENAMED_FIELDS, "foot_center_m", "rectangle_center_m")
    path = write_small_biped(tmp_path, replace=("half_width_m = 0.04", "foot_center_m = [0, 0]"))
    with pytest.raises(SpecError, match="'foot_center_m' is now 'rectangle_center_m'"):
        load_robot(str(path))


def test_a_base_body_below_the_root_link_names_the_root(tmp_path):
    path = write_small_biped(tmp_path, replace=MODEL[0:1] + ('base_body = "arm"',))
    with pytest.raises(SpecError, match=r"\[model\] base_body: 'arm' .* base_body = 'base_link'"):
        load_robot(str(path))
