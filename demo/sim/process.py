"""A simulation in a process of its own, with `SimThread`'s interface: a student's robot.

`serve --sessions N` gives each student's page a `SimProcess`. Its child process runs a
`SimThread` and sends each published snapshot back (pickled: about 14 kB, 30 times a second);
commands go the other way, checked here first (`validate_for`, so the page gets its answer at
once) and again by the child's thread. The children are forked from a process that has loaded the
project once (multiprocessing's forkserver, started by `prepare_workers`), so a robot starts in
about a second. A process rather than a thread of the server, because:

- cores: threads of one Python process share one interpreter lock, so robots in threads hold real
  time on one core however many the machine has;
- memory: a process that ends gives all its memory back; a thread's leaves the allocator's
  high-water mark in the server;
- faults: a crash in compiled code ends one student's robot, not the class's server. The page
  is told (an "error" event) and its last picture stays.

The child ends when asked (`stop`), and on its own when the server goes away (its command pipe
closes).
"""

from __future__ import annotations

import dataclasses
import logging
import multiprocessing
import multiprocessing.forkserver
import threading
import time
from collections.abc import Callable
from multiprocessing.connection import Connection

from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.faults import InjectFault
from dcm_stepping.demo.sim.snapshot import SimEvent, Snapshot
from dcm_stepping.demo.sim.thread import (
    CommandReceipt,
    LatestSnapshot,
    SimThread,
    check_setup,
    validate_for,
)

log = logging.getLogger(__name__)
START_TIMEOUT_S = 60.0  # the child's first snapshot (a loaded machine is slow)
POLL_S = 0.5


