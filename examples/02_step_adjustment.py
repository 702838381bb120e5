"""Step adjustment on one push, on the LIPM (Khadiv et al. 2016, Sec. III, Eq. 6-8).

What it shows:
- the paper's controller closed around an exact LIPM, run by the robot's own gait scheduler:
  the DCM plan (Eq. 4-5), DCM tracking by the CoP inside the stance foot (Eq. 12-13) and step
  adjustment (Eq. 6-8), walking (times count from the first lift-off);
- a lateral push of 10 % of body weight for 0.3 s: the landing point moves, the DCM comes back
  to its plan within a step or two; without step adjustment the DCM runs away;
- Eq. 6-8 by hand at the end of the push: the DCM predicted at the end of the step (Eq. 6), the
  footprint that brings it back to the plan (Eq. 7), the modification (Eq. 8), equal to what
  the closed loop did at that instant.
A figure of the lateral DCM and footprints with and without step adjustment goes to ``--out``.
"""

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # drawn with Agg, no window

from dcm_stepping.controllers.lipm.closed_loop import ClosedLoopConfig, LipmPush, run_closed_loop
from dcm_stepping.controllers.planning.dcm_plan import plan_dcm
from dcm_stepping.controllers.planning.step_adjustment import (
    StepAdjustmentParameters,
    adjust_step,
)

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--push", type=float, default=0.1, help="force / body weight (default 0.1)")
parser.add_argument("--out", type=Path, default=Path("out/examples"), help="figure folder")
parser.add_argument("--quick", action="store_true", help="a shorter run (for CI)")
args = parser.parse_args()

T, push_start_s, push_s = 0.5, 1.1, 0.3  # the push ends at 80 % of step 2 (steps start at k T)
push = LipmPush.from_force_fraction(push_start_s, args.push, push_s, direction_world=(0.0, 1.0))
logs = {}
for mode in ("location", "off"):
    config = ClosedLoopConfig(
        com_height_m=0.767,
        step_duration_s=T,
        step_length_m=0.15,
        step_adjustment=StepAdjustmentParameters(mode),
    )
    logs[mode] = run_closed_loop(config, 2.5 if args.quick else 4.0, (push,))
log = logs["location"]

k = int(round((push_start_s + push_s) / 0.001))  # the tick at the end of the push
i = int(log.step_index[k])  # the step then, and the time into it
t_step = log.time_s[k] - log.step_start_times_s[i]
plan = plan_dcm(log.plan_footprints_world[k], T, log.omega)  # stance foot where it landed
adj = adjust_step(plan, log.dcm_world[k], t_step, StepAdjustmentParameters("location"))
print(f"t = {log.time_s[k]:.2f} s, {t_step:.2f} s into step {i}", end=", ")
print(f"DCM error {log.dcm_error_m[k]:.3f} m")
np.set_printoptions(precision=3, suppress=True)  # positions in m, to the mm
print(f"Eq. 6  xi_es  = {adj.predicted_end_dcm_world} (plan: {plan.end_dcm(0)})")
print(f"Eq. 7  u_1,es = {adj.landing_world} (nominal: {plan.footprints_world[1]})")
print(f"Eq. 8  mod    = {adj.modification_world} (the loop's: {log.modification_world[k]})")
assert np.allclose(adj.modification_world, log.modification_world[k], atol=1e-9)
for mode, run in logs.items():
    moved = np.abs(run.footprints_world - run.nominal_footprints_world).max()
    error = run.dcm_error_m
    print(f"{mode:>8}: feet land <= {moved:.3f} m off the plan", end="; ")
    print(f"DCM error {error.max():.3f} m at most, {error[-1]:.4f} m at the end")

fig = Figure(figsize=(11, 4), layout="tight")
axes = fig.subplots(1, 2, sharey=True)
for ax, (mode, run) in zip(axes, logs.items(), strict=True):
    ax.plot(run.time_s, run.dcm_desired_world[:, 1], "k--", label="desired DCM")
    ax.plot(run.time_s, run.dcm_world[:, 1], "C3", label="measured DCM")
    ax.plot(run.time_s, run.landing_target_world[:, 1], "C1", lw=1, label="landing target")
    ax.axvspan(push_start_s, push_start_s + push_s, color="C1", alpha=0.15, label="push")
    ax.set(xlabel="time (s)", title=f"step adjustment {mode}", ylim=(-0.4, 0.5))
    ax.grid(alpha=0.3)
axes[0].set_ylabel("lateral y (m)")
axes[0].legend(fontsize=8)
args.out.mkdir(parents=True, exist_ok=True)
fig.savefig(args.out / "02_step_adjustment.png", dpi=100)
print(f"wrote {args.out / '02_step_adjustment.png'}")
