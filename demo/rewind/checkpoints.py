"""Checkpoints of a running simulation: MuJoCo's state and the controller's, every 0.1 s.

"Try again from here" restores one: MuJoCo's integration state (positions, velocities,
actuator activations, warm starts, the clock) and a deep copy of the controller's own state:
its gait (phase, plan, swing trajectory, step adjustment, the timing QP's iterates), hierarchy
and the whole-body QP's fallback torques and failure count. The whole-body QP itself is shared,
not copied (its levels write into views of shared buffers, which a deep copy would cut apart):
its cascade's state (warm starts, working sets) is kept by value and written back in place
(`demo.rewind.solver_state`), so a restored instant runs on as it ran the first time. Compiled
solvers are never copied: the timing QP sets its solver up again.
"""

from __future__ import annotations

import copy
import sys
import types
from collections import deque
from dataclasses import dataclass

import mujoco
import numpy as np

from dcm_stepping.controllers.walking import WalkingController
from dcm_stepping.demo.rewind.solver_state import KeptState, keep_state, restore_in_place
from dcm_stepping.demo.sim.simulation import Push, Simulation

CHECKPOINT_PERIOD_S = 0.1  # simulated time between two checkpoints
KEEP_WINDOW_S = 25.0  # at least the last 20 s of every run (the issue), with a margin
MUJOCO_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class RewindRefused(ValueError):
    """No checkpoint for the asked instant; the message says which instants are kept."""


SOLVER_PACKAGES = ("osqp", "daqp", "proxsuite")  # compiled solvers: set up again after a restore


def _shared(controller) -> dict[int, object]:
    """deepcopy's memo for a controller's copy: the whole-body model (and its Pinocchio
    workspace), the whole-body QP, the hierarchies and the spec are shared, modules kept,
    compiled solvers left out (None: the timing QP sets its solver up again)."""
    memo: dict[int, object] = {
        id(controller.model): controller.model,
        id(controller.hid): controller.hid,
        id(controller.spec): controller.spec,
    }
    for hierarchy in (controller.hierarchy, controller._double_support_hierarchy):
        memo[id(hierarchy)] = hierarchy  # immutable; the QP keeps its levels per hierarchy
    stack, seen = [controller], set(memo)
    while stack:
        obj = stack.pop()
        if id(obj) in seen:
            continue
        seen.add(id(obj))
        if isinstance(obj, types.ModuleType):
            memo[id(obj)] = obj
        elif type(obj).__module__.split(".")[0] in SOLVER_PACKAGES:
            memo[id(obj)] = None
        elif isinstance(obj, dict):
            stack.extend(obj.values())
        elif isinstance(obj, (list, tuple, set, frozenset, deque)):
            stack.extend(obj)
        elif hasattr(obj, "__dict__") and not isinstance(obj, type):
            stack.extend(vars(obj).values())
    return memo


def copy_controller(controller):
    """A deep copy of `controller`'s state (see `_shared` for what it shares)."""
    return copy.deepcopy(controller, _shared(controller))


@dataclass(frozen=True, eq=False)
class Checkpoint:
    """One instant of one run (`run`: the runner's reset count when it was taken)."""

    run: int
    t_s: float
    mujoco_state: np.ndarray
    controller: object  # a `copy_controller` copy, never run itself
    pushes: tuple[Push, ...]
    warnings: np.ndarray
    fallback_tau: np.ndarray  # the whole-body QP's last torques (its fallback)
    qp_failures: int
    qp_cascade: object  # the whole-body QP's cascade the state below was kept from
    qp_state: KeptState  # its warm starts and working sets, by value


def take_checkpoint(sim: Simulation, run: int = 0) -> Checkpoint:
    state = np.empty(mujoco.mj_stateSize(sim.model, MUJOCO_STATE))
    mujoco.mj_getState(sim.model, sim.data, state, MUJOCO_STATE)
    return Checkpoint(
        run=run,
        t_s=sim.t_s,
        mujoco_state=state,
        controller=copy_controller(sim.controller),
        pushes=tuple(sim.pushes),
        warnings=np.array(sim._warnings),
        fallback_tau=np.array(sim.controller.hid._last_tau),
        qp_failures=sim.controller.hid.failures,
        qp_cascade=sim.controller.hid.cascade,
        qp_state=keep_state(sim.controller.hid.cascade, {id(sim.controller.hid.model)}),
    )


