"""`dcm-stepping soak`: a few seconds of it, so that the command keeps working (the real soak,
30 minutes, is not run in CI)."""

from __future__ import annotations

import json

import pytest

from dcm_stepping.demo.cli.main import main
from dcm_stepping.demo.experiments.soak import SoakSettings


def test_a_short_soak_reports_memory_falls_and_speed(tmp_path, capsys):
    rc = main(["soak", "--minutes", "0.05", "--push-interval-s", "0.5", "--out", str(tmp_path)])
    assert rc == 0
    report = json.loads((tmp_path / "soak.json").read_text())
    assert report["thread_alive"] and report["logged_errors"] == 0 and report["errors"] == 0
    assert report["pushes_sent"] >= 3 and report["pushes"] == report["pushes_sent"]
    assert 50 < report["rss_start_mb"] < 4000 and 50 < report["rss_end_mb"] < 4000
    assert len(report["samples"]) >= 2
    assert all(s["real_time_factor"] > 0.05 for s in report["samples"])
    assert report["simulated_s"] > 0.05  # the clock advanced (3 s of wall time, a loaded machine)
    out = capsys.readouterr().out
    assert "RSS" in out and "target within 10 %" in out and "wrote" in out


def test_soak_settings_are_checked():
    with pytest.raises(ValueError, match="minutes"):
        SoakSettings(0.0)
    with pytest.raises(ValueError, match="unknown robot"):
        SoakSettings(1.0, robot="hermes")
    with pytest.raises(ValueError, match="push interval"):
        SoakSettings(1.0, push_interval_s=0.0)
