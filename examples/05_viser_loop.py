"""A minimal viser loop: the simulation stepping at real time and the robot drawn in the browser.

What it shows:
- the loop the web demo runs, without its panels: a ``SimRunner`` (``demo.sim``: MuJoCo and the
  whole controller, Eq. 1-16, one 1 ms tick at a time, a reset after a fall) advanced to keep up
  with the wall clock, and a ``SceneView`` (``demo.web.scene``) moved to each new snapshot in one
  ``server.atomic()`` batch: the robot, the planned footprints (Eq. 4-5), the adjusted landing
  point (Eq. 8), the reachable region, the DCM, CoM and CoP markers (Eq. 1-2, 13);
- a push button: viser runs its callback on its own thread, so it only queues the push and the
  loop, which alone touches the simulation, applies it.
Open the printed address; ``--seconds S`` ends the loop after S seconds (``--quick``: 4 s with
one push pressed by the script at 2 s).
"""

import argparse
import queue
import time

import viser

from dcm_stepping.demo.sim.commands import ApplyPush
from dcm_stepping.demo.sim.runner import SimRunner
from dcm_stepping.demo.web.presets import default_simulation_factory, robot_setup
from dcm_stepping.demo.web.scene import SceneView

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--robot", default="active", help="robot name or spec file (default active)")
parser.add_argument("--port", type=int, default=8080, help="port on 127.0.0.1 (default 8080)")
parser.add_argument("--seconds", type=float, help="stop after this many wall seconds")
parser.add_argument("--quick", action="store_true", help="4 s, one scripted push (for CI)")
args = parser.parse_args()
seconds = 4.0 if args.quick else args.seconds

runner = SimRunner(robot_setup(args.robot), default_simulation_factory)
spec = runner.sim.models.spec
server = viser.ViserServer(host="127.0.0.1", port=args.port, verbose=False)
scene = SceneView(server)
foot = spec.feet[0]
scene.set_robot(spec.name, runner.sim.model, (2 * foot.half_length_m, 2 * foot.half_width_m))
push = ApplyPush(force_n=0.1 * runner.body_weight_n, direction_deg=90.0, duration_s=0.3)
pushes: queue.SimpleQueue = queue.SimpleQueue()
button = server.gui.add_button("Push left (10 % of body weight, 0.3 s)")
button.on_click(lambda _event: pushes.put(push))
print(f"{spec.title} at http://127.0.0.1:{server.get_port()}", flush=True)

dt, frame_s, max_ticks_per_frame = runner.sim.dt_s, 1.0 / 30.0, 100
start, ticks, seq, scripted_push = time.perf_counter(), 0, 0, args.quick
while seconds is None or time.perf_counter() - start < seconds:
    elapsed = time.perf_counter() - start
    if scripted_push and elapsed >= 2.0:
        pushes.put(push)
        scripted_push = False
    while not pushes.empty():
        runner.apply(pushes.get())
    due = min(int(elapsed / dt) - ticks, max_ticks_per_frame)  # no catching up beyond 0.1 s
    for _ in range(max(due, 0)):
        runner.tick()
    ticks += max(due, 0)
    seq += 1
    snapshot = runner.snapshot(seq, real_time_factor=ticks * dt / max(elapsed, 1e-9))
    with server.atomic():
        scene.update(snapshot)
    time.sleep(max(frame_s - (time.perf_counter() - start - elapsed), 0.0))

c = snapshot.counters
print(
    f"{ticks * dt:.2f} s simulated in {time.perf_counter() - start:.2f} s: {snapshot.steps} "
    f"steps in this run, {c.pushes} pushes, {c.falls} falls, {c.qp_failures} QP failures"
)
server.stop()
