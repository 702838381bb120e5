"""The LIPM and a DCM plan from previewed footprints (Khadiv et al. 2016, Sec. II, Eq. 1-5).

What it shows:
- w0 = sqrt(g / z0), the LIPM's natural frequency (Eq. 1);
- a straight walk's footprints u_0 .. u_n (the CoP of each step) and the DCM boundary values
  xi_{0,k} planned backwards from the last one (Eq. 4-5), printed as a table;
- the desired DCM inside each step, xi(t) = (xi_{0,k} - u_k) e^(w0 t) + u_k (Eq. 3), which ends
  every step exactly on the next boundary value (checked);
- the LIPM itself (Eq. 1-2) run from the plan's first DCM with the CoP on the footprints: its
  CoM follows the DCM, which stays on the plan.
A figure of the lateral and forward DCM, CoM and footprints goes to ``--out``.
"""

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # drawn with Agg, no window

from dcm_stepping.controllers.lipm.pendulum import natural_frequency, propagate
from dcm_stepping.controllers.planning.dcm_plan import plan_dcm
from dcm_stepping.controllers.planning.footsteps import walking_plan

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--com-height", type=float, default=0.767, help="z0 in m (default 0.767)")
parser.add_argument("--step-duration", type=float, default=0.5, help="T in s (default 0.5)")
parser.add_argument("--steps", type=int, default=4, help="previewed steps n (default 4)")
parser.add_argument("--out", type=Path, default=Path("out/examples"), help="figure folder")
parser.add_argument("--quick", action="store_true", help="coarser time grid (for CI)")
args = parser.parse_args()

omega = natural_frequency(args.com_height)  # Eq. 1
footsteps = walking_plan(step_length_m=0.15, step_width_m=0.2, n_steps=args.steps)
T = args.step_duration
plan = plan_dcm(footsteps.positions_world(0, args.steps + 1), T, omega)
print(f"w0 = sqrt(g / z0) = {omega:.3f} 1/s (Eq. 1, z0 = {args.com_height} m), T = {T} s")
print(" k   footprint u_k (m)    boundary DCM xi_0,k (m)   (Eq. 4-5)")
for k, (u, xi) in enumerate(zip(plan.footprints_world, plan.boundary_dcm_world, strict=True)):
    print(f"{k:2d}   ({u[0]:+.3f}, {u[1]:+.3f})      ({xi[0]:+.3f}, {xi[1]:+.3f})")
for k in range(plan.n_steps):  # Eq. 3 run for T from xi_{0,k} lands on xi_{0,k+1}
    end = plan.desired(T, step=k).dcm_world
    assert np.allclose(end, plan.end_dcm(k)), (k, end, plan.end_dcm(k))
print("Eq. 3 over each step ends on the next boundary value: checked")

dt = 0.01 if args.quick else 0.001
t = np.arange(0.0, plan.n_steps * T, dt)
dcm_plan = plan.sample(t)
step_of_t = np.minimum(np.round(t, 9) // T, plan.n_steps).astype(int)
com, dcm, com_log, dcm_log = plan.start_dcm(0), plan.start_dcm(0), [], []
for k in step_of_t:  # the LIPM, CoP held on footprint k during step k (Eq. 1-2, exact)
    com_log.append(com)
    dcm_log.append(dcm)
    state = propagate(com, dcm, plan.footprints_world[k], omega, dt)
    com, dcm = state.com_world, state.dcm_world
com_log, dcm_log = np.array(com_log), np.array(dcm_log)
print(f"largest |DCM of the LIPM - plan| over the walk: {np.abs(dcm_log - dcm_plan).max():.1e} m")

fig = Figure(figsize=(11, 4), layout="tight")
axes = fig.subplots(1, 2)
for ax, axis, name in ((axes[0], 1, "lateral y"), (axes[1], 0, "forward x")):
    ax.plot(t, dcm_plan[:, axis], "C3", label="planned DCM (Eq. 3-5)")
    ax.plot(t, com_log[:, axis], "C1", label="CoM of the LIPM (Eq. 1-2)")
    u_k = plan.footprints_world[step_of_t, axis]
    ax.step(t, u_k, "k", where="post", lw=1, label="CoP = footprint u_k")
    ax.set(xlabel="time (s)", ylabel=f"{name} (m)", title=f"{name}: DCM plan")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
args.out.mkdir(parents=True, exist_ok=True)
fig.savefig(args.out / "01_lipm_dcm_plan.png", dpi=100)
print(f"wrote {args.out / '01_lipm_dcm_plan.png'}")
