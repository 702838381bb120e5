"""Exercise 5: the CoM task's reference acceleration. Eq. 14 of the paper.

Task: write ``com_reference_acceleration``. The whole-body controller reaches the desired CoP
through the CoM: the LIPM (Eq. 1) turns u_des into the horizontal CoM acceleration that
realises it, and the CoM height is held by a PD (the LIPM's constant height):

    x''_ref = [ w0^2 (x_com - u_des) ;  Kp (z_d - z) - Kd z' ]     (Eq. 14)

Arguments (only these attributes are used; world frame, x forward, y left, z up):
    terms.p_com_world        CoM position, m, shape (3,)
    terms.v_com_world        CoM velocity, m/s, shape (3,)
    refs.cop_desired_world   u_des of Eq. 13, m, shape (2,)
    refs.omega         w0, 1/s
    refs.com_height_m        z_d, m
    gains.com_height_kp      Kp, 1/s^2;   gains.com_height_kd   Kd, 1/s
Returns:
    x''_ref, the CoM's reference acceleration, world frame, m/s^2, shape (3,)

Check by hand: p_com = (0.05, 0.02, 0.8) m, v_com = (0, 0, 0.01) m/s, u_des = (0, 0.05) m,
w0 = 3.5, z_d = 0.8 m, Kp = 100, Kd = 20: x''_ref = (0.6125, -0.3675, -0.2) m/s^2.

The robot asks the CoM task for it every tick (controllers/hid/tasks/com.py, ComTask).
"""

import numpy as np


def com_reference_acceleration(terms, refs, gains) -> np.ndarray:
    raise NotImplementedError("exercise 5: Eq. 1 for the CoM's x, y and a PD on its height")
