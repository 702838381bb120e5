"""A LIPM simulator and the paper's stepping controller closed around it (teaching view, tests).

The simulator is a point mass at constant height over a CoP (Eq. 1), advanced by the exact
closed-form solution (:func:`controllers.lipm.pendulum.propagate`) with the CoP held over each fixed
time step, so it has no integration error. A push is a constant external acceleration a (force over
mass) over an interval; the LIPM then behaves as if the CoP were at u - a / w0^2, which keeps the
step exact. A push of duration 0 is an instantaneous velocity change.

:func:`run_closed_loop` runs the planner (Eq. 4-5), DCM tracking (Eq. 12-13, active ankles) or a
CoP fixed at the ankle (passive ankles), and step adjustment (Eq. 6-8) with the swing foot
re-targeted in flight (:mod:`controllers.planning.swing`). Support switches when the step time
T is up; the new stance footprint is where the swing foot landed, i.e. its last accepted target.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from dcm_stepping.controllers.lipm.pendulum import (
    STANDARD_GRAVITY_MPS2,
    as_vector2,
    natural_frequency,
    propagate,
)
from dcm_stepping.controllers.planning.dcm_control import RectangleSupport, dcm_control
from dcm_stepping.controllers.planning.dcm_plan import DcmPlanner, check_step_duration
from dcm_stepping.controllers.planning.footsteps import FootstepPlan
from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentParameters, adjust_step
from dcm_stepping.controllers.planning.swing import SwingParameters, SwingTrajectory


@dataclass(frozen=True)
class LipmPush:
    """An external push: a velocity change (m/s, world) spread over ``duration_s`` (0: impulse)."""

    start_time_s: float
    delta_velocity_world: tuple[float, float]
    duration_s: float = 0.0

    def __post_init__(self) -> None:
        as_vector2(self.delta_velocity_world, "delta_velocity_world")
        if not self.duration_s >= 0.0:
            raise ValueError(f"push duration_s must be >= 0 s, got {self.duration_s}")

    @classmethod
    def from_force_fraction(
        cls,
        start_time_s: float,
        fraction_of_weight: float,
        duration_s: float,
        direction_world,
        gravity_mps2: float = STANDARD_GRAVITY_MPS2,
    ) -> LipmPush:
        """A force of ``fraction_of_weight`` times the body weight along ``direction_world``."""
        direction = as_vector2(direction_world, "direction_world")
        dv = direction / np.linalg.norm(direction) * fraction_of_weight * gravity_mps2 * duration_s
        return cls(start_time_s, (float(dv[0]), float(dv[1])), duration_s)


class LipmSimulator:
    """Exact fixed-step LIPM: CoM position and velocity over a CoP held for each time step."""

    def __init__(
        self,
        omega: float,
        com_world,
        com_velocity_world,
        time_step_s: float = 0.001,
        pushes: tuple[LipmPush, ...] = (),
    ):
        self.omega = float(omega)
        self.time_step_s = check_step_duration(time_step_s)
        self.com_world = as_vector2(com_world, "com_world").copy()
        self.com_velocity_world = as_vector2(com_velocity_world, "com_velocity_world").copy()
        self.pushes = tuple(pushes)
        self.time_s = 0.0
        self._tick = 0

    @property
    def dcm_world(self) -> np.ndarray:
        """Current DCM xi = x + x' / w0 (Eq. 2)."""
        return self.com_world + self.com_velocity_world / self.omega

    def apply_velocity_change(self, delta_velocity_world) -> None:
        """An instantaneous CoM velocity change (an impulse divided by the mass)."""
        self.com_velocity_world = self.com_velocity_world + as_vector2(delta_velocity_world, "dv")

    def external_acceleration(self, t_s: float) -> np.ndarray:
        """Acceleration of the pushes active at ``t_s`` (the middle of a time step)."""
        acc = np.zeros(2)
        for p in self.pushes:
            if p.duration_s > 0.0 and p.start_time_s <= t_s < p.start_time_s + p.duration_s:
                acc += np.asarray(p.delta_velocity_world) / p.duration_s
        return acc

    def step(self, cop_world, support=None) -> np.ndarray:
        """Advance one time step with the CoP held (projected onto ``support`` if given).

        Returns the CoP applied. Implements Eq. 1-2 exactly (closed form of :func:`propagate`).
        """
        dt = self.time_step_s
        t0, t_mid = self._tick * dt, (self._tick + 0.5) * dt
        for p in self.pushes:
            if p.duration_s == 0.0 and t0 - 0.5 * dt <= p.start_time_s < t0 + 0.5 * dt:
                self.apply_velocity_change(p.delta_velocity_world)
        cop = np.asarray(cop_world, dtype=float)
        if support is not None:
            cop = support.project(cop)
        effective_cop = cop - self.external_acceleration(t_mid) / self.omega**2
        state = propagate(self.com_world, self.dcm_world, effective_cop, self.omega, dt)
        self.com_world, self.com_velocity_world = state.com_world, state.com_velocity_world
        self._tick += 1
        self.time_s = self._tick * dt
        return cop


@dataclass(frozen=True)
class ClosedLoopConfig:
    """Settings of :func:`run_closed_loop` (SI units; active: CoP by Eq. 13 within the foot)."""

    com_height_m: float = 0.9
    gravity_mps2: float = STANDARD_GRAVITY_MPS2
    step_duration_s: float = 0.6
    n_preview_steps: int = 3
    time_step_s: float = 0.001
    ankles: Literal["active", "passive"] = "active"
    foot_half_length_m: float = 0.1
    foot_half_width_m: float = 0.05
    dcm_gain_per_s: float = 3.0
    step_adjustment: StepAdjustmentParameters = field(default_factory=StepAdjustmentParameters)
    swing: SwingParameters = field(default_factory=SwingParameters)

    def __post_init__(self) -> None:
        if self.ankles not in ("active", "passive"):
            raise ValueError(f"ankles must be 'active' or 'passive', got {self.ankles!r}")
        check_step_duration(self.step_duration_s)
        if self.dcm_gain_per_s < 0.0:
            raise ValueError(f"dcm_gain_per_s must be >= 0 1/s, got {self.dcm_gain_per_s}")


