"""`dcm-stepping bench`: where the wall time of the closed loop goes, scenario by scenario.

In one process and one sitting, each of the scenarios (``stand``, ``walk``, ``walk-timing``,
``step-in-place``) runs headless (MuJoCo at 1 ms, the controller every tick) with the lines of
:meth:`demo.sim.simulation.Simulation.step` replicated here, so that the state conversion and
``mj_step`` are timed on their own. Per tick it keeps the wall time of: the state conversion
(MuJoCo -> Pinocchio), the Pinocchio terms, the gait, the task assembly, the QP cascade (all
levels, and each level with its iterations), the controller in total (everything but the
physics) and ``mj_step``; the report gives median, p99 and max of each, in microseconds.
The real-time factor is the simulated time over the summed wall time of the ticks (state,
controller, push, ``mj_step`` and the fall check: what :meth:`Simulation.step` runs); the
bench's own bookkeeping between ticks is left out (``wall_s`` keeps the loop with it).

The physics floor: the same model, from the same keyframe, stepped by MuJoCo alone with the
torques (and pushes) the closed loop applied, replayed open loop. MuJoCo is deterministic, so
the replay retraces the closed loop's trajectory exactly (``physics_replay_exact`` says whether
it did): the same contacts, the same simulated time, no controller.

Several QP back ends or engines (``--qp-solver osqp,textbook``) run the same scenarios one
after the other in the same process, so their numbers compare like for like. ``--repeat N`` runs
every scenario of every back end N times, round after round (so that a slow spell of a shared
machine falls on all of them alike); each scenario reports its median run (the lower one of the
middle two for an even N) with the real-time factors of all N in ``real_time_factor_runs``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from dcm_stepping.controllers.qp.backends.registry import DEFAULT_SOLVER
from dcm_stepping.demo.experiments.bench_report import machine_info, versions

BENCH_SCENARIOS = ("stand", "walk", "walk-timing", "step-in-place")
# The passive robot falls without step adjustment (README, experiment B); the bench times it
# stepping with step adjustment on, so that a run of any length measures the steady loop and
# not a fall.
BENCH_OVERRIDES = {"step-in-place": {"step_adjustment": "location"}}
# bench-only names: a scenario with other settings (name -> scenario, overrides)
BENCH_VARIANTS = {"walk-timing": ("walk", {"step_adjustment": "timing"})}


def bench_config(name: str, duration_s: float, robot: str | None = None):
    """The scenario a bench name stands for (a scenario, or one of BENCH_VARIANTS); ``robot``
    None: the scenario's own."""
    from dcm_stepping.demo.experiments.scenarios import scenario_config

    scenario, overrides = BENCH_VARIANTS.get(name, (name, BENCH_OVERRIDES.get(name, {})))
    return scenario_config(scenario, duration_s=duration_s, **{**overrides, "robot": robot})


PARTS = ("state", "dynamics", "gait", "assembly", "qp", "controller", "mj_step")
DEFAULT_DURATION_S = 5.0


@dataclass(frozen=True)
class BenchSettings:
    """What to run: simulated seconds per scenario, the scenarios, the QP back ends."""

    duration_s: float = DEFAULT_DURATION_S
    scenarios: tuple[str, ...] = BENCH_SCENARIOS
    qp_solvers: tuple[str, ...] = (DEFAULT_SOLVER,)
    repeat: int = 1  # runs of each scenario and back end; the median one is reported
    robot: str | None = None  # every scenario on this robot (name or spec file); None: its own

    def __post_init__(self) -> None:
        if not (np.isfinite(self.duration_s) and 0 < self.duration_s <= 600):
            raise ValueError(f"bench duration must be in (0, 600] s, got {self.duration_s}")
        if not (isinstance(self.repeat, int) and 1 <= self.repeat <= 20):
            raise ValueError(f"bench repeat must be a whole number in [1, 20], got {self.repeat}")
        if not self.scenarios or not self.qp_solvers:
            raise ValueError("the bench needs at least one scenario and one QP solver")


# LevelResult.method: solved without the QP back end (closed form or elimination) ...
_NO_QP_SOLVER = ("least squares", "eliminated", "no freedom", "empty", "nearest point")
PROJECTION = "nearest point"  # ... or as an exact projection (qp_active_set.nearest_point)


