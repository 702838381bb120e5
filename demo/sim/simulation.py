"""The simulation loop: MuJoCo at 1 ms, the controller every tick, pushes, fall detection.

Data flows one way (DESIGN.md): read MuJoCo's state, convert it once to Pinocchio's convention,
ask the controller for torques, write them to the motors, apply any push, step. Nothing here
draws or serves; the web app runs this loop in a thread and reads snapshots.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from dcm_stepping.robots.model import RobotModels
from dcm_stepping.robots.state import mujoco_to_pinocchio

log = logging.getLogger(__name__)
FALL_HEIGHT_FRACTION = 0.6
FALL_TILT_RAD = np.deg2rad(45.0)
COS_FALL_TILT = float(np.cos(FALL_TILT_RAD))


class Controller(Protocol):
    """What the loop needs of a controller: torques from (time, Pinocchio state)."""

    def compute(self, t_s: float, q: np.ndarray, v: np.ndarray): ...

    def reset(self, q: np.ndarray, v: np.ndarray) -> None: ...


@dataclass(frozen=True)
class Push:
    """A horizontal force on the pelvis: `force_n` newtons towards `direction_deg` (0 = +x,
    90 = +y, to the robot's left), from `start_s` for `duration_s` seconds of simulated time."""

    force_n: float
    direction_deg: float
    start_s: float
    duration_s: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.force_n) and self.force_n >= 0):
            raise ValueError(f"push force must be finite and >= 0 N, got {self.force_n}")
        if not (np.isfinite(self.duration_s) and 0 < self.duration_s <= 5):
            raise ValueError(f"push duration must be in (0, 5] s, got {self.duration_s}")
        if not (np.isfinite(self.direction_deg) and np.isfinite(self.start_s)):
            raise ValueError("push direction and start time must be finite")

    def force_world(self, t_s: float) -> np.ndarray:
        if not self.start_s <= t_s < self.start_s + self.duration_s:
            return np.zeros(3)
        angle = np.deg2rad(self.direction_deg)
        return self.force_n * np.array([np.cos(angle), np.sin(angle), 0.0])


@dataclass(frozen=True)
class FallCheck:
    """Whether the run is over, and why; `unstable`: the numerics failed (a non-finite state,
    a MuJoCo warning or MuJoCo's own reset), not the robot's balance."""

    fell: bool
    reason: str
    unstable: bool = False


NO_FALL = FallCheck(False, "")


def check_state(data: mujoco.MjData) -> FallCheck:
    """A non-finite position or velocity, before the controller sees the state (one sum: a
    NaN or inf anywhere makes it non-finite)."""
    if not math.isfinite(sum(data.qpos.tolist()) + sum(data.qvel.tolist())):
        return FallCheck(True, "non-finite state", unstable=True)
    return NO_FALL


def check_fall(models: RobotModels, data: mujoco.MjData, warnings_before: np.ndarray) -> FallCheck:
    """Fall: pelvis below 60 % of its nominal height, torso tilt over 45 degrees, a non-finite
    state, or any new MuJoCo warning (MuJoCo's silent auto-reset raises one)."""
    state = check_state(data)
    if state.fell:
        return state
    number = data.warning.number
    # any count changed (MuJoCo's reset clears the counts, then adds one)
    if number.tobytes() != warnings_before.tobytes():
        names = [mujoco.mjtWarning(i).name for i in np.flatnonzero(number != warnings_before)]
        return FallCheck(True, f"MuJoCo warning {', '.join(names)}", unstable=True)
    height, w, x, y, z = data.qpos[2:7].tolist()
    if height < FALL_HEIGHT_FRACTION * models.spec.nominal_base_height_m:
        return FallCheck(True, f"pelvis at {height:.2f} m, below 60 % of its nominal height")
    # z axis of the base in the world: cos(tilt) = R[2, 2] = 1 - 2 (x^2 + y^2) for a unit
    # quaternion
    norm2 = w * w + x * x + y * y + z * z
    if not norm2 > 0.0:
        return FallCheck(True, "zero base quaternion", unstable=True)
    cos_tilt = 1.0 - 2.0 * (x * x + y * y) / norm2
    if cos_tilt < COS_FALL_TILT:
        return FallCheck(
            True, f"torso tilted {np.degrees(np.arccos(np.clip(cos_tilt, -1, 1))):.0f} deg"
        )
    return NO_FALL


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass
class StepReport:
    t_s: float
    output: object  # what the controller returned this tick
    push_force_world: np.ndarray
    fall: FallCheck


def _mujoco_warning(message: str) -> None:
    log.warning("MuJoCo: %s", message.strip())


def route_mujoco_warnings() -> None:
    """MuJoCo's warnings to this log, instead of stdout and a MUJOCO_LOG.TXT file in the
    working folder (unless someone installed a handler of their own)."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_mujoco_warning)


class Simulation:
    """One robot in MuJoCo driven by one controller, at the model's 1 ms timestep."""

    def __init__(self, models: RobotModels, controller: Controller) -> None:
        route_mujoco_warnings()
        self.models = models
        self.model = models.mj_model
        self.data = mujoco.MjData(self.model)
        self.controller = controller
        self.pelvis_id = mujoco.mj_name2id(
            self.model, mujoco.mjtObj.mjOBJ_BODY, models.spec.base_body
        )
        self.pushes: list[Push] = []
        self.reset()

    @property
    def t_s(self) -> float:
        return float(self.data.time)

    @property
    def dt_s(self) -> float:
        return float(self.model.opt.timestep)

    def reset(self) -> None:
        """Back to the nominal standing posture (keyframe 'home') at t = 0, no push."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
        mujoco.mj_forward(self.model, self.data)
        self.pushes = []
        self._warnings = np.array(self.data.warning.number)
        q, v = self.state()
        self.controller.reset(q, v)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's state in Pinocchio's convention."""
        return mujoco_to_pinocchio(self.data.qpos, self.data.qvel)

    def push(self, push: Push) -> None:
        self.pushes = [p for p in self.pushes if p.start_s + p.duration_s > self.t_s] + [push]

    def push_force_world(self, t_s: float) -> np.ndarray:
        if not self.pushes:
            return np.zeros(3)
        return sum((p.force_world(t_s) for p in self.pushes), np.zeros(3))

    def step(self) -> StepReport:
        """One control tick and one physics step."""
        t_s = self.t_s
        q, v = self.state()
        output = self.controller.compute(t_s, q, v)
        self.data.ctrl[self.models.actuator_of_joint] = output.tau
        force = self.push_force_world(t_s)
        self.data.xfrc_applied[self.pelvis_id, :3] = force
        mujoco.mj_step(self.model, self.data)
        fall = check_fall(self.models, self.data, self._warnings)
        if not fall.fell and self.data.time < t_s:  # MuJoCo reset its data without a warning
            fall = FallCheck(True, "MuJoCo reset the simulation (its clock went back)", True)
        if fall.fell:  # no fall: no new warning, the counts are those held
            self._warnings = np.array(self.data.warning.number)
        return StepReport(t_s=t_s, output=output, push_force_world=force, fall=fall)
