"""The web page's one-click presets (the paper's experiments A and B,
`demo.experiments.scenarios`) and the `RunSetup` from which the simulation thread builds every
(re)start.

A preset sets the robot, the hierarchy, the gait parameters and (for the push experiment) the
scheduled push, then resets. The page's own push button works on top of any preset.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

from dcm_stepping.controllers.hid.hierarchy import Hierarchy, get_preset
from dcm_stepping.controllers.planning.gait_parameters import GaitParameters
from dcm_stepping.controllers.walking import WalkingController
from dcm_stepping.demo.experiments.scenarios import SCENARIOS, ScenarioConfig
from dcm_stepping.demo.sim.simulation import Push, Simulation
from dcm_stepping.robots.model import RobotModels, load_robot
from dcm_stepping.robots.spec import get_robot_spec


@dataclass(frozen=True)
class WebPreset:
    """One preset: a `ScenarioConfig` and the words the page shows for it."""

    name: str
    title: str
    teaching_topic: str  # the static/*.md file (without .md) that explains it
    config: ScenarioConfig


WEB_PRESETS: dict[str, WebPreset] = {
    p.name: p
    for p in (
        WebPreset("stand", "Stand (no stepping)", "overview", SCENARIOS["stand"]),
        WebPreset("walk", "A: walk, active ankles", "experiment_a", SCENARIOS["walk"]),
        WebPreset(
            "walk-push",
            "A: walk + lateral push (10 % weight, 0.3 s)",
            "experiment_a",
            SCENARIOS["walk-push"],
        ),
        WebPreset(
            "step-in-place",
            "B: step in place, passive ankles, no step adjustment (falls)",
            "experiment_b",
            SCENARIOS["step-in-place"],
        ),
        WebPreset(
            "step-in-place-slow",
            "B: T + 50 %, no step adjustment (falls)",
            "experiment_b",
            SCENARIOS["step-in-place-slow"],
        ),
        WebPreset(
            "step-in-place-slow-adjusted",
            "B: T + 50 %, with step adjustment",
            "experiment_b",
            replace(
                SCENARIOS["step-in-place-slow"],
                name="step-in-place-slow-adjusted",
                step_adjustment="location",
            ),
        ),
    )
}
# the passive robot starts with the preset it survives (without step adjustment it falls, README)
DEFAULT_PRESET = {"active": "walk", "passive": "step-in-place-slow-adjusted"}


def preset_by_title(title: str) -> WebPreset:
    for preset in WEB_PRESETS.values():
        if preset.title == title:
            return preset
    raise ValueError(f"unknown preset {title!r}; presets: {', '.join(WEB_PRESETS)}")


@dataclass(frozen=True)
class RunSetup:
    """What a (re)start builds: robot, gait parameters, hierarchy, preset and its push."""

    robot: str
    parameters: GaitParameters
    hierarchy: Hierarchy
    scenario: str
    scheduled_push: Push | None = None


SimulationFactory = Callable[[RunSetup], Simulation]
_MODELS: dict[str, RobotModels] = {}


def default_simulation_factory(setup: RunSetup) -> Simulation:
    """A fresh simulation (new MuJoCo data, new controller) of `setup`; models are cached."""
    if setup.robot not in _MODELS:
        _MODELS[setup.robot] = load_robot(setup.robot)
    models = _MODELS[setup.robot]
    controller = WalkingController(models.pin_model, models.spec, setup.parameters, setup.hierarchy)
    return Simulation(models, controller)


def preset_setup(name: str) -> RunSetup:
    """The setup of preset `name`: its robot, hierarchy, gait parameters and push."""
    config = WEB_PRESETS[name].config
    hierarchy = get_preset(config.hierarchy or get_robot_spec(config.robot).default_hierarchy)
    return RunSetup(config.robot, config.gait_parameters, hierarchy, name, config.push())


def robot_setup(robot: str) -> RunSetup:
    """The setup a robot starts with: its default preset, or for a robot without one the
    run its spec starts with (`GaitDefaults.start`: `walk`, or `step-in-place` with step
    adjustment), on that robot with its own gait defaults and hierarchy."""
    if robot in DEFAULT_PRESET:
        return preset_setup(DEFAULT_PRESET[robot])
    spec = get_robot_spec(robot)
    scenario = spec.gait.start
    config = replace(SCENARIOS[scenario], robot=robot, step_adjustment=True)
    hierarchy = get_preset(spec.default_hierarchy)
    return RunSetup(robot, config.gait_parameters, hierarchy, scenario, config.push())
