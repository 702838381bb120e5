"""The closed loop with the whole hierarchy solved in one DAQP call (engine daqp-hierarchy):
the same walking as the Python cascade's, 3 s of `walk` and of `step-in-place`."""

import pytest

from dcm_stepping.demo.experiments.metrics import scenario_metrics
from dcm_stepping.demo.experiments.scenarios import (
    build_simulation,
    run_scenario,
    scenario_config,
)

pytest.importorskip("daqp")


def _with_engine(name):
    def build(config):
        sim = build_simulation(config)
        sim.controller.hid.set_qp_solver(name)
        return sim

    return build


@pytest.mark.parametrize(
    "scenario, overrides, dcm_bound_m, fallback_share, same_m",
    [
        ("walk", {}, 0.03, 0.0, 1e-3),
        # the passive robot's levels use up the freedom left to them exactly; there DAQP's
        # hierarchical mode gives up on about one tick in six (measured 318 of 2000), which the
        # Python cascade then solves; the torques of a few ticks differ (README), and the
        # step modifications by 2.7 mm of 46 (measured)
        ("step-in-place", {"step_adjustment": "location"}, 0.05, 0.25, 5e-3),
    ],
)
def test_engine_walks_like_the_cascade(scenario, overrides, dcm_bound_m, fallback_share, same_m):
    config = scenario_config(scenario, duration_s=3.0, **overrides)
    runs = {}
    for name in ("osqp", "daqp-hierarchy"):
        built = []

        def factory(c, name=name, built=built):
            sim = _with_engine(name)(c)
            built.append(sim)
            return sim

        runs[name] = (scenario_metrics(run_scenario(config, simulation_factory=factory)), built[0])
    m, sim = runs["daqp-hierarchy"]
    reference, _ = runs["osqp"]
    assert type(sim.controller.hid.cascade).__name__ == "DaqpHierarchy"
    assert not m["fell"], m["fall_reason"]
    assert m["qp_failures"] == 0
    assert sim.controller.hid.cascade.cascade_fallbacks <= fallback_share * 3000
    assert m["steps_taken"] == reference["steps_taken"] >= 2
    assert m["max_dcm_error_m"] < dcm_bound_m
    # the same walk: the DCM error and the step modifications within same_m of the cascade's
    assert abs(m["max_dcm_error_m"] - reference["max_dcm_error_m"]) < same_m
    assert abs(m["max_step_modification_m"] - reference["max_step_modification_m"]) < same_m
