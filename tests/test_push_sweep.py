"""The push sweep (`dcm-stepping push-sweep`): bisection, the random protocol, the JSON schema,
and the same numbers from a process pool and a Dask cluster.

The first tests use a stand-in simulation (a known survival threshold) and run in
milliseconds; the last two run a tiny sweep in MuJoCo (2 directions x 1 moment x on/off, coarse
bisection, short walk) on a local process pool and on a Dask LocalCluster.
"""

from __future__ import annotations

import json
import math
import random

import pytest

from demo.cli import build_parser, main
from demo.push_cases import CaseResult, PushCase, random_pushes, velocity_change_mps
from demo.push_executors import SerialRunner, make_runner
from demo.push_settings import SweepSettings
from demo.push_sweep import run_sweep


def _threshold(case: PushCase) -> float:
    """The stand-in robot: strongest forward, weakest backward, step adjustment adds 0.05."""
    base = 0.2 + 0.1 * math.cos(math.radians(case.direction_deg)) - 0.02 * case.phase
    return base + (0.05 if case.step_adjustment else 0.0)


def _fake_simulate(case: PushCase) -> CaseResult:
    survived = case.force_fraction <= _threshold(case)
    return CaseResult(
        case=case,
        survived=survived,
        fall_reason="" if survived else "torso tilted 50 deg",
        time_to_fall_s=None if survived else case.push_start_s + 1.0,
        steps_taken=5,
        qp_failures=0,
        simulated_s=6.0,
        wall_time_s=random.random(),  # machine-dependent: must not matter
    )


class _ShuffledRunner(SerialRunner):
    """Hands results back in a random order, like a pool of uneven workers."""

    def __init__(self, seed: int) -> None:
        super().__init__(_fake_simulate)
        self._rng = random.Random(seed)

    def next_result(self):
        k = self._rng.randrange(len(self._queue))
        tag, case = self._queue.pop(k)
        return tag, self._simulate(case)


SETTINGS = SweepSettings(directions=4, phases=(0.2, 0.7), random_pushes=20)


def test_bisection_brackets_the_threshold_to_the_tolerance():
    with SerialRunner(_fake_simulate) as runner:
        result = run_sweep(SETTINGS, runner)
    assert len(result.brackets) == 4 * 2 * 2
    for b in result.brackets:
        case = SETTINGS.case(b.direction_deg, b.phase, b.step_adjustment, 0.0)
        assert b.survived_fraction <= _threshold(case) < b.fell_fraction
        assert b.fell_fraction - b.survived_fraction <= SETTINGS.bisection_tolerance
        assert len(b.trials) == SETTINGS.bisection_steps == 6  # 0.6 / 2^6 < 0.01
        assert b.trials[0].case.force_fraction == pytest.approx(0.3)
    summary = result.to_json()["summary"]
    # the smallest over the moments: phase 0.7 is the weaker one here
    assert summary["max_push_fraction"]["on"]["0"] == pytest.approx(0.3 + 0.05 - 0.014, abs=0.01)
    assert summary["max_push_fraction"]["off"]["180"] == pytest.approx(0.1 - 0.014, abs=0.01)
    assert summary["max_push_fraction"]["on"]["90"] > summary["max_push_fraction"]["off"]["90"]
    assert set(summary["max_push_fraction"]["on"]) == {"0", "90", "180", "270"}
    on, off = summary["random_survival_rate"]["on"], summary["random_survival_rate"]["off"]
    assert 0 <= off <= on <= 1
    assert result.to_json()["run"]["simulations"] == SETTINGS.simulations


def test_numbers_do_not_depend_on_the_completion_order():
    with SerialRunner(_fake_simulate) as runner:
        in_order = run_sweep(SETTINGS, runner).to_json()
    with _ShuffledRunner(seed=3) as runner:
        shuffled = run_sweep(SETTINGS, runner).to_json()
    del in_order["run"], shuffled["run"]
    assert in_order == shuffled


def test_a_bracket_that_never_falls_is_reported():
    settings = SweepSettings(directions=1, phases=(0.45,), random_pushes=0, max_fraction=0.05)
    with SerialRunner(_fake_simulate) as runner:
        sweep = run_sweep(settings, runner).to_json()
    assert sweep["summary"]["at_bracket_top"]["on"] == [{"direction_deg": 0.0, "phase": 0.45}]
    assert sweep["map"][0]["min_fall_fraction"] is None
    assert sweep["summary"]["random_survival_rate"] == {"on": None, "off": None}


def test_random_pushes_are_seeded_and_in_range():
    a, b = random_pushes(7, 100, 0.3), random_pushes(7, 100, 0.3)
    assert a == b
    assert a != random_pushes(8, 100, 0.3)
    assert all(0 <= p.direction_deg < 360 and 0 <= p.force_fraction <= 0.3 for p in a)
    assert all(0 <= p.phase < 1 for p in a)
    assert max(p.direction_deg for p in a) > 300 and min(p.direction_deg for p in a) < 60


