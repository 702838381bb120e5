"""Measure the passive robot's pendulum frequency w from its own stepping in place.

    python -m dcm_stepping.demo.experiments.identify_pendulum [--robot passive]
        [--step-duration-s T] [--duration-s D]

Runs stepping in place with step adjustment, then fits x'' = w^2 (x - p) to the lateral CoM
(x) over the stance foot (p) in single support from the third step on
(:mod:`controllers.lipm.pendulum_fit`), and prints w next to the value the controller uses
(`RobotSpec.pendulum_frequency_rad_s`) and sqrt(g / z).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import numpy as np

from dcm_stepping.controllers.lipm.pendulum import natural_frequency
from dcm_stepping.controllers.lipm.pendulum_fit import PendulumFit, fit_pendulum_frequency
from dcm_stepping.demo.experiments.scenarios import ScenarioResult, run_scenario, scenario_config
from dcm_stepping.robots.spec import get_robot_spec


def lateral_fit(result: ScenarioResult, first_step: int = 2) -> PendulumFit:
    """The fit of a scenario's lateral CoM against the stance foot, single support only."""
    s = result.series
    t = s["t_s"]
    if len(t) < 3:
        raise ValueError("the run is too short to fit a pendulum frequency")
    swing_left = s["swing_is_left"] > 0.5
    pivot_y = np.where(swing_left, s["right_y"], s["left_y"])
    mask = (s["single_support"] > 0.5) & (s["step_index"] >= first_step)
    return fit_pendulum_frequency(s["com_y"], pivot_y, float(np.median(np.diff(t))), mask)


def identify(robot: str, step_duration_s: float, duration_s: float) -> dict:
    config = replace(
        scenario_config("step-in-place", robot=robot, step_adjustment=True, duration_s=duration_s),
        step_duration_s=step_duration_s,
    )
    result = run_scenario(config)
    fit = lateral_fit(result)
    spec = get_robot_spec(robot)
    return {
        "robot": robot,
        "step_duration_s": step_duration_s,
        "simulated_s": float(result.series["t_s"][-1]),
        "fell": result.fell,
        "fitted_frequency_rad_s": fit.frequency_rad_s,
        "residual_ratio": fit.residual_ratio,
        "samples": fit.samples,
        "controller_frequency_rad_s": spec.pendulum_frequency_rad_s,
        "sqrt_g_over_com_height_rad_s": natural_frequency(spec.com_height_m),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m dcm_stepping.demo.experiments.identify_pendulum", description=__doc__
    )
    parser.add_argument("--robot", default="passive")
    parser.add_argument("--step-duration-s", type=float, default=0.5)
    parser.add_argument("--duration-s", type=float, default=10.0)
    args = parser.parse_args(argv)
    print(json.dumps(identify(args.robot, args.step_duration_s, args.duration_s), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
