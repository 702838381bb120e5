"""The page's "Save recording" button: the last seconds of this page's robot as a download.

The page keeps the snapshots it was shown (`demo.rewind.history.SnapshotHistory`, for rewind);
the button takes the last `PAGE_WINDOW_S` of the newest run from them (`kept_frames`), writes
them as one HTML page (`recording_html`) and hands it to the browser as a download, which the
browser saves to its downloads folder. A viewer may save too: it changes nothing but its own
downloads. The recording is built in viser's worker thread, so neither the simulation nor the
other pages wait for it. With the twin view's robot B beside A, it saves both side by side
(B's frames on A's clock, as `dcm-stepping record --compare` does).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import viser

from dcm_stepping.demo.recording.frames import PAGE_WINDOW_S, FrameBuffer, SceneFrame, scene_frame
from dcm_stepping.demo.recording.writer import RecordingTrack, recording_html

log = logging.getLogger(__name__)


def recording_filename(robot: str, saved_at_s: float) -> str:
    """`dcm-stepping-<robot>-<local date and time>.html`."""
    return f"dcm-stepping-{robot}-{time.strftime('%Y%m%d-%H%M%S', time.localtime(saved_at_s))}.html"


def kept_frames(history, window_s: float = PAGE_WINDOW_S) -> tuple[SceneFrame, ...]:
    """The frames of the newest run in `history` (anything with `len` and `at(index)` of
    snapshots, oldest first): its last `window_s`, at `FRAME_RATE_HZ`."""
    frames = FrameBuffer(window_s)  # a reset or a robot switch starts it anew
    for index in range(len(history)):
        frames.offer(scene_frame(history.at(index)))
    return frames.frames()


@dataclass(frozen=True, eq=False)
class TwinFrames:
    """Robot B's frames beside A's in one recording (on A's clock), and both labels."""

    label_a: str
    label_b: str
    frames_b: tuple[SceneFrame, ...]


class SaveRecordingButton:
    """A button on `gui` that saves the frames `frames()` gives (of the robots `models(name)`
    loads) for `client`; `twin(frames_a)` gives B's beside them (None: A alone)."""

    def __init__(
        self,
        gui: viser.GuiApi,
        client: viser.ClientHandle,
        frames: Callable[[], Sequence[SceneFrame]],
        models: Callable[[str], object],
        twin: Callable[[Sequence[SceneFrame]], TwinFrames | None] = lambda _frames: None,
    ) -> None:
        self.client, self.frames, self._models, self._twin = client, frames, models, twin
        self.button = gui.add_button(
            "Save recording",
            hint=(
                f"the last {PAGE_WINDOW_S:g} s of the 3D scene as one HTML page, downloaded by "
                "your browser: it plays anywhere, offline, with play / pause / scrub"
            ),
        )
        self.button.on_click(lambda _event: self.save())

    def save(self) -> str | None:
        """Build the recording and send it to the page; its file name, or None (the page is
        told why: nothing kept yet)."""
        self.button.disabled = True
        frames = tuple(self.frames())
        try:
            if not frames:
                raise ValueError("nothing to record yet: let the simulation run a moment first")
            title = self._models(frames[-1].robot).spec.title
            label = f"{title}, t = {frames[0].t_s:.1f}-{frames[-1].t_s:.1f} s"
            twin = self._twin(frames)
            if twin is None:
                tracks = [self._track(label, frames)]
            else:
                label = f"{twin.label_a} and {twin.label_b}, t = {frames[0].t_s:.1f} s on"
                tracks = [
                    self._track(twin.label_a, frames),
                    self._track(twin.label_b, twin.frames_b),
                ]
            page = recording_html(tracks, f"dcm-stepping: {label}").encode("utf-8")
        except ValueError as error:
            self.client.add_notification("Nothing to save", str(error), color="orange")
            return None
        finally:
            self.button.disabled = False
        name = recording_filename(frames[-1].robot, time.time())
        self.client.send_file_download(name, page, save_immediately=True)
        self.client.add_notification(
            "Recording saved",
            f"{name} ({frames[-1].t_s - frames[0].t_s:.1f} s, {len(page) / 1e6:.1f} MB) is in "
            "your browser's downloads: open it in any browser, no server or network needed",
            color="green",
            auto_close_seconds=10.0,
        )
        log.info("web: saved a recording of %d frames (%d bytes)", len(frames), len(page))
        return name

    def _track(self, label: str, frames: Sequence[SceneFrame]) -> RecordingTrack:
        models = self._models(frames[-1].robot)
        foot = models.spec.feet[0]
        return RecordingTrack(
            label=label,
            mj_model=models.mj_model,
            foot_size_m=(2 * foot.half_length_m, 2 * foot.half_width_m),
            base_height_m=models.spec.nominal_base_height_m,
            frames=tuple(frames),
        )
