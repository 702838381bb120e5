"""Faults injected on purpose, so that tests and the soak can check the demo survives them.

The web page cannot send these: `InjectFault` is no `demo.sim.commands` command, so
`SimThread.submit` refuses it; tests and `dcm-stepping soak` call `SimRunner.inject` or
`SimThread.inject`. Each fault acts on what a real failure would touch (the MuJoCo state, the
forces on the robot, the controller's QP solver or torque limits), never on the counters and
events that report it:

- `nan-state`: a NaN in the joint velocities, as a corrupted state would leave it.
- `huge-push`: 100 body weights on the pelvis for 0.3 s (the page allows 2): a fall.
- `mujoco-blowup`: 1e9 body weights: MuJoCo's accelerations overflow and MuJoCo silently
  resets its own state (a warning is all that is left of it).
- `qp-failure`: for `ticks` ticks every QP level is solved by an OSQP limited to one
  iteration, so the cascade fails and the controller's fallback acts.
- `impossible-torque-limit`: torque limits of -1 N m (lower above upper) for `ticks` ticks.
- `infinite-torque-limit`: infinite torque limits for `ticks` ticks (non-finite torques).
- `controller-error`: the controller raises in its next tick.
"""

from __future__ import annotations

import enum
import logging
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from dcm_stepping.controllers.qp.cascade import QPCascade
from dcm_stepping.demo.sim.simulation import Push, Simulation

log = logging.getLogger(__name__)
HUGE_PUSH_BODY_WEIGHTS = 100.0
BLOWUP_BODY_WEIGHTS = 1e9
PUSH_DURATION_S = 0.3
MAX_FAULT_TICKS = 10_000


class Fault(str, enum.Enum):
    NAN_STATE = "nan-state"
    HUGE_PUSH = "huge-push"
    MUJOCO_BLOWUP = "mujoco-blowup"
    QP_FAILURE = "qp-failure"
    IMPOSSIBLE_TORQUE_LIMIT = "impossible-torque-limit"
    INFINITE_TORQUE_LIMIT = "infinite-torque-limit"
    CONTROLLER_ERROR = "controller-error"


@dataclass(frozen=True)
class InjectFault:
    """Inject `fault` now; the lasting ones (QP, torque limits) last `ticks` control ticks."""

    fault: Fault
    ticks: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "fault", Fault(self.fault))  # raises for an unknown fault
        if isinstance(self.ticks, bool) or not 1 <= self.ticks <= MAX_FAULT_TICKS:
            raise ValueError(f"fault ticks must be 1 to {MAX_FAULT_TICKS}, got {self.ticks!r}")


class FaultInjector:
    """Applies faults to one simulation and undoes the lasting ones when their ticks are over.
    Used by `SimRunner` only (one thread); `forget` when the simulation is rebuilt."""

    def __init__(self) -> None:
        self._undo: list[tuple[int, Callable[[], None]]] = []  # (ticks left, undo)

    @property
    def active(self) -> int:
        return len(self._undo)

    def inject(self, sim: Simulation, command: InjectFault) -> None:
        fault = Fault(command.fault)
        log.warning("injecting fault %s at t = %.3f s", fault.value, sim.t_s)
        weight_n = sim.models.spec.mass_kg * 9.81
        if fault is Fault.NAN_STATE:
            sim.data.qvel[6] = np.nan
        elif fault in (Fault.HUGE_PUSH, Fault.MUJOCO_BLOWUP):
            scale = HUGE_PUSH_BODY_WEIGHTS if fault is Fault.HUGE_PUSH else BLOWUP_BODY_WEIGHTS
            sim.push(Push(scale * weight_n, 90.0, sim.t_s, PUSH_DURATION_S))
        elif fault is Fault.QP_FAILURE:
            self._undo.append((command.ticks, _one_iteration_qp(sim)))
        elif fault is Fault.IMPOSSIBLE_TORQUE_LIMIT:
            self._undo.append((command.ticks, _torque_limits(sim, -1.0)))
        elif fault is Fault.INFINITE_TORQUE_LIMIT:
            self._undo.append((command.ticks, _torque_limits(sim, np.inf)))
        elif fault is Fault.CONTROLLER_ERROR:
            self._undo.append((1, _raise_once(sim)))

    def after_tick(self) -> None:
        """One tick is over: undo the faults whose ticks are spent."""
        still = []
        for left, undo in self._undo:
            if left <= 1:
                undo()
            else:
                still.append((left - 1, undo))
        self._undo = still

    def forget(self) -> None:
        """The simulation was rebuilt: its faults went with it."""
        self._undo = []


def _hid(sim: Simulation):
    hid = getattr(sim.controller, "hid", None)
    if hid is None or not hasattr(hid, "cascade"):
        raise ValueError("this fault needs the walking controller (controller.hid.cascade)")
    return hid


def _one_iteration_qp(sim: Simulation) -> Callable[[], None]:
    hid = _hid(sim)
    healthy = hid.cascade
    settings = healthy.settings
    crippled = replace(
        settings,
        try_least_squares=False,
        osqp=replace(settings.osqp, max_iter=1, rescue_after_iter=0),
    )
    hid.cascade = QPCascade(healthy.n, crippled)

    def undo() -> None:
        hid.cascade = healthy  # with its warm starts

    return undo


def _torque_limits(sim: Simulation, value: float) -> Callable[[], None]:
    model = getattr(sim.controller, "model", None)
    if model is None or not hasattr(model, "torque_limits"):
        raise ValueError("this fault needs the walking controller (controller.model)")
    healthy = model.torque_limits
    model.torque_limits = np.full_like(healthy, value)

    def undo() -> None:
        model.torque_limits = healthy

    return undo


def _raise_once(sim: Simulation) -> Callable[[], None]:
    controller = sim.controller

    def compute(*_args, **_kwargs):
        raise RuntimeError("injected controller fault")

    controller.compute = compute  # shadows the method for one tick

    def undo() -> None:
        controller.__dict__.pop("compute", None)

    return undo
