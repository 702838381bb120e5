"""Fig. 5a, looked for: can the passive robot step in place without step adjustment?

The paper shows its passive-ankle robot on a lateral limit cycle at a tuned step time T, lost at
T x 1.5 (Fig. 5a-b). Ours falls without step adjustment at every T (README). This runs
`step-in-place` with step adjustment off, one change at a time, at several T:

- ``clock``: the baseline (the support switches when T is up, as in the paper);
- ``touchdown``: the support switches when the swing sole comes down (controllers.planning.gait);
- ``literal-hierarchy``: the paper's literal rank 1, swing foot and joint posture (Eq. 15),
  which holds every motor: the body rocks as one piece and loses energy at each impact;
- ``rolling-sole``: each sole's four contact spheres replaced by one sphere of radius
  ``ROLLING_SOLE_RADIUS_M`` touching the ground at the sole frame, so that the contact point
  rolls by R theta as the foot tilts (the simulated robot only: the controller still models
  a flat sole, the passive robot's CoP at its ankle).

For each run: time to fall (or survived), steps, and how far the DCM strayed sideways and
forwards before the fall (a lateral limit cycle keeps the lateral error bounded).

    python -m dcm_stepping.demo.experiments.fig5a [--variants clock,touchdown,literal-hierarchy]
        [--durations 0.4,0.5,0.6,0.75] [--duration-s 30] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np

from dcm_stepping.controllers.hid.hierarchy import Hierarchy, TaskEntry
from dcm_stepping.controllers.hid.tasks import BaseOrientationTask, PostureTask, SwingFootTask
from dcm_stepping.controllers.walking import WalkingController
from dcm_stepping.demo.cli.paths import writable_dir
from dcm_stepping.demo.experiments.metrics import scenario_metrics
from dcm_stepping.demo.experiments.scenarios import ScenarioConfig, run_scenario, scenario_config
from dcm_stepping.demo.sim.simulation import Simulation
from dcm_stepping.robots.model import load_robot

VARIANTS = ("clock", "touchdown", "literal-hierarchy", "rolling-sole")
ROLLING_SOLE_RADIUS_M = 0.3
LITERAL_POSTURE_FIRST = Hierarchy(
    "literal posture-first",
    (
        (TaskEntry(SwingFootTask(), 10.0), TaskEntry(PostureTask(), 1.0)),
        (TaskEntry(BaseOrientationTask(), 1.0),),
    ),
)


def _config(variant: str, step_duration_s: float, duration_s: float) -> ScenarioConfig:
    config = scenario_config("step-in-place", step_adjustment="off", duration_s=duration_s)
    config = replace(config, step_duration_s=step_duration_s, step_duration_scale=1.0)
    if variant == "touchdown":
        config = replace(config, support_switch="touchdown")
    return config


def _literal_simulation(config: ScenarioConfig) -> Simulation:
    models = load_robot(config.robot)
    controller = WalkingController(
        models.pin_model, models.spec, config.gait_parameters, LITERAL_POSTURE_FIRST
    )
    return Simulation(models, controller)


def _rolling_sole_simulation(config: ScenarioConfig) -> Simulation:
    models = load_robot(config.robot)  # a fresh MjModel: edited here only
    model = models.mj_model
    for foot in models.spec.feet:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, foot.body)
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, foot.sole_frame)
        contacts = [
            g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_contype[g]
        ]
        keep, *others = contacts
        model.geom_size[keep, 0] = ROLLING_SOLE_RADIUS_M
        model.geom_rbound[keep] = ROLLING_SOLE_RADIUS_M
        model.geom_pos[keep] = model.site_pos[site] + [0.0, 0.0, ROLLING_SOLE_RADIUS_M]
        model.geom_conaffinity[keep] = 0  # touches the floor, not the other foot's sphere
        for g in others:
            model.geom_contype[g] = model.geom_conaffinity[g] = 0
    controller = WalkingController(models.pin_model, models.spec, config.gait_parameters)
    return Simulation(models, controller)


def run_variant(variant: str, step_duration_s: float, duration_s: float) -> dict:
    """One passive step-in-place run without step adjustment; a flat result dict."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; valid: {', '.join(VARIANTS)}")
    config = _config(variant, step_duration_s, duration_s)
    factory = {
        "literal-hierarchy": _literal_simulation,
        "rolling-sole": _rolling_sole_simulation,
    }.get(variant)
    result = run_scenario(config, simulation_factory=factory)
    m = scenario_metrics(result)
    s = result.series
    stepping = s["step_index"] >= 1
    lateral = np.abs(s["dcm_y"] - s["dcm_desired_y"])[stepping]
    forward = np.abs(s["dcm_x"] - s["dcm_desired_x"])[stepping]
    return {
        "variant": variant,
        "step_duration_s": step_duration_s,
        "fell": m["fell"],
        "time_to_fall_s": m["time_to_fall_s"],
        "steps_taken": m["steps_taken"],
        "max_lateral_dcm_error_m": float(lateral.max()) if len(lateral) else None,
        "max_forward_dcm_error_m": float(forward.max()) if len(forward) else None,
        "qp_failures": m["qp_failures"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m dcm_stepping.demo.experiments.fig5a", description=__doc__
    )
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--durations", default="0.4,0.5,0.6,0.75")
    parser.add_argument("--duration-s", type=float, default=30.0)
    parser.add_argument("--out", type=Path, default=Path("out/fig5a"))
    args = parser.parse_args(argv)
    variants = args.variants.split(",")
    unknown = set(variants) - set(VARIANTS)
    if unknown:
        parser.error(f"unknown variant(s) {sorted(unknown)}; valid: {', '.join(VARIANTS)}")
    try:
        durations = [float(x) for x in args.durations.split(",")]
    except ValueError:
        parser.error(f"--durations must be numbers separated by commas, got {args.durations!r}")
    try:
        writable_dir(args.out)
    except ValueError as error:
        parser.error(str(error))
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for variant in variants:
        for step_duration_s in durations:
            rows.append(run_variant(variant, step_duration_s, args.duration_s))
            print(json.dumps(rows[-1]), flush=True)
    (args.out / "fig5a.json").write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
