"""`TryAgainFrom` on the simulation runner: back to a kept instant as a new run, with the
settings of now; an instant not kept is refused with the kept window, and the run goes on."""

from __future__ import annotations

import pytest

from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.runner import SimRunner
from dcm_stepping.demo.web.presets import default_simulation_factory, preset_setup


def test_try_again_goes_back_with_the_settings_of_now_and_refuses_what_is_not_kept():
    runner = SimRunner(preset_setup("walk"), default_simulation_factory)
    run = runner.counters.resets
    for _ in range(700):
        assert runner.tick()
    assert runner.apply(cmd.SetParameter("step_adjustment", "off"))
    assert runner.apply(cmd.TryAgainFrom(run, 0.45))
    assert runner.sim.t_s == pytest.approx(0.45, abs=1e-9)
    assert runner.counters.resets == run + 1  # a new run
    assert str(runner.sim.controller.parameters.step_adjustment) == "off"
    assert runner.tick()
    # run 0 from before 0.45 s is still kept; a run that never was is refused, the robot goes on
    assert not runner.apply(cmd.TryAgainFrom(run + 5, 0.2))
    assert "no instant of that run is kept" in runner.events[-1].message
    with pytest.raises(cmd.CommandRefused, match="count >= 0"):
        runner.validate(cmd.TryAgainFrom(-1, 0.2))
    before = runner.sim.t_s
    assert runner.tick() and runner.sim.t_s > before
