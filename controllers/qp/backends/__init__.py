"""The QP solvers of one cascade level: OSQP (default), DAQP and ProxSuite (extra `qp`)."""

from dcm_stepping.controllers.qp.backends.registry import (
    QPProblemError,
    available_backends,
    check_backend,
)

__all__ = [
    "QPProblemError",
    "available_backends",
    "check_backend",
]
