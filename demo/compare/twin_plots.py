"""The Plots tab's four charts with A and B overlaid: A solid, B dashed, one legend a chart.

B's rows are drawn on A's time axis: each robot restarts its own clock at its falls, so B's
time is moved by the offset of the two clocks at the last chunk boundary of their current runs
(`TwinClock.offset_s`) and B's values are interpolated at A's times (gaps where B has none).
"""

from __future__ import annotations

import numpy as np
import viser
import viser.uplot

from dcm_stepping.demo.sim.snapshot import PlotSeries
from dcm_stepping.demo.web.plots import CHARTS

B_DASH = (6.0, 4.0)
B_DASH_OF_DASHED = (2.0, 3.0)  # a series A already draws dashed (the desired DCM): dotted


def _b_style(style: dict) -> dict:
    b = dict(style)
    b["label"] = f"B: {style['label']}"
    b["dash"] = B_DASH_OF_DASHED if style.get("dash") else B_DASH
    return b


def _a_style(style: dict) -> dict:
    return {**style, "label": f"A: {style['label']}"}


class TwinPlots:
    """Every chart of `demo.web.plots.CHARTS`, each column once for A and once for B."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self.handles: list[viser.GuiUplotHandle] = []
        for title, columns, styles in CHARTS:
            series = [viser.uplot.Series(label="t (s)")]
            for style in styles:
                series += [_a_style(style), _b_style(style)]
            self.handles.append(
                gui.add_uplot(
                    data=(np.array([0.0, 0.02]), *[np.zeros(2)] * (2 * len(columns))),
                    series=tuple(series),
                    title=f"A (solid) and B (dashed): {title}",
                    scales={"x": viser.uplot.Scale(time=False, auto=True)},
                    legend=viser.uplot.Legend(show=True),
                    aspect=1.6,
                )
            )

    def update(self, a: PlotSeries, b: PlotSeries, b_offset_s: float | None) -> bool:
        """A's window with B's rows on its time axis (`b_offset_s`: A's clock minus B's;
        None: B's rows are left out). False when A has nothing to draw."""
        if len(a) < 2:
            return False
        t = np.asarray(a["t_s"])
        for handle, (_, columns, _) in zip(self.handles, CHARTS, strict=True):
            data = [t]
            for column in columns:
                data += [np.asarray(a[column]), b_on_a_axis(t, b, column, b_offset_s)]
            handle.data = tuple(data)
        return True


def b_on_a_axis(t_a: np.ndarray, b: PlotSeries, column: str, b_offset_s: float | None):
    """B's `column` at A's times `t_a` (NaN where B has no row: a gap in the chart)."""
    if b_offset_s is None or len(b) < 2:
        return np.full(t_a.shape, np.nan)
    t_b = np.asarray(b["t_s"]) + b_offset_s
    return np.interp(t_a, t_b, np.asarray(b[column]), left=np.nan, right=np.nan)
