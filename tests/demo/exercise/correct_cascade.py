"""The cascade exercise made of the project's own function (the robot then runs the textbook
cascade: kept apart from correct.py, whose walk-push must match the default back end's)."""

from dcm_stepping.controllers.qp.strict_priority import solve_level as _solve_level


def solve_level(level, above, settings):
    return _solve_level(level, above, settings)
