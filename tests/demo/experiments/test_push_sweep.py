"""The push sweep (`dcm-stepping push-sweep`): bisection, the random protocol, the JSON schema,
and the same numbers from a process pool and a Dask cluster.

The first tests use a stand-in simulation (a known survival threshold per step adjustment
mode) and run in milliseconds; the last two run a tiny sweep in MuJoCo (2 directions x 1 moment
x the three modes, coarse bisection, short walk) on a local process pool and on a Dask
LocalCluster.
"""

from __future__ import annotations

import json
import math
import pickle
import random
from dataclasses import replace

import pytest

from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode
from dcm_stepping.demo.cli.main import build_parser, main
from dcm_stepping.demo.cli.push_sweep import _format_summary
from dcm_stepping.demo.push_sweep.cases import (
    Bracket,
    CaseResult,
    PushCase,
    random_pushes,
    velocity_change_mps,
)
from dcm_stepping.demo.push_sweep.executors import SerialRunner, make_runner
from dcm_stepping.demo.push_sweep.settings import SweepSettings
from dcm_stepping.demo.push_sweep.sweep import SCHEMA_VERSION, run_sweep

OFF, LOCATION, TIMING = (
    StepAdjustmentMode.OFF,
    StepAdjustmentMode.LOCATION,
    StepAdjustmentMode.TIMING,
)
# what each mode adds to the stand-in robot's threshold
BONUS = {OFF: 0.0, LOCATION: 0.05, TIMING: 0.08}


def _threshold(case: PushCase) -> float:
    """The stand-in robot: strongest forward, weakest backward, 0.03 weaker on the right foot
    (odd steps); moving the landing point adds 0.05, moving it and the step time 0.08."""
    base = 0.2 + 0.1 * math.cos(math.radians(case.direction_deg)) - 0.02 * case.phase
    base -= 0.03 * (case.push_step % 2)
    return base + BONUS[case.step_adjustment]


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
    assert SETTINGS.modes == (OFF, LOCATION, TIMING)  # the default: all three
    assert SETTINGS.push_steps == (2, 3)  # the default: one step on each foot
    assert len(result.brackets) == 4 * 2 * 2 * 3
    assert [b.step_adjustment for b in result.brackets[::16]] == [OFF, LOCATION, TIMING]
    assert [b.push_step for b in result.brackets[:16:8]] == [2, 3]
    for b in result.brackets:
        case = SETTINGS.case(b.direction_deg, b.phase, b.step_adjustment, 0.0, b.push_step)
        assert b.survived_fraction <= _threshold(case) < b.fell_fraction
        assert b.fell_fraction - b.survived_fraction <= SETTINGS.bisection_tolerance
        assert len(b.trials) == SETTINGS.bisection_steps == 6  # 0.6 / 2^6 < 0.01
        assert b.trials[0].case.force_fraction == pytest.approx(0.3)
    summary = result.to_json()["summary"]
    assert summary["modes"] == ["off", "location", "timing"]
    fractions = summary["max_push_fraction"]
    assert set(fractions) == {"off", "location", "timing"}
    # the smallest over the moments: phase 0.7 of step 3 (right foot) is the weakest here
    assert fractions["location"]["0"] == pytest.approx(0.3 + 0.05 - 0.014 - 0.03, abs=0.01)
    assert fractions["timing"]["0"] == pytest.approx(0.3 + 0.08 - 0.014 - 0.03, abs=0.01)
    assert fractions["off"]["180"] == pytest.approx(0.1 - 0.014 - 0.03, abs=0.01)
    for mode in ("off", "location", "timing"):
        for d in ("0", "90", "180", "270"):
            assert summary["worst_moment"][mode][d] == {"push_step": 3, "phase": 0.7}
        by_moment = summary["max_push_fraction_by_moment"][mode]
        assert set(by_moment) == {"2", "3"}
        assert by_moment["3"]["0.7"]["90"] == fractions[mode]["90"] < by_moment["2"]["0.7"]["90"]
        assert summary["max_push_fraction_by_phase"][mode]["0.2"] == by_moment["3"]["0.2"]
        assert summary["falls"][mode] == {"0": [], "90": [], "180": [], "270": []}  # bisected
    assert fractions["off"]["90"] < fractions["location"]["90"] < fractions["timing"]["90"]
    assert result.max_push_fraction(LOCATION)[90.0] == fractions["location"]["90"]
    assert result.max_push_fraction(True) == result.max_push_fraction("on")  # on = location
    for mode in ("off", "location", "timing"):
        assert set(fractions[mode]) == {"0", "90", "180", "270"}
        assert set(summary["max_push_fraction_by_phase"][mode]) == {"0.2", "0.7"}
    rates = summary["random_survival_rate"]
    assert 0 <= rates["off"] <= rates["location"] <= rates["timing"] <= 1
    n_sims = 4 * 2 * 2 * 3 * 6 + 3 * 20
    assert result.to_json()["run"]["simulations"] == SETTINGS.simulations == n_sims
    assert {r["push_step"] for r in result.to_json()["random"]} == {2, 3}  # both feet


