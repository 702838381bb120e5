"""Exercise 1: the divergent component of motion (DCM) from the CoM. Eq. 2 of the paper.

Task: write ``dcm_from_com``. The LIPM (Eq. 1) splits into a stable part (the CoM follows the
DCM) and an unstable one (the DCM runs away from the CoP). The DCM is defined as

    xi = x + x' / w0                                              (Eq. 2)

so that x' = w0 (xi - x) and xi' = w0 (xi - u).

Arguments (world frame, horizontal: x forward, y left):
    p_com   CoM position x, m, shape (2,)
    v_com   CoM velocity x', m/s, shape (2,)
    omega   w0 = sqrt(g / z0), the LIPM's natural frequency, 1/s (a float)
Returns:
    xi, the DCM, m, world frame, shape (2,)

Check by hand: p_com = (0.1, 0.0) m, v_com = (0.3, -0.2) m/s, omega = 3.5 1/s gives
xi = (0.1 + 0.3 / 3.5, 0.0 - 0.2 / 3.5) = (0.18571, -0.05714) m.

The robot uses it every tick to measure the DCM it tracks (controllers/walking.py).
"""

import numpy as np


def dcm_from_com(p_com, v_com, omega: float) -> np.ndarray:
    raise NotImplementedError("exercise 1: write xi = x + x' / w0 (Eq. 2)")
