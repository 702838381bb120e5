"""Step adjustment: move the current swing foot's landing point from the measured DCM (Sec. III).

At time t in step i (stance footprint u_i, nominal landing u_{i+1}), from the DCM plan of that
step (boundary values xi_{0,k}, :mod:`controllers.dcm_planner`):

    Eq. 6   xi_{0,i+1,es} = (xi_mea - u_i) e^(w0 (T - t)) + u_i
    Eq. 7   u_{i+1,es} = (xi_{0,i+2} - xi_{0,i+1,es} e^(w0 T)) / (1 - e^(w0 T))
    Eq. 8   mod = u_{i+1,es} - u_{i+1}

Eq. 6 as typed in the paper has e^(w0 (t - T)); with t the time since the step began, the DCM
at the end of the step is the expression above (Eq. 3 run for the remaining T - t), which is
what is implemented. With the DCM on its plan, xi_{0,i+1,es} = xi_{0,i+1} and mod = 0.

The landing point is then clipped to a reachable region: a box of half-sizes
(``forward_m``, ``lateral_m``) around the nominal footprint, and never closer than
``min_lateral_separation_m`` to the stance foot laterally, on the swing foot's own side (the
feet never cross). Where the two disagree, the no-crossing bound wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.dcm_planner import DcmPlan
from controllers.records import frozen_record


@dataclass(frozen=True)
class ReachabilityLimits:
    """Reachable landing region (world x forward, y lateral, in m).

    ``forward_m`` and ``lateral_m`` (>= 0) are half-sizes of a box around the nominal footprint;
    ``min_lateral_separation_m`` is the least lateral distance from the stance foot on the
    swing foot's side (negative values allow crossing by that much; -inf disables the bound).
    """

    forward_m: float = 0.25
    lateral_m: float = 0.15
    min_lateral_separation_m: float = 0.1

    def __post_init__(self) -> None:
        for name in ("forward_m", "lateral_m"):
            value = getattr(self, name)
            if not (value >= 0.0):
                raise ValueError(f"{name} must be >= 0 m (inf: no bound), got {value}")
        if math.isnan(self.min_lateral_separation_m) or self.min_lateral_separation_m == math.inf:
            value = self.min_lateral_separation_m
            raise ValueError(f"min_lateral_separation_m must be a number < inf, got {value}")


UNLIMITED = ReachabilityLimits(math.inf, math.inf, -math.inf)
"""No reachability limit at all: the landing point is never clipped."""


@dataclass(frozen=True)
class StepAdjustmentParameters:
    """Whether step adjustment is on (off: the modification is zero) and the reachable region."""

    enabled: bool = True
    limits: ReachabilityLimits = ReachabilityLimits()


@dataclass(frozen=True, eq=False)
class StepAdjustmentResult:
    """What step adjustment decided at one instant (world frame, m).

    ``landing_unclipped_world`` is u_{i+1,es} of Eq. 7 (computed even when disabled, for
    display); ``landing_world`` is where the swing foot should land (nominal when disabled);
    ``modification_world`` = landing_world - nominal (Eq. 8 after clipping, zero when disabled).
    """

    predicted_end_dcm_world: np.ndarray
    nominal_landing_world: np.ndarray
    landing_unclipped_world: np.ndarray
    landing_world: np.ndarray
    modification_unclipped_world: np.ndarray
    modification_world: np.ndarray
    clipped: bool
    clip_distance_m: float
    enabled: bool


def predict_end_of_step_dcm(
    dcm_measured_world, cop_world, omega: float, time_in_step_s: float, step_duration_s: float
) -> np.ndarray:
    """DCM at the end of the step from the measured one, CoP held. Implements Eq. 6 (corrected).
    On arrays, or on one axis as floats.

    xi_es = (xi_mea - u_i) e^(w0 (T - t)); the paper's e^(w0 (t - T)) is a typo. Past the end of
    the step (t > T) the remaining time is taken as 0 (xi_es = xi_mea).
    """
    remaining = max(step_duration_s - time_in_step_s, 0.0)
    return (dcm_measured_world - cop_world) * math.exp(omega * remaining) + cop_world


def footprint_for_boundary(
    predicted_end_dcm_world, next_boundary_dcm_world, omega: float, step_duration_s: float
) -> np.ndarray:
    """Next footprint taking the DCM from xi_es to xi_{0,i+2} in one step. Implements Eq. 7.
    On arrays, or on one axis as floats."""
    grow = math.exp(omega * step_duration_s)
    return (next_boundary_dcm_world - predicted_end_dcm_world * grow) / (1.0 - grow)


def clip_landing(
    landing_world, nominal_world, stance_world, landing_side: str, limits
) -> np.ndarray:
    """Clip a landing point to the reachable box around the nominal footprint, feet not crossing."""
    x, y = float(landing_world[0]), float(landing_world[1])
    x_nom, y_nom = float(nominal_world[0]), float(nominal_world[1])
    x = min(max(x, x_nom - limits.forward_m), x_nom + limits.forward_m)
    y = min(max(y, y_nom - limits.lateral_m), y_nom + limits.lateral_m)
    if landing_side == "left":
        y = max(y, float(stance_world[1]) + limits.min_lateral_separation_m)
    else:
        y = min(y, float(stance_world[1]) - limits.min_lateral_separation_m)
    return np.array([x, y])


def infer_landing_side(plan: DcmPlan) -> str:
    """The side of the swing foot from the nominal footprints: left if u_1 is left of u_0."""
    dy = plan.footprints_world[1, 1] - plan.footprints_world[0, 1]
    if dy == 0.0:
        raise ValueError("cannot infer the swing side from footprints at the same y; pass it")
    return "left" if dy > 0.0 else "right"


def adjust_step(
    plan: DcmPlan,
    dcm_measured_world,
    time_in_step_s: float,
    parameters: StepAdjustmentParameters = StepAdjustmentParameters(),
    landing_side: str | None = None,
) -> StepAdjustmentResult:
    """Landing point of the current swing foot from the measured DCM. Implements Eq. 6, 7 and 8.

    ``plan`` is the DCM plan of the current step (footprint 0 the stance foot, footprint 1 the
    nominal landing). With only one previewed step left (n = 1) there is no xi_{0,i+2}: the foot
    lands on the predicted DCM (the capture point), where the robot can stand still.
    ``landing_side`` ("left"/"right", the swing foot) is inferred from the footprints if None.
    """
    if plan.n_steps < 1:
        raise ValueError("step adjustment needs a plan with at least one previewed step (n >= 1)")
    # Eq. 6 and 7 axis by axis on floats (cheaper than numpy on 2-vectors, the same numbers)
    xi = np.asarray(dcm_measured_world, dtype=float).tolist()
    u = plan.footprints_world
    omega, big_t = plan.omega_per_s, plan.step_duration_s
    stance, nominal = u[0], u[1]
    predicted = [
        predict_end_of_step_dcm(xi_k, u_k, omega, time_in_step_s, big_t)
        for xi_k, u_k in zip(xi, stance.tolist(), strict=True)
    ]
    if plan.n_steps >= 2:
        boundary = plan.boundary_dcm_world[2].tolist()
        unclipped = [
            footprint_for_boundary(xi_k, b_k, omega, big_t)
            for xi_k, b_k in zip(predicted, boundary, strict=True)
        ]
    else:
        unclipped = predicted
    nominal_xy = nominal.tolist()
    if parameters.enabled:
        side = landing_side or infer_landing_side(plan)
        landing = clip_landing(unclipped, nominal_xy, stance, side, parameters.limits)
        landing_xy = landing.tolist()
        clip_distance = math.hypot(unclipped[0] - landing_xy[0], unclipped[1] - landing_xy[1])
    else:
        landing, landing_xy = nominal.copy(), nominal_xy
        clip_distance = 0.0
    return frozen_record(
        StepAdjustmentResult,
        predicted_end_dcm_world=np.array(predicted),
        nominal_landing_world=nominal,
        landing_unclipped_world=np.array(unclipped),
        landing_world=landing,
        modification_unclipped_world=np.array(
            [unclipped[0] - nominal_xy[0], unclipped[1] - nominal_xy[1]]
        ),
        modification_world=np.array([landing_xy[0] - nominal_xy[0], landing_xy[1] - nominal_xy[1]]),
        clipped=clip_distance > 0.0,
        clip_distance_m=clip_distance,
        enabled=parameters.enabled,
    )
