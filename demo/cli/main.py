"""The command line: `dcm-stepping` (also `python -m dcm_stepping.demo`).

The contract (DESIGN.md): `serve` (the default), `robots`, `scenario`, `compare`, `bench`,
`push-sweep`, `soak`. Each subcommand is registered by the module that implements it.
"""

from __future__ import annotations

import argparse
import sys

from dcm_stepping.robots.registry import ROBOTS


def _cmd_robots(args: argparse.Namespace) -> int:
    from dcm_stepping.demo.cli.robots import format_robot_table, model_check_report

    if args.check is not None:
        report, passed = model_check_report(args.check)
        print(report)
        return 0 if passed else 1
    print(format_robot_table(), end="")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dcm-stepping",
        description=(
            "Stepping stabilization by DCM tracking and step adjustment (Khadiv et al. 2016): "
            "two simulated bipeds, a hierarchical inverse dynamics controller, headless "
            "scenarios of the paper's experiments."
        ),
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    robots = sub.add_parser("robots", help=f"list the robots ({', '.join(sorted(ROBOTS))})")
    robots.add_argument(
        "--check",
        metavar="NAME|PATH",
        help="compare MuJoCo and Pinocchio on this robot's model (a name or a spec file) and "
        "print every number compared; exit status 1 on a problem",
    )
    robots.set_defaults(func=_cmd_robots)
    from dcm_stepping.demo.cli import push_sweep as push_sweep_cli
    from dcm_stepping.demo.cli import scenario as scenario_cli
    from dcm_stepping.demo.cli import serve as serve_cli

    scenario_cli.add_parser(sub)
    from dcm_stepping.demo.cli import compare as compare_cli

    compare_cli.add_parser(sub)
    from dcm_stepping.demo.cli import bench as bench_cli

    bench_cli.add_parser(sub)
    push_sweep_cli.add_parser(sub)
    from dcm_stepping.demo.cli import record as record_cli

    record_cli.add_parser(sub)
    from dcm_stepping.demo.experiments import soak

    soak.add_parser(sub)
    serve_cli.add_parser(sub)
    from dcm_stepping.demo.exercise import cli as exercise_cli

    exercise_cli.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:  # the default command: the web demo with its defaults
        args = parser.parse_args(["serve"])
    try:
        return args.func(args)
    except ValueError as error:
        print(f"dcm-stepping: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
