"""The paper's figures from a scenario's series: Fig. 4 (walking) and Fig. 5 (passive stepping)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dcm_stepping.demo.experiments.scenarios import ScenarioResult  # noqa: E402


def _axis_panel(ax, s, axis: str, title: str, show_landing: bool) -> None:
    t = s["t_s"]
    ax.plot(t, s[f"dcm_desired_{axis}"], "k--", lw=1.2, label="desired DCM")
    ax.plot(t, s[f"dcm_{axis}"], "C3", lw=1.4, label="measured DCM")
    ax.plot(t, s[f"left_{axis}"], "C2", lw=1.0, label="left foot")
    ax.plot(t, s[f"right_{axis}"], "C4", lw=1.0, label="right foot")
    if show_landing:
        adjusted = np.abs(s[f"modification_{axis}"]) > 1e-3
        ax.plot(
            t[adjusted],
            s[f"landing_{axis}"][adjusted],
            ".",
            color="C1",
            ms=2,
            label="adjusted landing",
        )
        ax.plot(t, s[f"landing_nominal_{axis}"], ":", color="0.5", lw=1, label="nominal landing")
    pushed = np.hypot(s["push_force_x"], s["push_force_y"]) > 0
    if pushed.any():
        ax.axvspan(t[pushed][0], t[pushed][-1], color="C1", alpha=0.15, label="push")
    ax.set_title(title)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{'sagittal x' if axis == 'x' else 'lateral y'} (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")


def write_figures(result: ScenarioResult, out_dir: Path) -> list[Path]:
    """PNG figures laid out like the paper's; returns their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    s, c = result.series, result.config
    status = f"fell at {result.time_to_fall_s:.2f} s" if result.fell else "no fall"
    label = (
        f"{c.name}: robot {c.robot}, T = {c.gait_parameters.step_duration_s:.2f} s, "
        f"step adjustment {c.step_adjustment}, {status}"
    )
    paths = []
    walking_forward = c.walking and c.gait_parameters.step_length_m != 0.0
    if walking_forward:  # Fig. 4: walking (the paper's active-ankle robot)
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
        _axis_panel(axes[0], s, "x", "sagittal DCM and feet", False)
        _axis_panel(axes[1], s, "y", "lateral DCM and feet", result.push is not None)
        fig.suptitle(("Fig. 4b" if result.push else "Fig. 4a") + " - " + label, fontsize=10)
        name = "fig4_walking.png"
    elif c.walking:  # Fig. 5: stepping in place (the paper's passive-ankle robot)
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
        _axis_panel(axes[0], s, "y", "lateral DCM and feet", bool(c.step_adjustment))
        _axis_panel(axes[1], s, "x", "sagittal DCM and feet", bool(c.step_adjustment))
        fig.suptitle("Fig. 5 - " + label, fontsize=10)
        name = "fig5_stepping_in_place.png"
    else:
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
        _axis_panel(axes[0], s, "x", "sagittal DCM and feet", False)
        _axis_panel(axes[1], s, "y", "lateral DCM and feet", False)
        fig.suptitle("standing - " + label, fontsize=10)
        name = "standing.png"
    fig.tight_layout()
    path = out_dir / name
    fig.savefig(path, dpi=110)
    plt.close(fig)
    paths.append(path)
    return paths
