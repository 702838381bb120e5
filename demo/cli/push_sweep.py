"""`dcm-stepping push-sweep [...]`: the push-recovery map and the random push protocol; writes
DIR/push_sweep.json and the PNG figures."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dcm_stepping.demo.cli.paths import writable_dir
from dcm_stepping.demo.push_sweep.settings import (
    DEFAULT_MODES,
    DEFAULT_PHASES,
    DEFAULT_PUSH_STEPS,
    MODE_NAMES,
    SweepSettings,
    parse_modes,
)
from dcm_stepping.robots.registry import validate_robot_argument

_DEFAULTS = SweepSettings()


def _phases(value: str) -> tuple[float, ...]:
    try:
        phases = tuple(float(v) for v in value.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated fractions of the step in [0, 1), got {value!r}"
        ) from None
    if not phases:
        raise argparse.ArgumentTypeError("expected one or more fractions of the step in [0, 1)")
    for phase in phases:
        if not 0 <= phase < 1:  # also rejects nan
            raise argparse.ArgumentTypeError(
                f"each phase must be a fraction of the step in [0, 1), got {phase:g}"
            )
    return phases


def _push_steps(value: str) -> tuple[int, ...]:
    """--push-steps 2,3: the steps pushed, comma-separated (even: left stance foot)."""
    try:
        steps = tuple(int(v) for v in value.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated step numbers in [0, 100], got {value!r}"
        ) from None
    if not steps or len(set(steps)) != len(steps) or not all(0 <= k <= 100 for k in steps):
        raise argparse.ArgumentTypeError(
            f"expected distinct step numbers in [0, 100], comma-separated; got {value!r}"
        )
    return steps


def _modes(value: str) -> tuple:
    """--modes off,location,timing: step adjustment modes, comma-separated (on = location)."""
    names = [v.strip() for v in value.split(",") if v.strip()]
    if not names:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated step adjustment modes from {MODE_NAMES}; got {value!r}"
        )
    try:
        return parse_modes(names)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _bounded(kind, low, high, what: str):
    def parse(value: str):
        try:
            number = kind(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a number, got {value!r}") from None
        if not low <= number <= high:  # also rejects nan
            raise argparse.ArgumentTypeError(f"{what} must be in [{low}, {high}], got {value}")
        return number

    return parse


def add_parser(sub) -> None:
    d = _DEFAULTS
    p = sub.add_parser(
        "push-sweep",
        help="largest survivable push per direction and moment, and a seeded random protocol; "
        "writes push_sweep.json and polar plots",
        description=(
            "The walking robot is pushed on the pelvis from evenly spaced directions at every 5 %% "
            "of two consecutive steps (one on each stance foot); for each (step adjustment mode, "
            "step, moment, direction) the largest push it survives is found by bisection on the "
            "force (or, with --force-fraction, whether it survives that one push), and the worst "
            "moment of each direction is reported. Then a seeded set of random "
            "pushes runs in every mode. The modes: off (the feet land on the plan), location "
            "(the paper, Eq. 6-8) and timing (landing point and step time). Survived = no fall "
            "within 3 s after the push. Runs on all local cores, or on a Dask cluster with "
            "--scheduler; the numbers do not depend on the executor. The options below shrink "
            "a sweep."
        ),
    )
    p.add_argument(
        "--robot",
        type=validate_robot_argument,
        default=d.robot,
        metavar="NAME|PATH",
        help="robot name or spec file (default %(default)s)",
    )
    p.add_argument(
        "--seed", type=int, default=d.seed, metavar="N", help="random protocol seed (%(default)s)"
    )
    p.add_argument(
        "--workers",
        type=_bounded(int, 1, 4096, "--workers"),
        metavar="K",
        help="local worker processes (default: all cores)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the Dask distributed cluster at ADDRESS (e.g. tcp://host:8786; needs the "
        "optional extra: pip install 'dcm-stepping[dask]')",
    )
    p.add_argument(
        "--directions",
        type=_bounded(int, 1, 360, "--directions"),
        default=d.directions,
        metavar="N",
        help="push directions, every 360/N deg from forward (%(default)s)",
    )
    p.add_argument(
        "--phases",
        type=_phases,
        default=DEFAULT_PHASES,
        metavar="P[,P...]",
        help="moments of the step, fractions in [0, 1) (default: every 5 %%, "
        + ",".join(f"{x:g}" for x in DEFAULT_PHASES[:3])
        + ",...)",
    )
    p.add_argument(
        "--modes",
        type=_modes,
        default=DEFAULT_MODES,
        metavar="M[,M...]",
        help="step adjustment modes to compare, each push runs in every one: "
        f"{MODE_NAMES} (default " + ",".join(m.value for m in DEFAULT_MODES) + ")",
    )
    p.add_argument(
        "--random-pushes",
        type=_bounded(int, 0, 100_000, "--random-pushes"),
        default=d.random_pushes,
        metavar="N",
        help="pushes of the random protocol (%(default)s)",
    )
    p.add_argument(
        "--random-max-fraction",
        type=_bounded(float, 0.001, 5.0, "--random-max-fraction"),
        default=d.random_max_fraction,
        metavar="F",
        help="largest random push, fraction of body weight (%(default)s)",
    )
    p.add_argument(
        "--max-fraction",
        type=_bounded(float, 0.001, 5.0, "--max-fraction"),
        default=d.max_fraction,
        metavar="F",
        help="top of the bisection bracket, fraction of body weight (%(default)s)",
    )
    p.add_argument(
        "--bisection-tolerance",
        type=_bounded(float, 1e-4, 5.0, "--bisection-tolerance"),
        default=d.bisection_tolerance,
        metavar="F",
        help="final bracket width, fraction of body weight (%(default)s)",
    )
    p.add_argument(
        "--push-steps",
        "--push-step",
        dest="push_steps",
        type=_push_steps,
        default=DEFAULT_PUSH_STEPS,
        metavar="I[,I...]",
        help="the steps (from the first lift-off) the pushes start in; even steps stand on the "
        "left foot (default " + ",".join(str(k) for k in DEFAULT_PUSH_STEPS) + ")",
    )
    p.add_argument(
        "--force-fraction",
        type=_bounded(float, 0.001, 5.0, "--force-fraction"),
        default=None,
        metavar="F",
        help="instead of bisecting, push every cell once with F of body weight and map "
        "survived / fell (0.1: the paper's push)",
    )
    p.add_argument(
        "--post-push-s",
        type=_bounded(float, 0.1, 60.0, "--post-push-s"),
        default=d.post_push_s,
        metavar="S",
        help="survived = no fall this long after the push ends (%(default)s s)",
    )
    p.add_argument(
        "--two-step-capture",
        action="store_true",
        help="the location and timing modes choose the landing point with the next step "
        "(docs/push-map.md)",
    )
    p.add_argument("--out", type=Path, default=Path("out"), metavar="DIR", help="output folder")
    p.set_defaults(func=run)


_CELL = 32  # "0.300 (0.88 m/s) step 12 45 %" and room


def _moment(cell: dict) -> str:
    return f"step {cell['push_step']} {100 * cell['phase']:g} %"


def _format_summary(summary: dict) -> str:
    """Per direction and mode: the largest push at the worst moment and that moment, or (a
    survive/fall map) how many moments fell and which; then the random protocol per mode."""
    modes = summary["modes"]
    fractions, velocities = summary["max_push_fraction"], summary["max_push_velocity_mps"]
    worst, falls = summary["worst_moment"], summary["falls"]
    force = summary["force_fraction"]
    if force is None:
        title = (
            "largest survived push per direction, fraction of body weight (velocity change), "
            "at the worst moment of the pushed steps"
        )
    else:
        title = f"push of {force:g} of body weight: moments that fell, per direction"
    lines = [title, f"{'direction':<13}" + "".join(f"{m:<{_CELL}}" for m in modes).rstrip()]
    for d in fractions[modes[0]]:
        if force is None:
            texts = [
                f"{fractions[m][d]:.3f} ({velocities[m][d]:.2f} m/s) {_moment(worst[m][d])}"
                for m in modes
            ]
        else:
            texts = [f"{len(falls[m][d])} fell" for m in modes]
        lines.append(f"{d:>7} deg  " + "".join(f"{t:<{_CELL}}" for t in texts).rstrip())
    if force is not None:
        for m in modes:
            for d, cells in falls[m].items():
                if cells:
                    lines.append(f"  {m}, {d} deg: " + ", ".join(_moment(c) for c in cells))
    rates = summary["random_survival_rate"]
    if summary["random_pushes"]:
        lines.append(
            f"random protocol ({summary['random_pushes']} pushes up to "
            f"{summary['random_max_fraction']:g}, seed {summary['seed']}): survived "
            + ", ".join(f"{m} {100 * rates[m]:.0f} %" for m in modes)
        )
    return "\n".join(lines) + "\n"


def settings_from_args(args: argparse.Namespace) -> SweepSettings:
    return SweepSettings(
        robot=args.robot,
        seed=args.seed,
        directions=args.directions,
        phases=tuple(args.phases),
        modes=tuple(args.modes),
        random_pushes=args.random_pushes,
        random_max_fraction=args.random_max_fraction,
        max_fraction=args.max_fraction,
        bisection_tolerance=args.bisection_tolerance,
        push_steps=tuple(args.push_steps),
        force_fraction=args.force_fraction,
        post_push_s=args.post_push_s,
        two_step_capture=args.two_step_capture,
    )


def run(args: argparse.Namespace) -> int:
    from dcm_stepping.demo.cli.progress_bar import ProgressBar
    from dcm_stepping.demo.push_sweep.executors import make_runner
    from dcm_stepping.demo.push_sweep.figures import write_sweep_figures
    from dcm_stepping.demo.push_sweep.sweep import run_sweep

    settings = settings_from_args(args)
    writable_dir(args.out)
    runner = make_runner(args.workers, args.scheduler)
    modes = "/".join(m.value for m in settings.modes)
    per_cell = (
        f"{settings.bisection_steps} bisection steps each"
        if settings.force_fraction is None
        else f"one push of {settings.force_fraction:g} each"
    )
    with runner:
        print(
            f"push-sweep: robot {settings.robot}, {settings.directions} directions x "
            f"{len(settings.phases)} moments x steps "
            f"{','.join(str(k) for k in settings.push_steps)} x {modes}, {per_cell}, "
            f"{settings.random_pushes} random "
            f"pushes x {modes} (seed {settings.seed}): "
            f"{settings.simulations} simulations on {runner.name}",
            flush=True,
        )
        bar = ProgressBar(settings.simulations, "push-sweep", sys.stderr)
        try:
            result = run_sweep(settings, runner, bar.update)
        finally:
            bar.close()
    sweep = result.to_json()
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "push_sweep.json"
    path.write_text(json.dumps(sweep, indent=2) + "\n")
    figures = write_sweep_figures(sweep, args.out)
    print(_format_summary(sweep["summary"]), end="")
    print(
        f"{sweep['run']['simulations']} simulations, {sweep['run']['simulated_s']:.0f} s simulated "
        f"in {sweep['run']['wall_time_s']:.0f} s wall; wrote {path} and "
        + ", ".join(str(f) for f in figures)
    )
    return 0