def test_a_survive_or_fall_map_pushes_each_moment_once_and_lists_the_falls():
    # the stand-in's threshold to the left (90 deg) with location: 0.25 - 0.02 phase
    # - 0.03 on the right foot; a push of 0.23 falls only on the right foot late in the step
    settings = SweepSettings(
        directions=4, phases=(0.0, 0.5, 0.9), modes=("location",), random_pushes=0,
        force_fraction=0.23,
    )  # fmt: skip
    assert settings.simulations == 4 * 3 * 2
    with _ShuffledRunner(seed=1) as runner:
        result = run_sweep(settings, runner)
    assert all(len(b.trials) == 1 for b in result.brackets)
    assert {t.case.force_fraction for b in result.brackets for t in b.trials} == {0.23}
    summary = result.to_json()["summary"]
    assert summary["force_fraction"] == 0.23
    falls = summary["falls"]["location"]
    # 90 deg: 0.25 - 0.03 - 0.02 p < 0.23 for every phase on step 3; 180 deg falls everywhere
    assert falls["90"] == [{"push_step": 3, "phase": p} for p in (0.0, 0.5, 0.9)]
    assert falls["0"] == [] and len(falls["180"]) == 6
    assert summary["max_push_fraction"]["location"]["0"] == 0.23
    assert summary["max_push_fraction"]["location"]["90"] == 0.0
    text = _format_summary(summary)
    assert "location, 90 deg: step 3 0 %, step 3 50 %, step 3 90 %" in text, text


def test_numbers_do_not_depend_on_the_completion_order():
    with SerialRunner(_fake_simulate) as runner:
        in_order = run_sweep(SETTINGS, runner).to_json()
    with _ShuffledRunner(seed=3) as runner:
        shuffled = run_sweep(SETTINGS, runner).to_json()
    del shuffled["run"]
    assert _restricted(in_order, in_order["modes"]) == shuffled
    # a mode's numbers do not depend on the other modes swept with it
    with _ShuffledRunner(seed=4) as runner:
        timing = run_sweep(replace(SETTINGS, modes=("timing",)), runner).to_json()
    del timing["run"]
    assert _restricted(in_order, ["timing"]) == timing
    assert timing["map"] and all(b["step_adjustment"] == "timing" for b in timing["map"])


def test_a_bracket_that_never_falls_is_reported():
    settings = SweepSettings(
        directions=1, phases=(0.45,), push_steps=(2,), random_pushes=0, max_fraction=0.05
    )
    with SerialRunner(_fake_simulate) as runner:
        sweep = run_sweep(settings, runner).to_json()
    # 0 deg holds 0.3 and more in every mode: no bracket sees a fall
    for mode in ("off", "location", "timing"):
        assert sweep["summary"]["at_bracket_top"][mode] == [
            {"direction_deg": 0.0, "push_step": 2, "phase": 0.45}
        ]
    assert [b["min_fall_fraction"] for b in sweep["map"]] == [None, None, None]
    assert sweep["summary"]["random_survival_rate"] == {
        "off": None,
        "location": None,
        "timing": None,
    }
    assert "random protocol" not in _format_summary(sweep["summary"])


