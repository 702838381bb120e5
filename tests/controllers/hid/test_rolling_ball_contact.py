"""A point foot rolls on its ball: the contact terms of controllers.hid.whole_body."""

import numpy as np
import pinocchio as pin

from dcm_stepping.controllers.hid.whole_body import E_Z, WholeBodyModel
from dcm_stepping.robots.model import load_robot


def _bolt():
    models = load_robot("bolt")
    return WholeBodyModel(models.pin_model, models.spec)


def _rolling_velocity(model, side, q, v):
    """v_center - r w x e_z of the ball on `side`, from Pinocchio directly."""
    data = model.model.createData()
    pin.forwardKinematics(model.model, data, q, v)
    frame_id = model.sole_frame_ids[side]
    placement = pin.updateFramePlacement(model.model, data, frame_id)
    twist = pin.getFrameVelocity(model.model, data, frame_id, pin.LOCAL_WORLD_ALIGNED).vector
    r = model.ball_radius_m[side]
    to_center = placement.rotation @ (r * E_Z)
    v_center = twist[:3] + np.cross(twist[3:], to_center)
    return v_center - r * np.cross(twist[3:], E_Z), placement.translation + to_center


def test_the_contact_point_jacobian_and_drift_are_those_of_the_rolling_ball():
    model = _bolt()
    rng = np.random.default_rng(0)
    q0 = model.nominal_q()
    for _ in range(5):
        q = pin.integrate(model.model, q0, rng.normal(0.0, 0.2, model.nv))
        v = rng.normal(0.0, 1.0, model.nv)
        terms = model.compute(q, v)
        for side in ("left", "right"):
            foot = terms.feet[side]
            rolling, center = _rolling_velocity(model, side, q, v)
            r = model.ball_radius_m[side]
            assert r == 0.016
            np.testing.assert_allclose(foot.p_sole_world, center - r * E_Z, atol=1e-12)
            np.testing.assert_allclose(foot.jacobian[:3] @ v, rolling, atol=1e-10)
            np.testing.assert_allclose(foot.twist_sole_world[:3], rolling, atol=1e-10)
            # the drift: d/dt of the rolling velocity at q'' = 0, by central differences
            dt = 1e-6
            ahead, _ = _rolling_velocity(model, side, pin.integrate(model.model, q, v * dt), v)
            behind, _ = _rolling_velocity(model, side, pin.integrate(model.model, q, -v * dt), v)
            np.testing.assert_allclose(foot.drift[:3], (ahead - behind) / (2 * dt), atol=1e-5)
