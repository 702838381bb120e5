"""A student's robot in a process of its own: the simulation thread's interface across a pipe,
and what happens when the child or the server goes away."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.faults import InjectFault
from dcm_stepping.demo.sim.process import SimProcess, prepare_workers


@pytest.fixture
def robot():
    prepare_workers()
    threads = threading.active_count()
    sim = SimProcess("active", preset="walk")
    sim.start()
    yield sim
    sim.stop()
    assert not sim.alive
    assert threading.active_count() <= threads  # the pipe's reader ended with the child


def test_snapshots_flow_and_commands_reach_the_child(robot):
    first = robot.latest()
    time.sleep(1.0)
    last = robot.latest()
    assert robot.alive and os.getpid() != robot._process.pid
    assert 15 <= last.seq - first.seq <= 45 and last.t_s > first.t_s
    assert robot.submit(cmd.ApplyPush(60.0, 90.0, 0.1)).accepted
    assert robot.wait_for(lambda s: s.counters.pushes == 1, 10) is not None
    refused = robot.submit(cmd.SetParameter("step_duration_s", 99.0))
    assert not refused.accepted and "step_duration_s" in refused.message
    assert robot.wait_for(lambda s: s.counters.refused == 1, 5) is not None
    assert robot.submit(cmd.SetPaused(True)).accepted
    paused = robot.wait_for(lambda s: s.paused, 5)
    time.sleep(0.3)
    assert paused is not None and robot.latest().t_s == paused.t_s
    with pytest.raises(TypeError):
        robot.inject("not a fault")


def test_hold_stops_the_clock_in_the_child(robot):
    robot.hold(True)
    assert robot.held
    time.sleep(0.3)
    t_s = robot.latest().t_s
    time.sleep(0.5)
    assert robot.latest().t_s == t_s
    robot.hold(False)
    assert robot.wait_for(lambda s: s.t_s > t_s, 5) is not None


def test_a_fault_in_the_child_resets_it_and_it_goes_on(robot):
    robot.inject(InjectFault("controller-error"))
    assert robot.wait_for(lambda s: s.counters.errors == 1, 10) is not None
    t_s = robot.latest().t_s
    assert robot.wait_for(lambda s: s.t_s > t_s + 0.2, 10) is not None


def test_a_child_that_dies_is_told_to_the_page_and_refuses_commands(robot):
    os.kill(robot._process.pid, signal.SIGKILL)
    ended = robot.wait_for(lambda s: any(e.kind == "error" for e in s.events), 10)
    assert ended is not None and ended.paused
    assert "ended" in ended.events[-1].message
    assert not robot.alive
    receipt = robot.submit(cmd.ApplyPush(60.0, 90.0, 0.1))
    assert not receipt.accepted and "reload" in receipt.message


def test_the_child_ends_by_itself_when_the_server_goes_away(robot):
    robot._commands.close()  # what the server's exit does to the pipe
    deadline = time.monotonic() + 10
    while robot.alive and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not robot.alive


def test_bad_setups_are_refused_before_any_process_starts():
    with pytest.raises(ValueError, match="unknown robot"):
        SimProcess("no-such-robot")
    with pytest.raises(ValueError, match="preset"):
        SimProcess("active", preset="no-such-preset")
    with pytest.raises(RuntimeError, match="not started"):
        SimProcess("active").latest()
