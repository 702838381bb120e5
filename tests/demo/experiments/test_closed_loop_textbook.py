"""The closed loop on the readable cascade (`strict_priority`, solver "textbook", the default):
the OSQP cascade meets it on every tick, and the robot walks on either."""

import numpy as np
import pytest

from dcm_stepping.controllers.qp import QPCascade
from dcm_stepping.controllers.qp.strict_priority import StrictPriorityCascade
from dcm_stepping.demo.experiments.metrics import scenario_metrics
from dcm_stepping.demo.experiments.scenarios import (
    build_simulation,
    run_scenario,
    scenario_config,
)


def _run(config, solver: str):
    built = []

    def factory(c):
        sim = build_simulation(c)
        sim.controller.hid.set_qp_solver(solver)
        built.append(sim)
        return sim

    return scenario_metrics(run_scenario(config, simulation_factory=factory)), built[0]


def _norms(level, x: np.ndarray) -> tuple[float, float]:
    """||W^1/2 (A x - b)|| and the distance of C x to its bounds."""
    A, b, w, C, lower, upper, _ = level.stacked
    v = C @ x
    out = np.maximum(lower - v, 0.0) + np.maximum(v - upper, 0.0)
    return float(np.linalg.norm(np.sqrt(w) * (A @ x - b))), float(np.linalg.norm(out))


@pytest.mark.parametrize(
    "scenario, overrides, x_gap",
    [("walk", {}, 1e-4), ("step-in-place", {"step_adjustment": "location"}, None)],
)
def test_every_tick_of_the_osqp_cascade_meets_the_readable_one(scenario, overrides, x_gap):
    # Level by level the same residuals, but for the regularisation: the OSQP cascade consumes
    # strictly active inequality rows, which on some ticks of the passive robot leaves it no
    # freedom, so x differs there in what only the regularisation (weight 1e-4) decides.
    gaps, worse, osqp = [], [], {}
    readable_solve = StrictPriorityCascade.solve

    def solve_both(cascade, levels, eliminate=None):
        reference = readable_solve(cascade, levels, eliminate)
        other = osqp.setdefault(id(cascade), QPCascade(cascade.n, cascade.settings))
        result = other.solve(levels, eliminate)  # warm started from its own last tick
        assert reference.solved == result.solved
        gaps.append(float(np.abs(result.x - reference.x).max()))
        for level in levels[:-1]:
            for ours, ref in zip(_norms(level, result.x), _norms(level, reference.x), strict=True):
                worse.append(abs(ours - ref) / (1.0 + ref))
        return reference

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(StrictPriorityCascade, "solve", solve_both)
        run_scenario(scenario_config(scenario, duration_s=0.6, **overrides))
    assert len(gaps) == 600
    # OSQP's tolerance is 1e-6 per level; the reference's eps ||z||^2 trades with rank 0's
    # slack on rows that barely move in z (up to 5e-4 N or N m on the passive robot)
    assert max(worse) < 1e-3, max(worse)
    if x_gap is not None:  # the accelerations and scaled wrenches are O(1-100)
        assert max(gaps) < x_gap, (np.median(gaps), max(gaps))


def test_the_robot_walks_on_the_readable_cascade_as_on_the_osqp_one():
    config = scenario_config("walk", duration_s=3.0)
    m, sim = _run(config, "textbook")
    reference, _ = _run(config, "osqp")
    assert type(sim.controller.hid.cascade).__name__ == "StrictPriorityCascade"
    assert not m["fell"], m["fall_reason"]
    assert m["qp_failures"] == 0
    assert m["steps_taken"] == reference["steps_taken"] >= 2
    assert m["max_dcm_error_m"] < 0.01
    # per-tick gaps of 1e-5 grow in the closed loop (contact switches): mm, not cm
    assert abs(m["max_step_modification_m"] - reference["max_step_modification_m"]) < 5e-3
