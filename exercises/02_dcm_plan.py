"""Exercise 2: the DCM plan's boundary values from the footprints. Eq. 4 and 5 of the paper.

Task: write ``dcm_boundary_values``. With the CoP held on footprint u_k during step k, the DCM
runs as Eq. 3, xi(t) = (xi_{0,k} - u_k) e^(w0 t) + u_k. The plan previews n steps (footprints
u_0 .. u_n, u_0 the current stance foot) and asks the DCM to end on the last one. Run Eq. 3
backwards over one step of duration T, from the end of the preview to its start:

    xi_{0,n}   = u_n                                              (the DCM ends on u_n)
    xi_{0,n-1} = (u_n - u_{n-1}) e^(-w0 T) + u_{n-1}              (Eq. 4)
    xi_{0,k-1} = (xi_{0,k} - u_{k-1}) e^(-w0 T) + u_{k-1}         (Eq. 5, k = n-1 .. 1)

Arguments:
    footprints_world   u_0 .. u_n, world frame, m, a float array of shape (n+1, 2), n >= 0
    step_duration_s    T, the duration of every step, s (> 0)
    omega              w0, 1/s (> 0)
Returns:
    xi_{0,0} .. xi_{0,n}: the DCM at the start of each step, world frame, m, shape (n+1, 2)
    (a new array; do not change footprints_world)

Check by hand: footprints (0, 0.1), (0.2, -0.1), (0.4, 0.1) m, T = 0.5 s, omega = 3.5 1/s:
e^(-w0 T) = e^(-1.75) = 0.17377, and the result is
(0.04079, 0.07128), (0.23475, -0.06525), (0.4, 0.1) m.

The robot plans with it at every step start (controllers/planning/dcm_plan.py, plan_dcm).
"""

import numpy as np


def dcm_boundary_values(footprints_world: np.ndarray, step_duration_s: float, omega: float):
    raise NotImplementedError("exercise 2: run Eq. 3 backwards from xi_{0,n} = u_n (Eq. 4-5)")
