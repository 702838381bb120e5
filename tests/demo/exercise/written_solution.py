"""A solution written from the equations (as a student would), not from the project's code.
The tests make one deliberate mistake at a time in a copy of it (MARK lines)."""

import math

import numpy as np


def dcm_from_com(p_com, v_com, omega):
    return np.asarray(p_com) + np.asarray(v_com) / omega  # MARK dcm


def dcm_boundary_values(footprints_world, step_duration_s, omega):
    u = np.asarray(footprints_world, dtype=float)
    decay = math.exp(-omega * step_duration_s)  # MARK plan
    xi = u.copy()
    for k in range(len(u) - 1, 0, -1):
        xi[k - 1] = u[k - 1] + (xi[k] - u[k - 1]) * decay
    return xi


def predict_end_of_step_dcm(dcm_measured_world, cop_world, omega, time_in_step_s, step_duration_s):
    left = max(step_duration_s - time_in_step_s, 0.0)  # MARK predict
    u = np.asarray(cop_world)
    return u + (np.asarray(dcm_measured_world) - u) * math.exp(omega * left)


def footprint_for_boundary(
    predicted_end_dcm_world, next_boundary_dcm_world, omega, step_duration_s
):
    grow = math.exp(omega * step_duration_s)  # MARK footprint
    xi_es, xi_next = np.asarray(predicted_end_dcm_world), np.asarray(next_boundary_dcm_world)
    return (xi_next - grow * xi_es) / (1.0 - grow)


def desired_cop(dcm_world, dcm_desired_world, dcm_desired_velocity_world, omega, gain_per_s):
    xi, xi_d = np.asarray(dcm_world), np.asarray(dcm_desired_world)
    feedback = np.asarray(gain_per_s) * (xi - xi_d)  # MARK cop
    return xi + (feedback - np.asarray(dcm_desired_velocity_world)) / omega


def com_reference_acceleration(terms, refs, gains):
    horizontal = refs.omega_rad_s**2 * (terms.p_com_world[:2] - refs.cop_desired_world)  # MARK com
    z, v_z = terms.p_com_world[2], terms.v_com_world[2]
    vertical = gains.com_height_kp * (refs.com_height_m - z) - gains.com_height_kd * v_z
    return np.array([horizontal[0], horizontal[1], vertical])


def end_of_step_dcm(problem, tau):
    rel = problem.dcm_measured_world - problem.stance_world
    decay = math.exp(-problem.omega_per_s * problem.time_in_step_s)  # MARK timing
    return rel * decay * tau + problem.stance_world
