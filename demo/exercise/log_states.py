"""Log the arguments of every exercise function's calls in the paper's walk-push scenario (the
location and the timing mode of step adjustment) into ``logged_states.npz``, for the grader.

Run from the repository: ``python -m dcm_stepping.demo.exercise.log_states``. The project's
functions run unchanged; a recorder beside each call keeps a copy of its arguments.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from dcm_stepping.demo.exercise.cases import LOGGED_STATES, OBJECT_ATTRIBUTES
from dcm_stepping.demo.exercise.catalog import ExerciseFunction, all_functions
from dcm_stepping.demo.exercise.plugin import lookup_sites

SAMPLES_PER_FUNCTION = 30
# the cascade's levels are large: a copy of every 50th call, 8 kept
RECORD_EVERY = {"solve_level": 50}
SAMPLES = {"solve_level": 8}
DURATION_S = 10.0  # past the push (it starts in step 7, at about 5 s)
CASCADE_DURATION_S = 2.5  # the textbook cascade, which calls solve_level, runs at 0.1 x real time


def _on_textbook_cascade(config):
    from dcm_stepping.demo.experiments.scenarios import build_simulation

    sim = build_simulation(config)
    sim.controller.hid.set_qp_solver("textbook")
    return sim


def _recorder(function: ExerciseFunction, calls: list) -> Callable:
    project, every, seen = function.project(), RECORD_EVERY.get(function.name, 1), [0]

    def recorded(*args):
        if seen[0] % every == 0:
            calls.append(copy.deepcopy(args))
        seen[0] += 1
        return project(*args)

    return recorded


def record_calls() -> dict[str, list]:
    """Every call's arguments of each exercise function, over the scenarios."""
    from dcm_stepping.demo.experiments.scenarios import run_scenario, scenario_config

    calls: dict[str, list] = {name: [] for name in all_functions()}
    installed = []
    for name, function in all_functions().items():
        for module, attribute in lookup_sites(function):
            installed.append((module, attribute, getattr(module, attribute)))
            setattr(module, attribute, _recorder(function, calls[name]))
    try:
        base = scenario_config("walk-push", duration_s=DURATION_S)
        for mode in ("location", "timing"):
            run_scenario(replace(base, step_adjustment=mode))
        cascade = replace(base, duration_s=CASCADE_DURATION_S)
        run_scenario(cascade, simulation_factory=_on_textbook_cascade)
    finally:
        for module, attribute, original in reversed(installed):
            setattr(module, attribute, original)
    return calls


def _arrays(name: str, calls: list) -> dict[str, np.ndarray]:
    parameters = all_functions()[name].parameters()
    samples = SAMPLES.get(name, SAMPLES_PER_FUNCTION)
    picked = np.unique(np.linspace(0, len(calls) - 1, samples).astype(int))
    out = {}
    for i, k in enumerate(picked if calls else ()):
        for j, (parameter, value) in enumerate(zip(parameters, calls[k], strict=True)):
            if parameter in OBJECT_ATTRIBUTES:
                for attribute in OBJECT_ATTRIBUTES[parameter]:
                    item = getattr(value, attribute)
                    if isinstance(item, tuple):
                        for k, part in enumerate(item):
                            out[f"{name}.{i}.{j}.{attribute}.{k}"] = np.asarray(part)
                    else:
                        out[f"{name}.{i}.{j}.{attribute}"] = np.asarray(item)
            else:
                out[f"{name}.{i}.{j}"] = np.asarray(value, dtype=float)
    return out


def main() -> None:
    calls = record_calls()
    arrays = {}
    for name, function_calls in calls.items():
        arrays.update(_arrays(name, function_calls))
        kept = min(len(function_calls), SAMPLES.get(name, SAMPLES_PER_FUNCTION))
        print(f"{name}: {len(function_calls)} calls recorded, {kept} kept")
    np.savez_compressed(LOGGED_STATES, **arrays)
    print(f"wrote {LOGGED_STATES}")


if __name__ == "__main__":
    main()