def test_a_sweep_of_chosen_modes_reports_each_of_them(tmp_path):
    from dcm_stepping.demo.push_sweep.figures import write_sweep_figures

    settings = SweepSettings(
        directions=2, phases=(0.2, 0.7), random_pushes=30, modes=("off", "timing")
    )
    assert settings.modes == (OFF, TIMING)
    assert settings.simulations == 2 * 2 * 2 * 2 * 6 + 2 * 30
    with _ShuffledRunner(seed=1) as runner:
        result = run_sweep(settings, runner)
    sweep = result.to_json()
    assert sweep["schema_version"] == SCHEMA_VERSION == 3
    assert sweep["modes"] == sweep["settings"]["modes"] == ["off", "timing"]
    summary = sweep["summary"]
    for key in ("max_push_fraction", "max_push_velocity_mps", "max_push_fraction_by_phase"):
        assert list(summary[key]) == ["off", "timing"], key
    assert (
        list(summary["at_bracket_top"])
        == list(summary["random_survival_rate"])
        == ["off", "timing"]
    )
    # timing moves the threshold by 0.08 in every direction, off by nothing
    for d in ("0", "180"):
        gain = summary["max_push_fraction"]["timing"][d] - summary["max_push_fraction"]["off"][d]
        assert gain == pytest.approx(0.08, abs=0.01)
    assert {b["step_adjustment"] for b in sweep["map"]} == {"off", "timing"}
    assert all(set(r["results"]) == {"off", "timing"} for r in sweep["random"])
    for outcome in result.random:
        assert outcome["timing"].case.step_adjustment is TIMING
        assert outcome[OFF].case.force_fraction == outcome.push.force_fraction
        # a push the robot survives without step adjustment it survives with it (stand-in)
        assert outcome["timing"].survived >= outcome["off"].survived
    rates = summary["random_survival_rate"]
    assert 0 <= rates["off"] < rates["timing"] <= 1
    assert sweep["run"]["simulations"] == settings.simulations
    # the terminal table: one column per mode
    table = _format_summary(summary).splitlines()
    assert table[1].split() == ["direction", "off", "timing"]
    # per mode: fraction, (velocity m/s), and the worst moment "step 3 70 %"
    assert table[2].split()[:2] == ["0", "deg"] and len(table[2].split()) == 2 + 2 * 7
    assert table[2].split()[5:9] == ["step", "3", "70", "%"]
    assert f"off {100 * rates['off']:.0f} %, timing {100 * rates['timing']:.0f} %" in table[-1]
    paths = write_sweep_figures(json.loads(json.dumps(sweep)), tmp_path)
    names = ["push_sweep_polar.png", "push_sweep_cycle.png", "push_sweep_random.png"]
    assert [p.name for p in paths] == names
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_random_pushes_are_seeded_and_in_range():
    a, b = random_pushes(7, 100, 0.3), random_pushes(7, 100, 0.3)
    assert a == b
    assert a != random_pushes(8, 100, 0.3)
    assert all(0 <= p.direction_deg < 360 and 0 <= p.force_fraction <= 0.3 for p in a)
    assert all(0 <= p.phase < 1 for p in a)
    assert max(p.direction_deg for p in a) > 300 and min(p.direction_deg for p in a) < 60


def test_push_timing_and_velocity_change():
    case = PushCase("active", 90.0, 0.45, "location", 0.1)
    assert case.step_adjustment is LOCATION
    assert PushCase("active", 90.0, 0.45, True, 0.1) == case  # the old bool: on = location
    assert PushCase("active", 90.0, 0.45, "on", 0.1) == case
    timing = PushCase("active", 90.0, 0.45, "timing", 0.1)
    assert pickle.loads(pickle.dumps(timing)) == timing  # for the process pool and Dask
    assert pickle.loads(pickle.dumps(timing)).step_adjustment is TIMING
    assert timing.config().step_adjustment is TIMING
    bracket = Bracket(0.0, 0.45, "off", survived_fraction=0.0, fell_fraction=0.6)
    assert bracket.step_adjustment is OFF and pickle.loads(pickle.dumps(bracket)) == bracket
    # stand 0.5 s + transfer 1.0 s + 2.45 steps of 0.5 s
    assert case.push_start_s == pytest.approx(2.725)
    config = case.config()
    assert config.duration_s == pytest.approx(2.725 + 0.3 + 3.0)
    push = config.push()
    assert push.start_s == pytest.approx(2.725) and push.duration_s == 0.3
    assert push.force_n == pytest.approx(0.1 * 55 * 9.81)
    assert velocity_change_mps(0.1, 0.3) == pytest.approx(0.2943)  # the paper's ~0.29 m/s
    assert not config.two_step_capture  # the paper's Eq. 7 unless asked
    two_steps = SweepSettings(two_step_capture=True).case(90.0, 0.45, "timing", 0.1)
    assert (
        two_steps.config().two_step_capture and two_steps.config().gait_parameters.two_step_capture
    )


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


