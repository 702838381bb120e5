"""Pushes at a chosen moment of the gait, whatever the test machine's speed: the push is
scheduled in simulated time (`ApplyPush.start_s`), not sent when a poll happens to see a step."""

from __future__ import annotations

from dcm_stepping.demo.sim import commands as cmd

LEAD_S = 0.05  # a push is scheduled at least this far after the snapshot it is computed from


def push_in_step(
    sim,
    swing_side: str,
    phase: float,
    force_n: float,
    direction_deg: float,
    duration_s: float = 0.3,
    after_steps: int = 0,
    timeout_s: float = 240.0,
):
    """Push at `phase` (fraction of T) of the next step with `swing_side` swinging, once the
    run has taken `after_steps` steps; returns the snapshot it was scheduled from and the
    push's start time (s)."""

    def in_step(s) -> bool:
        return (
            s.steps >= after_steps
            and s.phase == "single_support"
            and s.swing_side == swing_side
            and s.equations is not None
            and s.equations.step is not None
        )

    seen = sim.wait_for(in_step, timeout_s)
    assert seen is not None, f"no step with the {swing_side} foot swinging was published"
    step = seen.equations.step
    start_s = seen.t_s - step.time_in_step_s + phase * step.step_duration_s
    while start_s < seen.t_s + LEAD_S:  # too late for this step: the next one on the same foot
        start_s += 2 * step.step_duration_s
    assert sim.submit(cmd.ApplyPush(force_n, direction_deg, duration_s, start_s)).accepted
    return seen, start_s
