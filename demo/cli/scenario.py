"""`dcm-stepping scenario NAME ...`: a headless run that writes metrics.json and the figures."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from dcm_stepping.controllers.hid.hierarchy import PRESETS
from dcm_stepping.controllers.planning.gait_parameters import PARAMETER_RANGES
from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode
from dcm_stepping.demo.cli.paths import writable_dir
from dcm_stepping.demo.exercise.cli import add_exercise_argument
from dcm_stepping.demo.experiments.scenarios import SCENARIOS
from dcm_stepping.robots.registry import validate_robot_argument


def metres_text(value: float | None) -> str:
    """A length for the terminal, to the millimetre ("-" when there is none)."""
    return "-" if value is None else f"{value:.3f} m"


def step_adjustment_mode(value: str) -> StepAdjustmentMode:
    """argparse type of --step-adjustment: off, on (= location), location or timing."""
    try:
        return StepAdjustmentMode.parse(value)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def add_parser(sub) -> None:
    p = sub.add_parser(
        "scenario",
        help="run one of the paper's experiments headless; writes metrics.json and PNG figures",
        description="Scenarios: " + ", ".join(SCENARIOS),
    )
    add_scenario_arguments(p)
    p.add_argument("--out", type=Path, default=Path("out"), metavar="DIR", help="output folder")
    add_exercise_argument(p)
    p.set_defaults(func=run)


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """NAME and the scenario options (`scenario`, `record`); `scenario_config_from(args)`."""
    p.add_argument("name", choices=list(SCENARIOS), metavar="NAME", help=", ".join(SCENARIOS))
    p.add_argument(
        "--robot",
        type=validate_robot_argument,
        metavar="NAME|PATH",
        help="override the scenario's robot: a name or a robot spec file",
    )
    p.add_argument("--hierarchy", choices=list(PRESETS), help="override the robot's default preset")
    p.add_argument(
        "--step-adjustment",
        type=step_adjustment_mode,
        metavar="off|on|location|timing",
        help="off; location (= on): Eq. 6-8; timing: landing point and step time",
    )
    p.add_argument(
        "--step-duration-scale", type=float, metavar="S", help="multiply the step time T"
    )
    p.add_argument(
        "--push-force-fraction",
        type=float,
        metavar="F",
        help="push force as a fraction of body weight",
    )
    p.add_argument("--duration-s", type=float, metavar="D", help="simulated time in seconds")
    low, high, _, _ = PARAMETER_RANGES["turn_rate_deg_per_s"]
    p.add_argument(
        "--turn-rate-deg-per-s",
        type=turn_rate_deg_per_s,
        metavar="R",
        help=f"turn the plan's heading at R deg/s, left positive, within [{low:g}, {high:g}] "
        "(default 0: straight)",
    )
    p.add_argument(
        "--push-step",
        type=int,
        metavar="K",
        help="the push starts in step K (from the first lift-off)",
    )
    p.add_argument(
        "--push-phase", type=float, metavar="P", help="... at this fraction of the step, in [0, 1)"
    )
    p.add_argument(
        "--two-step-capture",
        action="store_const",
        const=True,
        help="location/timing: the landing point chosen with the next step (docs/push-map.md)",
    )


def turn_rate_deg_per_s(value: str) -> float:
    """argparse type of --turn-rate-deg-per-s: a number within the gait parameter's range."""
    low, high, unit, _ = PARAMETER_RANGES["turn_rate_deg_per_s"]
    try:
        rate = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {value!r}") from None
    if not (math.isfinite(rate) and low <= rate <= high):
        raise argparse.ArgumentTypeError(
            f"the turn rate must be within [{low:g}, {high:g}] {unit}, got {value}"
        )
    return rate


def scenario_config_from(args: argparse.Namespace):
    """The `ScenarioConfig` that `add_scenario_arguments`' options ask for."""
    from dcm_stepping.demo.experiments.scenarios import scenario_config

    return scenario_config(
        args.name,
        robot=args.robot,
        hierarchy=args.hierarchy,
        step_adjustment=args.step_adjustment,
        step_duration_scale=args.step_duration_scale,
        push_force_fraction=args.push_force_fraction,
        push_step=args.push_step,
        push_phase=args.push_phase,
        two_step_capture=args.two_step_capture,
        duration_s=args.duration_s,
        turn_rate_deg_per_s=args.turn_rate_deg_per_s,
    )


def run(args: argparse.Namespace) -> int:
    from dcm_stepping.demo.experiments.figures import write_figures
    from dcm_stepping.demo.experiments.metrics import scenario_metrics
    from dcm_stepping.demo.experiments.scenarios import run_scenario

    config = scenario_config_from(args)
    writable_dir(args.out)
    print(
        f"scenario {config.name}: robot {config.robot}, {config.duration_s:g} s simulated",
        flush=True,
    )

    def progress(t_s: float, duration_s: float) -> None:
        print(f"  {t_s:6.1f} / {duration_s:g} s", file=sys.stderr, flush=True)

    if args.exercise is None:
        result = run_scenario(config, progress)
    else:
        result = _run_on_exercise(args.exercise, config, progress)
        if result is None:
            return 2
    metrics = scenario_metrics(result)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    figures = write_figures(result, args.out)
    verdict = (
        f"FELL at {result.time_to_fall_s:.2f} s ({result.fall_reason})"
        if result.fell
        else "no fall"
    )
    print(
        f"{verdict}; {metrics['steps_taken']} steps, "
        f"max DCM error {metres_text(metrics['max_dcm_error_m'])}, "
        f"max modification {metrics['max_step_modification_m']:.3f} m, "
        f"step time {metrics['min_step_duration_s'] or 0:.3f}-"
        f"{metrics['max_step_duration_s'] or 0:.3f} s, "
        f"walked {metrics['distance_walked_m']:.2f} m, "
        f"heading {metrics['final_base_yaw_deg']:.1f} deg (plan "
        f"{metrics['final_plan_yaw_deg']:.1f}, "
        f"error up to {metrics['max_heading_error_deg']:.1f}), "
        f"real-time factor {metrics['real_time_factor']:.2f}, QP failures {metrics['qp_failures']}"
    )
    if metrics["first_qp_failure"]:
        print(f"first QP failure: {metrics['first_qp_failure']}")
    if metrics["joint_limit_ticks_dropped"]:
        dropped = metrics["joint_limit_ticks_dropped"]
        print(f"joint limits dropped on {dropped} ticks (rank 0 could not meet them)")
    print(f"wrote {args.out / 'metrics.json'} and {', '.join(str(f) for f in figures)}")
    return 0


def _run_on_exercise(path, config, progress):
    """`run_scenario` with the functions of the student's file `path` (None if they failed)."""
    from dcm_stepping.demo.exercise.plugin import ExercisePlugin
    from dcm_stepping.demo.exercise.status import StudentCodeError
    from dcm_stepping.demo.experiments.scenarios import build_simulation, run_scenario

    plugin = ExercisePlugin(path)
    if plugin.error is not None:
        raise ValueError(str(plugin.error))
    print(f"the robot runs your {', '.join(plugin.functions)} ({plugin.path.name})", flush=True)
    try:
        with plugin.installed():
            return run_scenario(config, progress, lambda c: plugin.prepare(build_simulation(c)))
    except StudentCodeError as error:
        print(f"dcm-stepping: your code stopped the run: {error}", file=sys.stderr)
        return None
