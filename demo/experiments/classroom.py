"""`python -m dcm_stepping.demo.experiments.classroom`: a room of students against `dcm-stepping
serve --sessions N`, as a separate server process. (Not run in CI but for a short version.)

`run_classroom` starts the server on loopback with a presenter's and a viewer's token (given in
its environment, as a teacher could), and `clients` students (websocket clients that send what
a page sends: `tests/viser_ws.py`, so the source checkout is needed) that, for `seconds`, each
connect with the viewer's token, stay a random while, push their robot now and then (the push
button with a random force, or a drag on the robot), and leave, now and then in the middle of a
drag, then come back after a random pause. Each gets a robot of its own while the server has
room, or watches the shared one. At the end, once all have left, the server must be alive and
take a new page, have logged no error, and its process tree (the server, the process the robots
are forked from, the robots still running) must hold about the memory (`MEMORY_TARGET_PCT`) and
the threads and processes it had at the start: after `SETTLE_S` and one student's visit, which
loads what a server loads once (the robot's drawing, viser's mesh export); the report has the
memory before that visit too. The server process alone must hold it as well: the tree's own
baseline would otherwise hide its growth.

`measure_capacity` adds students one by one, each after the last one's robot has run
`CAPACITY_SETTLE_S`, until the server makes one watch because a robot fell behind real time:
with N robots admitted then, N - 1 held real time on this machine (the shared robot is held
meanwhile: no page shows it).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import socket
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from dcm_stepping.demo.cli.paths import writable_dir
from dcm_stepping.demo.experiments.processes import TreeStatus, tree_status

MEMORY_TARGET_PCT = 5.0
SETTLE_S = 8.0  # the server's start: imports done, the shared robot walking
CAPACITY_SETTLE_S = 8.0
PRESENTER_TOKEN = "classroom-presenter-" + "0" * 12
VIEWER_TOKEN = "classroom-viewer-" + "0" * 15
PUSH_FORCE_RANGE = (0.05, 0.3)  # body weights


@dataclass(frozen=True)
class ClassroomSettings:
    clients: int = 10
    seconds: float = 120.0
    sessions: int = 10
    seed: int = 1
    stay_s: tuple[float, float] = (4.0, 25.0)
    away_s: tuple[float, float] = (0.5, 5.0)
    push_every_s: tuple[float, float] = (0.5, 3.0)
    settle_s: float = SETTLE_S  # wait after the server's start, s

    def __post_init__(self) -> None:
        if not 1 <= self.clients <= 64:
            raise ValueError(f"clients must be in [1, 64], got {self.clients}")
        if not 1.0 <= self.seconds <= 3600.0:
            raise ValueError(f"seconds must be in [1, 3600], got {self.seconds}")
        if not 0 <= self.sessions <= 64:
            raise ValueError(f"sessions must be in [0, 64], got {self.sessions}")


def _client_class():
    tests = Path(__file__).resolve().parents[2] / "tests"
    if not (tests / "viser_ws.py").exists():
        raise RuntimeError(f"needs the source checkout's websocket client ({tests}/viser_ws.py)")
    if str(tests) not in sys.path:
        sys.path.insert(0, str(tests))
    from viser_ws import ViserWsClient

    return ViserWsClient


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """`dcm-stepping serve` in a process of its own; its output is kept."""

    def __init__(self, sessions: int, preset_robot: str = "active") -> None:
        self.port = _free_port()
        env = {
            **os.environ,
            "DCM_STEPPING_TOKEN": PRESENTER_TOKEN,
            "DCM_STEPPING_VIEWER_TOKEN": VIEWER_TOKEN,
        }
        command = [sys.executable, "-m", "dcm_stepping.demo", "serve", "--port", str(self.port)]
        command += ["--sessions", str(sessions), "--robot", preset_robot]
        self.process = subprocess.Popen(
            command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        self.lines: list[str] = []
        self._ready = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        if not self._ready.wait(120.0):
            self.stop()
            raise RuntimeError("the server did not start: " + " | ".join(self.lines[-5:]))

    def _read(self) -> None:
        for line in self.process.stdout:
            self.lines.append(line.rstrip())
            if "viewers" in line and f":{self.port}/?token=" in line:
                self._ready.set()

    @property
    def alive(self) -> bool:
        return self.process.poll() is None

    def status(self) -> TreeStatus:
        return tree_status(self.process.pid)

    def errors(self) -> list[str]:
        return [line for line in self.lines if re.search(r"ERROR|Traceback|Exception", line)]

    def stop(self) -> None:
        if self.alive:
            self.process.terminate()
            try:
                self.process.wait(15.0)
            except subprocess.TimeoutExpired:
                self.process.kill()
        self._reader.join(5.0)


@dataclass
class _Tally:
    connections: int = 0
    own_robot: int = 0
    watching: int = 0
    pushes: int = 0
    drags: int = 0
    left_mid_drag: int = 0
    error_notices: int = 0
    client_failures: int = 0

    def add(self, **counts: int) -> None:
        with _LOCK:
            for name, n in counts.items():
                setattr(self, name, getattr(self, name) + n)


_LOCK = threading.Lock()


def _watching(client, timeout_s: float = 3.0) -> bool:
    """Whether the page was told it watches (the notice comes right after its panel)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if any(title == "Watching" for title, _ in client.notes()):
            return True
        time.sleep(0.1)
    return False


