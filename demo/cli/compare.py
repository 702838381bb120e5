"""`dcm-stepping compare SCENARIO --a KEY=VALUE... --b KEY=VALUE...`: one scenario run as A and
B, each in a process of its own; writes DIR/a/metrics.json, DIR/b/metrics.json and compare.png."""

from __future__ import annotations

import argparse
from pathlib import Path

from dcm_stepping.demo.cli.paths import writable_dir
from dcm_stepping.demo.compare.side_settings import SIDE_KEYS
from dcm_stepping.demo.experiments.scenarios import SCENARIOS
from dcm_stepping.robots.registry import validate_robot_argument


def add_parser(sub) -> None:
    keys = ", ".join(SIDE_KEYS)
    p = sub.add_parser(
        "compare",
        help="run one scenario twice, A and B differing in the settings you give; one figure",
        description=(
            f"Scenarios: {', '.join(SCENARIOS)}. Keys of --a and --b: {keys}. Both sides get the "
            "same push at the same simulated instant. Example: dcm-stepping compare walk-push "
            "--a step-adjustment=location --b step-adjustment=off"
        ),
    )
    p.add_argument("name", choices=list(SCENARIOS), metavar="SCENARIO", help=", ".join(SCENARIOS))
    p.add_argument("--a", nargs="*", default=[], metavar="KEY=VALUE", help=f"A's settings: {keys}")
    p.add_argument("--b", nargs="*", default=[], metavar="KEY=VALUE", help="B's settings")
    p.add_argument(
        "--robot",
        type=validate_robot_argument,
        metavar="NAME|PATH",
        help="both sides' robot: a name or a robot spec file",
    )
    p.add_argument("--out", type=Path, default=Path("out/compare"), metavar="DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dcm_stepping.demo.compare.headless import compare_setup, run_compare, side_line
    from dcm_stepping.demo.compare.side_settings import parse_side

    setup = compare_setup(
        args.name, parse_side(args.a, "a"), parse_side(args.b, "b"), robot=args.robot
    )
    writable_dir(args.out)
    c = setup.config_a
    print(f"compare {c.name}: robot {c.robot}, {setup.label_a} vs {setup.label_b}", flush=True)
    compared = run_compare(setup, args.out)
    print(side_line(setup.label_a, compared.result_a, compared.metrics_a))
    print(side_line(setup.label_b, compared.result_b, compared.metrics_b))
    print(f"wrote {args.out}/a/metrics.json, {args.out}/b/metrics.json, {args.out}/compare.png")
    return 0
