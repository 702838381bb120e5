"""The QP back ends of the cascade's levels: which exist, which are installed, one by name.

Every back end solves one level's small dense QP over w = [z, s] (:mod:`controllers.qp.level`
states it) and keeps one problem object per shape (n_z, n_slack, n_rows):

* ``osqp`` (the default, OSQP 1.x, :mod:`controllers.qp.backends.osqp_level`);
* ``daqp`` (optional extra, ``pip install daqp``): DAQP's dual active-set method, exact to its
  active set (:mod:`controllers.qp.backends.dense_levels`);
* ``proxsuite`` (optional extra): ProxQP's dense back end, warm started.

Besides these per-level back ends, ``textbook`` names the readable cascade alone
(:mod:`controllers.qp.strict_priority`), the one the HID runs unless told otherwise;
:func:`check_solver` accepts all of them.
"""

from __future__ import annotations

BACKENDS = ("osqp", "daqp", "proxsuite")
TEXTBOOK = "textbook"  # the readable cascade, every level by its exact active set
DEFAULT_SOLVER = TEXTBOOK  # what the HID solves with (docs/hid-cascade.md: why not OSQP's)
OSQP_INFTY = 1e30  # OSQP's infinity (also used to clip the bounds of the other back ends)


class QPProblemError(ValueError):
    """A level's QP cannot be posed as given (e.g. a lower bound above its upper bound): a
    failed QP, for which the HID's fallback acts, not a programming error."""


def check_bounds(lower, upper) -> None:
    """A QPProblemError naming the first row whose lower bound is above its upper one."""
    crossed = (lower > upper).nonzero()[0]
    if crossed.size:
        k = int(crossed[0])
        raise QPProblemError(
            f"QP bounds cross at row {k}: lower {lower[k]:.4g} > upper {upper[k]:.4g} "
            "(e.g. an impossible torque limit)"
        )


def _importable(module: str) -> bool:
    try:
        __import__(module)
    except ImportError:
        return False
    return True


def available_backends() -> tuple[str, ...]:
    """The QP back ends importable here, the default (osqp) first."""
    return tuple(name for name in BACKENDS if _importable(name))


def check_backend(name: str) -> str:
    """`name` if it is a known, installed back end; else a ValueError saying what to do."""
    if name not in BACKENDS:
        raise ValueError(f"unknown QP solver {name!r}; known: {', '.join(BACKENDS)}")
    if name not in available_backends():
        raise ValueError(
            f"QP solver {name!r} is not installed: pip install {name} "
            "(or pip install 'dcm-stepping[qp]')"
        )
    return name


def problem_class(name: str):
    """The problem class of back end `name` (its module imported on first use)."""
    if name == "osqp":
        from dcm_stepping.controllers.qp.backends.osqp_level import OsqpProblem

        return OsqpProblem
    from dcm_stepping.controllers.qp.backends.dense_levels import DaqpProblem, ProxsuiteProblem

    return {"daqp": DaqpProblem, "proxsuite": ProxsuiteProblem}[name]


def available_solvers() -> tuple[str, ...]:
    """The readable cascade (the default), then the installed per-level back ends."""
    return (TEXTBOOK, *available_backends())


def check_solver(name: str) -> str:
    """`name` if it is an installed back end or "textbook"; else a ValueError saying what to do."""
    if name == TEXTBOOK:
        return name
    if name not in BACKENDS:
        raise ValueError(f"unknown QP solver {name!r}; known: {', '.join((*BACKENDS, TEXTBOOK))}")
    return check_backend(name)
