"""Eq. 2, 6, 7, 8 and 13 and the timing QP's result, with the numbers of one control tick.

`live_equations` takes a tick's `ControlOutput` and evaluates each equation from the inputs
the controller used (xi_mea, u_0, t, T, w0, K_xi, xi_d, xi_d'), with the controller's own
functions, beside what the controller decided. While the swing foot's target is frozen (the end
of a step) or off, the controller keeps or ignores Eq. 6-8, and the panel says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.lipm.pendulum import dcm_from_com
from dcm_stepping.controllers.planning.dcm_control import desired_cop
from dcm_stepping.controllers.planning.dcm_plan import plan_dcm
from dcm_stepping.controllers.planning.step_adjustment import (
    StepAdjustmentMode,
    footprint_for_boundary,
    predict_end_of_step_dcm,
)

DECIDED_TOLERANCE_M = 1e-9  # Eq. 6 of this tick equal to the controller's: decided this tick


@dataclass(frozen=True, eq=False)
class StepEquations:
    """Eq. 6-8 in single support (world frame, m; times in s). `step_duration_s` is the T of
    Eq. 6 and 7: the plan's, or the timing QP's adapted T."""

    mode: str
    time_in_step_s: float  # t
    step_duration_s: float  # T
    nominal_step_duration_s: float
    stance_world: np.ndarray  # u_0
    nominal_landing_world: np.ndarray  # u_1
    next_boundary_dcm_world: np.ndarray | None  # xi_{0,2}; None with one previewed step
    predicted_end_dcm_world: np.ndarray  # xi_es, Eq. 6 of this tick
    landing_estimate_world: np.ndarray  # u_1,es, Eq. 7 of this tick
    modification_estimate_world: np.ndarray  # mod = u_1,es - u_1, Eq. 8 of this tick
    controller_predicted_end_dcm_world: np.ndarray  # xi_es as the controller holds it
    landing_world: np.ndarray  # where the swing foot goes (after the reachable-region clip)
    modification_world: np.ndarray  # landing - u_1, as the controller applies it
    decided_this_tick: bool  # False: the landing decided before the swing's freeze stands


@dataclass(frozen=True, eq=False)
class LiveEquations:
    """Eq. 2 and 13 at every tick, Eq. 6-8 in single support (`step`)."""

    t_s: float
    phase: str
    omega: float  # w0
    dcm_gain_per_s: np.ndarray  # K_xi (2,)
    com_world: np.ndarray  # x (2,)
    com_velocity_world: np.ndarray  # x' (2,)
    dcm_world: np.ndarray  # xi = x + x'/w0, Eq. 2 of this tick
    dcm_measured_world: np.ndarray  # xi_mea, as the controller computed it
    dcm_desired_world: np.ndarray  # xi_d
    dcm_desired_velocity_world: np.ndarray  # xi_d'
    cop_desired_world: np.ndarray  # u_des, Eq. 13 of this tick
    controller_cop_desired_world: np.ndarray  # u_des as the controller computed it
    step: StepEquations | None


def _step_equations(output, omega: float) -> StepEquations | None:
    gait, adjustment = output.gait, output.gait.adjustment
    if adjustment is None or gait.footprints_world is None:
        return None
    xi_mea, t = np.asarray(output.dcm_world, dtype=float), gait.time_in_phase_s
    footprints = np.asarray(gait.footprints_world, dtype=float)
    big_t = float(adjustment.step_duration_s)
    plan = plan_dcm(footprints, adjustment.nominal_step_duration_s, omega)  # the step's plan
    xi_next = plan.boundary_dcm_world[2] if plan.n_steps >= 2 else None
    xi_es = predict_end_of_step_dcm(xi_mea, footprints[0], omega, t, big_t)  # Eq. 6
    u_es = xi_es if xi_next is None else footprint_for_boundary(xi_es, xi_next, omega, big_t)
    decided = bool(
        np.max(np.abs(xi_es - adjustment.predicted_end_dcm_world)) <= DECIDED_TOLERANCE_M
    )
    return StepEquations(
        mode=str(adjustment.mode),
        time_in_step_s=float(t),
        step_duration_s=big_t,
        nominal_step_duration_s=float(adjustment.nominal_step_duration_s),
        stance_world=footprints[0].copy(),
        nominal_landing_world=footprints[1].copy(),
        next_boundary_dcm_world=None if xi_next is None else np.array(xi_next),
        predicted_end_dcm_world=xi_es,
        landing_estimate_world=np.asarray(u_es, dtype=float),
        modification_estimate_world=np.asarray(u_es - footprints[1], dtype=float),  # Eq. 8
        controller_predicted_end_dcm_world=np.array(adjustment.predicted_end_dcm_world),
        landing_world=np.array(adjustment.landing_world),
        modification_world=np.array(adjustment.modification_world),
        decided_this_tick=decided,
    )


def live_equations(output, omega: float, dcm_gain_per_s) -> LiveEquations:
    """The equations of the tick that gave `output` (a `ControlOutput` with `v_com_world`);
    `omega` and `dcm_gain_per_s` are the controller's w0 and K_xi of that tick."""
    gain = np.broadcast_to(np.asarray(dcm_gain_per_s, dtype=float), (2,)).copy()
    x, v = np.asarray(output.p_com_world[:2]), np.asarray(output.v_com_world[:2])
    gait = output.gait
    xi = dcm_from_com(x, v, omega)  # Eq. 2
    u_des = desired_cop(  # Eq. 13
        output.dcm_world,
        gait.dcm_desired_world,
        gait.dcm_desired_velocity_world,
        omega,
        gain,
    )
    return LiveEquations(
        t_s=float(output.t_s),
        phase=gait.phase,
        omega=float(omega),
        dcm_gain_per_s=gain,
        com_world=np.array(x, dtype=float),
        com_velocity_world=np.array(v, dtype=float),
        dcm_world=xi,
        dcm_measured_world=np.array(output.dcm_world, dtype=float),
        dcm_desired_world=np.array(gait.dcm_desired_world, dtype=float),
        dcm_desired_velocity_world=np.array(gait.dcm_desired_velocity_world, dtype=float),
        cop_desired_world=np.asarray(u_des, dtype=float),
        controller_cop_desired_world=np.array(output.cop.cop_desired_world, dtype=float),
        step=_step_equations(output, omega),
    )


def timing_qp_applies(step: StepEquations | None) -> bool:
    """Whether the step time of this tick came from the timing QP."""
    return step is not None and step.mode == StepAdjustmentMode.TIMING.value
