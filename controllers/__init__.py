"""The controller of the paper, free of MuJoCo, viser and threads (testable alone).

- `lipm`: the linear inverted pendulum and its DCM (Eq. 1-2), a LIPM closed loop for teaching;
- `planning`: footprints, the DCM plan (Eq. 3-5), step adjustment (Eq. 6-8) and timing, swing
  trajectories, the gait that runs them tick by tick;
- `hid`: the hierarchical inverse dynamics (Sec. IV): rigid-body terms, rank 0, the tasks
  (Eq. 10-16), hierarchies;
- `qp`: the strict-priority cascade of QPs that the HID solves, and its solver back ends;
- `walking`: all of it composed, (time, state, parameters) -> joint torques.
"""