def _student(k: int, port: int, settings: ClassroomSettings, end: float, tally: _Tally) -> None:
    client_class = _client_class()
    rng = random.Random(settings.seed * 1000 + k)
    while time.monotonic() < end:
        try:
            client = client_class(port, token=VIEWER_TOKEN).hello(timeout_s=60.0)
        except Exception as error:  # a refused or failed connection is a failure
            tally.add(client_failures=1)
            print(f"student {k}: connection failed: {error!r}", file=sys.stderr, flush=True)
            time.sleep(1.0)
            continue
        try:
            watching = _watching(client)
            tally.add(connections=1, own_robot=not watching, watching=watching)
            leave = min(time.monotonic() + rng.uniform(*settings.stay_s), end)
            meshes = [n for n, o in client.owners.items() if "/robot_" in n and "/geom" in n and o]
            while time.monotonic() < leave:
                time.sleep(rng.uniform(*settings.push_every_s))
                if rng.random() < 0.6 or not meshes:
                    client.set("Force (body weights)", round(rng.uniform(*PUSH_FORCE_RANGE), 2))
                    client.click("Push")
                    tally.add(pushes=1)
                else:
                    mesh = rng.choice(meshes)
                    end_point = (rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), 0.9)
                    client.drag(mesh, "start", (0.0, 0.0, 0.9), (0.0, 0.0, 0.9))
                    client.drag(mesh, "update", (0.0, 0.0, 0.9), end_point)
                    if rng.random() < 0.2:  # leaves mid-drag
                        tally.add(left_mid_drag=1)
                        break
                    client.drag(mesh, "end", (0.0, 0.0, 0.9), end_point)
                    tally.add(drags=1)
            if client.closed.is_set():
                tally.add(client_failures=1)
            tally.add(error_notices=sum(title == "Error" for title, _ in client.notes()))
        finally:
            client.close()
        time.sleep(rng.uniform(*settings.away_s))


def _settle(server: Server, threads: int, timeout_s: float = 30.0) -> TreeStatus:
    """The server's status once its thread count is back to `threads` (or the timeout passed)."""
    deadline = time.monotonic() + timeout_s
    while server.status().threads > threads and time.monotonic() < deadline:
        time.sleep(0.5)
    time.sleep(2.0)  # a last publisher round
    return server.status()


