"""Recordings: the frames a run keeps, the page that holds them, `dcm-stepping record`."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import WALK_S, recorded_messages

from dcm_stepping.demo.cli.main import main
from dcm_stepping.demo.recording.frames import FRAME_RATE_HZ, FrameBuffer
from dcm_stepping.demo.recording.writer import check_tracks, recording_html


def _positions(recording: dict, node: str) -> list[tuple[float, np.ndarray]]:
    return [
        (t, np.array(message["position"]))
        for t, message in recording["messages"]
        if message["type"] == "SetPositionMessage" and message["name"] == node
    ]


def test_a_recording_holds_every_frame_of_the_run_at_its_simulated_time(walk_recording):
    recorded, path = walk_recording
    frames = recorded.track.frames
    assert len(frames) == int(round(WALK_S * FRAME_RATE_HZ)) + 1
    assert frames[0].t_s == 0.0 and frames[-1].t_s == pytest.approx(WALK_S, abs=1e-3)
    recording = recorded_messages(path.read_text())
    assert recording["durationSeconds"] == pytest.approx(frames[-1].t_s, abs=1e-9)
    pelvis = _positions(recording, "/robot_active/pelvis")
    assert len(pelvis) == len(frames)  # the scene as built at t = 0, then one move per frame
    pelvis_id = frames[0].bodies.names.index("pelvis")
    for (t_s, position), frame in zip(pelvis, frames, strict=True):
        assert t_s == pytest.approx(frame.t_s, abs=1e-9)
        np.testing.assert_allclose(position, frame.bodies.positions_world[pelvis_id], atol=1e-6)
    # the robot walks: its pelvis is elsewhere at the end, and its feet left the ground
    assert np.linalg.norm(pelvis[-1][1][:2] - pelvis[0][1][:2]) > 0.02
    assert recorded.result.steps_taken >= 1 and not recorded.result.fell


def test_a_recording_needs_two_frames_in_time_order(walk_recording):
    recorded, _ = walk_recording
    with pytest.raises(ValueError, match="nothing to record: no robot"):
        check_tracks([])
    for frames in ((), recorded.track.frames[:1]):
        with pytest.raises(ValueError, match=r"needs at least 2 .*let the simulation run"):
            recording_html([replace(recorded.track, frames=frames)], "empty")
    backwards = replace(recorded.track, frames=recorded.track.frames[::-1])
    with pytest.raises(ValueError, match="not in time order"):
        check_tracks([backwards])


def test_the_page_keeps_a_window_of_frames_at_the_frame_rate(walk_recording):
    recorded, _ = walk_recording
    frames = recorded.track.frames
    buffer = FrameBuffer(window_s=2.0, rate_hz=FRAME_RATE_HZ / 2)
    kept = [buffer.offer(frame) for frame in frames]
    assert kept[:4] == [True, False, True, False]  # every other frame at half the rate
    assert len(buffer) == int(round(2.0 * FRAME_RATE_HZ / 2)) + 1
    window = buffer.frames()
    assert window[-1].t_s > frames[-1].t_s - buffer.period_s  # the latest kept ...
    span_s = window[-1].t_s - window[0].t_s  # ... and the 2 s before it
    assert 2.0 - buffer.period_s < span_s < 2.0 + buffer.period_s
    assert buffer.offer(frames[0]) and len(buffer) == 1  # time went back (a reset): anew


TIMED = ("real_time_factor", "controller_tick_median_ms", "controller_tick_p99_ms")


def test_record_writes_the_page_and_scenarios_metrics(tmp_path, capsys):
    options = ["walk-push", "--duration-s", "0.5", "--step-adjustment", "timing"]
    assert main(["record", *options, "--out", str(tmp_path / "record")]) == 0
    out = capsys.readouterr().out
    assert "recording.html" in out and "open it in a browser" in out and "viser" not in out
    assert main(["scenario", *options, "--out", str(tmp_path / "scenario")]) == 0
    metrics = {}
    for command in ("record", "scenario"):
        written = json.loads((tmp_path / command / "metrics.json").read_text())
        metrics[command] = {k: v for k, v in written.items() if k not in TIMED}
    assert metrics["record"] == metrics["scenario"]
    assert metrics["record"]["step_adjustment_mode"] == "timing"
    recording = recorded_messages((tmp_path / "record" / "recording.html").read_text())
    assert recording["durationSeconds"] == pytest.approx(0.5, abs=1e-9)


def test_record_refuses_bad_options_with_a_clear_message(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["record", "walk-push", "--frames-per-second", "30", "--out", str(tmp_path)])
    assert exit_.value.code == 2
    assert "unrecognized arguments: --frames-per-second" in capsys.readouterr().err
    assert main(["record", "walk-push", "--duration-s", "0", "--out", str(tmp_path)]) == 2
    assert "duration must be in (0, 3600] s, got 0.0" in capsys.readouterr().err
    assert not (tmp_path / "recording.html").exists()


def test_record_compare_draws_both_sides_and_writes_compares_outputs(tmp_path, capsys):
    sides = ["--compare", "--a", "step-adjustment=location", "--b", "step-adjustment=off"]
    argv = ["record", "walk-push", "--duration-s", "0.6", *sides, "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "A: location: no fall" in out and "B: off: no fall" in out
    for side, mode in (("a", "location"), ("b", "off")):
        metrics = json.loads((tmp_path / side / "metrics.json").read_text())
        assert metrics["step_adjustment_mode"] == mode
    assert (tmp_path / "compare.png").stat().st_size > 0
    recording = recorded_messages((tmp_path / "recording.html").read_text())
    labels = {m["props"]["text"] for _, m in recording["messages"] if m["type"] == "LabelMessage"}
    assert labels == {"A: location", "B: off"}
    a = _positions(recording, "/robot_active/pelvis")
    b = _positions(recording, "/track1/robot_active/pelvis")
    assert len(a) == len(b) > 10  # both robots move on one timeline
    assert [t for t, _ in a] == pytest.approx([t for t, _ in b], abs=1e-9)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--a", "step-adjustment=off"], "--a and --b set the two sides of --compare"),
        (["--compare"], "--compare needs the settings that differ"),
        (["--compare", "--a", "stepsize=2"], "--a: unknown key 'stepsize'; keys: step-adjustment"),
        (["--compare", "--b", "step-duration-scale=9"], "step duration scale must be in [0.2, 3]"),
    ],
)
def test_record_compare_refuses_bad_sides(tmp_path, capsys, argv, message):
    assert main(["record", "walk-push", *argv, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "recording.html").exists()