def test_bad_modes_say_the_valid_ones(capsys):
    parse = build_parser().parse_args
    assert parse(["push-sweep"]).modes == (OFF, LOCATION, TIMING)
    assert parse(["push-sweep", "--modes", "timing, on"]).modes == (TIMING, LOCATION)
    for value, message in [
        ("off,walk", "unknown step adjustment mode 'walk'; valid modes: off, location, timing"),
        ("location,on", "modes must be distinct"),
        (",", "expected comma-separated step adjustment modes"),
    ]:
        with pytest.raises(SystemExit):
            parse(["push-sweep", "--modes", value])
        err = capsys.readouterr().err
        assert "argument --modes" in err and message in err, err
    with pytest.raises(ValueError, match="valid modes: off, location, timing"):
        SweepSettings(modes=("off", "fast"))
    with pytest.raises(ValueError, match="at least one step adjustment mode"):
        SweepSettings(modes=())
    with pytest.raises(ValueError, match="distinct"):
        SweepSettings(modes=("timing", "timing"))
    with pytest.raises(ValueError, match="unknown step adjustment mode"):
        PushCase("active", 0.0, 0.45, "sometimes", 0.1)


# The tiny closed-loop sweep: 2 directions (0, 180 deg) x 1 moment x 3 modes, bisection from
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
    assert summary["modes"] == ["off", "location", "timing"]
    for mode in ("off", "location", "timing"):
        assert set(summary["max_push_fraction"][mode]) == {"0", "180"}
        assert 0 <= summary["random_survival_rate"][mode] <= 1
        for direction, fraction in summary["max_push_fraction"][mode].items():
            velocity = summary["max_push_velocity_mps"][mode][direction]
            assert velocity == pytest.approx(fraction * 9.81 * 0.3, abs=1e-5)
    assert len(sweep["map"]) == 2 * 3 and len(sweep["random"]) == 1
    assert set(sweep["random"][0]["results"]) == {"off", "location", "timing"}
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
    for mode in ("location", "timing"):
        assert min(summary["max_push_fraction"][mode].values()) >= 0.1, mode
    assert sweep["run"]["simulations"] == 6 * 2 + 3
    for name in ("push_sweep_polar.png", "push_sweep_cycle.png", "push_sweep_random.png"):
        assert (pool_sweep / name).stat().st_size > 10_000


def _restricted(sweep: dict, modes: list[str]) -> dict:
    """The part of a sweep's JSON that a sweep of `modes` alone gives (each bracket and each
    random result depends on its own mode only); `run` left out."""
    out = json.loads(json.dumps(sweep))
    del out["run"]
    out["modes"] = out["settings"]["modes"] = out["summary"]["modes"] = modes
    out["map"] = [b for b in out["map"] if b["step_adjustment"] in modes]
    for row in out["random"]:
        row["results"] = {m: row["results"][m] for m in modes}
    for key, value in out["summary"].items():
        if isinstance(value, dict) and set(value) == set(sweep["modes"]):
            out["summary"][key] = {m: value[m] for m in modes}
    return out


def test_dask_cluster_gives_the_same_numbers_as_the_process_pool(pool_sweep):
    pytest.importorskip(
        "distributed",
        reason="dask.distributed is not installed (optional extra: pip install "
        "'dcm-stepping[dask]'); the process-pool part ran",
    )
    from distributed import LocalCluster

    from dcm_stepping.demo.cli.push_sweep import settings_from_args
    from dcm_stepping.demo.push_sweep.executors import DaskRunner

    # the timing mode alone (a third of the simulations): the same numbers as the pool's
    # three-mode sweep gave for it, so the modes do not influence each other either
    args = build_parser().parse_args(["push-sweep", *TINY, "--modes", "timing"])
    settings = settings_from_args(args)
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with DaskRunner(cluster.scheduler_address) as runner:
            dask_sweep = run_sweep(settings, runner).to_json()
    pool = json.loads((pool_sweep / "push_sweep.json").read_text())
    assert dask_sweep["run"]["executor"].startswith("dask cluster")
    assert pool["run"]["executor"].startswith("process pool")
    del dask_sweep["run"]
    assert json.loads(json.dumps(dask_sweep)) == _restricted(pool, ["timing"])
