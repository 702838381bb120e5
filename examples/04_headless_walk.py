"""A headless walk of the robot in MuJoCo, pushed sideways, and a figure of its DCM (Sec. V-A).

What it shows:
- one of the paper's experiments run headless (``demo.experiments.scenarios``): MuJoCo at 1 ms,
  the whole controller every tick: the DCM plan (Eq. 3-5), step adjustment (Eq. 6-8), DCM
  tracking (Eq. 12-13) and the hierarchical inverse dynamics (Eq. 9-16) giving the torques;
- the default ``walk-push`` is Fig. 4b: walking with active ankles, pushed to the left by 10 % of
  body weight for 0.3 s; the DCM leaves its plan, the landing point moves (Eq. 8), the DCM
  returns;
- what the run measured: steps, fall or not, DCM error, step modification, real-time factor.
A figure of the measured and desired DCM with the feet, sideways and forwards, goes to ``--out``.
"""

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # drawn with Agg, no window

from dcm_stepping.demo.experiments.scenarios import SCENARIOS, run_scenario, scenario_config

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--scenario", choices=list(SCENARIOS), default="walk-push")
parser.add_argument("--robot", help="a robot name or spec file (default: the scenario's)")
parser.add_argument("--step-adjustment", choices=("off", "location", "timing"))
parser.add_argument("--duration-s", type=float, default=10.0, help="simulated time (default 10)")
parser.add_argument("--out", type=Path, default=Path("out/examples"), help="figure folder")
parser.add_argument("--quick", action="store_true", help="6.5 s simulated (for CI)")
args = parser.parse_args()

config = scenario_config(
    args.scenario,
    robot=args.robot,
    step_adjustment=args.step_adjustment,
    duration_s=6.5 if args.quick else args.duration_s,
)
print(f"{config.name}: robot {config.robot}, {config.duration_s:g} s simulated ...", flush=True)
result = run_scenario(config)
s = result.series
t, error = s["t_s"], s.dcm_error_m()
modification = np.hypot(s["modification_x"], s["modification_y"])
if result.push is not None:
    p = result.push
    print(f"push: {p.force_n:.1f} N towards {p.direction_deg:g} deg, {p.start_s:.2f} s", end=" ")
    print(f"to {p.start_s + p.duration_s:.2f} s")
print(f"fell at {result.time_to_fall_s:.2f} s ({result.fall_reason})" if result.fell else "no fall")
print(f"{result.steps_taken} steps, DCM error {error.max():.3f} m at most", end=", ")
print(f"step modification {modification.max():.3f} m at most, {result.qp_failures} QP failures")
print(f"{result.real_time_factor:.1f}x real time")

fig = Figure(figsize=(10, 6), layout="tight")
axes = fig.subplots(2, 1, sharex=True)
for ax, axis in zip(axes, ("y", "x"), strict=True):
    ax.plot(t, s[f"dcm_desired_{axis}"], "k--", lw=1.2, label="desired DCM (Eq. 3)")
    ax.plot(t, s[f"dcm_{axis}"], "C3", lw=1.4, label="measured DCM (Eq. 2)")
    ax.plot(t, s[f"left_{axis}"], "C2", lw=0.8, label="left sole")
    ax.plot(t, s[f"right_{axis}"], "C4", lw=0.8, label="right sole")
    pushed = np.hypot(s["push_force_x"], s["push_force_y"]) > 0
    if pushed.any():
        ax.axvspan(t[pushed][0], t[pushed][-1], color="C1", alpha=0.2, label="push")
    ax.set_ylabel(f"{'lateral' if axis == 'y' else 'forward'} {axis} (m)")
    ax.grid(alpha=0.3)
axes[0].legend(fontsize=8, ncol=5, loc="upper left")
axes[0].set_title(f"{config.name}, robot {config.robot}: DCM in MuJoCo")
axes[1].set_xlabel("time (s)")
args.out.mkdir(parents=True, exist_ok=True)
fig.savefig(args.out / "04_headless_walk.png", dpi=100)
print(f"wrote {args.out / '04_headless_walk.png'}")
