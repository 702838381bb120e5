"""Bounds on the DCM offset b = xi_T - u_T at touch-down: T-RO 2020's viable offsets.

Khadiv et al., "Walking control based on step timing adaptation", T-RO 2020 (Sec. IV, their
Eq. 7 and 9, as reactive_planners' ``DcmVrpPlanner`` computes them): the offsets of the periodic
gaits whose step length l, step width W and step time T lie within their bounds. From an offset
b at touch-down, a step d of time T leaves b' = b e^(w T) - d; the periodic gait (b' = b
forwards, b' = -b sideways, where the width alternates) has

    forward:  b_x = l / (sigma - 1)          inward:  b_in = W / (1 + sigma),   sigma = e^(w T)

so over l in [l_min, l_max], W in [W_min, W_max] and sigma in [sigma_min, sigma_max]:

    l_min / (sigma_max - 1) <= b_x <= l_max / (sigma_min - 1)
    W_min / (1 + sigma_max) <= b_in <= W_max / (1 + sigma_min)

in the stance foot's heading frame, "inward" pointing from the landing foot back to the stance
side, where the next step goes. l and W span the reachable region of the next step (the same
polygon, mirrored), so nothing robot-specific is needed beyond the region. The bounds are
widened to contain the plan's own offset at the nominal landing point (as T's bounds contain
the nominal T); T-RO softens them with slack variables (:mod:`controllers.planning.step_timing`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.planning.reachable_region import WorldRegion


@dataclass(frozen=True, eq=False)
class DcmOffsetBounds:
    """lower <= basis^T b <= upper: b in the heading frame as (forward, outward), m."""

    basis: np.ndarray  # (2, 2): world = basis @ (forward, outward), the region's
    lower_m: np.ndarray  # (forward, outward)
    upper_m: np.ndarray

    def in_heading(self, b_world) -> np.ndarray:
        """b as (forward, outward) in the stance foot's heading frame."""
        return self.basis.T @ np.asarray(b_world, dtype=float)

    def violation_m(self, b_world) -> np.ndarray:
        """How far b lies outside its bounds on each heading axis (0 inside)."""
        b = self.in_heading(b_world)
        return np.maximum(self.lower_m - b, 0.0) + np.maximum(b - self.upper_m, 0.0)


def viable_dcm_offset_bounds(
    region: WorldRegion,
    sigma_min: float,
    sigma_max: float,
    nominal_offset_world: np.ndarray | None = None,
) -> DcmOffsetBounds:
    """T-RO 2020's Eq. 7 and 9 (module notes) over the steps of ``region`` (relative to the
    stance foot) and the step times e^(w T) in [sigma_min, sigma_max]; widened to contain
    ``nominal_offset_world`` when given."""
    if not (1.0 < sigma_min <= sigma_max):
        raise ValueError(f"need 1 < sigma_min <= sigma_max, got [{sigma_min}, {sigma_max}]")
    steps = region.region.vertices_m  # (forward, outward) relative to the stance foot
    l_min, l_max = float(steps[:, 0].min()), float(steps[:, 0].max())
    w_min, w_max = float(steps[:, 1].min()), float(steps[:, 1].max())
    forward = (l_min / (sigma_max - 1.0), l_max / (sigma_min - 1.0))
    inward = (w_min / (1.0 + sigma_max), w_max / (1.0 + sigma_min))
    lower = np.array([forward[0], -inward[1]])
    upper = np.array([forward[1], -inward[0]])
    bounds = DcmOffsetBounds(region.basis, lower, upper)
    if nominal_offset_world is not None:
        b = bounds.in_heading(nominal_offset_world)
        bounds = DcmOffsetBounds(region.basis, np.minimum(lower, b), np.maximum(upper, b))
    return bounds
