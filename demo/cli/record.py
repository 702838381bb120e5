"""`dcm-stepping record NAME ... --out DIR`: a scenario run saved as a page that plays anywhere.

Writes `DIR/recording.html` (the 3D scene with a play / pause / scrub bar; it opens from disk,
with no server and no network) and `DIR/metrics.json`, the same as `scenario` writes. With
`--compare --a KEY=VALUE... --b KEY=VALUE...`: both robots side by side in one recording, and
what `compare` writes (`DIR/a/metrics.json`, `DIR/b/metrics.json`, `DIR/compare.png`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dcm_stepping.demo.cli.paths import writable_dir
from dcm_stepping.demo.cli.scenario import (
    add_scenario_arguments,
    metres_text,
    scenario_config_from,
)
from dcm_stepping.demo.compare.side_settings import SIDE_KEYS

RECORDING_FILE = "recording.html"


def add_parser(sub) -> None:
    p = sub.add_parser(
        "record",
        help="run a scenario headless and save its 3D scene as one HTML page that plays offline",
        description=(
            "Run a scenario as `scenario` does and write DIR/recording.html (open it in any "
            "browser, from disk or a static web host: play, pause, scrub) and DIR/metrics.json."
        ),
    )
    add_scenario_arguments(p)
    keys = ", ".join(SIDE_KEYS)
    p.add_argument(
        "--compare",
        action="store_true",
        help="record two runs side by side, A and B (as `compare`), on top of the options above",
    )
    p.add_argument("--a", nargs="*", default=[], metavar="KEY=VALUE", help=f"A's settings: {keys}")
    p.add_argument("--b", nargs="*", default=[], metavar="KEY=VALUE", help="B's settings")
    p.add_argument("--out", type=Path, default=Path("out"), metavar="DIR", help="output folder")
    p.set_defaults(func=run)


def _common_overrides(args: argparse.Namespace) -> dict:
    """The scenario options given, as `compare_setup` overrides (both sides get them)."""
    given = {
        "hierarchy": args.hierarchy,
        "step_adjustment": args.step_adjustment,
        "step_duration_scale": args.step_duration_scale,
        "push_force_fraction": args.push_force_fraction,
        "duration_s": args.duration_s,
    }
    return {field: value for field, value in given.items() if value is not None}


def run(args: argparse.Namespace) -> int:
    if args.compare:
        return run_compare(args)
    if args.a or args.b:
        raise ValueError("--a and --b set the two sides of --compare: add --compare")
    from dcm_stepping.demo.experiments.metrics import scenario_metrics
    from dcm_stepping.demo.recording.headless import record_scenario
    from dcm_stepping.demo.recording.writer import write_recording

    config = scenario_config_from(args)
    writable_dir(args.out)
    print(f"record {config.name}: robot {config.robot}, {config.duration_s:g} s simulated")
    recorded = record_scenario(config)
    result = recorded.result
    metrics = scenario_metrics(result)
    (args.out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    path = write_recording(
        args.out / RECORDING_FILE, [recorded.track], f"dcm-stepping: {recorded.track.label}"
    )
    verdict = f"FELL at {result.time_to_fall_s:.2f} s" if result.fell else "no fall"
    size_mb = path.stat().st_size / 1e6
    print(
        f"{verdict}; {metrics['steps_taken']} steps, "
        f"max DCM error {metres_text(metrics['max_dcm_error_m'])}; "
        f"{len(recorded.track.frames)} frames"
    )
    print(f"wrote {path} ({size_mb:.2f} MB; open it in a browser) and {args.out / 'metrics.json'}")
    sys.stdout.flush()
    return 0


def run_compare(args: argparse.Namespace) -> int:
    from dcm_stepping.demo.compare.headless import compare_setup, side_line, write_compare_outputs
    from dcm_stepping.demo.compare.side_settings import parse_side
    from dcm_stepping.demo.recording.headless import record_compare
    from dcm_stepping.demo.recording.writer import write_recording

    if not (args.a or args.b):
        raise ValueError("--compare needs the settings that differ: --a KEY=VALUE... --b ...")
    common = _common_overrides(args)
    setup = compare_setup(
        args.name,
        {**common, **parse_side(args.a, "a")},
        {**common, **parse_side(args.b, "b")},
        robot=args.robot,
    )
    writable_dir(args.out)
    print(f"record {args.name}: {setup.label_a} vs {setup.label_b}", flush=True)
    compared, run_a, run_b = record_compare(setup)
    written = write_compare_outputs(compared, args.out)
    path = write_recording(
        args.out / RECORDING_FILE,
        [run_a.track, run_b.track],
        f"dcm-stepping: {args.name}, {setup.label_a} vs {setup.label_b}",
    )
    print(side_line(setup.label_a, compared.result_a, compared.metrics_a))
    print(side_line(setup.label_b, compared.result_b, compared.metrics_b))
    size_mb = path.stat().st_size / 1e6
    print(f"wrote {path} ({size_mb:.2f} MB; open it in a browser), {', '.join(map(str, written))}")
    return 0
