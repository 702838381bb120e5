"""Eq. 1-3: the LIPM, its DCM, and the exact closed form used by the simulator."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dcm_stepping.controllers.lipm.closed_loop import LipmPush, LipmSimulator
from dcm_stepping.controllers.lipm.pendulum import (
    com_acceleration,
    com_velocity_from_dcm,
    dcm_at,
    dcm_from_com,
    dcm_velocity,
    natural_frequency,
    propagate,
)

OMEGA = natural_frequency(0.9)


def integrate_lipm(x0, v0, cop, t_s, ext_acc=(0.0, 0.0)):
    """Reference: integrate Eq. 1 (plus an external acceleration) numerically."""

    def rhs(_t, s):
        return np.concatenate([s[2:], OMEGA**2 * (s[:2] - cop) + ext_acc])

    sol = solve_ivp(rhs, (0.0, t_s), np.concatenate([x0, v0]), rtol=1e-12, atol=1e-13)
    return sol.y[:2, -1], sol.y[2:, -1]


def test_natural_frequency_is_sqrt_g_over_z0():
    assert natural_frequency(0.9) == pytest.approx(math.sqrt(9.81 / 0.9), abs=1e-15)
    assert natural_frequency(1.0, gravity_mps2=4.0) == pytest.approx(2.0, abs=1e-15)


@pytest.mark.parametrize("bad", [0.0, -0.5, float("nan")])
def test_natural_frequency_rejects_bad_height(bad):
    with pytest.raises(ValueError, match="com_height_m must be > 0"):
        natural_frequency(bad)


def test_dcm_definition_and_eq2_first_line_are_inverse():
    x, v = np.array([0.1, -0.2]), np.array([0.3, 0.05])
    xi = dcm_from_com(x, v, OMEGA)
    np.testing.assert_allclose(xi, x + v / OMEGA, atol=1e-15)
    np.testing.assert_allclose(com_velocity_from_dcm(x, xi, OMEGA), v, atol=1e-15)


def test_dcm_dynamics_follow_from_eq1():
    """xi' = x' + x''/w0 = w0 (xi - u): Eq. 2 second line from Eq. 1."""
    x, v, u = np.array([0.1, -0.2]), np.array([0.3, 0.05]), np.array([0.02, 0.01])
    xi_dot = v + com_acceleration(x, u, OMEGA) / OMEGA
    np.testing.assert_allclose(
        dcm_velocity(dcm_from_com(x, v, OMEGA), u, OMEGA), xi_dot, atol=1e-14
    )


def test_dcm_at_matches_numerical_integration_of_eq1():
    x0, v0, u = np.array([0.0, 0.05]), np.array([0.2, -0.1]), np.array([0.03, 0.1])
    for t in (0.1, 0.37, 0.8):
        x, v = integrate_lipm(x0, v0, u, t)
        xi_ref = dcm_from_com(x, v, OMEGA)
        np.testing.assert_allclose(
            dcm_at(dcm_from_com(x0, v0, OMEGA), u, OMEGA, t), xi_ref, atol=1e-9
        )
        state = propagate(x0, dcm_from_com(x0, v0, OMEGA), u, OMEGA, t)
        np.testing.assert_allclose(state.com_world, x, atol=1e-9)
        np.testing.assert_allclose(state.com_velocity_world, v, atol=1e-9)
        np.testing.assert_allclose(state.dcm_world, xi_ref, atol=1e-9)


def test_dcm_at_vectorised_over_times_and_backwards():
    xi0, u = np.array([0.1, 0.2]), np.array([0.0, 0.1])
    ts = np.array([0.0, 0.2, 0.5])
    out = dcm_at(xi0, u, OMEGA, ts)
    assert out.shape == (3, 2)
    np.testing.assert_allclose(out[0], xi0, atol=1e-15)
    np.testing.assert_allclose(dcm_at(out[2], u, OMEGA, -0.5), xi0, atol=1e-14)


def test_propagate_rejects_negative_time():
    with pytest.raises(ValueError, match=">= 0 s"):
        propagate([0, 0], [0, 0], [0, 0], OMEGA, -0.1)


def test_simulator_push_is_exact_and_gives_the_velocity_change():
    """A 10 % body-weight push over 0.3 s: exact against integration, Delta v = 0.2943 m/s."""
    push = LipmPush.from_force_fraction(0.1, 0.1, 0.3, (0.0, 1.0))
    assert push.delta_velocity_world[1] == pytest.approx(0.2943, abs=1e-12)
    u = np.array([0.0, 0.0])
    sim = LipmSimulator(OMEGA, [0.01, 0.0], [0.0, 0.0], 0.001, (push,))
    for _ in range(400):
        sim.step(u)
    # reference: three phases, integrated numerically
    x, v = integrate_lipm(np.array([0.01, 0.0]), np.zeros(2), u, 0.1)
    x, v = integrate_lipm(x, v, u, 0.3, ext_acc=np.array([0.0, 0.981]))
    np.testing.assert_allclose(sim.com_world, x, atol=1e-9)
    np.testing.assert_allclose(sim.com_velocity_world, v, atol=1e-9)


def test_simulator_impulse_changes_velocity_only():
    sim = LipmSimulator(OMEGA, [0.0, 0.0], [0.0, 0.0], 0.001, (LipmPush(0.0, (0.0, 0.29)),))
    sim.step(sim.com_world)
    ref = propagate([0.0, 0.0], dcm_from_com([0, 0], [0, 0.29], OMEGA), [0, 0], OMEGA, 0.001)
    np.testing.assert_allclose(sim.com_velocity_world, ref.com_velocity_world, atol=1e-15)
    np.testing.assert_allclose(sim.time_s, 0.001)
