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
DURATION_S = 10.0  # past the push (it starts in step 7, at about 6 s)


def _recorder(function: ExerciseFunction, calls: list) -> Callable:
    project = function.project()

    def recorded(*args):
        calls.append(copy.deepcopy(args))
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
    finally:
        for module, attribute, original in reversed(installed):
            setattr(module, attribute, original)
    return calls


def _arrays(name: str, calls: list) -> dict[str, np.ndarray]:
    parameters = all_functions()[name].parameters()
    picked = np.unique(np.linspace(0, len(calls) - 1, SAMPLES_PER_FUNCTION).astype(int))
    out = {}
    for i, k in enumerate(picked if calls else ()):
        for j, (parameter, value) in enumerate(zip(parameters, calls[k], strict=True)):
            if parameter in OBJECT_ATTRIBUTES:
                for attribute in OBJECT_ATTRIBUTES[parameter]:
                    out[f"{name}.{i}.{j}.{attribute}"] = np.asarray(getattr(value, attribute))
            else:
                out[f"{name}.{i}.{j}"] = np.asarray(value, dtype=float)
    return out


def main() -> None:
    calls = record_calls()
    arrays = {}
    for name, function_calls in calls.items():
        arrays.update(_arrays(name, function_calls))
        print(f"{name}: {len(function_calls)} calls, {SAMPLES_PER_FUNCTION} kept")
    np.savez_compressed(LOGGED_STATES, **arrays)
    print(f"wrote {LOGGED_STATES}")


if __name__ == "__main__":
    main()
