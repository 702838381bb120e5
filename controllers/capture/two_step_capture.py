"""Two-step capture: the landing point chosen with the step after it (beyond the paper).

Eq. 7 returns the DCM to the plan in one step: the footprint u_{i+1} that takes it from
xi_{0,i+1,es} (Eq. 6) to xi_{0,i+2}. When the reachable region clips that point (a push towards
the stance foot's side asks for a crossing step), whatever is left over is the next step's to
take back, which then finds itself asked for a step beyond its own reach. Here the current swing
foot's landing u_{i+1} and the next footprint u_{i+2} are chosen together. With the CoP on each
footprint for its step (Eq. 3, duration T each, E = e^(w0 T)), the DCM at the end of the second
step is

    xi_{0,i+3,es} = xi_{0,i+1,es} E^2 + E (1 - E) u_{i+1} + (1 - E) u_{i+2}

and the footprints are the ones nearest to the plan's that bring it to the plan's xi_{0,i+3}:

    min ||u_{i+1} - u_{i+1,nom}||^2 + ||u_{i+2} - u_{i+2,nom}||^2
    s.t. xi_{0,i+3,es} = xi_{0,i+3}
         u_{i+1} in the reachable region at the stance foot u_i
         u_{i+2} in the reachable region at u_{i+1}, mirrored (the other foot swings; this
         bound gives way, at a tiny compliance, where no pair of footprints reaches)

With u_{i+2} held at the plan's footprint the equality is Eq. 7 (the plan's own boundary values
satisfy Eq. 5 from u_{i+2}): :func:`two_step_capture` with ``second_step_free=False`` and no
bound active returns Eq. 7's point (tested). The equality eliminates u_{i+2}; what is left is the
projection of one point onto the polygon where both steps reach, solved exactly by
:func:`controllers.qp.active_set.nearest_point` (2 variables, the two regions' rows).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from dcm_stepping.controllers.planning.dcm_plan import DcmPlan
from dcm_stepping.controllers.planning.reachable_region import WorldRegion
from dcm_stepping.controllers.planning.step_adjustment import (
    StepAdjustmentParameters,
    StepAdjustmentResult,
    adjust_step,
    predict_end_of_step_dcm,
)
from dcm_stepping.controllers.qp.active_set import nearest_point

# the second step's reach gives way at this compliance (m^2 of first footprint per m^2 of
# violation) when no reachable pair of footprints returns the DCM in two steps
SECOND_REACH_COMPLIANCE_M2 = 1e-8


@dataclass(frozen=True, eq=False)
class TwoStepCapture:
    """The two footprints chosen together (world frame, m) and the DCM they lead to.

    ``end_dcm_world`` is xi_{0,i+3,es}, the DCM at the end of the second step;
    ``terminal_error_m`` its distance to the plan's xi_{0,i+3} (0 unless no reachable pair of
    footprints returns the DCM in two steps)."""

    predicted_end_dcm_world: np.ndarray  # xi_{0,i+1,es} (Eq. 6)
    landing_world: np.ndarray  # u_{i+1}
    second_landing_world: np.ndarray  # u_{i+2}
    end_dcm_world: np.ndarray
    terminal_error_m: float


def dcm_after_two_steps(
    predicted_end_dcm_world, landing_world, second_landing_world, omega: float, step_s: float
) -> np.ndarray:
    """xi_{0,i+3,es}: Eq. 3 run over two steps of duration ``step_s`` from xi_{0,i+1,es}, the
    CoP on u_{i+1}, then on u_{i+2} (module notes)."""
    grow = math.exp(omega * step_s)
    return (
        np.asarray(predicted_end_dcm_world) * grow**2
        + grow * (1.0 - grow) * np.asarray(landing_world)
        + (1.0 - grow) * np.asarray(second_landing_world)
    )


def two_step_capture(
    plan: DcmPlan,
    dcm_measured_world,
    time_in_step_s: float,
    region_world: WorldRegion | None,
    second_region_world: WorldRegion | None,
    second_step_free: bool = True,
    step_duration_s: float | None = None,
) -> TwoStepCapture | None:
    """The current swing foot's landing point chosen with the next footprint (module notes).

    ``region_world``: the reachable region at the stance foot; ``second_region_world``: the
    region of the next step placed at the origin (its rows then bound u_{i+2} - u_{i+1}); None:
    no bound. ``second_step_free`` False holds u_{i+2} on the plan (Eq. 7 with clipping).
    ``step_duration_s``: T of the current step in Eq. 6 (the timing mode's; None: the plan's);
    the two steps after it take the plan's T. None: the plan previews fewer than three steps,
    or the active-set solve failed (the caller keeps Eq. 7).

    The equality gives u_{i+2} = c - E u_{i+1} with c = (xi_{0,i+3} - xi_{0,i+1,es} E^2) /
    (1 - E), so the cost is (1 + E^2) ||u_{i+1} - u*||^2 + const, u* = (u_{i+1,nom} +
    E (c - u_{i+2,nom})) / (1 + E^2): the landing point is u*'s nearest point in the region
    where both steps reach (the second one's rows giving way when it is empty).
    """
    if plan.n_steps < 3:
        return None
    omega, big_t = plan.omega, plan.step_duration_s
    grow = math.exp(omega * big_t)
    xi = np.asarray(dcm_measured_world, dtype=float)
    now_t = big_t if step_duration_s is None else step_duration_s
    predicted = predict_end_of_step_dcm(xi, plan.footprints_world[0], omega, time_in_step_s, now_t)
    nominal_1, nominal_2 = plan.footprints_world[1], plan.footprints_world[2]
    target = plan.boundary_dcm_world[3]
    c = (target - predicted * grow**2) / (1.0 - grow)
    if not second_step_free:
        best = (c - nominal_2) / grow  # Eq. 7 (module notes)
        landing = best if region_world is None else region_world.nearest(best)
    else:
        best = (nominal_1 + grow * (c - nominal_2)) / (1.0 + grow**2)
        rows, upper, compliance = [], [], []
        if region_world is not None:  # N_1 u_{i+1} <= o_1
            rows.append(region_world.normals_world)
            upper.append(region_world.offsets_world_m - region_world.normals_world @ best)
            compliance.append(np.zeros(len(region_world.normals_world)))
        if second_region_world is not None:  # N_2 (c - (1 + E) u_{i+1}) <= o_2
            normals = second_region_world.normals_world
            rows.append(-(1.0 + grow) * normals)
            upper.append(second_region_world.offsets_world_m - normals @ (c - (1.0 + grow) * best))
            compliance.append(np.full(len(normals), SECOND_REACH_COMPLIANCE_M2))
        if rows:
            upper_all = np.concatenate(upper)
            solved = nearest_point(
                np.vstack(rows),
                np.full(len(upper_all), -np.inf),
                upper_all,
                compliance=np.concatenate(compliance),
            )
            if solved is None:
                return None
            landing = best + solved[0]
            if region_world is not None:  # exactly on the region (the solve meets it to rounding)
                landing = region_world.nearest(landing)
        else:
            landing = best
    second = c - grow * landing if second_step_free else nominal_2.copy()
    end = dcm_after_two_steps(predicted, landing, second, omega, big_t)
    return TwoStepCapture(
        predicted_end_dcm_world=predicted,
        landing_world=landing,
        second_landing_world=second,
        end_dcm_world=end,
        terminal_error_m=float(np.linalg.norm(end - target)),
    )


def adjust_step_two_steps(
    plan: DcmPlan,
    dcm_measured_world,
    time_in_step_s: float,
    parameters: StepAdjustmentParameters,
    landing_side: str,
    region_world: WorldRegion | None,
    second_region_world: WorldRegion | None,
) -> StepAdjustmentResult:
    """The ``location`` mode's result with the landing point of :func:`two_step_capture`
    instead of Eq. 7's clipped one; ``landing_unclipped_world``, ``clipped`` and
    ``clip_distance_m`` still describe Eq. 7's point against the region (for display). Eq. 7
    where the two-step capture does not apply (fewer than three previewed steps) or step
    adjustment is off."""
    xi, t = dcm_measured_world, time_in_step_s
    eq7 = adjust_step(plan, xi, t, parameters, landing_side, region_world)
    if not parameters.enabled:
        return eq7
    return with_two_step_landing(eq7, plan, xi, t, region_world, second_region_world)


def with_two_step_landing(
    result: StepAdjustmentResult,
    plan: DcmPlan,
    dcm_measured_world,
    time_in_step_s: float,
    region_world: WorldRegion | None,
    second_region_world: WorldRegion | None,
) -> StepAdjustmentResult:
    """``result`` (Eq. 7's, or the timing QP's) with the two-step capture's landing point for
    the step time it stands for; unchanged where the two-step capture does not apply."""
    capture = two_step_capture(
        plan,
        dcm_measured_world,
        time_in_step_s,
        region_world,
        second_region_world,
        step_duration_s=result.step_duration_s,
    )
    if capture is None:
        return result
    landing = capture.landing_world
    return replace(
        result, landing_world=landing, modification_world=landing - result.nominal_landing_world
    )