def _context():
    """Forkserver where the platform has it (its server preloads this module), spawn elsewhere."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([__name__])
    return context


def prepare_workers() -> None:
    """Start the process the children are forked from, so that the first student does not wait
    for it to load the project."""
    if _context().get_start_method() == "forkserver":
        multiprocessing.forkserver.ensure_running()


def _child(
    robot: str, preset: str | None, publish_hz: float, commands: Connection, snapshots: Connection
) -> None:
    """The child process: a `SimThread`, its snapshots forwarded, commands applied."""
    sim = SimThread(robot, preset, publish_hz=publish_hz)
    snapshots.send(sim.latest())
    sim.start()
    done = threading.Event()

    def forward() -> None:
        sent = [sim.latest().seq]
        try:
            while not done.is_set():
                snapshot = sim.wait_for(lambda s: s.seq != sent[0], POLL_S)
                if snapshot is not None:
                    snapshots.send(snapshot)
                    sent[0] = snapshot.seq
        except OSError:  # the server went away
            done.set()

    sender = threading.Thread(target=forward, name="dcm-forward", daemon=True)
    sender.start()
    actions = {"submit": sim.submit, "hold": sim.hold, "inject": sim.inject}
    try:
        while not done.is_set():
            if commands.poll(POLL_S):
                kind, value = commands.recv()
                if kind == "stop":
                    break
                actions[kind](value)
    except (EOFError, OSError):  # the server went away
        pass
    finally:
        done.set()
        sim.stop()
        sender.join(2.0)


class SimProcess:
    """A `SimThread` in a child process: `start`, `submit` commands, read `latest()`, `stop`."""

    def __init__(self, robot: str = "active", preset: str | None = None, publish_hz: float = 30.0):
        check_setup(robot, preset, publish_hz)
        self._args = (robot, preset, publish_hz)
        self._publish_period_s = 1.0 / publish_hz
        self._held = False
        self._stopping = False
        self._refused = 0  # refused here, before reaching the child
        self._lock = threading.Lock()  # the command pipe, `_refused`
        self._process = None
        self._latest: LatestSnapshot | None = None
        self._reader: threading.Thread | None = None
        self.started_at = float("inf")

    # -- SimThread's interface ------------------------------------------------------------
    def start(self) -> None:
        """Start the child and wait for its first snapshot (at most `START_TIMEOUT_S`)."""
        context = _context()
        commands_child, self._commands = context.Pipe(duplex=False)
        self._snapshots, snapshots_child = context.Pipe(duplex=False)
        self._process = context.Process(
            target=_child,
            args=(*self._args, commands_child, snapshots_child),
            name="dcm-session",
            daemon=True,
        )
        self._process.start()
        commands_child.close()
        snapshots_child.close()
        try:
            if not self._snapshots.poll(START_TIMEOUT_S):
                raise RuntimeError(f"no first snapshot in {START_TIMEOUT_S:.0f} s")
            first = self._snapshots.recv()
        except (EOFError, OSError, RuntimeError) as error:
            self.stop()
            raise RuntimeError(f"the simulation process did not start: {error!r}") from error
        self._latest = LatestSnapshot(first)
        self.started_at = time.monotonic()
        self._reader = threading.Thread(target=self._read, name="dcm-session-reader", daemon=True)
        self._reader.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Ask the child to end, wait for it (at most `timeout_s`), kill it if it will not."""
        self._stopping = True
        if self._process is None:
            return
        self._send(("stop", None))
        self._process.join(timeout_s)
        if self._process.is_alive():
            log.warning("a simulation process did not stop in %.0f s: killed", timeout_s)
            self._process.kill()
            self._process.join(timeout_s)
        if self._reader is not None:
            self._reader.join(timeout_s)
        with self._lock:
            self._commands.close()
        self._snapshots.close()

    def hold(self, held: bool) -> None:
        if bool(held) != self._held:
            self._held = bool(held)
            self._send(("hold", self._held))

    @property
    def held(self) -> bool:
        return self._held

    @property
    def alive(self) -> bool:
        return self._process is not None and self._process.is_alive()

    @property
    def publish_period_s(self) -> float:
        return self._publish_period_s

    def latest(self) -> Snapshot:
        if self._latest is None:
            raise RuntimeError("the simulation process has not started")
        return self._latest.get()

    def wait_for(self, predicate: Callable[[Snapshot], bool], timeout_s: float) -> Snapshot | None:
        reader = self._reader
        return self._latest.wait_for(
            predicate, timeout_s, lambda: reader is not None and reader.is_alive()
        )

    def submit(self, command: object) -> CommandReceipt:
        try:
            checked = validate_for(command, self.latest())
        except Exception as error:  # CommandRefused, or anything a strange value raises
            message = str(error) if isinstance(error, cmd.CommandRefused) else repr(error)
            return self._refuse(message)
        if not self._send(("submit", checked)):
            return self._refuse("this robot's simulation has ended; reload the page")
        return CommandReceipt(True, "")

    def inject(self, fault: InjectFault, timeout_s: float = 5.0) -> None:
        if not isinstance(fault, InjectFault):
            raise TypeError(f"inject takes an InjectFault, not {type(fault).__name__}")
        if not self._send(("inject", fault)):
            raise RuntimeError("the simulation process has ended")

    # -- the pipes ------------------------------------------------------------------------
    def _send(self, message: tuple) -> bool:
        with self._lock:
            try:
                self._commands.send(message)
            except (OSError, ValueError):  # the child has gone, or the pipe is closed
                return False
        return True

    def _refuse(self, message: str) -> CommandReceipt:
        with self._lock:
            self._refused += 1
        return CommandReceipt(False, message)

    def _read(self) -> None:
        """Publish the child's snapshots (with the refusals counted here) until its pipe ends."""
        while True:
            try:
                snapshot = self._snapshots.recv()
            except (EOFError, OSError):
                break
            with self._lock:
                refused = self._refused
            if refused:
                counters = snapshot.counters
                counters = dataclasses.replace(counters, refused=counters.refused + refused)
                snapshot = dataclasses.replace(snapshot, counters=counters)
            self._latest.publish(snapshot)
        if not self._stopping:
            self._process.join(1.0)
            code = self._process.exitcode
            log.error("a simulation process ended by itself (exit code %s)", code)
            self._latest.publish(_ended(self._latest.get(), code))


def _ended(last: Snapshot, exit_code: int | None) -> Snapshot:
    """`last`, paused, with an event that tells the page its robot's process has ended."""
    seq = max((e.seq for e in last.events), default=0) + 1
    message = f"this robot's simulation ended (exit code {exit_code}); reload the page"
    event = SimEvent(seq, "error", message, last.t_s)
    return dataclasses.replace(last, seq=last.seq + 1, paused=True, events=(*last.events, event))
