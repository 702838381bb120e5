"""A student's exercise file, loaded and put where the controller looks its functions up.

The controller calls each exercise function through a module global (``from ... import f`` binds
``f`` in the caller's module). Installing a file replaces, in every loaded controller module, the
global that is the project's function by a guard that calls the student's version; uninstalling
puts the project's back. The controllers stay free of exercise flags: this happens in the process
that runs the robot. The guard turns an exception, a non-finite value or a wrong shape into a
`StudentCodeError` that names the file's line; a file that changes on disk is loaded again
(`ExercisePlugin.poll`), with the project's functions in place while it loads (so a solution may
import and call them).
"""

from __future__ import annotations

import importlib
import inspect
import os
import sys
import traceback
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from dcm_stepping.demo.exercise.catalog import ExerciseFunction, all_functions
from dcm_stepping.demo.exercise.status import ExerciseStatus, StudentCodeError

CONTROLLER_PACKAGE = "dcm_stepping.controllers"


def lookup_sites(function: ExerciseFunction) -> list[tuple[object, str]]:
    """The controller modules whose global ``function.name`` is the project's function."""
    importlib.import_module("dcm_stepping.controllers.walking")  # loads every caller
    original = function.project()
    return [
        (module, function.name)
        for name, module in list(sys.modules.items())
        if name.startswith(CONTROLLER_PACKAGE) and getattr(module, function.name, None) is original
    ]


def _student_line(path: str, error: BaseException) -> int | None:
    """The line of ``path`` nearest the error in its traceback (a SyntaxError's own line)."""
    if isinstance(error, SyntaxError) and error.filename == path:
        return error.lineno
    frames = [f for f in traceback.extract_tb(error.__traceback__) if f.filename == path]
    return frames[-1].lineno if frames else None


def load_functions(path: Path) -> dict[str, Callable]:
    """The exercise functions ``path`` defines (by name), checked against the project's
    signatures; a StudentCodeError if the file does not load or defines none of them."""
    where = str(path)
    try:
        code = compile(path.read_text(), where, "exec")
        namespace: dict = {"__name__": f"exercise_{path.stem}", "__file__": where}
        exec(code, namespace)
    except Exception as error:
        text = f"{type(error).__name__}: {error}"
        raise StudentCodeError(
            where, "", f"the file does not load ({text})", _student_line(where, error)
        ) from error
    known = all_functions()
    functions = {
        name: value
        for name, value in namespace.items()
        if name in known and inspect.isfunction(value) and value.__code__.co_filename == where
    }
    if not functions:
        raise StudentCodeError(
            where, "", f"defines none of the exercise functions ({', '.join(known)})", None
        )
    for name, value in functions.items():
        got, want = tuple(inspect.signature(value).parameters), known[name].parameters()
        if got != want:
            raise StudentCodeError(
                where,
                name,
                f"takes ({', '.join(got)}); the project's takes ({', '.join(want)})",
                value.__code__.co_firstlineno,
            )
    return functions


class ExercisePlugin:
    """A student's file: its functions, installed in place of the project's while it is."""

    def __init__(self, path) -> None:
        self.path = Path(path).resolve()
        if not self.path.is_file():
            raise ValueError(f"no exercise file at {path} (make one: dcm-stepping exercise new)")
        self.functions: dict[str, Callable] = {}
        self.error: StudentCodeError | None = None
        self.version = 0
        self._installed: list[tuple[object, str, Callable]] = []
        self._stamp: tuple[int, int] | None = None
        self.load()

    def load(self) -> StudentCodeError | None:
        """(Re)load the file with the project's functions in place; its error, or None."""
        was_installed = bool(self._installed)
        self.uninstall()
        self._stamp = self._file_stamp()
        try:
            self.functions, self.error = load_functions(self.path), None
        except StudentCodeError as error:
            self.error = error
        self.version += 1
        if was_installed:
            self.install()
        return self.error

    def poll(self) -> bool:
        """Load the file again if it changed on disk since the last load; True if it did."""
        if self._file_stamp() == self._stamp:
            return False
        self.load()
        return True

    def install(self) -> None:
        """Put a guard for each of the file's functions where the controller looks it up."""
        self.uninstall()
        known = all_functions()
        for name in self.functions:
            guard = self._guard(known[name])
            for module, attribute in lookup_sites(known[name]):
                self._installed.append((module, attribute, getattr(module, attribute)))
                setattr(module, attribute, guard)

    def uninstall(self) -> None:
        """The project's functions back where they were."""
        for module, attribute, original in reversed(self._installed):
            setattr(module, attribute, original)
        self._installed = []

    @contextmanager
    def installed(self):
        self.install()
        try:
            yield self
        finally:
            self.uninstall()

    def prepare(self, sim):
        """Switch ``sim``'s controller to the QP back end that calls the student's functions
        (the cascade exercise needs the textbook cascade); returns ``sim``."""
        known = all_functions()
        for name in self.functions:
            if known[name].qp_solver is not None:
                sim.controller.hid.set_qp_solver(known[name].qp_solver)
        return sim

    def status(self) -> ExerciseStatus:
        error = self.error
        return ExerciseStatus(
            path=self.path.name,
            functions=tuple(self.functions),
            version=self.version,
            error=None if error is None else str(error),
            error_line=None if error is None else error.line,
        )

    def _file_stamp(self) -> tuple[int, int] | None:
        try:
            stat = os.stat(self.path)
        except OSError:
            return None
        return stat.st_mtime_ns, stat.st_size

    def _fail(self, name: str, message: str, line: int | None) -> StudentCodeError:
        self.error = StudentCodeError(str(self.path), name, message, line)
        return self.error

    def _guard(self, function: ExerciseFunction) -> Callable:
        """The student's ``function.name``, its result checked for shape and finiteness."""
        name, project = function.name, function.project()
        signature = inspect.signature(project)
        inside = [False]  # the student's code calling the project's own function reaches it

        def guarded(*args, **kwargs):
            if inside[0]:
                return project(*args, **kwargs)
            student = self.functions[name]
            if kwargs:
                bound = signature.bind(*args, **kwargs)
                args, kwargs = bound.args, {}
            inside[0] = True
            try:
                value = student(*args)
            except Exception as error:
                text = f"raised {type(error).__name__}: {error}"
                raise self._fail(name, text, _student_line(str(self.path), error)) from error
            finally:
                inside[0] = False
            line = student.__code__.co_firstlineno
            if function.observe is not None:  # an object result: checked through its numbers
                try:
                    numbers = function.observe(value)
                except Exception as error:
                    text = f"returned a {type(value).__name__} ({type(error).__name__}: {error})"
                    raise self._fail(name, text, line) from None
                if np.isnan(numbers).any():
                    raise self._fail(name, "returned NaN", line)
                return value
            if not (isinstance(value, np.ndarray) and value.dtype == np.float64):
                try:
                    value = np.asarray(value, dtype=float)
                except (TypeError, ValueError):
                    raise self._fail(name, f"returned a {type(value).__name__}", line) from None
            expected = function.result_shape(*args)
            if value.shape != expected:
                raise self._fail(name, f"returned shape {value.shape}, expected {expected}", line)
            if not np.isfinite(value).all():
                raise self._fail(name, f"returned a non-finite value {value}", line)
            return value

        guarded.__name__ = guarded.__qualname__ = name
        guarded.__doc__ = f"The student's {name}, guarded (demo.exercise.plugin)."
        return guarded
