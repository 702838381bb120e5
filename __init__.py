"""dcm-stepping: stepping stabilization by DCM tracking and step adjustment, live in the browser.

Khadiv et al., "Stepping Stabilization Using a Combination of DCM Tracking and Step Adjustment"
(ICRoM 2016), in four packages:

- `dcm_stepping.controllers`: the method, free of simulation and web code (planning, the
  hierarchical inverse dynamics, its QP cascade);
- `dcm_stepping.robots`: the bipeds, as spec files and the MuJoCo/Pinocchio models built from them;
- `dcm_stepping.demo`: the simulation loop, the web page, the paper's experiments, the command line;
- `dcm_stepping.static`: the teaching text and images the web page shows.
"""
