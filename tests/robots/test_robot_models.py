"""The bipeds (home-made, and Talos from example-robot-data when installed): the scene steps,
MuJoCo and Pinocchio agree to 1e-8, the completed spec matches the model files."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from dcm_stepping.robots.model import load_robot
from dcm_stepping.robots.model_numbers import LEVEL_TOLERANCE_RAD
from dcm_stepping.robots.registry import available_robots
from dcm_stepping.robots.spec import get_robot_spec
from dcm_stepping.robots.state import (
    mujoco_to_pinocchio,
    pinocchio_to_mujoco,
    velocity_map_pinocchio_to_mujoco,
)

ROBOT_NAMES = available_robots()
HOME_MADE = ("active", "passive")


def test_the_robots_of_example_robot_data_are_available():
    """The test extra installs example-robot-data: CI covers Talos."""
    assert "talos" in ROBOT_NAMES and "bolt" in ROBOT_NAMES


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_scene_steps_one_second_at_zero_torque(name):
    model = mujoco.MjModel.from_xml_path(str(get_robot_spec(name).scene_xml))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    assert model.opt.timestep == pytest.approx(0.001)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for _ in range(1000):
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]


def _random_state(models, rng):
    """A random Pinocchio state: base pose and twist, joints inside their limits."""
    pm = models.pin_model
    q = pin.randomConfiguration(
        pm, pm.lowerPositionLimit.clip(-2, 2), pm.upperPositionLimit.clip(-2, 2)
    )
    q[0:3] = rng.uniform(-1, 1, 3)
    v = rng.uniform(-2, 2, pm.nv)
    return q, v


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_mujoco_and_pinocchio_agree_at_random_states(name):
    models = load_robot(name)
    mj_model, pm = models.mj_model, models.pin_model
    mj_data, pd = mujoco.MjData(mj_model), pm.createData()
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(20):
        q, v = _random_state(models, rng)
        qpos, qvel = pinocchio_to_mujoco(q, v)
        q_back, v_back = mujoco_to_pinocchio(qpos, qvel)
        np.testing.assert_allclose(q_back, q, rtol=0, atol=1e-14)
        np.testing.assert_allclose(v_back, v, rtol=0, atol=1e-13)

        mj_data.qpos[:], mj_data.qvel[:] = qpos, qvel
        mujoco.mj_forward(mj_model, mj_data)
        t = velocity_map_pinocchio_to_mujoco(q)

        mass_mj = np.zeros((mj_model.nv, mj_model.nv))
        mujoco.mj_fullM(mj_model, mj_data, mass_mj)
        mass_pin = pin.crba(pm, pd, q)
        mass_pin = np.triu(mass_pin) + np.triu(mass_pin, 1).T
        expected_mass = t.T @ mass_mj @ t

        # qacc_mj = T a_pin + dT/dt v_pin, with dT/dt v_pin = [R (w x v_local); 0]
        t_dot_v = np.zeros(pm.nv)
        t_dot_v[0:3] = t[0:3, 0:3] @ np.cross(v[3:6], v[0:3])
        # qfrc_bias, like nonLinearEffects, holds no joint damping (MuJoCo keeps it in qfrc_passive)
        expected_nle = t.T @ (mj_data.qfrc_bias + mass_mj @ t_dot_v)
        nle_pin = pin.nonLinearEffects(pm, pd, q, v)

        pin.computeJointJacobians(pm, pd, q)
        pin.updateFramePlacements(pm, pd)
        errors = [
            _relative_error(mass_pin, expected_mass),
            _relative_error(nle_pin, expected_nle),
        ]
        for side in ("left", "right"):
            frame = models.spec.foot(side).sole_frame
            frame_id = pm.getFrameId(frame)
            jac_pos, jac_rot = np.zeros((3, pm.nv)), np.zeros((3, pm.nv))
            site_id = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, frame)
            if site_id >= 0:  # an MJCF site
                p_mj, r_mj = mj_data.site_xpos[site_id], mj_data.site_xmat[site_id]
                mujoco.mj_jacSite(mj_model, mj_data, jac_pos, jac_rot, site_id)
            else:  # a URDF link: a body of the generated MJCF
                body_id = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, frame)
                p_mj, r_mj = mj_data.xpos[body_id], mj_data.xmat[body_id]
                mujoco.mj_jacBody(mj_model, mj_data, jac_pos, jac_rot, body_id)
            errors.append(_relative_error(pd.oMf[frame_id].translation, p_mj))
            errors.append(_relative_error(pd.oMf[frame_id].rotation, r_mj.reshape(3, 3)))
            jac_pin = pin.getFrameJacobian(pm, pd, frame_id, pin.LOCAL_WORLD_ALIGNED)
            errors.append(_relative_error(jac_pin, np.vstack([jac_pos, jac_rot]) @ t))
        com_pin = pin.centerOfMass(pm, pd, q)
        jac_com_pin = pin.jacobianCenterOfMass(pm, pd, q)
        jac_com_mj = np.zeros((3, pm.nv))
        mujoco.mj_jacSubtreeCom(mj_model, mj_data, jac_com_mj, 1)
        errors.append(_relative_error(com_pin, mj_data.subtree_com[1]))
        errors.append(_relative_error(jac_com_pin, jac_com_mj @ t))
        worst = max(worst, *errors)
    print(f"{name}: worst relative disagreement {worst:.2e}")
    assert worst < 1e-8


def _relative_error(actual, expected):
    return float(np.max(np.abs(actual - expected)) / max(1.0, np.max(np.abs(expected))))


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_spec_matches_model_files(name):
    models = load_robot(name)
    spec, mj_model, pm = models.spec, models.mj_model, models.pin_model
    assert sum(pm.inertias[i].mass for i in range(pm.njoints)) == pytest.approx(spec.mass_kg)
    assert float(np.sum(mj_model.body_mass)) == pytest.approx(spec.mass_kg)
    # torque limits: the motors' control ranges are the spec's limits
    ctrl_limits = mj_model.actuator_ctrlrange[models.actuator_of_joint]
    np.testing.assert_allclose(ctrl_limits[:, 1], spec.torque_limits_nm)
    np.testing.assert_allclose(ctrl_limits[:, 0], -np.asarray(spec.torque_limits_nm))
    # joint limits agree between the two models
    np.testing.assert_allclose(pm.lowerPositionLimit[7:], mj_model.jnt_range[1:, 0])
    np.testing.assert_allclose(pm.upperPositionLimit[7:], mj_model.jnt_range[1:, 1])
    # damping of the unactuated joints is what the spec tells the controller, nothing hidden
    np.testing.assert_allclose(
        mj_model.dof_damping[models.v_index_passive], spec.passive_joint_damping_nms
    )
    mask = np.ones(mj_model.nv, bool)
    mask[models.v_index_passive] = False
    assert np.all(mj_model.dof_damping[mask] == 0) and np.all(mj_model.dof_armature == 0)
    assert np.all(mj_model.jnt_stiffness == 0)
    # nominal posture: the keyframe, CoM height, soles flat on the floor
    q = models.nominal_q_pin()
    np.testing.assert_allclose(
        mj_model.key_qpos[0], pinocchio_to_mujoco(q, np.zeros(pm.nv))[0], atol=1e-6
    )
    pd = pm.createData()
    com = pin.centerOfMass(pm, pd, q)
    assert com[2] == pytest.approx(spec.com_height_m, abs=1e-4)
    # the CoM above the support: the middle of the feet, within the sole's half length (a
    # point foot: within 1 cm)
    pin.framesForwardKinematics(pm, pd, q)
    feet_x = np.mean([pd.oMf[models.sole_frame_id(s)].translation[0] for s in ("left", "right")])
    reach_x = max(spec.feet[0].half_length_m, 0.01)
    assert abs(com[0] - feet_x) < reach_x and abs(com[1]) < 0.25 * spec.hip_width_m
    if name in HOME_MADE:  # built so: the CoM right above the ankles
        assert abs(com[0]) < 1e-3 and abs(com[1]) < 1e-9
    pin.framesForwardKinematics(pm, pd, q)
    for side in ("left", "right"):
        sole = pd.oMf[models.sole_frame_id(side)]
        assert abs(sole.translation[2]) < 1e-6
        tilt = np.arccos(np.clip(sole.rotation[2, 2], -1, 1))
        if spec.foot(side).contact == "flat":  # a point foot may sit at any angle
            assert tilt <= (1e-9 if name in HOME_MADE else LEVEL_TOLERANCE_RAD)


def test_passive_robot_has_no_ankle_actuator():
    models = load_robot("passive")
    actuated_joints = {
        mujoco.mj_id2name(models.mj_model, mujoco.mjtObj.mjOBJ_JOINT, j)
        for j in models.mj_model.actuator_trnid[:, 0]
    }
    assert not any("ankle" in j for j in actuated_joints)
    assert len(actuated_joints) == 8
    assert set(models.spec.passive_joints) == {
        f"{s}_ankle_{a}" for s in ("left", "right") for a in ("pitch", "roll")
    }
    assert not models.spec.has_ankle_torque and get_robot_spec("active").has_ankle_torque


def test_unknown_robot_lists_the_known_ones():
    with pytest.raises(ValueError, match="known robots: active, bolt, passive, talos"):
        load_robot("atlas")
