"""`dcm-stepping soak --minutes M`: the demo's simulation loop for a long time, pushed now and
then; does memory stay flat, does anything raise, how fast does it run? (Not run in CI.)

It runs the web page's own loop (`SimThread`: the same commands, validation and snapshots; with
`--web` also the viser server and its publisher, with no page connected) walking with the
robot's default preset, and every `--push-interval-s` seconds (wall time, jittered by a
quarter) submits a random push: uniform direction, force up to `--push-max-fraction` of the
body weight, 0.1 to 0.4 s. `--fault-interval-s` also injects a random fault of `demo.sim.faults`
that often. Every sample period (a minute, or a tenth of a short run) it prints and keeps: the
resident memory, the falls, resets, errors and QP failures so far, and the real-time factor of
that period. `DIR/soak.json` has them all; memory growth is measured from the first sample
(imports and solver set-up are done by then) to the end. Exit status 1 if the loop died or,
without injected faults, anything logged an error.
"""

from __future__ import annotations

import argparse
import json
import logging
import random
import resource
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from dcm_stepping.demo.cli.paths import writable_dir
from dcm_stepping.demo.experiments.processes import process_status
from dcm_stepping.robots.registry import spec_path, validate_robot_argument

MEMORY_TARGET_PCT = 10.0
MAX_SAMPLE_PERIOD_S = 60.0


def rss_mb() -> float:
    """Resident memory of this process now (peak if /proc is missing), in MiB."""
    rss, _threads = process_status("self")
    return rss or resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class _ErrorCount(logging.Handler):
    """Counts log records at ERROR and above (tracebacks the loop caught)."""

    def __init__(self) -> None:
        super().__init__(logging.ERROR)
        self.count = 0
        self.first: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.count += 1
        if len(self.first) < 5:
            self.first.append(f"{record.name}: {record.getMessage()}")


@dataclass(frozen=True)
class SoakSettings:
    minutes: float
    robot: str = "active"
    seed: int = 0
    push_interval_s: float = 5.0
    push_max_fraction: float = 0.25
    fault_interval_s: float = 0.0
    web: bool = False

    def __post_init__(self) -> None:
        if not 0 < self.minutes <= 24 * 60:
            raise ValueError(f"minutes must be in (0, 1440], got {self.minutes}")
        spec_path(self.robot)  # an unknown robot lists the known ones
        if not 0.2 <= self.push_interval_s <= 3600:
            raise ValueError(f"push interval must be in [0.2, 3600] s, got {self.push_interval_s}")
        if not 0 <= self.push_max_fraction <= 2:
            raise ValueError(f"push max fraction must be in [0, 2], got {self.push_max_fraction}")
        if self.fault_interval_s and not 0.2 <= self.fault_interval_s <= 3600:
            raise ValueError(
                f"fault interval must be 0 or in [0.2, 3600] s, got {self.fault_interval_s}"
            )


def _counts(c) -> dict:
    """The `Counters` a soak reports."""
    names = ("falls", "unstable", "resets", "errors", "qp_failures", "pushes")
    return {name: getattr(c, name) for name in names}