def test_push_timing_and_velocity_change():
    case = PushCase("active", 90.0, 0.45, True, 0.1)
    # stand 0.5 s + transfer 1.0 s + 2.45 steps of 0.5 s
    assert case.push_start_s == pytest.approx(2.725)
    config = case.config()
    assert config.duration_s == pytest.approx(2.725 + 0.3 + 3.0)
    push = config.push()
    assert push.start_s == pytest.approx(2.725) and push.duration_s == 0.3
    assert push.force_n == pytest.approx(0.1 * 55 * 9.81)
    assert velocity_change_mps(0.1, 0.3) == pytest.approx(0.2943)  # the paper's ~0.29 m/s


def test_bad_options_say_the_valid_range(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["push-sweep", "--phases", "0.2,1.2"])
    assert "[0, 1)" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        SweepSettings(phases=(1.0,))
    with pytest.raises(ValueError, match="tolerance must be in"):
        SweepSettings(bisection_tolerance=0.9)
    with pytest.raises(ValueError, match="give one or the other"):
        make_runner(workers=2, scheduler="tcp://127.0.0.1:8786")


# The tiny closed-loop sweep: 2 directions (0, 180 deg) x 1 moment x on/off, bisection from
# [0, 0.4] to 0.1 (2 steps), 1 random push; pushed in step 1, survived = 1 s without a fall.
TINY = [
    "--directions", "2", "--phases", "0.45", "--max-fraction", "0.4",
    "--bisection-tolerance", "0.1", "--random-pushes", "1", "--push-step", "1",
    "--post-push-s", "1.0", "--seed", "5",
]  # fmt: skip


@pytest.fixture(scope="module")
def pool_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("push_sweep")
    assert main(["push-sweep", *TINY, "--workers", "2", "--out", str(out)]) == 0
    return out


def test_tiny_sweep_writes_the_json_schema_and_figures(pool_sweep):
    sweep = json.loads((pool_sweep / "push_sweep.json").read_text())
    assert sweep["robot"] == "active" and sweep["seed"] == 5
    summary = sweep["summary"]
    assert summary["robot"] == "active" and summary["seed"] == 5
    for mode in ("on", "off"):
        assert set(summary["max_push_fraction"][mode]) == {"0", "180"}
        assert 0 <= summary["random_survival_rate"][mode] <= 1
        for direction, fraction in summary["max_push_fraction"][mode].items():
            velocity = summary["max_push_velocity_mps"][mode][direction]
            assert velocity == pytest.approx(fraction * 9.81 * 0.3, abs=1e-5)
    assert len(sweep["map"]) == 4 and len(sweep["random"]) == 1
    for bracket in sweep["map"]:
        forces = [t["force_fraction"] for t in bracket["trials"]]
        assert forces[0] == pytest.approx(0.2) and len(forces) == 2
        survived = [t["force_fraction"] for t in bracket["trials"] if t["survived"]]
        fell = [t["force_fraction"] for t in bracket["trials"] if not t["survived"]]
        assert bracket["max_push_fraction"] == max(survived, default=0.0)
        top = bracket["min_fall_fraction"] if fell else 0.4
        assert top - bracket["max_push_fraction"] <= 0.1 + 1e-9
        assert not any(t["fell_before_push"] for t in bracket["trials"])  # the walk itself holds
    # the paper's push (10 % of body weight for 0.3 s) is survived with step adjustment
    assert min(summary["max_push_fraction"]["on"].values()) >= 0.1
    assert sweep["run"]["simulations"] == 4 * 2 + 2
    for name in ("push_sweep_polar.png", "push_sweep_random.png"):
        assert (pool_sweep / name).stat().st_size > 10_000


def test_dask_cluster_gives_the_same_numbers_as_the_process_pool(pool_sweep):
    pytest.importorskip(
        "distributed",
        reason="dask.distributed is not installed (optional extra: pip install "
        "'dcm-stepping[dask]'); the process-pool part ran",
    )
    from distributed import LocalCluster

    from demo.push_executors import DaskRunner
    from demo.push_sweep_cli import settings_from_args

    settings = settings_from_args(build_parser().parse_args(["push-sweep", *TINY]))
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with DaskRunner(cluster.scheduler_address) as runner:
            dask_sweep = run_sweep(settings, runner).to_json()
    pool = json.loads((pool_sweep / "push_sweep.json").read_text())
    assert dask_sweep["run"]["executor"].startswith("dask cluster")
    assert pool["run"]["executor"].startswith("process pool")
    del pool["run"], dask_sweep["run"]
    assert json.loads(json.dumps(dask_sweep)) == pool
