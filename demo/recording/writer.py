"""A recording as one HTML page that plays from disk: viser's scene serializer, and its client.

The scene is built by the page's own `SceneView` on a viser server that no browser visits (it
binds 127.0.0.1 on a free port for the few seconds the recording takes), so that the recording
shows exactly what the page shows. `StateSerializer` keeps every scene message with its time;
`as_html` puts them, zstd-compressed and base64-encoded, into viser's client build, which is one
self-contained HTML file (scripts, styles, environment map inlined): nothing is fetched when the
page opens, so it plays from `file://` or any static host, offline. The client draws a play /
pause button, a speed selector and a scrub bar for a recording that has a duration.
"""

from __future__ import annotations

import contextlib
import html
import io
import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import viser

from dcm_stepping.demo.recording.frames import SceneFrame
from dcm_stepping.demo.web.scene import SceneView

MIN_FRAMES = 2  # a recording needs a timeline: at least two instants
LABEL_ABOVE_PELVIS_M = 0.75  # a track's label floats this high above its pelvis (times scale)
TWIN_SPACING_M = 1.0  # a second robot stands this far to the first one's left (times scale)


@dataclass(frozen=True, eq=False)
class RecordingTrack:
    """One robot of a recording: its model, its frames (in time order) and its label."""

    label: str  # shown above the robot, e.g. "walk-push, step adjustment: location"
    mj_model: mujoco.MjModel
    foot_size_m: tuple[float, float]  # (length, width) of the footprint markers
    base_height_m: float  # the robot's nominal pelvis height: camera distance and label height
    frames: tuple[SceneFrame, ...]


def check_tracks(tracks: Sequence[RecordingTrack]) -> None:
    """A clear `ValueError` for a recording that cannot play: no track, or too few frames."""
    if not tracks:
        raise ValueError("nothing to record: no robot was given")
    for track in tracks:
        if len(track.frames) < MIN_FRAMES:
            raise ValueError(
                f"nothing to record for {track.label!r}: {len(track.frames)} frame(s) kept, a "
                f"recording needs at least {MIN_FRAMES} (let the simulation run a moment first)"
            )
        times_s = np.array([frame.t_s for frame in track.frames])
        if np.any(np.diff(times_s) < 0):
            raise ValueError(f"the frames of {track.label!r} are not in time order")


def _page_camera() -> tuple[np.ndarray, np.ndarray, float]:
    """The page's view: camera offset and look-at point for a pelvis this high (m)."""
    # imported here: the page's view imports the "Save recording" button, which imports this
    from dcm_stepping.demo.web.view import (
        CAMERA_LOOK_AT_M,
        CAMERA_OFFSET_M,
        CAMERA_ROBOT_HEIGHT_M,
    )

    return CAMERA_OFFSET_M, CAMERA_LOOK_AT_M, CAMERA_ROBOT_HEIGHT_M


def robot_scale(tracks: Sequence[RecordingTrack]) -> float:
    """The largest robot's size against the one the page's view is set for."""
    return max(t.base_height_m for t in tracks) / _page_camera()[2]


def track_offset_world(index: int, tracks: Sequence[RecordingTrack]) -> np.ndarray:
    """Where track `index` is drawn, relative to where it ran: A where it ran, B beside it
    (to the robots' left, where the paper's pushes send them: a falling B falls away from A;
    `TWIN_SPACING_M` scaled by the robots' size)."""
    return np.array([0.0, index * TWIN_SPACING_M * robot_scale(tracks), 0.0])


