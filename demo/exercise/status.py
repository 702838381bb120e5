"""What the runner and the page know of a student's file: its functions and its last error."""

from __future__ import annotations

from dataclasses import dataclass


class StudentCodeError(Exception):
    """A student's function raised, returned a non-finite value or a wrong shape (or the file
    did not load). ``line`` is the line of the student's file it points at (None if unknown)."""

    def __init__(self, path: str, function: str, message: str, line: int | None) -> None:
        self.path, self.function, self.message, self.line = path, function, message, line
        where = f"{path}, line {line}" if line is not None else path
        what = f"{function}: " if function else ""
        super().__init__(f"{where}: {what}{message}")


@dataclass(frozen=True)
class ExerciseStatus:
    """A snapshot's view of the student's file: which functions are the student's, and the
    error that paused the robot (None while it runs on them)."""

    path: str
    functions: tuple[str, ...]
    version: int  # bumps at every (re)load of the file
    error: str | None = None
    error_line: int | None = None