def run_soak(settings: SoakSettings, progress=print) -> dict:
    """Run the soak of `settings`; the report as a JSON-able dict."""
    from dcm_stepping.demo.sim import commands as cmd
    from dcm_stepping.demo.sim.faults import Fault, InjectFault
    from dcm_stepping.demo.sim.thread import SimThread
    from dcm_stepping.demo.web.presets import DEFAULT_PRESET

    errors = _ErrorCount()
    logging.getLogger().addHandler(errors)
    rng = random.Random(settings.seed)
    app = None
    if settings.web:
        from dcm_stepping.demo.web.app import DemoApp

        app = DemoApp(port=0, robot=settings.robot, preset=DEFAULT_PRESET.get(settings.robot))
        app.start()
        sim = app.sim
    else:
        sim = SimThread(settings.robot, preset=DEFAULT_PRESET.get(settings.robot))
        sim.start()
    dt_s = 1e-3  # one control tick = one MuJoCo step of 1 ms (DESIGN.md)
    duration_s = 60.0 * settings.minutes
    period_s = min(MAX_SAMPLE_PERIOD_S, max(duration_s / 10.0, 1.0))
    start = time.monotonic()
    rss_start = rss_mb()
    samples: list[dict] = []
    pushes_sent = pushes_refused = faults = 0
    next_push = start + settings.push_interval_s * rng.uniform(0.75, 1.25)
    next_fault = start + settings.fault_interval_s if settings.fault_interval_s else float("inf")
    next_sample, last_wall, last_ticks = start + period_s, start, 0
    weight_n = sim.latest().body_weight_n
    try:
        while (now := time.monotonic()) < start + duration_s and sim.alive:
            if now >= next_push:
                command = cmd.ApplyPush(
                    rng.uniform(0.0, settings.push_max_fraction) * weight_n,
                    rng.uniform(-180.0, 180.0),
                    rng.uniform(0.1, 0.4),
                )
                receipt = sim.submit(command)
                pushes_sent += 1
                pushes_refused += not receipt.accepted
                next_push = now + settings.push_interval_s * rng.uniform(0.75, 1.25)
            if now >= next_fault:
                sim.inject(InjectFault(rng.choice(list(Fault)), ticks=rng.randint(1, 20)))
                faults += 1
                next_fault = now + settings.fault_interval_s
            if now >= next_sample:
                snapshot = sim.latest()
                c = snapshot.counters
                rtf = (c.ticks - last_ticks) * dt_s / (now - last_wall)
                sample = {
                    "minute": round((now - start) / 60.0, 3),
                    "rss_mb": round(rss_mb(), 1),
                    "real_time_factor": round(rtf, 3),
                    **_counts(c),
                }
                samples.append(sample)
                progress(
                    f"[{sample['minute']:6.2f} min] RSS {sample['rss_mb']:.1f} MiB, RTF "
                    f"{rtf:.2f}, falls {c.falls}, resets {c.resets}, errors {c.errors}, "
                    f"QP failures {c.qp_failures}, pushes {c.pushes}"
                )
                next_sample, last_wall, last_ticks = now + period_s, now, c.ticks
            time.sleep(0.05)
        final = sim.latest()
        alive = sim.alive
    finally:
        if app is not None:
            app.stop()
        else:
            sim.stop()
        logging.getLogger().removeHandler(errors)
    wall_s = time.monotonic() - start
    c = final.counters
    rss_end = rss_mb()
    rss_warm = samples[0]["rss_mb"] if samples else rss_start
    growth_pct = 100.0 * (rss_end - rss_warm) / rss_warm
    return {
        "minutes": settings.minutes,
        "robot": settings.robot,
        "seed": settings.seed,
        "web": settings.web,
        "push_interval_s": settings.push_interval_s,
        "push_max_fraction": settings.push_max_fraction,
        "fault_interval_s": settings.fault_interval_s,
        "wall_s": round(wall_s, 1),
        "simulated_s": round(c.ticks * dt_s, 1),
        "real_time_factor": round(c.ticks * dt_s / wall_s, 3),
        "rss_start_mb": round(rss_start, 1),
        "rss_first_sample_mb": rss_warm,
        "rss_end_mb": round(rss_end, 1),
        "rss_growth_pct": round(growth_pct, 2),
        "memory_flat": abs(growth_pct) <= MEMORY_TARGET_PCT,
        **_counts(c),
        "pushes_sent": pushes_sent,
        "pushes_refused": pushes_refused,
        "faults_injected": faults,
        "logged_errors": errors.count,
        "first_logged_errors": errors.first,
        "thread_alive": alive,
        "samples": samples,
    }


def add_parser(sub) -> None:
    p = sub.add_parser(
        "soak",
        help="run the demo's loop for M minutes with random pushes: memory, falls, speed",
        description=(
            "Walk with periodic random pushes for M minutes in the web demo's simulation loop "
            "(headless); print and write resident memory, falls, resets, errors and the "
            "real-time factor over time (DIR/soak.json). Target: memory flat within 10 % over "
            "30 minutes, no exception."
        ),
    )
    p.add_argument("--minutes", type=float, required=True, metavar="M", help="wall minutes")
    p.add_argument(
        "--robot",
        type=validate_robot_argument,
        default="active",
        metavar="NAME|PATH",
        help="robot name or spec file (default active)",
    )
    p.add_argument("--seed", type=int, default=0, metavar="N", help="pushes' seed (default 0)")
    p.add_argument(
        "--push-interval-s", type=float, default=5.0, metavar="S", help="default 5 s (wall)"
    )
    p.add_argument(
        "--push-max-fraction",
        type=float,
        default=0.25,
        metavar="F",
        help="largest push, in body weights (default 0.25)",
    )
    p.add_argument(
        "--fault-interval-s",
        type=float,
        default=0.0,
        metavar="S",
        help="also inject a random fault (demo.sim.faults) every S s (default 0: none)",
    )
    p.add_argument("--web", action="store_true", help="also run the viser server and publisher")
    p.add_argument("--out", type=Path, default=Path("out/soak"), metavar="DIR", help="output")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    settings = SoakSettings(
        args.minutes,
        args.robot,
        args.seed,
        args.push_interval_s,
        args.push_max_fraction,
        args.fault_interval_s,
        args.web,
    )
    writable_dir(args.out)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    report = run_soak(settings, progress=lambda line: print(line, flush=True))
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "soak.json"
    path.write_text(json.dumps(report, indent=2) + "\n")
    flat = "met" if report["memory_flat"] else "NOT met"
    print(
        f"soak {report['wall_s']:.0f} s ({report['simulated_s']:.0f} s simulated, RTF "
        f"{report['real_time_factor']:.2f}): RSS {report['rss_start_mb']:.1f} MiB at start, "
        f"{report['rss_first_sample_mb']:.1f} after the first sample, {report['rss_end_mb']:.1f} "
        f"at the end ({report['rss_growth_pct']:+.1f} %, target within "
        f"{MEMORY_TARGET_PCT:g} %: {flat}); falls {report['falls']} "
        f"({report['unstable']} unstable), resets {report['resets']}, errors {report['errors']}, "
        f"logged errors {report['logged_errors']}, QP failures {report['qp_failures']}, "
        f"pushes {report['pushes']}"
    )
    print(f"wrote {path}")
    # injected faults log their errors on purpose; without them any logged error counts
    bad = not report["thread_alive"] or (report["logged_errors"] and not args.fault_interval_s)
    if bad:
        print(f"errors: {report['first_logged_errors']}", file=sys.stderr)
    return 1 if bad else 0
