"""The push sweep's figures, drawn from `push_sweep.json`'s contents (so a saved sweep can be
re-plotted): a polar map of the largest survivable push per direction, one curve per step
adjustment mode (off, location, timing: those the sweep ran), at the worst moment of the step
(and at each moment when there are few); the cycle map, moment of the pushed steps x direction,
one heat map per mode; and the random protocol's pushes, survived or fallen, one panel per mode.

Polar axes seen from above with the robot facing up: 0 deg (+x, forward) at the top, 90 deg
(+y, the robot's left) to the left.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402


def _polar_axes(fig, position: tuple[int, int, int], title: str):
    ax = fig.add_subplot(*position, projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(1)
    ax.set_title(title, pad=14)
    ax.set_thetagrids(range(0, 360, 30))
    ax.yaxis.set_major_locator(MaxNLocator(4))
    return ax


def _closed(directions_deg: list[float], values: list[float]) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(directions_deg)
    theta = np.deg2rad(np.asarray(directions_deg, dtype=float)[order])
    r = np.asarray(values, dtype=float)[order]
    return np.append(theta, theta[:1]), np.append(r, r[:1])


# one colour and marker per step adjustment mode, the same in every figure
MODE_STYLES = {
    "off": ("C3", "s", "off: feet land on the plan"),
    "location": ("C0", "o", "location: landing point (paper, Eq. 6-8)"),
    "timing": ("C2", "^", "timing: landing point and step time"),
    "location-qp": ("C1", "v", "location-qp: landing point at timing's cost, T frozen"),
}


def _mode_style(mode: str, k: int) -> tuple[str, str, str]:
    return MODE_STYLES.get(mode, (f"C{4 + k}", "D", mode))


MAX_PHASE_PANELS = 4  # more moments are drawn in the cycle map only


def _grid(n: int, max_cols: int = 4) -> tuple[int, int]:
    cols = min(n, max_cols)
    return -(-n // cols), cols


def plot_polar_map(sweep: dict, path: Path) -> Path:
    """Largest survivable push (fraction of body weight) per direction, one curve per mode: at
    the worst moment of the step (first panel) and, with several moments, at each one."""
    summary, settings = sweep["summary"], sweep["settings"]
    modes = summary["modes"]
    by_phase = summary["max_push_fraction_by_phase"]
    phases = list(by_phase[modes[0]])
    panels = [("every moment of the step (smallest)", summary["max_push_fraction"])]
    if 1 < len(phases) <= MAX_PHASE_PANELS:
        panels += [
            (f"push at {100 * float(ph):g} % of the step", {m: by_phase[m][ph] for m in modes})
            for ph in phases
        ]
    top = max(
        [settings["max_fraction"] * 0.25]
        + [f for mode in by_phase.values() for d in mode.values() for f in d.values()]
    )
    rows, cols = _grid(len(panels))
    fig = plt.figure(figsize=(4.4 * cols, 4.6 * rows + 1.3))
    for k, (title, per_mode) in enumerate(panels):
        ax = _polar_axes(fig, (rows, cols, k + 1), title)
        for j, mode in enumerate(modes):
            color, marker, label = _mode_style(mode, j)
            per_direction = per_mode[mode]
            theta, r = _closed([float(d) for d in per_direction], list(per_direction.values()))
            ax.plot(theta, r, "-", marker=marker, color=color, lw=1.5, ms=4, label=label)
        ax.set_ylim(0, 1.1 * top)
        ax.set_rlabel_position(135)
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(modes), fontsize=8, frameon=False)
    dv = settings["push_duration_s"] / settings["body_mass_kg"] * settings["body_weight_n"]
    fig.suptitle(
        f"Largest survivable pelvis push by step adjustment mode, robot {settings['robot']}, "
        f"{settings['push_duration_s']:g} s, as a fraction of body weight "
        f"(0.1 = {0.1 * dv:.2f} m/s)\n"
        "0 deg forward (+x), 90 deg to the robot's left (+y); "
        f"survived = no fall within {settings['post_push_s']:g} s after the push",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_random_pushes(sweep: dict, path: Path) -> Path:
    """Each random push at (direction, force): survived (dot) or fell (cross), one panel per
    mode."""
    rows, summary = sweep["random"], sweep["summary"]
    modes = summary["modes"]
    grid_rows, cols = _grid(len(modes))
    fig = plt.figure(figsize=(4.6 * cols, 4.8 * grid_rows + 0.8))
    theta = np.deg2rad([r["direction_deg"] for r in rows])
    force = np.array([r["force_fraction"] for r in rows])
    for k, mode in enumerate(modes):
        rate = summary["random_survival_rate"][mode]
        ax = _polar_axes(
            fig, (grid_rows, cols, k + 1), f"{_mode_style(mode, k)[2]}\n{100 * rate:.0f} % survived"
        )
        ok = np.array([r["results"][mode]["survived"] for r in rows], dtype=bool)
        ax.plot(theta[ok], force[ok], "o", color="C2", ms=4, label="survived")
        ax.plot(theta[~ok], force[~ok], "x", color="C3", ms=5, label="fell")
        ax.set_ylim(0, summary["random_max_fraction"])
        ax.set_rlabel_position(135)
        ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(-0.2, -0.12))
    fig.suptitle(
        f"Random protocol: {len(rows)} pushes, seed {sweep['seed']}, force up to "
        f"{summary['random_max_fraction']:g} of body weight (radius), random moment in the step",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_cycle_map(sweep: dict, path: Path) -> Path:
    """Moment of the pushed steps (rows, step + phase) x direction (columns), one heat map per
    mode: the largest push survived, or (a survive/fall map) survived / fell."""
    summary, settings = sweep["summary"], sweep["settings"]
    modes, force = summary["modes"], summary["force_fraction"]
    by_moment = summary["max_push_fraction_by_moment"]
    steps = list(by_moment[modes[0]])
    phases = list(by_moment[modes[0]][steps[0]])
    directions = list(by_moment[modes[0]][steps[0]][phases[0]])
    rows = [(k, ph) for k in steps for ph in phases]
    top = force if force is not None else settings["max_fraction"]
    width_in = 2.7 + 0.45 * len(directions) * len(modes)
    fig, axes = plt.subplots(
        1, len(modes), figsize=(max(width_in, 6.0), 1.5 + 0.16 * len(rows)), squeeze=False
    )
    for k, (ax, mode) in enumerate(zip(axes[0], modes, strict=True)):
        grid = np.array([[by_moment[mode][k][ph][d] for d in directions] for k, ph in rows])
        image = ax.imshow(
            grid,
            aspect="auto",
            origin="upper",
            cmap="RdYlGn",
            vmin=0.0,
            vmax=top,
            interpolation="nearest",
        )
        ax.set_title(_mode_style(mode, 0)[2], fontsize=8)
        ax.set_xticks(range(len(directions)), [f"{d}" for d in directions], fontsize=7)
        ax.set_xlabel("push direction (deg; 90 = left)", fontsize=8)
        ticks = [j for j, (_, ph) in enumerate(rows) if float(ph) in (0.0, 0.5)]
        labels = [f"step {rows[j][0]}, {100 * float(rows[j][1]):g} %" for j in ticks]
        ax.set_yticks(ticks, labels if k == 0 else [])  # the moments, on the first panel
        ax.tick_params(axis="y", labelsize=7)
        for j in range(1, len(steps)):
            ax.axhline(j * len(phases) - 0.5, color="k", lw=0.8)
    label = (
        "largest push survived (fraction of body weight)"
        if force is None
        else f"survived (green) / fell (red) at {force:g} of body weight"
    )
    fig.colorbar(image, ax=axes[0].tolist(), shrink=0.8, label=label)
    stance = settings["stance_foot_during_push"]
    fig.suptitle(
        f"Push map over the step cycle, robot {settings['robot']}, "
        f"{settings['push_duration_s']:g} s pushes; stance foot: "
        + ", ".join(f"step {k} {side}" for k, side in stance.items()),
        fontsize=9,
        y=1.04,  # above the panels' titles (saved with a tight box)
    )
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def write_sweep_figures(sweep: dict, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    paths = [plot_polar_map(sweep, out / "push_sweep_polar.png")]
    paths.append(plot_cycle_map(sweep, out / "push_sweep_cycle.png"))
    if sweep["random"]:
        paths.append(plot_random_pushes(sweep, out / "push_sweep_random.png"))
    return paths
