"""Fixtures shared by the tests: the reference cascade, a running web demo."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from dcm_stepping.controllers.qp import Level
from dcm_stepping.controllers.qp.strict_priority import strict_priority_cascade


@pytest.fixture
def reference_cascade():
    """x of the strict-priority cascade as the textbook states it (the readable module), for
    the tests of the faster paths and of the whole-hierarchy engines."""

    def solve(levels: Sequence[Level], n: int) -> np.ndarray:
        result = strict_priority_cascade(levels, n)
        assert result.solved, result.status
        return result.x

    return solve


@pytest.fixture(scope="module")
def app(request):
    """A started web demo, stopped after the module's tests; the module's ``DEMO_APP`` dict
    gives its DemoApp keyword arguments (port 0: a free one)."""
    from dcm_stepping.demo.web.app import DemoApp

    demo = DemoApp(port=0, **getattr(request.module, "DEMO_APP", {}))
    demo.start()
    yield demo
    demo.stop()
    assert not demo.sim.alive
