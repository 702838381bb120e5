"""`dcm-stepping bench [--out DIR] [--duration-s D] [--qp-solver NAME[,NAME...]] [--repeat N]`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dcm_stepping.demo.cli.paths import writable_dir
from dcm_stepping.demo.experiments.bench import BENCH_SCENARIOS, DEFAULT_DURATION_S
from dcm_stepping.robots.registry import validate_robot_argument


def _names(value: str) -> tuple[str, ...]:
    names = tuple(v.strip() for v in value.split(",") if v.strip())
    if not names:
        raise argparse.ArgumentTypeError("expected one or more comma-separated names")
    return names


def add_parser(sub) -> None:
    from dcm_stepping.controllers.qp.backends.registry import DEFAULT_SOLVER, available_solvers

    p = sub.add_parser(
        "bench",
        help="time the closed loop of stand, walk and step-in-place; writes bench.json",
        description=(
            "Runs the scenarios headless in one process and reports, per tick, the wall time of "
            "the state conversion, Pinocchio terms, task assembly, each QP level, the whole "
            "controller and mj_step (median, p99, max), the real-time factor and the physics "
            "floor (MuJoCo alone replaying the same torques)."
        ),
    )
    p.add_argument("--out", type=Path, default=Path("out"), metavar="DIR", help="output folder")
    p.add_argument(
        "--duration-s",
        type=float,
        default=DEFAULT_DURATION_S,
        metavar="D",
        help=f"simulated seconds per scenario (default {DEFAULT_DURATION_S:g})",
    )
    p.add_argument(
        "--qp-solver",
        type=_names,
        default=(DEFAULT_SOLVER,),
        metavar="NAME[,NAME]",
        help="QP back end(s) of the cascade, or the readable cascade alone (textbook); side by "
        "side when several; installed: " + ", ".join(available_solvers()),
    )
    p.add_argument(
        "--scenarios",
        type=_names,
        default=BENCH_SCENARIOS,
        metavar="NAME[,NAME]",
        help=f"scenarios to run (default {','.join(BENCH_SCENARIOS)})",
    )
    p.add_argument(
        "--robot",
        type=validate_robot_argument,
        metavar="NAME|PATH",
        help="run every scenario on this robot (default: each scenario's own)",
    )
    p.add_argument(
        "--repeat",
        type=int,
        default=1,
        metavar="N",
        help="run every scenario N times, round after round, and report the median run "
        "(default 1; a shared machine varies by 10 %% between runs)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dcm_stepping.controllers.qp.backends.registry import check_solver
    from dcm_stepping.demo.experiments.bench import BENCH_VARIANTS, BenchSettings, run_bench
    from dcm_stepping.demo.experiments.bench_report import format_report, write_report
    from dcm_stepping.demo.experiments.scenarios import SCENARIOS

    known = (*SCENARIOS, *BENCH_VARIANTS)
    for name in args.scenarios:
        if name not in known:
            raise ValueError(f"unknown scenario {name!r}; scenarios: {', '.join(known)}")
    for name in args.qp_solver:
        check_solver(name)
    settings = BenchSettings(
        args.duration_s, tuple(args.scenarios), tuple(args.qp_solver), args.repeat, args.robot
    )

    def progress(message: str) -> None:
        print(f"  {message}", file=sys.stderr, flush=True)

    writable_dir(args.out)
    report = run_bench(settings, progress)
    print(format_report(report), end="")
    path = write_report(report, args.out)
    print(f"wrote {path}")
    return 0
