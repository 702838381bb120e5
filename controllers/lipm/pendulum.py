"""The linear inverted pendulum model (LIPM) and its divergent component of motion (DCM).

Eq. 1 to 3 of Khadiv et al. 2016 (Sec. II), in closed form:

    Eq. 1   x'' = w0^2 (x - u),               w0 = sqrt(g / z0)
    Eq. 2   x'  = w0 (xi - x),  xi' = w0 (xi - u),   xi = x + x' / w0
    Eq. 3   xi(t) = (xi0 - u) e^(w0 t) + u     (CoP u constant)

Horizontal quantities are 2-vectors (x forward, y left) in the world frame, in metres;
``omega`` is w0 in 1/s. With a constant CoP, the CoM relative to the CoP is
``(x0 - u) e^(-w0 t) + (xi0 - u) sinh(w0 t)``: the CoM converges to the DCM, the DCM
diverges from the CoP. :func:`propagate` uses that exact solution, so a simulator built on it
has no discretisation error as long as the CoP is held during a time step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

STANDARD_GRAVITY_MPS2 = 9.81


def as_vector2(value, name: str) -> np.ndarray:
    """Return ``value`` as a finite float array of shape (2,), or raise a ValueError naming it."""
    vec = np.asarray(value, dtype=float)
    if vec.shape != (2,):
        raise ValueError(f"{name} must be a horizontal 2-vector (x, y) in m, got shape {vec.shape}")
    if not (math.isfinite(vec[0]) and math.isfinite(vec[1])):
        raise ValueError(f"{name} must be finite, got {vec}")
    return vec


def check_omega(omega: float) -> float:
    """Return ``omega`` as a float, or raise if it is not a finite number > 0 (in 1/s)."""
    omega = float(omega)
    if not (math.isfinite(omega) and omega > 0.0):
        raise ValueError(f"omega (LIPM natural frequency) must be > 0 1/s, got {omega}")
    return omega


def natural_frequency(com_height_m: float, gravity_mps2: float = STANDARD_GRAVITY_MPS2) -> float:
    """Natural frequency w0 = sqrt(g / z0) of the LIPM, in 1/s. Implements Eq. 1."""
    if not (math.isfinite(com_height_m) and com_height_m > 0.0):
        raise ValueError(f"com_height_m must be > 0 m, got {com_height_m}")
    if not (math.isfinite(gravity_mps2) and gravity_mps2 > 0.0):
        raise ValueError(f"gravity_mps2 must be > 0 m/s^2, got {gravity_mps2}")
    return math.sqrt(gravity_mps2 / com_height_m)


def dcm_from_com(p_com, v_com, omega: float) -> np.ndarray:
    """DCM xi = x + x' / w0 from CoM position and velocity. Implements the definition in Eq. 2."""
    omega = check_omega(omega)
    return np.asarray(p_com, dtype=float) + np.asarray(v_com, dtype=float) / omega


def com_velocity_from_dcm(p_com, dcm, omega: float) -> np.ndarray:
    """CoM velocity x' = w0 (xi - x). Implements the first line of Eq. 2."""
    omega = check_omega(omega)
    return omega * (np.asarray(dcm, dtype=float) - np.asarray(p_com, dtype=float))


def dcm_velocity(dcm, cop, omega: float) -> np.ndarray:
    """DCM velocity xi' = w0 (xi - u). Implements the second line of Eq. 2."""
    omega = check_omega(omega)
    return omega * (np.asarray(dcm, dtype=float) - np.asarray(cop, dtype=float))


def com_acceleration(p_com, cop, omega: float) -> np.ndarray:
    """CoM acceleration x'' = w0^2 (x - u). Implements Eq. 1."""
    omega = check_omega(omega)
    return omega**2 * (np.asarray(p_com, dtype=float) - np.asarray(cop, dtype=float))


def dcm_at(xi0, cop, omega: float, t_s):
    """DCM after ``t_s`` seconds under a constant CoP: (xi0 - u) e^(w0 t) + u. Implements Eq. 3.

    ``t_s`` may be a scalar (result shape (2,)) or an array of times (result shape (k, 2)).
    Negative times run the solution backwards (used by the planner's recursion, Eq. 4-5).
    """
    omega = check_omega(omega)
    xi0 = np.asarray(xi0, dtype=float)
    cop = np.asarray(cop, dtype=float)
    growth = np.exp(omega * np.asarray(t_s, dtype=float))[..., None]
    return (xi0 - cop) * growth + cop


@dataclass(frozen=True, eq=False)
class LipmState:
    """CoM position, CoM velocity and DCM of the LIPM (world frame, m and m/s)."""

    com_world: np.ndarray
    com_velocity_world: np.ndarray
    dcm_world: np.ndarray


def propagate(p_com, dcm, cop, omega: float, t_s: float) -> LipmState:
    """CoM and DCM after ``t_s`` seconds under a constant CoP, exactly. Implements Eq. 2 and 3.

    Closed form of Eq. 2 with u constant: xi(t) - u = (xi0 - u) e^(w0 t) and
    x(t) - u = (x0 - u) e^(-w0 t) + (xi0 - u) sinh(w0 t).
    """
    omega = check_omega(omega)
    if not (math.isfinite(t_s) and t_s >= 0.0):
        raise ValueError(f"t_s must be >= 0 s, got {t_s}")
    cop = np.asarray(cop, dtype=float)
    rel_com = np.asarray(p_com, dtype=float) - cop
    rel_dcm = np.asarray(dcm, dtype=float) - cop
    grow = math.exp(omega * t_s)
    decay = 1.0 / grow
    com = rel_com * decay + rel_dcm * (0.5 * (grow - decay)) + cop
    new_dcm = rel_dcm * grow + cop
    return LipmState(com_world=com, com_velocity_world=omega * (new_dcm - com), dcm_world=new_dcm)
