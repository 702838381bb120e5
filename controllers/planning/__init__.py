"""What the robot should do: footprints, the DCM plan (Eq. 3-5), step adjustment (Eq. 6-8),
step timing, swing-foot trajectories, and the gait that schedules them tick by tick."""
