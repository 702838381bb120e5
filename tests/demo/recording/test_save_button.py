"""The page's "Save recording" button: with nothing kept it says so; with a run kept, the
browser downloads a recording of it (headless Chromium, on a real demo server)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import viser
from conftest import recorded_messages

from dcm_stepping.demo.recording.frames import FrameBuffer
from dcm_stepping.demo.recording.page import SaveRecordingButton, TwinFrames, kept_frames
from dcm_stepping.robots.model import load_robot


class _Page:
    """What the button tells its page: notifications and downloads."""

    def __init__(self) -> None:
        self.notifications: list[tuple[str, str]] = []
        self.downloads: list[tuple[str, bytes]] = []

    def add_notification(self, title: str, body: str, **_style) -> None:
        self.notifications.append((title, body))

    def send_file_download(self, name: str, content: bytes, **_options) -> None:
        self.downloads.append((name, content))


@pytest.fixture(scope="module")
def gui():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server.gui
    server.stop()


def test_save_with_nothing_kept_tells_the_page_and_sends_nothing(gui, walk_recording):
    page, frames = _Page(), FrameBuffer()
    button = SaveRecordingButton(gui, page, frames.frames, load_robot)
    assert button.save() is None
    frames.offer(walk_recording[0].track.frames[0])  # one frame: no timeline yet
    assert button.save() is None
    assert [title for title, _ in page.notifications] == ["Nothing to save"] * 2
    assert "let the simulation run a moment" in page.notifications[0][1]
    assert page.downloads == [] and not button.button.disabled


def test_save_sends_the_kept_window_as_a_page_that_plays(gui, walk_recording):
    page, frames = _Page(), FrameBuffer(window_s=1.0)
    for frame in walk_recording[0].track.frames:  # 3 s offered, the last 1 s kept
        frames.offer(frame)
    name = SaveRecordingButton(gui, page, frames.frames, load_robot).save()
    assert name is not None and name.startswith("dcm-stepping-active-") and name.endswith(".html")
    [(sent_name, content)] = page.downloads
    assert sent_name == name and page.notifications[0][0] == "Recording saved"
    recording = recorded_messages(content.decode("utf-8"))
    kept = frames.frames()
    assert recording["durationSeconds"] == pytest.approx(kept[-1].t_s - kept[0].t_s, abs=1e-9)
    assert any(
        message["type"] == "SetPositionMessage" and message["name"] == "/robot_active/pelvis"
        for _, message in recording["messages"]
    )
    assert np.linalg.norm(kept[-1].push_point_world - kept[0].push_point_world) > 0.01


def test_with_the_twin_view_the_button_saves_both_robots(gui, walk_recording):
    """B's frames (on A's clock) beside A's: one recording, two robots, each labelled."""
    page, frames = _Page(), FrameBuffer(window_s=2.0)
    for frame in walk_recording[0].track.frames:
        frames.offer(frame)
    kept = frames.frames()
    frames_b = tuple(replace(f, bodies=walk_recording[0].track.frames[0].bodies) for f in kept)
    asked = []

    def twin(frames_a):
        asked.append(frames_a)
        return TwinFrames("A: location", "B: off", frames_b)

    assert SaveRecordingButton(gui, page, frames.frames, load_robot, twin).save() is not None
    assert asked == [kept]  # B's frames asked for beside exactly A's
    [(_, content)] = page.downloads
    recording = recorded_messages(content.decode("utf-8"))
    names = {m.get("name") for _, m in recording["messages"]}
    assert "/robot_active/pelvis" in names and "/track1/robot_active/pelvis" in names
    texts = {m.get("props", {}).get("text") for _, m in recording["messages"]}
    assert {"A: location", "B: off"} <= texts


def test_a_robot_switch_starts_the_kept_window_anew(walk_recording):
    frames = walk_recording[0].track.frames
    buffer = FrameBuffer()
    for frame in (*frames[:5], replace(frames[0], robot="passive")):
        buffer.offer(frame)
    assert [f.robot for f in buffer.frames()] == ["passive"]  # a robot switch starts anew


class _History:
    """The page's snapshot history as `kept_frames` reads it (frames stand in for snapshots:
    they have the fields it takes)."""

    def __init__(self, items) -> None:
        self.items = list(items)

    def __len__(self) -> int:
        return len(self.items)

    def at(self, index: int):
        return self.items[index]


def test_the_button_saves_the_last_window_of_the_newest_run_of_the_history(walk_recording):
    frames = walk_recording[0].track.frames  # 4 s at 25 Hz
    after_reset = frames[:30]  # time starts again at 0
    kept = kept_frames(_History([*frames, *after_reset]), window_s=20.0)
    assert [f.t_s for f in kept] == [f.t_s for f in after_reset]
    last_second = kept_frames(_History(frames), window_s=1.0)
    assert [f.t_s for f in last_second] == [f.t_s for f in frames[-26:]]
