"""Faults injected on purpose (`demo.sim.faults`) and what the demo makes of them: each is
detected, counted, reported and survived; the counters are never touched by the injection.

Most tests drive `SimRunner` tick by tick (exact tick counts, no clock); the thread and the web
app are used where the claim is about them (logging and serving on, a client that leaves
mid-drag or mid-push). A few hundred control ticks per test.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
import pytest

from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.faults import Fault, InjectFault
from dcm_stepping.demo.sim.runner import SimRunner
from dcm_stepping.demo.sim.thread import MAX_QUEUED_COMMANDS, SimThread
from dcm_stepping.demo.web.presets import default_simulation_factory, preset_setup
from dcm_stepping.demo.web.view import status_html


def make_runner(preset: str = "walk") -> SimRunner:
    return SimRunner(preset_setup(preset), default_simulation_factory)


def advance(runner: SimRunner, ticks: int) -> None:
    for k in range(ticks):
        assert runner.tick(), f"the run ended at tick {k}: {list(runner.events)[-1:]}"


def ticks_until_reset(runner: SimRunner, limit: int) -> int:
    """Ticks (counting the one that ended the run) until the run ends."""
    for k in range(1, limit + 1):
        if not runner.tick():
            return k
    pytest.fail(f"no reset within {limit} ticks")


def published(runner: SimRunner):
    return runner.snapshot(0, float("nan"))


def finite(snapshot) -> bool:
    return bool(
        np.all(np.isfinite(snapshot.bodies.positions_world))
        and np.all(np.isfinite(snapshot.dcm_world))
        and np.all(np.isfinite(snapshot.com_world))
        and np.all(np.isfinite(snapshot.push_force_world))
    )


# -- falls and numerical blow-ups -----------------------------------------------------------
def test_a_fall_is_detected_reported_and_followed_by_a_reset():
    runner = make_runner()
    advance(runner, 100)
    runner.inject(InjectFault(Fault.HUGE_PUSH))  # 100 body weights for 0.3 s
    ticks = ticks_until_reset(runner, 200)
    assert ticks <= 50  # measured: 29 ticks (29 ms) to a 45 degree tilt
    c = runner.counters
    assert (c.falls, c.unstable, c.errors, c.resets) == (1, 0, 0, 1)
    assert runner.t_s == 0.0  # a fresh run
    fall = [e for e in runner.events if e.kind == "fall"]
    assert len(fall) == 1 and "the robot fell at t = 0.1" in fall[0].message
    assert "tilted" in fall[0].message or "pelvis" in fall[0].message
    advance(runner, 200)  # and it walks again
    assert finite(published(runner))


def test_a_nan_in_the_state_is_caught_in_the_next_tick_before_the_controller_sees_it():
    runner = make_runner()
    advance(runner, 50)
    runner.inject(InjectFault(Fault.NAN_STATE))
    assert ticks_until_reset(runner, 5) == 1
    c = runner.counters
    assert (c.falls, c.unstable, c.errors, c.resets) == (1, 1, 0, 1)  # not a controller error
    event = runner.events[-1]
    assert event.kind == "unstable" and "non-finite state" in event.message
    advance(runner, 100)
    assert finite(published(runner))


def test_mujocos_own_silent_reset_does_not_hide_a_blow_up():
    runner = make_runner()
    advance(runner, 50)
    blown = runner.sim
    t_before = blown.t_s
    runner.inject(InjectFault(Fault.MUJOCO_BLOWUP))  # 1e9 body weights on the pelvis
    assert ticks_until_reset(runner, 5) == 1
    # MuJoCo reset its own data in that step: finite state, clock back near 0 ...
    assert blown.data.time < t_before and np.all(np.isfinite(blown.data.qpos))
    # ... and yet the runner saw it, from MuJoCo's warning
    assert runner.counters.unstable == 1 and runner.counters.resets == 1
    assert "mjWARN_BADQACC" in runner.events[-1].message
    advance(runner, 100)


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_non_finite_torques_are_a_qp_failure_and_the_fallback_acts():
    # Infinite torque limits make the torques of Eq. 9 NaN: the HID refuses them and applies the
    # previous tick's torques; no reset, and the healthy limits come back after the fault.
    runner = make_runner()
    advance(runner, 50)
    tau_before = runner.last_output.tau.copy()
    runner.inject(InjectFault(Fault.INFINITE_TORQUE_LIMIT, ticks=5))
    advance(runner, 5)
    hid = runner.last_output.hid
    assert not hid.solved and "non-finite torques; previous torques applied" in hid.status
    np.testing.assert_array_equal(runner.last_output.tau, tau_before)
    assert published(runner).counters.qp_failures == 5
    advance(runner, 100)
    assert runner.last_output.hid.solved and runner.counters.resets == 0


# -- QP failures ----------------------------------------------------------------------------
def test_a_failed_qp_uses_the_fallback_the_page_says_so_and_the_next_tick_recovers():
    runner = make_runner()
    advance(runner, 200)
    before = published(runner)
    assert before.qp_solved and before.counters.qp_failures == 0
    tau_before = runner.last_output.tau.copy()
    runner.inject(InjectFault(Fault.QP_FAILURE, ticks=1))
    assert runner.tick()  # no reset: the fallback holds the robot
    hid = runner.last_output.hid
    assert not hid.solved and hid.used_fallback
    assert "previous torques applied" in hid.status
    np.testing.assert_array_equal(runner.last_output.tau, tau_before)
    during = published(runner)
    assert during.counters.qp_failures == 1 and not during.qp_solved
    assert "fallback acting" in status_html(during)
    assert "QP failures</b> 1" in status_html(during)
    assert "(last: t = 0.200 s, rank" in status_html(during)  # when and which level
    qp_events = [e for e in during.events if e.kind == "qp"]
    assert len(qp_events) == 1 and "QP failed at t = 0.20 s" in qp_events[0].message
    assert runner.tick()  # the next tick: the healthy cascade, with its warm starts
    after = published(runner)
    assert after.qp_solved and after.counters.qp_failures == 1
    assert "fallback acting" not in status_html(after)
    assert after.counters.resets == 0 and after.t_s == pytest.approx(0.202)


def test_a_run_of_failed_qps_is_counted_tick_by_tick_but_reported_once():
    runner = make_runner()
    advance(runner, 200)
    runner.inject(InjectFault(Fault.QP_FAILURE, ticks=30))
    advance(runner, 30)  # 30 ms of the previous torques: no fall
    assert not runner.last_output.hid.solved
    advance(runner, 1)
    assert runner.last_output.hid.solved
    snapshot = published(runner)
    assert snapshot.counters.qp_failures == 30
    assert sum(e.kind == "qp" for e in snapshot.events) == 1
    assert snapshot.counters.resets == 0
    advance(runner, 300)


def test_an_impossible_torque_limit_is_a_qp_failure_and_the_fallback_acts():
    # Limits of -1 N m put a lower bound above its upper one: the QP cannot be posed, the
    # controller says so and applies the previous torques; the next tick solves again.
    runner = make_runner()
    advance(runner, 100)
    tau_before = runner.last_output.tau.copy()
    runner.inject(InjectFault(Fault.IMPOSSIBLE_TORQUE_LIMIT, ticks=1))
    assert runner.tick()
    hid = runner.last_output.hid
    assert not hid.solved and "QP bounds cross" in hid.status
    np.testing.assert_array_equal(runner.last_output.tau, tau_before)
    assert published(runner).counters.qp_failures == 1
    assert runner.tick() and runner.last_output.hid.solved
    assert runner.counters.resets == 0 and runner.counters.errors == 0
    advance(runner, 100)


# -- exceptions -----------------------------------------------------------------------------
def wait(sim: SimThread, predicate, timeout_s: float = 20.0):
    snapshot = sim.wait_for(predicate, timeout_s)
    assert snapshot is not None, "the expected state was not published in time"
    return snapshot


def test_an_exception_in_the_controller_is_logged_and_the_loop_keeps_serving(caplog):
    sim = SimThread("active", preset="walk")
    sim.start()
    try:
        wait(sim, lambda s: s.t_s > 0.1)
        with caplog.at_level(logging.WARNING, logger="dcm_stepping.demo"):
            sim.inject(InjectFault(Fault.CONTROLLER_ERROR))
            after = wait(sim, lambda s: s.counters.errors == 1)
        assert after.counters.resets == 1
        assert any(
            r.levelno == logging.ERROR and "step failed" in r.getMessage() and r.exc_info
            for r in caplog.records
        ), "the traceback was not logged"
        assert any(
            e.kind == "error" and "injected controller fault" in e.message for e in after.events
        )
        later = wait(sim, lambda s: s.t_s > 0.3 and s.counters.resets == 1)  # serving on
        assert later.counters.errors == 1 and finite(later) and sim.alive
        assert sim.submit(cmd.SetParameter("dcm_gain_per_s", 4.0)).accepted
        wait(sim, lambda s: s.parameters.dcm_gain_per_s == 4.0)
    finally:
        sim.stop()


def test_the_thread_reports_a_nan_within_one_tick():
    sim = SimThread("active", preset="walk")
    sim.start()
    try:
        assert sim.submit(cmd.SetPaused(True)).accepted
        before = wait(sim, lambda s: s.paused and s.t_s > 0)
        sim.inject(InjectFault(Fault.NAN_STATE))
        assert sim.submit(cmd.SingleStep(1)).accepted
        after = wait(sim, lambda s: s.counters.unstable == 1)
        assert after.counters.resets == before.counters.resets + 1 and after.t_s == 0.0
        assert after.counters.errors == 0 and finite(after)
        assert after.events[-1].kind == "unstable"
    finally:
        sim.stop()


def test_the_page_cannot_inject_faults_or_flood_the_channel():
    sim = SimThread("active", preset="walk")  # not started: nothing drains the queue
    refused = sim.submit(InjectFault(Fault.NAN_STATE))
    assert not refused.accepted and "unknown command InjectFault" in refused.message
    receipts = [sim.submit(cmd.SetSpeed(0.5)) for _ in range(MAX_QUEUED_COMMANDS + 5)]
    assert sum(r.accepted for r in receipts) == MAX_QUEUED_COMMANDS
    assert "too many commands waiting" in receipts[-1].message
    with pytest.raises(ValueError, match="fault ticks"):
        InjectFault(Fault.QP_FAILURE, ticks=0)
    with pytest.raises(ValueError):
        InjectFault("no-such-fault")


def test_single_steps_add_up_to_at_most_one_second():
    runner = make_runner()
    for _ in range(50):
        assert runner.apply(cmd.SingleStep(cmd.SINGLE_STEP_MAX_TICKS))
    assert runner.paused and runner.pending_ticks == cmd.SINGLE_STEP_MAX_TICKS


# -- a client that leaves mid-drag or mid-push (the web app, a websocket client) --------------
DEMO_APP = {"host": "127.0.0.1", "robot": "active", "preset": "stand"}  # the `app` fixture


def connected(app, timeout_s: float = 20.0):
    from viser_ws import ViserWsClient

    n = len(app.server.get_clients())
    client = ViserWsClient(app.port).hello()
    deadline = time.monotonic() + timeout_s
    while len(app.server.get_clients()) <= n and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(app.server.get_clients()) > n, "the client was not registered"
    return client


def gone(app, n: int, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while len(app.server.get_clients()) > n and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(app.server.get_clients()) == n


def pelvis_force_applied(app) -> np.ndarray:
    """The force MuJoCo applies to the pelvis now (read while the loop is paused)."""
    assert app.sim.submit(cmd.SetPaused(True)).accepted
    wait(app.sim, lambda s: s.paused)
    sim = app.sim._runner.sim
    force = np.array(sim.data.xfrc_applied[sim.pelvis_id])
    assert app.sim.submit(cmd.SetPaused(False)).accepted
    wait(app.sim, lambda s: not s.paused)
    return force


def test_a_client_that_leaves_mid_drag_leaves_no_push_behind(app):
    n = len(app.server.get_clients())
    client = connected(app)
    before = app.sim.latest().counters.pushes
    from viser_ws import page_view

    scene = page_view(app, newest=True).scene  # the publisher draws the robot at its first frame
    mesh = scene.robot.meshes[0].name
    client.drag(mesh, "start", (0.0, 0.0, 0.9), (0.0, 0.0, 0.9))
    client.drag(mesh, "update", (0.0, 0.0, 0.9), (0.0, -0.3, 0.9))
    deadline = time.monotonic() + 10
    while not scene.drag_arrow.visible and time.monotonic() < deadline:
        time.sleep(0.05)
    assert scene.drag_arrow.visible, "the drag did not reach the server"
    client.close()  # mid-drag: viser ends the drag for the departed client
    gone(app, n)
    time.sleep(0.3)
    assert not scene.drag_arrow.visible
    t0 = app.sim.latest().t_s
    later = wait(app.sim, lambda s: s.t_s > t0 + 0.3)
    assert later.counters.pushes == before  # the drag was dropped, not applied
    assert not np.any(later.push_force_world)
    assert not np.any(pelvis_force_applied(app))


def test_a_client_that_leaves_mid_push_leaves_no_force_behind(app):
    n = len(app.server.get_clients())
    client = connected(app)
    before = app.sim.latest().counters.pushes
    client.click("Push")  # 0.1 body weights for 0.3 s (the sliders' defaults)
    pushing = wait(app.sim, lambda s: s.counters.pushes > before and np.any(s.push_force_world))
    client.close()  # while the push acts
    gone(app, n)
    assert np.linalg.norm(pushing.push_force_world) == pytest.approx(0.1 * pushing.body_weight_n)
    after = wait(app.sim, lambda s: s.t_s > pushing.t_s + 0.35 or s.t_s < pushing.t_s)
    assert not np.any(after.push_force_world)
    assert not np.any(pelvis_force_applied(app))
    assert after.counters.pushes == before + 1


def test_faults_are_announced_on_the_page(app):
    client = connected(app)
    try:
        for fault, title, text in (
            (Fault.QP_FAILURE, "QP failure", "QP failed at"),
            (Fault.NAN_STATE, "Unstable simulation", "non-finite state"),
            (Fault.HUGE_PUSH, "Fall", "the robot fell at"),
        ):
            app.sim.inject(InjectFault(fault, ticks=3))
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline and not any(
                t == title and text in body for t, body in client.notes()
            ):
                time.sleep(0.05)
            assert any(t == title and text in body for t, body in client.notes()), client.notes()
        counters = app.sim.latest().counters
        assert counters.qp_failures >= 3 and counters.unstable >= 1 and counters.falls >= 2
        assert math.isfinite(app.sim.latest().t_s) and app.sim.alive
    finally:
        client.close()


def test_ticks_without_joint_limits_are_counted_over_runs_and_shown():
    runner = make_runner()
    advance(runner, 10)
    assert "without joint limits" not in status_html(published(runner))
    runner.sim.controller.hid.joint_limits_dropped = 3  # as rank 0's soft part counts them
    shown = published(runner)
    assert shown.counters.joint_limit_ticks_dropped == 3
    assert "(3 ticks without joint limits)" in status_html(shown)
    runner.restart()  # a new run keeps the count of the runs before
    assert published(runner).counters.joint_limit_ticks_dropped == 3
