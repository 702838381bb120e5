"""Find the passive robot's natural stepping time: sweep the step time T, record how long it
steps in place (and how far its lateral DCM strays) with and without step adjustment.

    python -m dcm_stepping.demo.experiments.timing_sweep [--durations 0.3,0.35,...]
        [--duration-s 10] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode
from dcm_stepping.demo.cli.paths import writable_dir
from dcm_stepping.demo.experiments.metrics import scenario_metrics
from dcm_stepping.demo.experiments.scenarios import run_scenario, scenario_config


def sweep(durations_s, step_adjustment, duration_s: float, scenario: str = "step-in-place"):
    """One run per step time; returns a list of flat result dicts."""
    rows = []
    for step_duration_s in durations_s:
        config = replace(
            scenario_config(scenario, step_adjustment=step_adjustment, duration_s=duration_s),
            step_duration_s=float(step_duration_s),
            step_duration_scale=1.0,
        )
        result = run_scenario(config)
        m = scenario_metrics(result)
        s = result.series
        lateral = np.abs(s["dcm_y"] - s["dcm_desired_y"])[s["step_index"] >= 2]
        rows.append(
            {
                "step_duration_s": float(step_duration_s),
                "step_adjustment": str(config.step_adjustment),
                "min_step_duration_s": m["min_step_duration_s"],
                "max_step_duration_s": m["max_step_duration_s"],
                "fell": m["fell"],
                "time_to_fall_s": m["time_to_fall_s"],
                "fall_reason": m["fall_reason"],
                "steps_taken": m["steps_taken"],
                "max_lateral_dcm_error_m": float(lateral.max()) if len(lateral) else None,
                "max_step_modification_m": m["max_step_modification_m"],
                "qp_failures": m["qp_failures"],
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m dcm_stepping.demo.experiments.timing_sweep", description=__doc__
    )
    parser.add_argument("--durations", default="0.3,0.35,0.4,0.45,0.5,0.55,0.6,0.7")
    parser.add_argument("--duration-s", type=float, default=10.0)
    parser.add_argument(
        "--step-adjustment",
        default="off,location",
        help="comma-separated modes: off, on (= location), location, timing (%(default)s)",
    )
    parser.add_argument("--out", type=Path, default=Path("out/timing_sweep"))
    args = parser.parse_args(argv)
    durations = [float(x) for x in args.durations.split(",")]
    try:
        modes = [StepAdjustmentMode.parse(m) for m in args.step_adjustment.split(",")]
    except ValueError as error:
        parser.error(str(error))
    try:
        writable_dir(args.out)
    except ValueError as error:
        parser.error(str(error))
    rows = [row for mode in modes for row in sweep(durations, mode, args.duration_s)]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "timing_sweep.json").write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
