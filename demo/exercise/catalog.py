"""The exercises: which of the project's functions each one stands in for, in the paper's order.

Each exercise is a skeleton in the top-level ``exercises/`` folder whose functions have exactly
the names and signatures of project functions. The project function is the grader's reference
(imported, never copied) and the one the robot runs when the student's file does not define it.
"""

from __future__ import annotations

import functools
import importlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import dcm_stepping

EXERCISES_DIR = Path(dcm_stepping.__file__).parent / "exercises"


def _broadcast(*arrays) -> tuple[int, ...]:
    return np.broadcast_shapes(*(np.shape(a) for a in arrays))


@dataclass(frozen=True)
class ExerciseFunction:
    """One function of an exercise: the project module that defines it and the result shape
    its arguments call for (the guard checks it while the robot runs)."""

    name: str
    module: str
    equation: str
    result_shape: Callable[..., tuple[int, ...]] | None  # None: ``observe`` checks the result
    observe: Callable[[object], np.ndarray] | None = None  # an object result as numbers
    qp_solver: str | None = None  # the HID back end that calls it (demo.exercise.plugin)

    def project(self) -> Callable:
        """The project's own function (the original, even while a student's is installed)."""
        return project_function(self.module, self.name)

    def parameters(self) -> tuple[str, ...]:
        return tuple(inspect.signature(self.project()).parameters)


@dataclass(frozen=True)
class Exercise:
    """A skeleton file and the functions it asks for."""

    key: str  # the name `exercise new` and `--only` take
    file: str  # the skeleton, in exercises/
    title: str
    functions: tuple[ExerciseFunction, ...]

    @property
    def skeleton_path(self) -> Path:
        return EXERCISES_DIR / self.file


def observe_level_step(step) -> np.ndarray:
    """A LevelStep as numbers: x below, the projector Z Z^T onto the freedom left (a basis is
    not unique, its projector is), the held rows and bounds, the rank consumed, solved."""
    below = step.below
    return np.concatenate(
        (
            below.x,
            (below.Z @ below.Z.T).ravel(),
            below.C_held.ravel(),
            below.held_lower,
            below.held_upper,
            [step.rank_consumed, float(step.solved)],
        )
    )


@functools.cache
def project_function(module: str, name: str) -> Callable:
    """``module.name`` as the project defines it, looked up once (before any plug-in)."""
    return getattr(importlib.import_module(module), name)


PLANNING = "dcm_stepping.controllers.planning"
EXERCISES: tuple[Exercise, ...] = (
    Exercise(
        "dcm",
        "01_dcm.py",
        "the DCM from the CoM (Eq. 2)",
        (
            ExerciseFunction(
                "dcm_from_com",
                "dcm_stepping.controllers.lipm.pendulum",
                "Eq. 2",
                lambda p_com, v_com, omega: _broadcast(p_com, v_com),
            ),
        ),
    ),
    Exercise(
        "dcm-plan",
        "02_dcm_plan.py",
        "the DCM plan's boundary values from the footprints (Eq. 4-5)",
        (
            ExerciseFunction(
                "dcm_boundary_values",
                f"{PLANNING}.dcm_plan",
                "Eq. 4-5",
                lambda footprints_world, step_duration_s, omega: np.shape(footprints_world),
            ),
        ),
    ),
    Exercise(
        "step-adjustment",
        "03_step_adjustment.py",
        "the predicted end-of-step DCM and the adjusted landing point (Eq. 6-8)",
        (
            ExerciseFunction(
                "predict_end_of_step_dcm",
                f"{PLANNING}.step_adjustment",
                "Eq. 6",
                lambda dcm, cop, omega, t, big_t: _broadcast(dcm, cop),
            ),
            ExerciseFunction(
                "footprint_for_boundary",
                f"{PLANNING}.step_adjustment",
                "Eq. 7",
                lambda predicted, boundary, omega, big_t: _broadcast(predicted, boundary),
            ),
        ),
    ),
    Exercise(
        "desired-cop",
        "04_desired_cop.py",
        "the desired CoP of DCM tracking (Eq. 12-13)",
        (
            ExerciseFunction(
                "desired_cop",
                f"{PLANNING}.dcm_control",
                "Eq. 13",
                lambda xi, xi_d, xi_d_dot, omega, gain: _broadcast(xi, xi_d, xi_d_dot, gain),
            ),
        ),
    ),
    Exercise(
        "com-task",
        "05_com_task.py",
        "the CoM task's reference acceleration (Eq. 14)",
        (
            ExerciseFunction(
                "com_reference_acceleration",
                "dcm_stepping.controllers.hid.tasks.com",
                "Eq. 14",
                lambda terms, refs, gains: (3,),
            ),
        ),
    ),
    Exercise(
        "cascade-level",
        "06_cascade_level.py",
        "one level of the strict-priority cascade (Sec. IV)",
        (
            ExerciseFunction(
                "solve_level",
                "dcm_stepping.controllers.qp.strict_priority",
                "Sec. IV",
                None,
                observe=lambda step: observe_level_step(step),
                qp_solver="textbook",
            ),
        ),
    ),
    Exercise(
        "step-timing",
        "07_step_timing.py",
        "the step timing QP's equality: Eq. 3 linear in sigma = e^(w0 T)",
        (
            ExerciseFunction(
                "end_of_step_dcm",
                f"{PLANNING}.step_timing",
                "Eq. 3 in sigma",
                lambda problem, sigma: (2,),
            ),
        ),
    ),
)


def exercise_named(key: str) -> Exercise:
    """The exercise called ``key`` (or its file name), or an error that lists them."""
    for exercise in EXERCISES:
        if key in (exercise.key, exercise.file, Path(exercise.file).stem):
            return exercise
    raise ValueError(f"unknown exercise {key!r}; exercises: {', '.join(e.key for e in EXERCISES)}")


def exercise_function(name: str) -> ExerciseFunction:
    """The exercise function called ``name``, or an error that lists them."""
    for exercise in EXERCISES:
        for function in exercise.functions:
            if function.name == name:
                return function
    names = [f.name for e in EXERCISES for f in e.functions]
    raise ValueError(f"unknown exercise function {name!r}; functions: {', '.join(names)}")


def all_functions() -> dict[str, ExerciseFunction]:
    return {f.name: f for e in EXERCISES for f in e.functions}