def run_classroom(settings: ClassroomSettings, progress=print) -> dict:
    """The classroom run of the module docstring; the report as a JSON-able dict. Memory and
    threads are the server's process tree: the server, the process the students' robots are
    forked from, and the robots running at the time."""
    client_class = _client_class()
    server = Server(settings.sessions)
    try:
        time.sleep(settings.settle_s)
        cold = server.status()
        with client_class(server.port, token=VIEWER_TOKEN).hello(timeout_s=60.0) as first:
            first.click("Push")
            time.sleep(2.0)
        start = _settle(server, cold.threads)
        progress(
            f"server up (port {server.port}): {cold.rss_mb:.1f} MiB, after a first visit "
            f"{start.rss_mb:.1f} MiB ({start.processes} processes, the server "
            f"{start.server_rss_mb:.1f}), {start.threads} threads"
        )
        tally = _Tally()
        began = time.monotonic()
        end = began + settings.seconds
        students = [
            threading.Thread(target=_student, args=(k, server.port, settings, end, tally))
            for k in range(settings.clients)
        ]
        for student in students:
            student.start()
        rss_peak, threads_peak, processes_peak = start.rss_mb, start.threads, start.processes
        while any(s.is_alive() for s in students):
            time.sleep(1.0)
            now = server.status()
            rss_peak = max(rss_peak, now.rss_mb)
            threads_peak, processes_peak = (
                max(threads_peak, now.threads),
                max(processes_peak, now.processes),
            )
        for student in students:
            student.join()
        wall = time.monotonic() - began
        final = _settle(server, start.threads)
        alive = server.alive
        # still serving: one more page, with the presenter's token
        with client_class(server.port, token=PRESENTER_TOKEN).hello(timeout_s=60.0) as last:
            takes_pages = "Push" in last.controls_snapshot() and not last.closed.is_set()
        load = os.getloadavg()
        errors = server.errors()
        report = {
            "settings": asdict(settings),
            "wall_s": round(wall, 1),
            **asdict(tally),
            "server_alive": alive,
            "server_takes_a_new_page": takes_pages,
            "server_log_errors": len(errors),
            "server_log_error_lines": errors[:10],
            "rss_before_first_visit_mb": round(cold.rss_mb, 1),
            "rss_start_mb": round(start.rss_mb, 1),
            "rss_peak_mb": round(rss_peak, 1),
            "rss_end_mb": round(final.rss_mb, 1),
            "rss_change_pct": round(100.0 * (final.rss_mb - start.rss_mb) / start.rss_mb, 2),
            "server_rss_start_mb": round(start.server_rss_mb, 1),
            "server_rss_end_mb": round(final.server_rss_mb, 1),
            "server_rss_change_pct": round(
                100.0 * (final.server_rss_mb - start.server_rss_mb) / start.server_rss_mb, 2
            ),
            "processes_start": start.processes,
            "processes_peak": processes_peak,
            "processes_end": final.processes,
            "threads_start": start.threads,
            "threads_peak": threads_peak,
            "threads_end": final.threads,
            "load_average_1_5_15": [round(x, 2) for x in load],
            "cpus": os.cpu_count(),
        }
        report["passed"] = bool(
            alive
            and takes_pages
            and not errors
            and tally.error_notices == 0
            and tally.client_failures == 0
            and abs(report["rss_change_pct"]) <= MEMORY_TARGET_PCT
            and abs(report["server_rss_change_pct"]) <= MEMORY_TARGET_PCT
            and final.threads <= start.threads
            and final.processes <= start.processes
        )
        return report
    finally:
        server.stop()


def measure_capacity(max_sessions: int = 16, progress=print) -> dict:
    """How many robots of their own hold real time here, added one by one (module docstring)."""
    client_class = _client_class()
    server = Server(max_sessions)
    clients = []
    try:
        time.sleep(SETTLE_S)
        own, behind = 0, False
        reason = f"the cap of {max_sessions}"
        for _ in range(max_sessions + 1):
            client = client_class(server.port, token=VIEWER_TOKEN).hello(timeout_s=60.0)
            clients.append(client)
            if _watching(client):
                notes = [body for title, body in client.notes() if title == "Watching"]
                reason = notes[-1] if notes else "watching"
                behind = "capacity" in reason
                break
            own += 1
            load = os.getloadavg()[0]
            progress(f"{own} robots of their own running; load {load:.1f}")
            time.sleep(CAPACITY_SETTLE_S)
        return {
            "own_robots_admitted": own,
            "own_robots_holding_real_time": own - 1 if behind else own,
            "stopped_by": reason,
            "load_average_1_5_15": [round(x, 2) for x in os.getloadavg()],
            "cpus": os.cpu_count(),
        }
    finally:
        for client in clients:
            client.close()
        server.stop()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m dcm_stepping.demo.experiments.classroom", description=__doc__
    )
    parser.add_argument("--clients", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--sessions", type=int, default=10, help="the server's --sessions")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--capacity", action="store_true", help="measure how many robots hold real time instead"
    )
    parser.add_argument("--out", type=Path, default=Path("out/classroom"), metavar="DIR")
    args = parser.parse_args(argv)
    try:
        writable_dir(args.out)
        if args.capacity:
            report = measure_capacity(max(args.sessions, 1))
            name = "capacity.json"
        else:
            settings = ClassroomSettings(args.clients, args.seconds, args.sessions, args.seed)
            report = run_classroom(settings)
            name = "classroom.json"
    except (ValueError, RuntimeError) as error:
        parser.error(str(error))
    path = args.out / name
    path.write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))
    print(f"wrote {path}")
    return 0 if report.get("passed", True) else 1


if __name__ == "__main__":
    raise SystemExit(main())
