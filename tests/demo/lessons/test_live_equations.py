"""The equation panel's numbers against the controller's own outputs of the same tick (1e-9)."""

from __future__ import annotations

import numpy as np
import pytest

from dcm_stepping.demo.experiments.scenarios import build_simulation, scenario_config
from dcm_stepping.demo.lessons.equations import live_equations

TOLERANCE = 1e-9


# timing: a push strong enough for a bound to bind (with T-RO 2020's weights T moves only then)
PUSH_FRACTION = {"location": 0.1, "off": 0.1, "timing": 0.15}


def _pushed_run(mode: str, duration_s: float = 2.6):
    """Ticks of a walk pushed early (in the second step), the equations of each."""
    config = scenario_config(
        "walk-push", step_adjustment=mode, push_step=1, push_force_fraction=PUSH_FRACTION[mode]
    )
    sim = build_simulation(config)
    sim.push(config.push())
    ticks = []
    for _ in range(int(duration_s / sim.dt_s)):
        report = sim.step()
        c = sim.controller
        equations = live_equations(report.output, c.omega, c.parameters.dcm_gain_per_s)
        ticks.append((report.output, equations))
        assert not report.fall.fell
    return ticks


@pytest.mark.parametrize("mode", ["location", "off", "timing"])
def test_equations_equal_the_controllers_outputs(mode):
    ticks = _pushed_run(mode)
    single = decided = 0
    for output, eq in ticks:
        assert np.abs(eq.dcm_world - output.dcm_world).max() <= TOLERANCE  # Eq. 2
        assert np.abs(eq.cop_desired_world - output.cop.cop_desired_world).max() <= TOLERANCE
        adjustment = output.gait.adjustment
        if adjustment is None:
            assert eq.step is None
            continue
        single += 1
        step = eq.step
        assert step.mode == mode
        if not step.decided_this_tick:  # the swing's freeze: only in the last part of a step
            assert step.time_in_step_s > 0.8 * step.step_duration_s
            continue
        decided += 1
        assert np.abs(step.predicted_end_dcm_world - adjustment.predicted_end_dcm_world).max() <= (
            TOLERANCE
        )  # Eq. 6
        if mode != "timing":  # Eq. 7 and 8 (the timing QP chooses the landing itself)
            u_es = adjustment.landing_unclipped_world
            assert np.abs(step.landing_estimate_world - u_es).max() <= TOLERANCE
            mod = adjustment.modification_unclipped_world
            assert np.abs(step.modification_estimate_world - mod).max() <= TOLERANCE
        else:
            assert step.step_duration_s == adjustment.step_duration_s
    assert single > 500 and decided > 0.8 * single
    pushed = [eq.step for _, eq in ticks if eq.step is not None and eq.t_s > 1.8]
    largest_mod = max(np.linalg.norm(s.modification_estimate_world) for s in pushed)
    assert largest_mod > 0.02  # the push moved the estimate (in every mode, even off)
    if mode == "off":
        assert all(np.allclose(s.landing_world, s.nominal_landing_world) for s in pushed)
    if mode == "timing":
        assert any(abs(s.step_duration_s - s.nominal_step_duration_s) > 1e-3 for s in pushed)
