"""The capture region: the landing points from which the DCM can still return to its plan.

Eq. 7 gives one landing point u_{i+1,es}: the footprint whose CoP, held for the next step,
takes the DCM from its predicted value at touch-down (Eq. 6) to the plan's boundary value
xi_{0,i+2}. The CoP need not sit at the footprint's centre: Eq. 13 may put it anywhere on the
sole. With CoP u_0 + c_0 on the stance sole for the rest of this step (r = T - t left) and
u + c_1 on the landing sole for the next step (duration T_1), Eq. 3 twice gives the DCM at the
end of the next step; it equals xi_{0,i+2} when

    u = u_{i+1,es}(T) - c_1 - k c_0,   k = g (e^(w0 r) - 1) / (g - 1),   g = e^(w0 T_1)

(with one previewed step left, standing on the landing foot: u = xi_es - c_1 - (e^(w0 r) - 1)
c_0). With c_0, c_1 in the sole's rectangle S (symmetric about its centre), the landing points
that return the DCM form the rectangle u_{i+1,es}(T) + (1 + k) S: the sole scaled by 1 + k
around Eq. 7's point. It moves with the measured DCM (a push moves it) and shrinks towards the
sole itself as the step runs out (k -> 0). For a point foot it is Eq. 7's point alone.

Over the step times T in [T_low, T_high] (the timing mode's bounds), both the centre (through
Eq. 6's e^(w0 (T - t))) and the scale 1 + k are affine in e^(w0 T) - so the union over T is the
convex hull of the rectangles at the two ends.

Where this region and the reachable region (:mod:`controllers.planning.reachable_region`) do
not meet, no landing point the legs reach returns the DCM within the planned steps: a fall is
expected unless later steps (or the upper body) make up for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.planning.dcm_plan import DcmPlan
from dcm_stepping.controllers.planning.footsteps import rotated_by_yaw
from dcm_stepping.controllers.planning.step_adjustment import (
    footprint_for_boundary,
    predict_end_of_step_dcm,
)


@dataclass(frozen=True, eq=False)
class CaptureRegion:
    """The landing points that return the DCM to the plan (world frame, m): a convex polygon
    ``vertices_world`` (k, 2), counter-clockwise (one point, or two, for a point foot), for the
    step times ``step_durations_s`` (T_low, T_high); ``center_world`` is Eq. 7's footprint at
    T_low."""

    vertices_world: np.ndarray
    center_world: np.ndarray
    step_durations_s: tuple[float, float]


def capture_scale(omega: float, remaining_s: float, next_step_duration_s: float | None) -> float:
    """1 + k of the module notes: how much larger than the sole the region is, with
    ``remaining_s`` left in this step; ``next_step_duration_s`` None: the landing foot is the
    last (standing on it)."""
    grow_now = math.exp(omega * max(remaining_s, 0.0))
    if next_step_duration_s is None:
        return grow_now
    g = math.exp(omega * next_step_duration_s)
    return 1.0 + g * (grow_now - 1.0) / (g - 1.0)


def capture_region(
    plan: DcmPlan,
    dcm_measured_world,
    time_in_step_s: float,
    foot_half_sizes_m: tuple[float, float],
    step_durations_s: tuple[float, float] | None = None,
    next_step_duration_s: float | None = None,
    stance_yaw_rad: float = 0.0,
) -> CaptureRegion:
    """The capture region of the current step (module notes). Uses Eq. 6 and Eq. 7.

    ``plan``: the current step's DCM plan (footprint 0 the stance foot); ``foot_half_sizes_m``:
    the sole's half length and half width ((0, 0): a point foot); ``step_durations_s``: the
    step times allowed for this step (None: the plan's T alone); ``next_step_duration_s``: T_1
    (None: the plan's T); ``stance_yaw_rad``: the stance sole's heading (a turning plan)."""
    if plan.n_steps < 1:
        raise ValueError("a capture region needs a plan with at least one previewed step")
    half = np.asarray(foot_half_sizes_m, dtype=float)
    if half.shape != (2,) or not np.all(half >= 0.0):
        raise ValueError(f"foot half sizes must be two numbers >= 0 m, got {foot_half_sizes_m}")
    omega, big_t = plan.omega, plan.step_duration_s
    durations = (big_t, big_t) if step_durations_s is None else tuple(map(float, step_durations_s))
    if not (0.0 < durations[0] <= durations[1]):
        raise ValueError(f"step durations must satisfy 0 < T_low <= T_high, got {durations}")
    t_next = next_step_duration_s or big_t
    last = plan.n_steps < 2
    xi = np.asarray(dcm_measured_world, dtype=float)
    stance = plan.footprints_world[0]
    corners_sole = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float) * half
    corners = np.array([rotated_by_yaw(c, stance_yaw_rad) for c in corners_sole])
    points, centers = [], []
    for t_end in sorted(set(durations)):
        predicted = predict_end_of_step_dcm(xi, stance, omega, time_in_step_s, t_end)  # Eq. 6
        if last:
            center = predicted
        else:
            center = footprint_for_boundary(predicted, plan.boundary_dcm_world[2], omega, t_next)
        scale = capture_scale(omega, t_end - time_in_step_s, None if last else t_next)
        centers.append(center)
        points.append(center + scale * corners)
    return CaptureRegion(convex_hull(np.vstack(points)), centers[0], durations)


def convex_hull(points) -> np.ndarray:
    """The convex hull of 2-D points, counter-clockwise (Andrew's monotone chain); one or two
    points when they all coincide or lie on a line."""
    p = np.unique(np.asarray(points, dtype=float).round(12), axis=0)
    if len(p) <= 2:
        return p

    def half(ordered):
        chain: list[np.ndarray] = []
        for q in ordered:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], q) <= 0.0:
                chain.pop()
            chain.append(q)
        return chain

    lower, upper = half(p), half(p[::-1])
    return np.array(lower[:-1] + upper[:-1])


def polygon_gap_m(a_world, b_world) -> float:
    """The distance between two convex polygons (vertices (k, 2), counter-clockwise; a point or
    a segment allowed): 0 when they meet."""
    a, b = np.atleast_2d(np.asarray(a_world, float)), np.atleast_2d(np.asarray(b_world, float))
    if _inside(a, b).any() or _inside(b, a).any() or _edges_cross(a, b):
        return 0.0
    return min(_point_edges_distance(a, b), _point_edges_distance(b, a))


def _cross(o, p, q) -> float:
    return float((p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0]))


def _edges(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return poly, np.roll(poly, -1, axis=0)


def _inside(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Which of ``points`` lie in the polygon (never, for a point or a segment)."""
    if len(poly) < 3:
        return np.zeros(len(points), dtype=bool)
    start, end = _edges(poly)
    edge = end - start
    rel = points[:, None, :] - start[None, :, :]
    cross = edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]
    return (cross >= -1e-12).all(axis=1)


def _edges_cross(a: np.ndarray, b: np.ndarray) -> bool:
    for p, q in zip(*_edges(a), strict=True):
        for r, s in zip(*_edges(b), strict=True):
            d1, d2 = _cross(p, q, r), _cross(p, q, s)
            d3, d4 = _cross(r, s, p), _cross(r, s, q)
            if d1 * d2 <= 0.0 and d3 * d4 <= 0.0 and (d1, d2, d3, d4) != (0.0,) * 4:
                return True
    return False


def _point_edges_distance(points: np.ndarray, poly: np.ndarray) -> float:
    start, end = _edges(poly)
    edge = end - start
    length2 = np.maximum(np.einsum("ij,ij->i", edge, edge), 1e-24)
    rel = points[:, None, :] - start[None, :, :]
    s = np.clip(np.einsum("pij,ij->pi", rel, edge) / length2, 0.0, 1.0)
    nearest = start[None] + s[..., None] * edge[None]
    return float(np.linalg.norm(points[:, None, :] - nearest, axis=2).min())
