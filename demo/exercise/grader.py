"""The grader: each function a student's file defines, against the project's own on the
inputs of `demo.exercise.cases`; one line per check, the first failing input with the expected
and obtained values and a hint (a recognised mistake, `demo.exercise.mistakes`, else the
check's own)."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from dcm_stepping.demo.exercise.cases import checks_for
from dcm_stepping.demo.exercise.catalog import all_functions, exercise_named
from dcm_stepping.demo.exercise.mistakes import likely_mistake
from dcm_stepping.demo.exercise.plugin import load_functions
from dcm_stepping.demo.exercise.status import StudentCodeError

RTOL, ATOL = 1e-9, 1e-10  # a correct formula in another order of operations stays well inside


@dataclass(frozen=True)
class CheckResult:
    """One check of one function: passed, or its first failing input explained."""

    function: str
    check: str
    passed: bool
    n_inputs: int
    detail: str = ""

    @property
    def line(self) -> str:
        head = f"{'PASS' if self.passed else 'FAIL'} {self.function}: {self.check}"
        return f"{head} ({self.n_inputs} inputs)" if self.passed else f"{head}: {self.detail}"


@dataclass(frozen=True)
class GradeReport:
    path: str
    results: tuple[CheckResult, ...]

    @property
    def passed(self) -> bool:
        return bool(self.results) and all(r.passed for r in self.results)


def close(obtained, expected) -> bool:
    obtained, expected = np.asarray(obtained, dtype=float), np.asarray(expected, dtype=float)
    return obtained.shape == expected.shape and np.allclose(obtained, expected, RTOL, ATOL)


def _show(value) -> str:
    if isinstance(value, SimpleNamespace):
        inner = ", ".join(f"{k}={_show(v)}" for k, v in vars(value).items())
        return f"({inner})"
    if isinstance(value, np.ndarray):
        text = np.array2string(value, precision=6, separator=", ", threshold=24)
        return text.replace("\n", "")
    if isinstance(value, float):
        return f"{value:.6g}"
    text = repr(value)
    return text if len(text) <= 120 else f"<{type(value).__name__}>"


def _explain(function, parameters, args, expected, obtained, hint) -> str:
    inputs = ", ".join(f"{p}={_show(a)}" for p, a in zip(parameters, args, strict=True))
    observe = function.observe or (lambda value: value)
    mistake = likely_mistake(function.name, args, obtained, lambda a, b: close(a, observe(b)))
    return (
        f"{inputs}: expected {_show(np.asarray(expected))}, obtained {_show(obtained)}. "
        f"Hint: {'looks like ' + mistake if mistake else hint}"
    )


def run_check(name: str, student, check) -> CheckResult:
    """``student`` against the project's ``name`` on every input of ``check``."""
    function = all_functions()[name]
    project, parameters = function.project(), function.parameters()
    for k, args in enumerate(check.inputs):
        expected = project(*copy.deepcopy(args))
        where = f"input {k + 1} of {len(check.inputs)}"
        try:
            obtained = student(*copy.deepcopy(args))
        except Exception as error:
            text = f"{where} raised {type(error).__name__}: {error}"
            return CheckResult(name, check.name, False, len(check.inputs), text)
        try:
            if function.observe is not None:
                expected, obtained = function.observe(expected), function.observe(obtained)
            obtained = np.asarray(obtained, dtype=float)
        except Exception:
            text = f"{where} returned a {type(obtained).__name__}, not an array of numbers"
            return CheckResult(name, check.name, False, len(check.inputs), text)
        if obtained.shape != np.shape(expected):
            text = f"{where}: shape {obtained.shape}, expected {np.shape(expected)}"
            return CheckResult(name, check.name, False, len(check.inputs), text)
        if not close(obtained, expected):
            detail = _explain(function, parameters, args, expected, obtained, check.hint)
            return CheckResult(name, check.name, False, len(check.inputs), f"{where}: {detail}")
    return CheckResult(name, check.name, True, len(check.inputs))


def _selected(functions: dict, only: str | None) -> dict:
    if only is None:
        return functions
    known = all_functions()
    names = (only,) if only in known else tuple(f.name for f in exercise_named(only).functions)
    chosen = {n: functions[n] for n in names if n in functions}
    if not chosen:
        raise ValueError(f"the file defines no function of {only!r} ({', '.join(names)})")
    return chosen


def grade_file(path, only: str | None = None) -> GradeReport:
    """Every check of every exercise function ``path`` defines (or of ``only``: a function's
    or an exercise's name). A file that does not load gives one failing line."""
    path = Path(path).resolve()
    try:
        functions = load_functions(path)
    except StudentCodeError as error:
        return GradeReport(str(path), (CheckResult("file", "load", False, 0, str(error)),))
    results = []
    for name, student in _selected(functions, only).items():
        results.extend(run_check(name, student, check) for check in checks_for(name))
    return GradeReport(str(path), tuple(results))
