"""`dcm-stepping compare`: A and B pushed at the same instant, each side's metrics those of
`scenario`, bad settings refused with a message that names them."""

from __future__ import annotations

import json

import pytest

from dcm_stepping.demo.cli.main import main
from dcm_stepping.demo.compare.headless import compare_setup
from dcm_stepping.demo.compare.side_settings import parse_side
from dcm_stepping.demo.experiments.metrics import scenario_metrics
from dcm_stepping.demo.experiments.scenarios import run_scenario

WALL_CLOCK_KEYS = {"real_time_factor", "controller_tick_median_ms", "controller_tick_p99_ms"}


def test_walk_push_location_recovers_off_falls_and_metrics_equal_scenario(tmp_path, capsys):
    # the push starts at 5.1 s and B falls at about 6.3 s: 6.6 s show both outcomes
    code = main(
        [
            "compare",
            "walk-push",
            "--a",
            "step-adjustment=location",
            "duration-s=6.6",
            "--b",
            "step-adjustment=off",
            "duration-s=6.6",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(line.startswith("A: location: no fall; pushed 54.0 N at 5.100 s") for line in lines)
    assert any(line.startswith("B: off: FELL at") and "at 5.100 s" in line for line in lines)
    a = json.loads((tmp_path / "a" / "metrics.json").read_text())
    b = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert not a["fell"] and b["fell"]
    assert a["push_start_s"] == b["push_start_s"] and a["push_force_n"] == b["push_force_n"]
    assert (tmp_path / "compare.png").stat().st_size > 10_000
    # B as `scenario` runs it: every number but the wall-clock ones is the same
    b_words = ["step-adjustment=off", "duration-s=6.6"]
    setup = compare_setup("walk-push", {}, parse_side(b_words, "b"))
    alone = json.loads(json.dumps(scenario_metrics(run_scenario(setup.config_b))))
    assert set(alone) == set(b)
    assert {k: v for k, v in alone.items() if k not in WALL_CLOCK_KEYS} == {
        k: v for k, v in b.items() if k not in WALL_CLOCK_KEYS
    }


def test_b_with_a_longer_step_time_is_pushed_at_a_s_instant():
    setup = compare_setup("walk-push", {}, {"step_duration_scale": 1.5})
    assert setup.config_a.push() == setup.config_b.push()
    assert setup.config_b.gait_parameters.step_duration_s == pytest.approx(
        1.5 * setup.config_a.gait_parameters.step_duration_s
    )


@pytest.mark.parametrize(
    ("words", "message"),
    [
        (["stepadjust=off"], "unknown key 'stepadjust'; keys: step-adjustment"),
        (["step-adjustment=sideways"], "--a step-adjustment=sideways: unknown step adjustment"),
        (["hierarchy=nope"], "unknown preset 'nope'"),
        (["step-duration-scale"], "expected KEY=VALUE"),
        (["dcm-gain-per-s=-1"], "must be > 0"),
    ],
)
def test_bad_key_or_value_is_named(words, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        parse_side(words, "a")


def test_value_out_of_range_exits_2_with_one_line(tmp_path, capsys):
    code = main(["compare", "walk-push", "--b", "step-duration-scale=9", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert "step duration scale must be in [0.2, 3], got 9.0" in err
    assert not (tmp_path / "a").exists()


def test_two_different_pushes_are_refused():
    with pytest.raises(ValueError, match="same push"):
        compare_setup("walk-push", {"push_force_fraction": 0.1}, {"push_force_fraction": 0.2})
