"""The simulation thread headless: snapshots, commands, refusals, falls and errors -> resets.

Fast by design: most tests pause the loop and advance it with single steps, so they need a
few hundred control ticks at most, whatever the controller's speed.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode
from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.thread import SimThread
from dcm_stepping.demo.web.presets import default_simulation_factory


@pytest.fixture
def sim():
    thread = SimThread("active", preset="walk")
    thread.start()
    yield thread
    thread.stop()
    assert not thread.alive


def wait(sim: SimThread, predicate, timeout_s: float = 10.0):
    snapshot = sim.wait_for(predicate, timeout_s)
    assert snapshot is not None, "the expected state was not published in time"
    return snapshot


def paused(sim: SimThread):
    assert sim.submit(cmd.SetPaused(True)).accepted
    return wait(sim, lambda s: s.paused)


def test_snapshots_at_about_30_hz_and_immutable(sim):
    first = sim.latest()
    time.sleep(1.0)
    last = sim.latest()
    assert 15 <= last.seq - first.seq <= 45
    assert last.t_s > first.t_s
    assert last.bodies.positions_world.shape == (len(last.bodies.names), 3)
    assert last.bodies.wxyz_world.shape == (len(last.bodies.names), 4)
    assert "pelvis" in last.bodies.names
    assert np.all(np.isfinite(last.bodies.positions_world))
    pelvis = last.bodies.names.index("pelvis")
    assert last.bodies.positions_world[pelvis, 2] == pytest.approx(0.84, abs=0.05)
    with pytest.raises(ValueError):
        last.dcm_world[0] = 1.0  # read-only copies, never views of MuJoCo data
    assert last.robot == "active" and last.scenario == "walk"
    assert last.body_weight_n == pytest.approx(55 * 9.81)


def test_parameter_changes_apply_before_the_next_tick(sim):
    before = paused(sim)
    assert before.parameters.step_adjustment is StepAdjustmentMode.LOCATION
    assert sim.submit(cmd.SetParameter("step_adjustment", False)).accepted
    assert sim.submit(cmd.SetParameter("dcm_gain_per_s", 5.5)).accepted
    after = wait(
        sim, lambda s: not s.parameters.step_adjustment and s.parameters.dcm_gain_per_s == 5.5
    )
    assert after.t_s == before.t_s  # applied while paused: no tick in between
    assert sim.submit(cmd.SetPaused(False)).accepted
    running = wait(sim, lambda s: not s.paused)
    assert sim.submit(cmd.SetParameter("step_adjustment", "timing")).accepted
    on = wait(sim, lambda s: s.parameters.step_adjustment is StepAdjustmentMode.TIMING)
    assert on.t_s - running.t_s < 0.5  # within one step (T = 0.5 s)


BAD_COMMANDS = [
    (cmd.SetParameter("dcm_gain_per_s", 99.0), "[0, 20]"),
    (cmd.SetParameter("dcm_gain_per_s", float("nan")), "[0, 20]"),
    (cmd.SetParameter("step_duration_s", "0.5"), "number"),
    (cmd.SetParameter("step_adjustment", 1), "valid: off, on"),
    (cmd.SetParameter("no_such_parameter", 1.0), "valid:"),
    (cmd.ApplyPush(-1.0, 90.0, 0.3), "push force"),
    (cmd.ApplyPush(1e6, 90.0, 0.3), "push force"),
    (cmd.ApplyPush(50.0, float("inf"), 0.3), "direction"),
    (cmd.ApplyPush(50.0, 90.0, 0.0), "duration"),
    (cmd.SwitchRobot("hermes"), "valid: active, bolt, passive, talos"),
    (cmd.LoadScenario("moonwalk"), "unknown scenario"),
    (cmd.SetHierarchyPreset("best"), "dcm-first"),
    (cmd.SetTaskRank("arms", 1), "valid:"),
    (cmd.SetTaskRank("com", 7), "rank must be in"),
    (cmd.SetTaskRank("com", True), "whole number"),
    (cmd.SetSpeed(5.0), "[0.1, 1]"),
    (cmd.SetPaused("yes"), "true or false"),
    (cmd.SingleStep(0), "ticks"),
    ("reset please", "unknown command"),
]


@pytest.mark.parametrize(
    ("command", "hint"), BAD_COMMANDS, ids=[repr(c)[:40] for c, _ in BAD_COMMANDS]
)
def test_bad_values_are_refused_with_the_allowed_range(command, hint):
    thread = SimThread("active", preset="walk")  # not started: submit validates on the caller
    receipt = thread.submit(command)
    assert not receipt.accepted
    assert hint in receipt.message
    assert thread.latest().parameters.dcm_gain_per_s == 3.0


def test_the_thread_refuses_what_became_invalid_and_keeps_the_last_good_value(sim):
    paused(sim)
    # Emptying the hierarchy one task at a time: each command is valid when it is submitted
    # against the same snapshot, the last one is not by the time the thread applies it.
    for task in ("posture", "base_orientation", "swing_foot", "com"):
        sim._commands.put(cmd.SetTaskRank(task, None))  # as two racing clients would
    sim._commands.put(cmd.SetParameter("dcm_gain_per_s", 1e9))
    snapshot = wait(sim, lambda s: sum(e.kind == "refused" for e in s.events) == 2)
    assert [t for entries in snapshot.hierarchy.ranks for t in (e.name for e in entries)] == ["com"]
    assert snapshot.parameters.dcm_gain_per_s == 3.0
    assert snapshot.counters.refused == 2
    assert any("at least one rank" in e.message for e in snapshot.events)
    assert sim.alive


def test_pause_and_single_step(sim):
    before = paused(sim)
    time.sleep(0.3)
    assert sim.latest().t_s == before.t_s
    assert sim.submit(cmd.SingleStep(10)).accepted
    # a long step is published in chunks (one per publish period): wait for its end
    after = wait(sim, lambda s: s.t_s >= before.t_s + 0.010 - 1e-9)
    assert after.t_s == pytest.approx(before.t_s + 0.010, abs=1e-9)
    time.sleep(0.2)
    assert sim.latest().t_s == after.t_s  # and no further
    assert after.paused and after.real_time_factor == 0.0


def test_a_held_simulation_stands_still_and_goes_on_after(sim):
    t0 = wait(sim, lambda s: s.t_s > 0.2 and not s.paused).t_s
    sim.hold(True)
    time.sleep(0.2)
    held_at = sim.latest()
    time.sleep(0.5)
    assert sim.held and sim.latest().seq == held_at.seq  # no ticks, no snapshots
    assert held_at.t_s < t0 + 1.0
    sim.hold(False)
    later = wait(sim, lambda s: s.t_s > held_at.t_s + 0.3)
    assert not later.paused and not sim.held
    resumed = wait(sim, lambda s: math.isfinite(s.real_time_factor), 5.0)
    assert resumed.real_time_factor > 0.2  # the held time is not counted against it


def test_speed_caps_the_real_time_factor(sim):
    assert sim.submit(cmd.SetSpeed(0.1)).accepted
    wait(sim, lambda s: s.speed == 0.1)
    time.sleep(1.5)
    snapshot = sim.latest()
    assert 0.03 < snapshot.real_time_factor < 0.13


def test_push_moves_the_dcm_in_its_direction(sim):
    before = paused(sim)
    weight = before.body_weight_n
    assert sim.submit(cmd.ApplyPush(0.5 * weight, 90.0, 0.2)).accepted
    assert sim.submit(cmd.SingleStep(100)).accepted
    during = wait(sim, lambda s: s.t_s >= before.t_s + 0.099)
    assert during.push_force_world[1] == pytest.approx(0.5 * weight)
    assert during.counters.pushes == 1
    assert during.dcm_world[1] - before.dcm_world[1] > 0.03
    assert abs(during.dcm_world[0] - before.dcm_world[0]) < 0.03


def test_a_fall_is_counted_reported_and_followed_by_a_reset(sim):
    before = paused(sim)
    assert sim.submit(cmd.ApplyPush(2.0 * before.body_weight_n, 90.0, 1.0)).accepted
    assert sim.submit(cmd.SingleStep(1000)).accepted
    after = wait(sim, lambda s: s.counters.falls >= 1, timeout_s=60)
    assert after.counters.resets >= 1
    assert after.t_s < before.t_s + 0.5  # the clock restarted
    assert any(e.kind == "fall" and "fell" in e.message for e in after.events)
    assert sim.alive


class _FailingController:
    """Wraps a controller; raises on tick number `fail_at` (every tick with `always`)."""

    def __init__(self, inner, fail_at: int, always: bool = False) -> None:
        self.inner, self.fail_at, self.always, self.calls = inner, fail_at, always, 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def compute(self, t_s, q, v):
        self.calls += 1
        if self.always or self.calls == self.fail_at:
            raise RuntimeError("injected controller failure")
        return self.inner.compute(t_s, q, v)


def _factory(fail_at: int, always: bool = False, runs_that_fail: int = 1):
    built = []

    def factory(setup):
        simulation = default_simulation_factory(setup)
        if len(built) < runs_that_fail:
            simulation.controller = _FailingController(simulation.controller, fail_at, always)
        built.append(simulation)
        return simulation

    return factory


def test_an_exception_in_the_controller_is_counted_and_followed_by_a_reset():
    thread = SimThread("active", preset="walk", factory=_factory(fail_at=60))
    thread.start()
    try:
        after = wait(thread, lambda s: s.counters.errors == 1 and s.t_s > 0.02, timeout_s=30)
        assert after.counters.resets == 1
        assert any(e.kind == "error" and "injected" in e.message for e in after.events)
        later = wait(thread, lambda s: s.t_s > after.t_s + 0.05, timeout_s=30)
        assert later.counters.errors == 1 and not later.paused  # it goes on after the reset
    finally:
        thread.stop()


def test_a_controller_that_always_fails_pauses_instead_of_spinning():
    thread = SimThread("active", preset="walk", factory=_factory(1, always=True, runs_that_fail=99))
    thread.start()
    try:
        after = wait(thread, lambda s: s.paused, timeout_s=30)
        assert after.counters.errors == 5
        assert "paused" in after.events[-1].message
        assert thread.alive
    finally:
        thread.stop()


def test_switch_robot_preset_and_hierarchy(sim):
    paused(sim)
    assert sim.submit(cmd.SwitchRobot("passive")).accepted
    s = wait(sim, lambda s: s.robot == "passive")
    assert s.hierarchy.name == "posture-first" and s.hierarchy.rank_of("com") is None
    assert s.counters.resets == 1 and s.t_s == 0.0
    assert sim.submit(cmd.LoadScenario("step-in-place-slow-adjusted")).accepted
    s = wait(sim, lambda s: s.scenario == "step-in-place-slow-adjusted")
    assert s.parameters.step_duration_s == pytest.approx(0.75)
    assert s.parameters.step_adjustment is StepAdjustmentMode.LOCATION
    assert sim.submit(cmd.SetTaskRank("com", 1)).accepted
    s = wait(sim, lambda s: s.hierarchy.rank_of("com") == 1)
    assert s.hierarchy.rank_of("swing_foot") == 1 and s.hierarchy.rank_of("posture") == 2
    assert sim.submit(cmd.SetHierarchyPreset("dcm-first")).accepted
    s = wait(sim, lambda s: s.hierarchy.name == "dcm-first")
    assert s.robot == "passive"
    assert sim.submit(cmd.LoadScenario("walk-push")).accepted
    s = wait(sim, lambda s: s.scenario == "walk-push")
    assert s.robot == "active" and s.parameters.step_length_m == pytest.approx(0.15)


def test_stop_is_prompt():
    thread = SimThread("passive")
    thread.start()
    time.sleep(0.2)
    start = time.perf_counter()
    thread.stop()
    assert time.perf_counter() - start < 1.0
    assert not thread.alive
    assert math.isfinite(thread.latest().t_s)


def test_a_drag_on_the_robot_becomes_a_push_along_it():
    from dcm_stepping.demo.web.view import DRAG_BODY_WEIGHTS_PER_M, drag_to_push

    weight = 55 * 9.81
    push = drag_to_push((0.1, 0.0, 1.1), (0.1, -0.25, 1.05), weight)  # 0.25 m to the right
    assert push.force_n == pytest.approx(0.25 * DRAG_BODY_WEIGHTS_PER_M * weight)
    assert push.direction_deg == pytest.approx(-90.0)
    assert push.force_world == pytest.approx([0.0, -push.force_n, 0.0], abs=1e-9)
    assert drag_to_push((0, 0, 1), (50, 0, 1), weight).force_n == pytest.approx(weight)  # capped
    command = cmd.ApplyPush(push.force_n, push.direction_deg, 0.3)
    thread = SimThread("active", preset="walk")
    assert thread.submit(command).accepted


def test_the_snapshot_shows_the_cascade_that_was_solved(sim):
    """The hierarchy panel's text is the HID's built problem: rank 0's two levels, one level
    per rank with its tasks, the regularisation, each with how it went; an edit shows up."""
    snapshot = wait(sim, lambda s: s.t_s > 0.1)
    lines = snapshot.problem.splitlines()
    labels = [line.split(",")[0] for line in lines if not line.startswith(" ")]
    assert labels == [
        "rank 0: equations",
        "rank 0: inequalities",
        "rank 1",
        "rank 2",
        "regularization",
    ]
    assert "rank 0: equations, eliminated" in lines
    assert any(line.split()[:3] == ["com", "3", "rows"] for line in lines)
    assert sim.submit(cmd.SetTaskRank("posture", None)).accepted
    snapshot = wait(sim, lambda s: "posture" not in s.problem)
    assert "rank 2" not in snapshot.problem
