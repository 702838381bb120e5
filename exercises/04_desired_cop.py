"""Exercise 4: DCM tracking, the desired CoP. Eq. 12 and 13 of the paper.

Task: write ``desired_cop``. Ask the DCM error to decay at rate K_xi,

    xi' - xi_d' = -K_xi (xi - xi_d)                               (Eq. 12)

and replace xi' by w0 (xi - u) (Eq. 2): the CoP that realises it is

    u_des = xi + (K_xi (xi - xi_d) - xi_d') / w0                  (Eq. 13)

Arguments (world frame, horizontal):
    dcm_world                   xi, the measured DCM, m, shape (2,)
    dcm_desired_world           xi_d, the planned DCM, m, shape (2,)
    dcm_desired_velocity_world  xi_d', m/s, shape (2,)
    omega                       w0, 1/s
    gain_per_s                  K_xi, 1/s: a float, or a per-axis array of shape (2,)
Returns:
    u_des, world frame, m, shape (2,) (before the project projects it onto the sole)

Check by hand: xi = (0.1, 0.05), xi_d = (0.08, 0.06) m, xi_d' = (0.2, -0.1) m/s, omega = 3.5,
K_xi = 3.0: u_des = (0.1 + (0.06 - 0.2) / 3.5, 0.05 + (-0.03 + 0.1) / 3.5) = (0.06, 0.07) m.

The robot calls it every tick (controllers/planning/dcm_control.py, dcm_control).
"""

import numpy as np


def desired_cop(
    dcm_world, dcm_desired_world, dcm_desired_velocity_world, omega, gain_per_s
) -> np.ndarray:
    raise NotImplementedError("exercise 4: the CoP that makes the DCM error decay (Eq. 13)")
