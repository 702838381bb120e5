"""Both runs of a comparison in one figure, in the paper's layout: A solid, B dashed.

Fig. 4 (walking) puts the sagittal panel first, Fig. 5 (stepping in place) the lateral one, as
`demo.experiments.figures` does for one run. Each panel overlays the measured DCM, the desired
DCM and the feet of both sides; one legend says which line is which.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

SIDE_STYLES = {"a": "-", "b": "--"}  # A solid, B dashed (the page's plots too)
QUANTITY_COLORS = {"dcm": "C3", "dcm_desired": "k", "left": "C2", "right": "C4"}


def _panel(ax, runs, axis: str, title: str) -> None:
    for side, result in runs:
        s, style = result.series, SIDE_STYLES[side]
        t = s["t_s"]
        for quantity, color in QUANTITY_COLORS.items():
            width = 1.4 if quantity == "dcm" else 1.0
            ax.plot(t, s[f"{quantity}_{axis}"], style, color=color, lw=width)
        if result.fell:
            ax.axvline(result.time_to_fall_s, ls=style, color="C3", lw=0.8, alpha=0.6)
    push = runs[0][1].push
    if push is not None:
        ax.axvspan(push.start_s, push.start_s + push.duration_s, color="C1", alpha=0.15)
    ax.set_title(title)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{'sagittal x' if axis == 'x' else 'lateral y'} (m)")
    ax.grid(alpha=0.3)


def _legend_handles(labels: dict[str, str]) -> list[Line2D]:
    handles = [Line2D([], [], ls=SIDE_STYLES[s], color="0.3", label=labels[s]) for s in "ab"]
    names = {"dcm": "measured DCM", "dcm_desired": "desired DCM", "left": "left foot"}
    names["right"] = "right foot"
    handles += [Line2D([], [], color=c, label=names[q]) for q, c in QUANTITY_COLORS.items()]
    handles.append(plt.Rectangle((0, 0), 1, 1, color="C1", alpha=0.15, label="push"))
    return handles


def write_compare_figure(compared, out_dir: Path) -> Path:
    """compare.png in `out_dir`: Fig. 4 or Fig. 5 with both sides overlaid; returns its path."""
    setup = compared.setup
    runs = [("a", compared.result_a), ("b", compared.result_b)]
    c = setup.config_a
    stepping_in_place = c.walking and c.gait_parameters.step_length_m == 0.0
    axes_order = ("y", "x") if stepping_in_place else ("x", "y")
    figure_name = "Fig. 5" if stepping_in_place else ("Fig. 4b" if c.push() else "Fig. 4a")
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.4))
    for ax, axis in zip(axes, axes_order, strict=True):
        _panel(ax, runs, axis, f"{'sagittal' if axis == 'x' else 'lateral'} DCM and feet")
    verdicts = []
    for label, (_, result) in zip((setup.label_a, setup.label_b), runs, strict=True):
        fell = f"fell at {result.time_to_fall_s:.2f} s" if result.fell else "no fall"
        verdicts.append(f"{label} ({fell})")
    title = f"{figure_name} - {c.name}, robot {c.robot}: " + " vs ".join(verdicts)
    fig.suptitle(title, fontsize=10)
    fig.legend(
        handles=_legend_handles({"a": setup.label_a, "b": setup.label_b}),
        loc="lower center",
        ncol=7,
        fontsize=8,
    )
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "compare.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