def restore_checkpoint(sim: Simulation, checkpoint: Checkpoint) -> None:
    """Put `sim` back to `checkpoint` (the checkpoint stays usable: its controller is copied
    again). `sim` must run the robot the checkpoint was taken on."""
    if len(checkpoint.mujoco_state) != mujoco.mj_stateSize(sim.model, MUJOCO_STATE):
        raise RewindRefused("this checkpoint is of another robot")
    mujoco.mj_setState(sim.model, sim.data, checkpoint.mujoco_state, MUJOCO_STATE)
    sim.data.xfrc_applied[:] = 0.0
    mujoco.mj_forward(sim.model, sim.data)
    controller = sim.controller = copy_controller(checkpoint.controller)
    controller.hid._last_tau[:] = checkpoint.fallback_tau
    controller.hid.failures = checkpoint.qp_failures
    if controller.hid.cascade is checkpoint.qp_cascade:  # not replaced since (set_qp_solver)
        restore_in_place(checkpoint.qp_state)
    sim.pushes = list(checkpoint.pushes)
    sim._warnings = np.array(checkpoint.warnings)


def rewind_to(sim: Simulation, checkpoint: Checkpoint, t_s: float) -> int:
    """Restore `checkpoint` and run on to `t_s` (the runs are deterministic, so this is the
    state the run had at `t_s`); returns the ticks run. A fall on the way stops there."""
    restore_checkpoint(sim, checkpoint)
    ticks = 0
    while sim.t_s < t_s - 0.5 * sim.dt_s:
        ticks += 1
        if sim.step().fall.fell:
            break
    return ticks


class CheckpointRing:
    """The checkpoints of the last `window_s` of simulated time, over runs (a fall's run stays
    kept after the reset that follows it)."""

    def __init__(self, window_s: float = KEEP_WINDOW_S, period_s: float = CHECKPOINT_PERIOD_S):
        self.period_s = period_s
        self._ring: deque[Checkpoint] = deque(maxlen=int(round(window_s / period_s)) + 1)
        self._next_s = -np.inf
        self._run = None

    def __len__(self) -> int:
        return len(self._ring)

    def clear(self) -> None:
        self._ring.clear()
        self._next_s, self._run = -np.inf, None

    def maybe_take(self, sim: Simulation, run: int) -> bool:
        """A checkpoint when `period_s` has passed since the last one of this run."""
        if run != self._run:
            self._run, self._next_s = run, -np.inf
        if sim.t_s < self._next_s or not isinstance(sim.controller, WalkingController):
            return False  # a controller of a test or an experiment: nothing to restore it from
        self._ring.append(take_checkpoint(sim, run))
        self._next_s = sim.t_s + self.period_s - 1e-9
        return True

    def forget_after(self, run: int, t_s: float) -> None:
        """Drop the checkpoints after `t_s` of `run` (the future a restore replaces)."""
        kept = [c for c in self._ring if not (c.run == run and c.t_s > t_s + 1e-9)]
        self._ring.clear()
        self._ring.extend(kept)
        self._run, self._next_s = run, t_s + self.period_s - 1e-9

    def at_or_before(self, run: int, t_s: float) -> Checkpoint:
        """The latest checkpoint of `run` at or before `t_s`, or `RewindRefused`."""
        of_run = [c for c in self._ring if c.run == run]
        if not of_run or t_s < of_run[0].t_s - 1e-9:
            raise RewindRefused(self._kept_text(run, t_s))
        best = of_run[0]
        for c in of_run:
            if c.t_s <= t_s + 1e-9:
                best = c
        return best

    def _kept_text(self, run: int, t_s: float) -> str:
        of_run = [c for c in self._ring if c.run == run]
        if not of_run:
            return f"no instant of that run is kept (the last {self._window_s():g} s are)"
        return (
            f"t = {t_s:.2f} s is past the kept window: that run is kept from "
            f"{of_run[0].t_s:.2f} s to {of_run[-1].t_s:.2f} s"
        )

    def _window_s(self) -> float:
        return (self._ring.maxlen - 1) * self.period_s

    def controller_bytes(self) -> int:
        """An estimate of the memory of one checkpoint: its arrays' bytes and its controller's
        objects (`sys.getsizeof` over the copy, shared objects left out)."""
        if not self._ring:
            return 0
        last = self._ring[-1]
        shared = set(_shared(last.controller))
        return (
            last.mujoco_state.nbytes
            + _deep_size(last.controller, shared)
            + last.qp_state.nbytes()  # the QP's kept arrays (its dicts' shells aside)
        )


def _deep_size(obj, seen: set[int]) -> int:
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    size = obj.nbytes if isinstance(obj, np.ndarray) else sys.getsizeof(obj)
    if isinstance(obj, dict):
        size += sum(_deep_size(k, seen) + _deep_size(v, seen) for k, v in obj.items())
    elif isinstance(obj, (list, tuple, set, frozenset, deque)):
        size += sum(_deep_size(v, seen) for v in obj)
    elif hasattr(obj, "__dict__"):
        size += _deep_size(vars(obj), seen)
    elif hasattr(obj, "__slots__"):
        size += sum(_deep_size(getattr(obj, s), seen) for s in obj.__slots__ if hasattr(obj, s))
    return size
