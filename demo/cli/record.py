"""`dcm-stepping record NAME ... --out DIR`: a scenario run saved as a page that plays anywhere.

Writes `DIR/recording.html` (the 3D scene with a play / pause / scrub bar; it opens from disk,
with no server and no network) and `DIR/metrics.json`, the same as `scenario` writes.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dcm_stepping.demo.cli.paths import writable_dir
from dcm_stepping.demo.cli.scenario import add_scenario_arguments, scenario_config_from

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
    p.add_argument("--out", type=Path, default=Path("out"), metavar="DIR", help="output folder")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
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
        f"{verdict}; {metrics['steps_taken']} steps, max DCM error {metrics['max_dcm_error_m']}; "
        f"{len(recorded.track.frames)} frames"
    )
    print(f"wrote {path} ({size_mb:.2f} MB; open it in a browser) and {args.out / 'metrics.json'}")
    sys.stdout.flush()
    return 0
