"""GUI fuzz: random sequences of every control, good values and bad, from two clients at once.

Two parts, each half of `DCM_FUZZ_SECONDS` (default 60) of wall time:
- the command layer the GUI callbacks use (`SimThread.submit`, the same validation as the
  websocket path), from two threads, with values no page could even encode (None, huge ints,
  objects);
- the real websocket: two viser clients (`tests/viser_ws.py`) sending what a page can send,
  sliders at and beyond their extremes, NaN, strings, robot and preset switches, hierarchy
  edits, pushes, drags, reset, pause, single steps, malformed updates, share-link requests.

Both assert that the server logs no error and prints no traceback, that the simulation clock
keeps advancing, that every published state is finite, and that the demo still obeys a plain
command at the end. Seeded: the seed is in every failure message; `DCM_FUZZ_SEED=N` replays it
(the command sequences replay exactly; their timing against the simulation does not).
"""

from __future__ import annotations

import logging
import math
import os
import random
import threading
import time

import numpy as np

from dcm_stepping.controllers.hid.hierarchy import PRESETS
from dcm_stepping.controllers.hid.tasks import MOTION_TASKS
from dcm_stepping.controllers.planning.gait_parameters import PARAMETER_RANGES, GaitParameters
from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.thread import SimThread
from dcm_stepping.demo.web.presets import WEB_PRESETS

FUZZ_SECONDS = float(os.environ.get("DCM_FUZZ_SECONDS", "60"))
SEED = int(os.environ.get("DCM_FUZZ_SEED", str(random.SystemRandom().randrange(2**31))))
MEAN_INTERVAL_S = 0.02
MAX_STALL_S = 3.0  # running (not paused), the simulated clock moves at least this often


def finite_snapshot(s) -> bool:
    return bool(
        math.isfinite(s.t_s)
        and np.all(np.isfinite(s.bodies.positions_world))
        and np.all(np.isfinite(s.bodies.wxyz_world))
        and np.all(np.isfinite(s.com_world))
        and np.all(np.isfinite(s.dcm_world))
        and np.all(np.isfinite(s.dcm_desired_world))
        and np.all(np.isfinite(s.cop_world))
        and np.all(np.isfinite(s.push_force_world))
        and all(np.all(np.isfinite(p)) for p in s.feet_world.values())
    )


class Monitor(threading.Thread):
    """Reads the published state while the fuzz runs: finiteness, and whether the simulated
    clock moves (`max_stall_s`: the longest wall time, while not paused, in which it did not)."""

    def __init__(self, sim: SimThread) -> None:
        super().__init__(name="fuzz-monitor", daemon=True)
        self.sim, self.stop = sim, threading.Event()
        self.snapshots = self.bad = 0
        self.advanced_s = 0.0  # simulated seconds seen to pass (resets excluded)
        self.max_stall_s = 0.0
        self.first_bad = None

    def run(self) -> None:
        last = self.sim.latest()
        moved_at = time.monotonic()
        while not self.stop.wait(0.02):
            s, now = self.sim.latest(), time.monotonic()
            if s.paused:
                moved_at = now
            elif now - moved_at > self.max_stall_s:
                self.max_stall_s = now - moved_at
            if s.seq == last.seq:
                continue
            self.snapshots += 1
            if not finite_snapshot(s):
                self.bad += 1
                self.first_bad = self.first_bad or s
            if s.counters.resets == last.counters.resets and s.t_s > last.t_s:
                self.advanced_s += s.t_s - last.t_s
                moved_at = now
            last = s


def _pick(rng: random.Random, *options):
    return options[rng.randrange(len(options))]


def _number(rng: random.Random, low: float, high: float):
    """A value at, inside or beyond [low, high], or one that is no proper number at all."""
    return _pick(
        rng,
        low,
        high,
        rng.uniform(low, high),
        rng.uniform(low, high),
        low - abs(high - low) - 1.0,
        high + abs(high - low) + 1.0,
        float("nan"),
        float("inf"),
        -float("inf"),
        str(rng.uniform(low, high)),
        None,
        10**400,
        True,
        [low],
    )


