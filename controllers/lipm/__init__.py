"""The linear inverted pendulum model and its divergent component of motion (Eq. 1-2)."""
