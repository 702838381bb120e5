"""Exercise 3: step adjustment. Eq. 6, 7 and 8 of the paper.

Task: write ``predict_end_of_step_dcm`` (Eq. 6) and ``footprint_for_boundary`` (Eq. 7). The
project then takes mod = u_{i+1,es} - u_{i+1} (Eq. 8) and moves the swing foot's target by it.

Eq. 6: at time t into step i, the CoP held on the stance foot u_i, the DCM at the end of the
step (time T) is Eq. 3 run for the time that remains:

    xi_{0,i+1,es} = (xi_mea - u_i) e^(w0 (T - t)) + u_i          (Eq. 6, corrected)

The paper prints the exponent as e^(w0 (t - T)): a typo (the DCM diverges). Past the end of the
step (t > T) take the remaining time as 0.

Eq. 7: the next footprint that takes the DCM from xi_{0,i+1,es} to the plan's xi_{0,i+2} in one
step of duration T (Eq. 3 with u = u_{i+1,es}, solved for u):

    u_{i+1,es} = (xi_{0,i+2} - xi_{0,i+1,es} e^(w0 T)) / (1 - e^(w0 T))      (Eq. 7)

predict_end_of_step_dcm(dcm_measured_world, cop_world, omega, time_in_step_s, step_duration_s)
    dcm_measured_world  xi_mea, world frame, m, shape (2,)
    cop_world           u_i, the stance footprint, world frame, m, shape (2,)
    omega               w0, 1/s;  time_in_step_s  t, s (>= 0);  step_duration_s  T, s
    returns xi_{0,i+1,es}, world frame, m, shape (2,)
footprint_for_boundary(predicted_end_dcm_world, next_boundary_dcm_world, omega, step_duration_s)
    predicted_end_dcm_world  xi_{0,i+1,es}, world frame, m, shape (2,)
    next_boundary_dcm_world  xi_{0,i+2}, world frame, m, shape (2,)
    omega  w0, 1/s;  step_duration_s  T, s
    returns u_{i+1,es}, world frame, m, shape (2,)

Check by hand: xi_mea = (0.05, 0.12) m, u_i = (0, 0.1) m, omega = 3.5 1/s, t = 0.2 s, T = 0.5 s:
e^(w0 (T - t)) = e^(1.05) = 2.85765, so xi_{0,i+1,es} = (0.14288, 0.15715) m; with
xi_{0,i+2} = (0.3, 0.0) m and e^(w0 T) = 5.75460, u_{i+1,es} = (0.10984, 0.19021) m.

The robot calls both every tick of a step (controllers/planning/step_adjustment.py).
"""

import numpy as np


def predict_end_of_step_dcm(
    dcm_measured_world, cop_world, omega: float, time_in_step_s: float, step_duration_s: float
) -> np.ndarray:
    raise NotImplementedError("exercise 3: Eq. 3 run for the time left in the step (Eq. 6)")


def footprint_for_boundary(
    predicted_end_dcm_world, next_boundary_dcm_world, omega: float, step_duration_s: float
) -> np.ndarray:
    raise NotImplementedError("exercise 3: Eq. 3 over one step solved for the CoP (Eq. 7)")