def random_command(rng: random.Random, body_weight_n: float):
    """One command as a buggy or hostile page might send it."""
    names = [f.name for f in GaitParameters.__dataclass_fields__.values()]
    kind = rng.choices(
        (
            "param",
            "push",
            "reset",
            "robot",
            "preset",
            "hierarchy",
            "rank",
            "speed",
            "pause",
            "step",
            "garbage",
        ),
        weights=(6, 3, 1, 1, 1, 1, 3, 1, 2, 1, 1),
    )[0]
    if kind == "param":
        name = _pick(rng, *names, "no_such_parameter")
        if name in PARAMETER_RANGES:
            low, high, _, _ = PARAMETER_RANGES[name]
            return cmd.SetParameter(name, _number(rng, low, high))
        return cmd.SetParameter(name, _pick(rng, True, False, "true", 1, None))
    if kind == "push":
        return cmd.ApplyPush(
            _number(rng, 0.0, 2.0 * body_weight_n),
            _number(rng, -180.0, 180.0),
            _number(rng, *cmd.PUSH_DURATION_RANGE_S),
        )
    if kind == "reset":
        return cmd.Reset()
    if kind == "robot":
        return cmd.SwitchRobot(_pick(rng, "active", "passive", "hermes", None, 3))
    if kind == "preset":
        return cmd.LoadScenario(_pick(rng, *WEB_PRESETS, "moonwalk", None))
    if kind == "hierarchy":
        return cmd.SetHierarchyPreset(_pick(rng, *PRESETS, "best", None))
    if kind == "rank":
        return cmd.SetTaskRank(
            _pick(rng, *(t.name for t in MOTION_TASKS), "arms"),
            _pick(rng, None, 1, 2, 3, 4, 0, 7, -1, True, 1.5, "1"),
        )
    if kind == "speed":
        return cmd.SetSpeed(_number(rng, *cmd.SPEED_RANGE))
    if kind == "pause":  # mostly unpause: the clock must go on
        return cmd.SetPaused(rng.choices((False, True, "yes", None), weights=(6, 2, 1, 1))[0])
    if kind == "step":
        return cmd.SingleStep(_pick(rng, 1, 10, 10, 1000, 0, 1001, 2.5, None))
    return _pick(rng, "reset please", None, 42, object(), cmd)


def clean_logs(caplog) -> list[str]:
    return [f"{r.name}: {r.getMessage()}" for r in caplog.records if r.levelno >= logging.ERROR]


def finish_and_check(sim: SimThread, monitor: Monitor, seed: int) -> None:
    """After the fuzz: a plain walk, which must run."""
    monitor.stop.set()
    monitor.join(5)
    for command in (cmd.SetPaused(False), cmd.SetSpeed(1.0), cmd.LoadScenario("walk")):
        receipt = sim.submit(command)
        assert receipt.accepted, f"seed {seed}: {receipt.message}"
    # the clock, not the paused flag: with the twin view on, robot A is paused and stepped by it
    walking = sim.wait_for(lambda s: s.scenario == "walk" and s.speed == 1.0, 20)
    assert walking is not None, f"seed {seed}: the demo no longer obeys"
    later = sim.wait_for(lambda s: s.t_s > walking.t_s + 0.3, 20)
    assert later is not None, f"seed {seed}: the clock stopped"
    assert sim.alive and finite_snapshot(later), f"seed {seed}"
    assert monitor.bad == 0, f"seed {seed}: a non-finite state was published: {monitor.first_bad}"
    assert monitor.snapshots > 10 * FUZZ_SECONDS / 2 * 0.5, f"seed {seed}: few snapshots"


