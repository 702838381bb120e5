"""The push sweep's figures, drawn from `push_sweep.json`'s contents (so a saved sweep can be
re-plotted): a polar map of the largest survivable push per direction, step adjustment on and
off, one curve per moment of the step; and the random protocol's pushes, survived or fallen.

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


def _polar_axes(fig, position: int, title: str):
    ax = fig.add_subplot(position, projection="polar")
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


def plot_polar_map(sweep: dict, path: Path) -> Path:
    """Largest survivable push (fraction of body weight) per direction, one curve per moment."""
    summary, settings = sweep["summary"], sweep["settings"]
    by_phase = summary["max_push_fraction_by_phase"]
    top = max(
        [settings["max_fraction"] * 0.25]
        + [f for mode in by_phase.values() for d in mode.values() for f in d.values()]
    )
    fig = plt.figure(figsize=(11, 5.4))
    for k, mode in enumerate(("on", "off")):
        ax = _polar_axes(fig, 121 + k, f"step adjustment {mode}")
        for j, (phase, per_direction) in enumerate(by_phase[mode].items()):
            theta, r = _closed([float(d) for d in per_direction], list(per_direction.values()))
            ax.plot(
                theta,
                r,
                "o-",
                color=f"C{j}",
                lw=1.5,
                ms=4,
                label=f"{100 * float(phase):g} % of the step",
            )
        if len(by_phase[mode]) > 1:
            worst = summary["max_push_fraction"][mode]
            theta, r = _closed([float(d) for d in worst], list(worst.values()))
            ax.plot(theta, r, "k--", lw=1.0, label="smallest over the moments")
        ax.set_ylim(0, 1.1 * top)
        ax.set_rlabel_position(135)
        ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(-0.2, -0.18))
    dv = settings["push_duration_s"] / settings["body_mass_kg"] * settings["body_weight_n"]
    fig.suptitle(
        f"Largest survivable pelvis push, {settings['robot']} ankles, "
        f"{settings['push_duration_s']:g} s, as a fraction of body weight "
        f"(0.1 = {0.1 * dv:.2f} m/s)\n"
        "0 deg forward (+x), 90 deg to the robot's left (+y); "
        f"survived = no fall within {settings['post_push_s']:g} s after the push",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_random_pushes(sweep: dict, path: Path) -> Path:
    """Each random push at (direction, force): survived (dot) or fell (cross), on and off."""
    rows, summary = sweep["random"], sweep["summary"]
    fig = plt.figure(figsize=(11, 5.4))
    for k, mode in enumerate(("on", "off")):
        rate = summary["random_survival_rate"][mode]
        ax = _polar_axes(fig, 121 + k, f"step adjustment {mode}: {100 * rate:.0f} % survived")
        theta = np.deg2rad([r["direction_deg"] for r in rows])
        force = np.array([r["force_fraction"] for r in rows])
        ok = np.array([r[mode]["survived"] for r in rows], dtype=bool)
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


def write_sweep_figures(sweep: dict, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    paths = [plot_polar_map(sweep, out / "push_sweep_polar.png")]
    if sweep["random"]:
        paths.append(plot_random_pushes(sweep, out / "push_sweep_random.png"))
    return paths
