"""What a recording keeps of a run: one `SceneFrame` per shown instant, a few dozen a second.

A `SceneFrame` holds the `Snapshot` fields that `SceneView.update` reads, and nothing else (no
plot series, no text). `FrameBuffer` is a sliding window of them at `FRAME_RATE_HZ` (the page's
"Save recording" thins its rewind history through one); `frame_from_simulation` builds a frame
in a headless run.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from dcm_stepping.demo.sim.simulation import Simulation, StepReport
from dcm_stepping.demo.sim.snapshot import (
    PLOT_COLUMNS,
    BodyPoses,
    Counters,
    PlotSeries,
    Snapshot,
    frozen,
)
from dcm_stepping.demo.sim.snapshot_builder import build_snapshot

FRAME_RATE_HZ = 25.0  # frames per simulated second: smooth, and small (docs/recordings.md)
PAGE_WINDOW_S = 20.0  # what "Save recording" saves of the page's rewind history


@dataclass(frozen=True, eq=False)
class SceneFrame:
    """The 3D scene at simulated time `t_s` (world frame): the fields of `Snapshot` that
    `SceneView.update` draws."""

    t_s: float
    robot: str
    bodies: BodyPoses
    com_world: np.ndarray  # (3,)
    dcm_world: np.ndarray  # (2,)
    dcm_desired_world: np.ndarray  # (2,)
    cop_world: np.ndarray  # (2,)
    footprints_planned_world: np.ndarray  # (n+1, 2)
    landing_adjusted_world: np.ndarray | None  # (2,)
    reachable_region_world: np.ndarray | None  # (k, 2)
    push_force_world: np.ndarray  # (3,)
    push_point_world: np.ndarray  # (3,)
    capture_region_world: np.ndarray | None = None  # (k, 2), `Snapshot.capture_region_world`
    capture_gap_m: float = 0.0

    @property
    def fall_expected(self) -> bool:
        return self.capture_gap_m > 0.0


def scene_frame(snapshot: Snapshot) -> SceneFrame:
    """The part of `snapshot` that a recording shows (the arrays are shared, all read-only)."""
    return SceneFrame(
        t_s=snapshot.t_s,
        robot=snapshot.robot,
        bodies=snapshot.bodies,
        com_world=snapshot.com_world,
        dcm_world=snapshot.dcm_world,
        dcm_desired_world=snapshot.dcm_desired_world,
        cop_world=snapshot.cop_world,
        footprints_planned_world=snapshot.footprints_planned_world,
        landing_adjusted_world=snapshot.landing_adjusted_world,
        reachable_region_world=snapshot.reachable_region_world,
        push_force_world=snapshot.push_force_world,
        push_point_world=snapshot.push_point_world,
        capture_region_world=snapshot.capture_region_world,
        capture_gap_m=snapshot.capture_gap_m,
    )


_NO_SERIES = PlotSeries({name: frozen(()) for name in PLOT_COLUMNS})


def frame_from_simulation(sim: Simulation, report: StepReport | None, scenario: str) -> SceneFrame:
    """The frame of a headless run after `report`'s tick (None: before the first tick), built
    by the page's own `build_snapshot`, so that a recording shows what the page shows."""
    snapshot = build_snapshot(
        seq=0,
        sim=sim,
        output=None if report is None else report.output,
        push_force_world=None if report is None else report.push_force_world,
        scenario=scenario,
        paused=False,
        speed=1.0,
        real_time_factor=math.nan,
        controller_ms=math.nan,
        series=_NO_SERIES,
        counters=Counters(),
        events=(),
    )
    return scene_frame(snapshot)


class FrameBuffer:
    """The last `window_s` of one robot's frames, at most `rate_hz` frames per simulated second.
    A frame earlier than the last one (a reset, another robot) starts the window again."""

    def __init__(self, window_s: float = PAGE_WINDOW_S, rate_hz: float = FRAME_RATE_HZ) -> None:
        self.period_s = 1.0 / rate_hz
        self._frames: deque[SceneFrame] = deque(maxlen=int(round(window_s * rate_hz)) + 1)

    def offer(self, frame: SceneFrame) -> bool:
        """Keep `frame` if a period has passed since the last kept one; True if kept."""
        if self._frames:
            last = self._frames[-1]
            if frame.t_s < last.t_s or frame.robot != last.robot:
                self._frames.clear()
            elif frame.t_s < last.t_s + self.period_s - 1e-9:
                return False
        self._frames.append(frame)
        return True

    def frames(self) -> tuple[SceneFrame, ...]:
        return tuple(self._frames)

    def __len__(self) -> int:
        return len(self._frames)