def test_fuzz_the_command_layer_from_two_threads(caplog):
    seconds = FUZZ_SECONDS / 2
    caplog.set_level(logging.WARNING)
    sim = SimThread("active", preset="walk")
    sim.start()
    monitor = Monitor(sim)
    monitor.start()
    body_weight_n = sim.latest().body_weight_n
    sent = [0, 0]
    accepted = [0, 0]
    failures: list[str] = []

    def client(k: int) -> None:
        rng = random.Random(SEED * 2 + k)
        deadline = time.monotonic() + seconds
        try:
            while time.monotonic() < deadline:
                receipt = sim.submit(random_command(rng, body_weight_n))
                sent[k] += 1
                accepted[k] += receipt.accepted
                time.sleep(min(rng.expovariate(1.0 / MEAN_INTERVAL_S), 0.2))
        except Exception as error:  # submit must never raise
            failures.append(repr(error))

    clients = [threading.Thread(target=client, args=(k,)) for k in range(2)]
    start = time.monotonic()
    try:
        for t in clients:
            t.start()
        for t in clients:
            t.join(seconds + 30)
        wall = time.monotonic() - start
        finish_and_check(sim, monitor, SEED)
        c = sim.latest().counters
        print(
            f"\nfuzz (command layer) seed {SEED}: {wall:.0f} s, 2 clients, {sum(sent)} inputs, "
            f"{c.refused} refused, {c.resets} resets, {c.falls} falls ({c.unstable} unstable), "
            f"{c.qp_failures} QP fallbacks, {c.errors} errors, "
            f"{monitor.advanced_s:.1f} s simulated (longest stall {monitor.max_stall_s:.2f} s), "
            f"{monitor.snapshots} snapshots checked"
        )
        assert not failures, f"seed {SEED}: submit raised: {failures[:3]}"
        assert c.errors == 0, f"seed {SEED}: {[e.message for e in sim.latest().events][-5:]}"
        assert clean_logs(caplog) == [], f"seed {SEED}: {clean_logs(caplog)[:5]}"
        assert c.refused >= sum(sent) - sum(accepted), f"seed {SEED}"
        assert monitor.max_stall_s < MAX_STALL_S, f"seed {SEED}: the clock stood still"
    finally:
        monitor.stop.set()
        sim.stop()


# -- the websocket ---------------------------------------------------------------------------
def random_page_input(rng: random.Random, client, robot_meshes: list[str]) -> str:
    """Send one input as a page (or something pretending to be one) would; returns its kind."""
    labels = client.kinds
    kind = rng.choices(
        ("slider", "checkbox", "dropdown", "button", "drag", "malformed", "camera", "share"),
        weights=(8, 3, 4, 4, 2, 1, 1, 0.2),
    )[0]
    if kind == "slider":
        label = _pick(rng, *sorted(k for k, v in labels.items() if v == "GuiSliderMessage"))
        low, high = client.ranges[label]
        value = _number(rng, low, high)
        if value == 10**400 or isinstance(value, list):
            value = _pick(rng, 1e308, -1e308, [low, high])  # msgpack has no such ints
        client.set(label, value)
    elif kind == "checkbox":
        label = _pick(rng, *sorted(k for k, v in labels.items() if v == "GuiCheckboxMessage"))
        if label == "Paused":  # mostly unpause: the clock must go on
            value = rng.choices((False, True, "false", 1, None), weights=(6, 2, 1, 1, 1))[0]
        else:
            value = _pick(rng, True, False, "false", 1, None)
        client.set(label, value)
    elif kind == "dropdown":
        label = _pick(rng, *sorted(k for k, v in labels.items() if v == "GuiDropdownMessage"))
        options = client.options.get(label, ())
        client.set(label, _pick(rng, *options, *options, "hermes", "9", "", 1, None))
    elif kind == "button":
        label = _pick(rng, *sorted(k for k, v in labels.items() if v == "GuiButtonMessage"))
        if label in ("Reset",) or label.startswith(("A:", "B:", "Stand")):
            if rng.random() < 0.5:  # presets and resets: fewer, or the robot never walks
                return "skipped"
        client.click(label)
    elif kind == "drag":
        mesh = _pick(rng, *robot_meshes)
        start = (rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(0.5, 1.1))
        end = _pick(
            rng,
            (start[0] + rng.uniform(-0.5, 0.5), start[1] + rng.uniform(-0.5, 0.5), start[2]),
            (float("nan"), 0.0, 1.0),
            (1e308, -1e308, 0.0),
        )
        for phase in ("start", "update", "end")[: rng.randrange(1, 4)]:  # maybe never ending
            client.drag(mesh, phase, start, end)
    elif kind == "malformed":
        uuid = _pick(rng, *client.controls_snapshot().values(), "no-such-uuid")
        client.send_update(
            uuid, _pick(rng, {"value": 1.0, "disabled": True}, {"update_cb": []}, {}, {"min": 5})
        )
    elif kind == "camera":
        from viser_ws import CAMERA

        position = _pick(rng, (3.0, -2.0, 1.2), (float("nan"), 0.0, 0.0), (1e30, 1e30, 1e30))
        client.send({**CAMERA, "position": position})
    else:
        client.send({"type": "ShareUrlRequest"})
    return kind


