"""Live uPlot charts like the paper's Fig. 4 and 5: the DCM (desired and measured) with the
feet, lateral and sagittal, the step modification of Eq. 8 and the step duration T (which the
timing mode adapts), over a sliding window."""

from __future__ import annotations

import numpy as np
import viser
import viser.uplot

from dcm_stepping.demo.sim.snapshot import PlotSeries

_TIME = viser.uplot.Series(label="t (s)")


def _line(label: str, color: str, width: float = 2.0, dash: tuple[float, ...] | None = None):
    series = viser.uplot.Series(label=label, stroke=color, width=width)
    if dash is not None:
        series["dash"] = dash
    return series


_DCM_AND_FEET = (
    _line("left foot", "#4682e6", 1.5),
    _line("right foot", "#9b59b6", 1.5),
    _line("DCM measured", "#dc1e1e", 2.5),
    _line("DCM desired", "#1faa3c", 2.0, (6.0, 4.0)),
)
# (title, columns, series styles)
CHARTS = (
    (
        "Lateral (y, m): DCM and feet (Fig. 4b / 5)",
        ("left_y", "right_y", "dcm_y", "dcm_desired_y"),
        _DCM_AND_FEET,
    ),
    (
        "Sagittal (x, m): DCM and feet (Fig. 4)",
        ("left_x", "right_x", "dcm_x", "dcm_desired_x"),
        _DCM_AND_FEET,
    ),
    (
        "Step modification, Eq. 8 (m)",
        ("modification_x", "modification_y"),
        (_line("sagittal (x)", "#f58c14"), _line("lateral (y)", "#2a9d8f")),
    ),
    (
        "Step duration T (s): adapted in the timing mode",
        ("step_duration",),
        (_line("T of the current step", "#6c5ce7"),),
    ),
)


class DcmPlots:
    """The four charts; `update` sends the snapshot's window to every client."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self.handles: list[viser.GuiUplotHandle] = []
        placeholder_t = np.array([0.0, 0.02])
        for title, columns, styles in CHARTS:
            data = (placeholder_t, *[np.zeros(2) for _ in columns])
            handle = gui.add_uplot(
                data=data,
                series=(_TIME, *styles),
                title=title,
                scales={"x": viser.uplot.Scale(time=False, auto=True)},
                legend=viser.uplot.Legend(show=True),
                aspect=1.6,
            )
            self.handles.append(handle)
        self._last_t_s: float | None = None

    def update(self, series: PlotSeries) -> bool:
        """Send the window if it changed; False when there was nothing (new) to send."""
        if len(series) < 2:
            return False
        t_last = float(series["t_s"][-1])
        if t_last == self._last_t_s:
            return False
        self._last_t_s = t_last
        t = np.asarray(series["t_s"])
        for handle, (_, columns, _) in zip(self.handles, CHARTS, strict=True):
            handle.data = (t, *[np.asarray(series[c]) for c in columns])
        return True