@dataclass
class _Log:
    """Per-level times and QP records, the applied controls and pushes of one closed-loop run."""

    levels: list[list[float]] = field(default_factory=list)
    iterations: list[list[int]] = field(default_factory=list)
    used_qp: list[list[bool]] = field(default_factory=list)  # the level called the QP solver
    projected: list[list[bool]] = field(default_factory=list)  # ... an exact projection
    ctrl: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (ticks, nu)
    xfrc: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 6)))  # (ticks, nbody, 6)
    failures: int = 0

    def add_levels(self, cascade) -> None:
        # the cascade's own cheap records, not its LevelResults (built on demand, with
        # residual norms: the bench's bookkeeping must not slow the loop it times)
        levels = () if cascade is None else cascade.level_records
        while len(self.levels) < len(levels):
            self.levels.append([])
            self.iterations.append([])
            self.used_qp.append([])
            self.projected.append([])
        for k, level in enumerate(levels):
            self.levels[k].append(level.solve_time_s)
            self.iterations[k].append(level.iterations)
            self.used_qp[k].append(level.method not in _NO_QP_SOLVER)
            self.projected[k].append(level.method == PROJECTION)


def _stats_us(values: Sequence[float]) -> dict[str, float | None]:
    a = 1e6 * np.asarray(values, dtype=float)
    if a.size == 0:
        return {"p50": 0.0, "p99": 0.0, "max": 0.0}
    if np.isnan(a).any():  # not measured (the compiled cascade's levels): null in the JSON
        return {"p50": None, "p99": None, "max": None}
    return {
        "p50": float(np.median(a)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
    }


def _stats(values: Sequence[float]) -> dict[str, float]:
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return {"p50": 0.0, "p99": 0.0, "max": 0.0}
    return {"p50": float(np.median(a)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}


def _use_qp_solver(sim, name: str) -> None:
    hid = sim.controller.hid
    if hasattr(hid, "set_qp_solver"):
        hid.set_qp_solver(name)
    elif name != DEFAULT_SOLVER:
        raise ValueError(f"this controller has only the {DEFAULT_SOLVER} cascade, not {name!r}")


def run_closed_loop(
    name: str, duration_s: float, qp_solver: str = DEFAULT_SOLVER, robot: str | None = None
) -> dict:
    """One scenario headless, timed part by part; the numbers of ``scenarios.<name>``."""
    from dcm_stepping.demo.experiments.scenarios import build_simulation
    from dcm_stepping.demo.sim.simulation import check_fall

    config = bench_config(name, duration_s, robot)
    sim = build_simulation(config)
    _use_qp_solver(sim, qp_solver)
    push = config.push()
    if push is not None:
        sim.push(push)
    model, data, controller = sim.model, sim.data, sim.controller
    actuators, pelvis = sim.models.actuator_of_joint, sim.pelvis_id
    n_ticks = int(round(duration_s / sim.dt_s))
    log = _Log()
    # per tick: t0 state t1 controller t2 mj_step t3 fall check t4 (wall clock, s)
    clocks = np.zeros((n_ticks, 5))
    inner = np.zeros((n_ticks, 4))  # the controller's own dynamics, gait, assembly, qp
    ctrl_log = np.zeros((n_ticks, model.nu))
    xfrc_log = np.zeros((n_ticks,) + data.xfrc_applied.shape)
    ticks, fell, reason = 0, False, ""
    perf = time.perf_counter
    wall_start = perf()
    for k in range(n_ticks):
        # Simulation.step, line by line, with clocks in between.
        t0 = perf()
        t_s = float(data.time)
        q, v = sim.state()
        t1 = perf()
        output = controller.compute(t_s, q, v)
        data.ctrl[actuators] = output.tau
        force = sim.push_force_world(t_s)
        data.xfrc_applied[pelvis, :3] = force
        t2 = perf()
        mujoco.mj_step(model, data)
        t3 = perf()
        fall = check_fall(sim.models, data, sim._warnings)  # no fall: no new warning
        t4 = perf()
        # the bench's own bookkeeping, outside the clocks
        clocks[k] = (t0, t1, t2, t3, t4)
        timing, hid = output.timing, output.hid
        inner[k] = (timing.dynamics_s, timing.gait_s, timing.assembly_s, timing.qp_s)
        log.add_levels(hid.cascade)
        log.failures += 0 if hid.solved else 1
        ctrl_log[k] = data.ctrl
        xfrc_log[k] = data.xfrc_applied
        ticks = k + 1
        if fall.fell:
            fell, reason = True, fall.reason
            break
    wall = perf() - wall_start
    clocks, inner = clocks[:ticks], inner[:ticks]
    log.ctrl, log.xfrc = ctrl_log[:ticks], xfrc_log[:ticks]
    parts = {
        "state": clocks[:, 1] - clocks[:, 0],
        "dynamics": inner[:, 0],
        "gait": inner[:, 1],
        "assembly": inner[:, 2],
        "qp": inner[:, 3],
        "controller": clocks[:, 2] - clocks[:, 0],
        "mj_step": clocks[:, 3] - clocks[:, 2],
    }
    loop = float((clocks[:, 4] - clocks[:, 0]).sum())  # the closed loop, without the bench
    simulated = ticks * sim.dt_s
    final_qpos = data.qpos.copy()
    physics = _physics_only(model, log, final_qpos)
    result = {
        "robot": config.robot,
        "step_adjustment": str(config.step_adjustment),
        "qp_solver": qp_solver,
        "simulated_s": simulated,
        "ticks": ticks,
        "loop_s": loop,
        "wall_s": wall,
        "real_time_factor": simulated / loop,
        "physics_only_real_time_factor": simulated / physics["wall_s"],
        "slower_than_physics": loop / physics["wall_s"],
        "physics_replay_exact": physics["exact"],
        "fell": fell,
        "fall_reason": reason or None,
        "qp_failures": log.failures,
        "tick_us": {part: _stats_us(values) for part, values in parts.items()},
        "qp_iterations": {},
        "qp_solver_share": {},
        "projection_share": {},
    }
    result["tick_us"]["physics_only_mj_step"] = _stats_us(physics["steps"])
    for k, times in enumerate(log.levels):
        result["tick_us"][f"qp_level_{k}"] = _stats_us(times)
        result["qp_iterations"][f"qp_level_{k}"] = _stats(log.iterations[k])
        result["qp_solver_share"][f"qp_level_{k}"] = float(np.mean(log.used_qp[k]))
        result["projection_share"][f"qp_level_{k}"] = float(np.mean(log.projected[k]))
    return result


def _physics_only(model: mujoco.MjModel, log: _Log, final_qpos: np.ndarray) -> dict:
    """MuJoCo alone, replaying the closed loop's torques and pushes from the same keyframe."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    steps = np.zeros(len(log.ctrl))
    perf = time.perf_counter
    wall_start = perf()
    for k, (ctrl, xfrc) in enumerate(zip(log.ctrl, log.xfrc, strict=True)):
        t0 = perf()
        data.ctrl[:] = ctrl
        data.xfrc_applied[:] = xfrc
        mujoco.mj_step(model, data)
        steps[k] = perf() - t0
    wall = perf() - wall_start
    return {"wall_s": wall, "steps": steps, "exact": bool(np.array_equal(data.qpos, final_qpos))}


def run_bench(
    settings: BenchSettings | None = None, progress: Callable[[str], None] | None = None
) -> dict:
    """All scenarios for every QP back end; the first back end's numbers are ``scenarios``."""
    settings = settings if settings is not None else BenchSettings()
    rounds = settings.repeat
    all_runs: dict[str, dict[str, list[dict]]] = {
        solver: {name: [] for name in settings.scenarios} for solver in settings.qp_solvers
    }
    for k in range(rounds):
        for solver in settings.qp_solvers:
            for name in settings.scenarios:
                if progress is not None:
                    counter = f", run {k + 1}/{rounds}" if rounds > 1 else ""
                    progress(f"{name} ({solver}{counter}) ...")
                all_runs[solver][name].append(
                    run_closed_loop(name, settings.duration_s, solver, settings.robot)
                )
    by_solver = {
        solver: {name: median_run(runs) for name, runs in scenario_runs.items()}
        for solver, scenario_runs in all_runs.items()
    }
    primary = by_solver[settings.qp_solvers[0]]
    simulated = sum(r["simulated_s"] for r in primary.values())
    physics_wall = sum(
        r["simulated_s"] / r["physics_only_real_time_factor"] for r in primary.values()
    )
    report = {
        "duration_s": settings.duration_s,
        "qp_solver": settings.qp_solvers[0],
        "scenarios": primary,
        "physics_only_real_time_factor": simulated / physics_wall,
        "machine": machine_info(),
        "versions": versions(),
    }
    if len(settings.qp_solvers) > 1:
        report["by_qp_solver"] = by_solver
    return report


def median_run(runs: Sequence[dict]) -> dict:
    """The run with the median real-time factor (the lower of the middle two for an even
    count), with every run's factor, in run order, as ``real_time_factor_runs``."""
    factors = [r["real_time_factor"] for r in runs]
    order = sorted(range(len(runs)), key=factors.__getitem__)
    return {**runs[order[(len(runs) - 1) // 2]], "real_time_factor_runs": factors}