def test_fuzz_the_websocket_with_two_clients(caplog, capfd):
    from viser_ws import ViserWsClient, page_view

    from dcm_stepping.demo.web.app import DemoApp

    seconds = FUZZ_SECONDS / 2
    caplog.set_level(logging.WARNING)
    app = DemoApp(host="127.0.0.1", port=0, robot="active", preset="walk")
    app.start()
    clients, summary = [], "fuzz (websocket): did not finish"
    try:
        clients = [ViserWsClient(app.port).hello() for _ in range(2)]
        deadline = time.monotonic() + 20
        while len(app.views) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(app.server.get_clients()) == 2
        meshes = [m.name for m in page_view(app).scene.robot.meshes]
        monitor = Monitor(app.sim)
        monitor.start()
        sent = [0, 0]
        kinds: dict[str, int] = {}
        failures: list[str] = []

        def fuzz(k: int) -> None:
            rng = random.Random(SEED * 2 + 1000 + k)
            end = time.monotonic() + seconds
            try:
                while time.monotonic() < end:
                    kind = random_page_input(rng, clients[k], meshes)
                    kinds[kind] = kinds.get(kind, 0) + 1
                    sent[k] += kind != "skipped"
                    time.sleep(min(rng.expovariate(1.0 / MEAN_INTERVAL_S), 0.2))
            except Exception as error:
                failures.append(repr(error))

        threads = [threading.Thread(target=fuzz, args=(k,)) for k in range(2)]
        start = time.monotonic()
        for t in threads:
            t.start()
        for t in threads:
            t.join(seconds + 30)
        wall = time.monotonic() - start
        time.sleep(1.0)  # the last inputs reach the simulation
        finish_and_check(app.sim, monitor, SEED)
        c = app.sim.latest().counters
        guard = app.guard
        told = sum(title == "Refused" for client in clients for title, _ in client.notes())
        summary = (
            f"fuzz (websocket) seed {SEED}: {wall:.0f} s, 2 clients, {sum(sent)} inputs "
            f"{dict(sorted(kinds.items()))}, refused: {c.refused} commands + "
            f"{guard.refused_updates} messages ({told} 'Refused' notifications shown), "
            f"{guard.share_requests} share-link requests refused, {c.resets} resets, "
            f"{c.falls} falls ({c.unstable} unstable), {c.pushes} pushes, "
            f"{c.qp_failures} QP fallbacks, {c.errors} errors, "
            f"{monitor.advanced_s:.1f} s simulated (longest stall {monitor.max_stall_s:.2f} s)"
        )
        assert not failures, f"seed {SEED}: a client failed: {failures[:3]}"
        assert not any(client.closed.is_set() for client in clients), f"seed {SEED}: dropped"
        assert app._thread.is_alive(), f"seed {SEED}: the publisher died"
        assert c.errors == 0, f"seed {SEED}: {[e.message for e in app.sim.latest().events][-5:]}"
        assert clean_logs(caplog) == [], f"seed {SEED}: {clean_logs(caplog)[:5]}"
        assert monitor.max_stall_s < MAX_STALL_S, f"seed {SEED}: the clock stood still"
        assert c.refused > 0 and guard.refused_updates > 0 and told > 0, f"seed {SEED}"
        # the controls still work: a plain click from a page
        resets = c.resets
        clients[0].click("Reset")
        assert app.sim.wait_for(lambda s: s.counters.resets > resets, 10), f"seed {SEED}"
    finally:
        for client in clients:
            client.close()
        app.stop()
    err = capfd.readouterr().err
    with capfd.disabled():
        print("\n" + summary)
    assert "Traceback" not in err, f"seed {SEED}: {err[-3000:]}"
