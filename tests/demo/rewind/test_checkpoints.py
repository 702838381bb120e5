"""Checkpoints: a restored instant runs on exactly as it ran the first time, and a push that
felled the robot without step adjustment is survived from the same instant with it."""

from __future__ import annotations

import numpy as np
import pytest

from dcm_stepping.demo.experiments.scenarios import build_simulation, scenario_config
from dcm_stepping.demo.rewind.checkpoints import (
    CheckpointRing,
    RewindRefused,
    restore_checkpoint,
    rewind_to,
    take_checkpoint,
)


def _run(sim, ticks: int):
    """qpos after each tick, and whether it fell."""
    rows = []
    for _ in range(ticks):
        report = sim.step()
        rows.append(np.array(sim.data.qpos))
        if report.fall.fell:
            return np.array(rows), True
    return np.array(rows), False


def _torques(sim, ticks: int) -> np.ndarray:
    return np.array([sim.step().output.tau for _ in range(ticks)])


@pytest.mark.parametrize("mode", ["location", "timing"])
def test_restored_instant_runs_on_bit_for_bit(mode):
    """Restore a checkpoint after the run went on (the QP's warm starts moved on with it):
    the torques of the next 500 ticks are the first run's, bit for bit, and so is the pose."""
    config = scenario_config("walk-push", push_step=1, step_adjustment=mode)  # pushed at 1.9 s
    sim = build_simulation(config)
    sim.push(config.push())
    for _ in range(1850):
        sim.step()
    checkpoint = take_checkpoint(sim)
    first = _torques(sim, 500)  # the first run, on through the push
    qpos_first = np.array(sim.data.qpos)
    _torques(sim, 200)
    restore_checkpoint(sim, checkpoint)
    again = _torques(sim, 500)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(sim.data.qpos, qpos_first)
    assert np.abs(first).max() > 1.0  # torques that carry the robot


def test_restored_instant_runs_on_as_it_ran():
    config = scenario_config("walk-push", push_step=1)  # pushed at 1.9 s, in single support
    sim = build_simulation(config)
    sim.push(config.push())
    ring = CheckpointRing()
    qpos_at = {}
    for _ in range(1950):
        sim.step()
        ring.maybe_take(sim, run=0)
        qpos_at[round(sim.t_s, 6)] = np.array(sim.data.qpos)
    checkpoint = ring.at_or_before(0, 1.93)
    assert 1.83 < checkpoint.t_s <= 1.93
    restore_checkpoint(sim, checkpoint)
    first, _ = _run(sim, 400)
    restore_checkpoint(sim, checkpoint)  # the checkpoint stays usable
    again, _ = _run(sim, 400)
    np.testing.assert_array_equal(first, again)
    assert np.abs(first[-1] - first[0]).max() > 0.1  # it walked on
    # to an instant between two checkpoints: the state the run had then, exactly
    rewind_to(sim, checkpoint, 1.93)
    assert sim.t_s == pytest.approx(1.93, abs=1e-9)
    np.testing.assert_array_equal(sim.data.qpos, qpos_at[1.93])


def test_try_again_from_the_push_with_step_adjustment_recovers():
    config = scenario_config("walk-push", step_adjustment="off", push_step=1)
    sim = build_simulation(config)
    push = config.push()
    sim.push(push)
    ring = CheckpointRing()
    fell = False
    for _ in range(3500):
        fell = sim.step().fall.fell
        ring.maybe_take(sim, run=0)
        if fell:
            break
    assert fell, "without step adjustment the push should fell the robot"
    rewind_to(sim, ring.at_or_before(0, push.start_s), push.start_s)
    assert sim.t_s == pytest.approx(push.start_s, abs=1e-9)
    sim.controller.set_parameters(step_adjustment="location")
    _, fell_again = _run(sim, 2500)  # off fell 1.3 s after the push
    assert not fell_again


def test_past_the_kept_window_is_refused_with_the_window():
    sim = build_simulation(scenario_config("stand", duration_s=1.0))
    ring = CheckpointRing(window_s=0.3)
    for _ in range(800):
        sim.step()
        ring.maybe_take(sim, run=3)
    with pytest.raises(RewindRefused, match=r"past the kept window: that run is kept from 0\.4"):
        ring.at_or_before(3, 0.1)
    with pytest.raises(RewindRefused, match="no instant of that run"):
        ring.at_or_before(2, 0.5)
