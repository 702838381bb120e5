"""`dcm-stepping bench`: the report's schema and that its numbers are real (no timing bounds)."""

import json
import math

import pytest

from dcm_stepping.controllers.qp.backends.registry import DEFAULT_SOLVER
from dcm_stepping.demo.cli.main import main
from dcm_stepping.demo.experiments.bench import BENCH_SCENARIOS, PARTS


def _positive_finite(value) -> bool:
    return isinstance(value, int | float) and math.isfinite(value) and value > 0


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    assert main(["bench", "--out", str(out), "--duration-s", "0.3"]) == 0
    return json.loads((out / "bench.json").read_text())


def test_bench_json_has_every_scenario_and_part(report):
    assert set(report["scenarios"]) == set(BENCH_SCENARIOS)
    assert _positive_finite(report["physics_only_real_time_factor"])
    for name, run in report["scenarios"].items():
        assert _positive_finite(run["real_time_factor"]), name
        assert _positive_finite(run["physics_only_real_time_factor"]), name
        # the controller is slower than MuJoCo alone: the loop is slower than the physics
        assert run["slower_than_physics"] > 1.0, name
        assert run["ticks"] == 300 and run["simulated_s"] == pytest.approx(0.3)
        # the loop's ticks, without the bench's own logging between them
        assert 0.0 < run["loop_s"] <= run["wall_s"], name
        assert run["real_time_factor"] == pytest.approx(run["simulated_s"] / run["loop_s"])
        assert run["physics_replay_exact"], name  # MuJoCo replays the loop bit for bit
        assert not run["fell"], name
        assert isinstance(run["qp_failures"], int) and run["qp_failures"] >= 0, name
        tick = run["tick_us"]
        levels = [k for k in tick if k.startswith("qp_level_")]
        assert len(levels) >= 5, name  # rank 0 (2 levels), the ranks, the regularisation
        for part in (*PARTS, *levels):
            stats = tick[part]
            assert set(stats) == {"p50", "p99", "max"}, (name, part)
            if part in levels and stats["p50"] is None:  # one compiled call for all levels
                assert set(stats.values()) == {None} and run["qp_solver"] == "textbook"
                continue
            assert all(math.isfinite(v) and v >= 0 for v in stats.values()), (name, part)
            assert stats["p50"] <= stats["p99"] <= stats["max"], (name, part)
        for part in ("state", "dynamics", "assembly", "qp", "controller", "mj_step"):
            assert tick[part]["p50"] > 0, (name, part)
        # the parts fit inside the controller's tick
        parts_p50 = sum(tick[p]["p50"] for p in ("state", "dynamics", "assembly", "qp"))
        assert parts_p50 < 2.0 * tick["controller"]["p50"] + 1.0, name
        for level in levels:
            assert set(run["qp_iterations"][level]) == {"p50", "p99", "max"}
            qp, projected = run["qp_solver_share"][level], run["projection_share"][level]
            assert 0.0 <= qp and 0.0 <= projected and qp + projected <= 1.0 + 1e-12
        # rank 0's equations never need a QP solver (eliminated from their structure)
        assert run["qp_solver_share"]["qp_level_0"] == 0.0, name
        assert run["projection_share"]["qp_level_0"] == 0.0, name
        if name in ("stand", "walk"):
            assert run["qp_failures"] == 0, name


def test_bench_json_names_the_machine_and_versions(report):
    machine = report["machine"]
    assert machine["cpu_model"] and machine["cpu_count"] >= 1
    for package in ("mujoco", "pin", "osqp", "numpy"):
        assert report["versions"][package], package
    assert report["qp_solver"] == DEFAULT_SOLVER


def test_bench_refuses_unknown_solver_and_scenario(tmp_path, capsys):
    assert main(["bench", "--out", str(tmp_path), "--qp-solver", "cplex"]) == 2
    assert "unknown QP solver 'cplex'" in capsys.readouterr().err
    assert main(["bench", "--out", str(tmp_path), "--scenarios", "dance"]) == 2
    assert "unknown scenario 'dance'" in capsys.readouterr().err


def test_bench_repeats_report_the_median_run(tmp_path, capsys, report):
    run = report["scenarios"]["walk"]
    assert run["real_time_factor_runs"] == [run["real_time_factor"]]  # one run by default
    args = ["bench", "--out", str(tmp_path), "--duration-s", "0.2", "--scenarios", "stand"]
    assert main([*args, "--repeat", "3"]) == 0
    out = capsys.readouterr().out
    stand = json.loads((tmp_path / "bench.json").read_text())["scenarios"]["stand"]
    factors = stand["real_time_factor_runs"]
    assert len(factors) == 3 and all(_positive_finite(f) for f in factors)
    assert stand["real_time_factor"] == sorted(factors)[1]  # the median run's numbers
    assert stand["real_time_factor"] == pytest.approx(stand["simulated_s"] / stand["loop_s"])
    assert "median of 3 runs" in out
    assert main([*args, "--repeat", "0"]) == 2
    assert "repeat must be a whole number in [1, 20]" in capsys.readouterr().err
