"""A short classroom: three students against a real `dcm-stepping serve --sessions` process,
connecting, pushing and leaving for ten seconds (the two-minute run is the script's)."""

from __future__ import annotations

import pytest

from dcm_stepping.demo.experiments.classroom import (
    MEMORY_TARGET_PCT,
    ClassroomSettings,
    run_classroom,
)


def test_three_students_come_push_and_go_and_the_server_is_as_before():
    settings = ClassroomSettings(
        clients=3,
        seconds=10.0,
        sessions=2,
        seed=3,
        stay_s=(2.0, 5.0),
        away_s=(0.2, 1.0),
        settle_s=3.0,
    )
    report = run_classroom(settings, progress=lambda _line: None)
    summary = {k: v for k, v in report.items() if k != "settings"}
    assert report["connections"] >= 3, summary
    assert report["own_robot"] + report["watching"] == report["connections"], summary
    assert report["pushes"] + report["drags"] > 0, summary
    assert report["server_alive"] and report["server_takes_a_new_page"], summary
    assert report["server_log_errors"] == 0 and report["error_notices"] == 0, summary
    assert report["client_failures"] == 0, summary
    assert report["threads_end"] <= report["threads_start"], summary
    assert abs(report["rss_change_pct"]) <= MEMORY_TARGET_PCT, summary
    assert abs(report["server_rss_change_pct"]) <= MEMORY_TARGET_PCT, summary
    assert report["processes_end"] <= report["processes_start"], summary
    assert report["passed"], summary


def test_classroom_settings_are_checked():
    with pytest.raises(ValueError, match="clients"):
        ClassroomSettings(clients=0)
    with pytest.raises(ValueError, match="sessions"):
        ClassroomSettings(sessions=-1)