def place_camera(server: viser.ViserServer, tracks: Sequence[RecordingTrack]) -> None:
    """The page's view (front right of the robot), looking at the middle of everything the
    robots' pelvises travel, moved back to keep it all in view."""
    pelvis = np.array(
        [
            f.push_point_world + track_offset_world(i, tracks)
            for i, t in enumerate(tracks)
            for f in t.frames
        ]
    )
    low, high = pelvis.min(axis=0), pelvis.max(axis=0)
    offset_m, look_at_m, _ = _page_camera()
    scale = robot_scale(tracks)
    extent_m = float(np.linalg.norm(high[:2] - low[:2]))
    offset = scale * offset_m * (1.0 + 0.3 * extent_m / scale)
    look_at = np.array([*(0.5 * (low[:2] + high[:2])), scale * look_at_m[2]])
    server.initial_camera.look_at = tuple(look_at)
    server.initial_camera.position = tuple(look_at + offset)
    server.initial_camera.up = (0.0, 0.0, 1.0)


def recording_html(tracks: Sequence[RecordingTrack], title: str) -> str:
    """The recording of `tracks` (one robot each, drawn where it was) as one HTML page that
    plays in simulated time; `title` is the page's title."""
    check_tracks(tracks)
    with contextlib.redirect_stdout(io.StringIO()):  # viser prints its (unvisited) address
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        views = _add_tracks(server, tracks)
        # viser's player lights a recorded environment map far too brightly (the scene turns
        # white): a recording is lit by the default lights alone
        server.scene.configure_environment_map(None)
        place_camera(server, tracks)
        serializer = server.get_scene_serializer()
        times_s = sorted({frame.t_s for track in tracks for frame in track.frames})
        cursors = [0] * len(tracks)  # each track's frame shown (the first, by `_add_tracks`)
        for previous_s, t_s in itertools.pairwise(times_s):
            serializer.insert_sleep(t_s - previous_s)
            with server.atomic():
                for i, (track, view) in enumerate(zip(tracks, views, strict=True)):
                    cursor = _frame_at(track.frames, cursors[i], t_s)
                    if cursor != cursors[i]:
                        cursors[i] = cursor
                        view.update(track.frames[cursor])
        page = serializer.as_html()
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()
    return page.replace("<title>Viser</title>", f"<title>{html.escape(title)}</title>", 1)


class _TrackView:
    """One track's `SceneView` and the label that follows its robot."""

    def __init__(self, server: viser.ViserServer, track: RecordingTrack, index: int, root: str):
        self.scene = SceneView(server, root=root)  # the first ("" root) draws the floor
        self.label_height_m = LABEL_ABOVE_PELVIS_M * robot_scale([track])
        first = track.frames[0]
        self.scene.set_robot(first.robot, track.mj_model, track.foot_size_m)
        self.label = server.scene.add_label(
            f"{root}/label", track.label, position=self._label_position(first)
        )
        self.update(first)

    def _label_position(self, frame: SceneFrame) -> tuple[float, float, float]:
        pelvis = frame.push_point_world
        return (float(pelvis[0]), float(pelvis[1]), float(pelvis[2]) + self.label_height_m)

    def update(self, frame: SceneFrame) -> None:
        self.scene.update(frame)
        self.label.position = self._label_position(frame)


def _add_tracks(server: viser.ViserServer, tracks: Sequence[RecordingTrack]) -> list[_TrackView]:
    """A view per track (the first draws the floor), at its frame 0, each under its root."""
    views = []
    for index, track in enumerate(tracks):
        root = "" if index == 0 else f"/track{index}"
        if root:
            offset = track_offset_world(index, tracks)
            server.scene.add_frame(root, position=tuple(offset), show_axes=False)
        views.append(_TrackView(server, track, index, root))
    return views


def _frame_at(frames: Sequence[SceneFrame], cursor: int, t_s: float) -> int:
    """The index of the last frame at or before `t_s`, searching on from `cursor`."""
    while cursor + 1 < len(frames) and frames[cursor + 1].t_s <= t_s + 1e-9:
        cursor += 1
    return cursor


def write_recording(path: Path, tracks: Sequence[RecordingTrack], title: str) -> Path:
    """Write the recording of `tracks` to `path` (an .html file); returns `path`."""
    page = recording_html(tracks, title)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page, encoding="utf-8")
    return path