@dataclass(frozen=True, eq=False)
class ClosedLoopLog:
    """Logged arrays of a closed-loop run, one row per time step (world frame, m, s)."""

    time_s: np.ndarray
    step_index: np.ndarray
    dcm_world: np.ndarray
    dcm_desired_world: np.ndarray
    com_world: np.ndarray
    cop_world: np.ndarray
    cop_desired_world: np.ndarray
    modification_world: np.ndarray
    landing_target_world: np.ndarray
    swing_foot_world: np.ndarray
    footprints_world: np.ndarray
    nominal_footprints_world: np.ndarray
    step_start_times_s: np.ndarray
    omega_per_s: float

    @property
    def dcm_error_m(self) -> np.ndarray:
        """|xi - xi_d| at every time step."""
        return np.linalg.norm(self.dcm_world - self.dcm_desired_world, axis=1)


def run_closed_loop(
    footsteps: FootstepPlan,
    config: ClosedLoopConfig,
    duration_s: float,
    pushes: tuple[LipmPush, ...] = (),
    initial_dcm_offset_world=(0.0, 0.0),
    initial_com_world=None,
) -> ClosedLoopLog:
    """Run planner + DCM law + step adjustment on the LIPM for ``duration_s``. Eq. 1-8, 12-13.

    The DCM starts on the plan of step 0 plus ``initial_dcm_offset_world``, the CoM at
    ``initial_com_world`` (default: on the DCM, at rest).
    """
    if not duration_s > 0.0:
        raise ValueError(f"duration_s must be > 0 s, got {duration_s}")
    omega = natural_frequency(config.com_height_m, config.gravity_mps2)
    big_t, dt = config.step_duration_s, config.time_step_s
    planner = DcmPlanner(big_t, omega, config.n_preview_steps)
    nominal_footsteps = footsteps
    plan = planner.plan(footsteps, 0)
    xi0 = plan.start_dcm() + as_vector2(initial_dcm_offset_world, "initial_dcm_offset_world")
    com0 = xi0 if initial_com_world is None else as_vector2(initial_com_world, "initial_com_world")
    sim = LipmSimulator(omega, com0, omega * (xi0 - com0), dt, pushes)
    n = int(round(duration_s / dt))
    log_xi, log_xi_d, log_com, log_u, log_u_des, log_mod, log_land = np.zeros((7, n, 2))
    swing_log, step_log = np.zeros((n, 3)), np.zeros(n, dtype=int)
    i, tick_in_step, starts = 0, 0, [0.0]

    def new_swing(step):
        if plan.n_steps < 1:
            return None
        start = footsteps.footprint(step - 1).position_world
        return SwingTrajectory.plan(
            [*start, 0.0], [*plan.footprints_world[1], 0.0], big_t, config.swing
        )

    swing = new_swing(0)
    landing_side = footsteps.footprint(1).side if swing is not None else None
    for k in range(n):
        if tick_in_step * dt >= big_t - 1e-9 and plan.n_steps >= 1:
            i += 1
            footsteps = footsteps.replaced(i, swing.target_world[:2])
            plan = planner.plan(footsteps, i)
            swing = new_swing(i)
            landing_side = footsteps.footprint(i + 1).side if swing is not None else None
            tick_in_step = 0
            starts.append(k * dt)
        tau = tick_in_step * dt
        xi = sim.dcm_world
        ref = plan.desired(tau)
        stance = plan.footprints_world[0]
        if config.ankles == "active":
            support = RectangleSupport(stance, config.foot_half_length_m, config.foot_half_width_m)
            cmd = dcm_control(
                xi, ref.dcm_world, ref.dcm_velocity_world, omega, config.dcm_gain_per_s, support
            )
            u_des, u = cmd.cop_desired_world, cmd.cop_world
        else:
            u_des = u = stance
        if swing is not None:
            adj = adjust_step(plan, xi, tau, config.step_adjustment, landing_side)
            land, target = adj.landing_world, swing.target_world
            if abs(land[0] - target[0]) > 1e-12 or abs(land[1] - target[1]) > 1e-12:
                swing = swing.retargeted(tau, land)
            log_mod[k] = swing.target_world[:2] - adj.nominal_landing_world
            log_land[k] = swing.target_world[:2]
            swing_log[k] = swing.evaluate(tau).position_world
        else:  # standing at the end of a finite plan: the other foot rests on its footprint
            swing_log[k, :2] = footsteps.footprint(i - 1).position_world
        log_xi[k], log_xi_d[k], log_com[k] = xi, ref.dcm_world, sim.com_world
        log_u[k], log_u_des[k] = u, u_des
        step_log[k] = i
        sim.step(u)
        tick_in_step += 1
    nominal_fp = nominal_footsteps.positions_world(0, i + 1)
    return ClosedLoopLog(
        time_s=np.arange(n) * dt,
        step_index=step_log,
        dcm_world=log_xi,
        dcm_desired_world=log_xi_d,
        com_world=log_com,
        cop_world=log_u,
        cop_desired_world=log_u_des,
        modification_world=log_mod,
        landing_target_world=log_land,
        swing_foot_world=swing_log,
        footprints_world=footsteps.positions_world(0, i + 1),
        nominal_footprints_world=nominal_fp,
        step_start_times_s=np.array(starts),
        omega_per_s=omega,
    )
