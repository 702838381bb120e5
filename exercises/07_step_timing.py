"""Exercise 7: the step timing QP's equality: Eq. 3 linear in sigma = e^(w0 T).

Beyond the paper (its authors' T-RO 2020 sequel): the step time T becomes a decision variable.
Eq. 3 is not linear in T, but with sigma = e^(w0 T) it is linear in sigma. At time t into the step,
CoP on the stance foot u_0, the DCM at the end of the step is

    xi_T = (xi_mea - u_0) e^(-w0 t) sigma + u_0

(e^(w0 (T - t)) = e^(-w0 t) sigma). The QP's one equality is this, written for the DCM offset
b = xi_T - u_T at touch-down: u_T + b - (xi_mea - u_0) e^(-w0 t) sigma = u_0.

Task: write ``end_of_step_dcm(problem, sigma)``. Of ``problem`` (a StepTimingProblem,
controllers/planning/step_timing.py) only these attributes are used:
    problem.dcm_measured_world   xi_mea, world frame, m, shape (2,)
    problem.stance_world         u_0, world frame, m, shape (2,)
    problem.omega          w0, 1/s
    problem.time_in_step_s       t, s
sigma: e^(w0 T), dimensionless (>= 1).
Returns xi_T, world frame, m, shape (2,).

Check by hand: xi_mea = (0.05, 0.12) m, u_0 = (0, 0.1) m, w0 = 3.5, t = 0.2 s and
sigma = e^(3.5 * 0.5) = 5.75460 (T = 0.5 s) give xi_T = (0.14288, 0.15715) m: Eq. 6's answer.

The robot uses it in the ``timing`` mode of step adjustment: the QP reads its equality row from
this function (xi_T = k sigma + u_0: k and u_0 from its values at sigma = 1 and 2, so it must
be linear in sigma), and the predicted end-of-step DCM and DCM offset b it reports come from it
too (controllers/planning/step_timing.py). A wrong one moves the feet.
"""

import numpy as np


def end_of_step_dcm(problem, sigma: float) -> np.ndarray:
    raise NotImplementedError("exercise 7: Eq. 3 to the end of the step, written in sigma")
