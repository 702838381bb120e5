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
    horizontal = refs.omega**2 * (terms.p_com_world[:2] - refs.cop_desired_world)  # MARK com
    z, v_z = terms.p_com_world[2], terms.v_com_world[2]
    vertical = gains.com_height_kp * (refs.com_height_m - z) - gains.com_height_kd * v_z
    return np.array([horizontal[0], horizontal[1], vertical])


def end_of_step_dcm(problem, sigma):
    rel = problem.dcm_measured_world - problem.stance_world
    decay = math.exp(-problem.omega * problem.time_in_step_s)  # MARK timing
    return rel * decay * sigma + problem.stance_world


def solve_level(level, above, settings):
    from dcm_stepping.controllers.qp.active_set import primal_active_set
    from dcm_stepping.controllers.qp.strict_priority import AboveLevel, LevelStep, null_space_basis

    A, b, w, C, lower, upper, slack_weight = level.stacked
    x, Z = above.x, above.Z
    r, m_in = Z.shape[1], C.shape[0]
    AZ = A @ Z
    H = AZ.T @ np.diag(w) @ AZ + settings.regularization * np.eye(r)
    g = -AZ.T @ (w * (b - A @ x))
    G = np.vstack([above.C_held @ Z, C @ Z])
    lower_z = np.concatenate([above.held_lower - above.C_held @ x, lower - C @ x])
    upper_z = np.concatenate([above.held_upper - above.C_held @ x, upper - C @ x])
    if r:
        found = primal_active_set(
            H, g, slack_weight, G, lower_z, upper_z, np.ones(m_in), decrease_tol=1e-13
        )
    else:
        own = slice(G.shape[0] - m_in, None)
        found = (np.clip(0.0, lower_z[own], upper_z[own]), None, 0)
    if found is None:
        return LevelStep(above, np.zeros(r + m_in), 0, False, 0)
    w_found, _, iterations = found
    x_below = x + Z @ w_found[:r]
    norms = np.linalg.norm(A, axis=1)
    moving = norms > 0.0
    Z_null, rank = null_space_basis(AZ[moving] / norms[moving, None], settings.rank_tol)
    C_held = np.vstack([above.C_held, C])
    v = C_held @ x_below
    held_lower = np.minimum(np.concatenate([above.held_lower, lower - settings.hold_tol]), v)
    held_upper = np.maximum(np.concatenate([above.held_upper, upper + settings.hold_tol]), v)
    Z_below = Z @ Z_null  # MARK cascade
    below = AboveLevel(x_below, Z_below, C_held, held_lower, held_upper)
    return LevelStep(below, w_found, rank, True, iterations)
