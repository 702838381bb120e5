"""Identify the pendulum frequency w of Eq. 1 from a robot's own motion.

The LIPM says x'' = w^2 (x - p) for the CoM x over the pivot p (Eq. 1 with the CoP at p). Given
CoM positions sampled every dt and the pivot at the same instants, the accelerations come from
central differences and w^2 is the least-squares slope of x'' against x - p (through the origin).
A robot that is not a point mass on a massless leg (heavy legs, a pivot above the sole, a
controller that holds the torso upright) has its own w; this is how it is measured.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PendulumFit:
    """w (rad/s) and how well x'' = w^2 (x - p) describes the samples.

    ``residual_ratio`` is |x'' - w^2 (x - p)| / |x''| over the samples (0: exact, 1: no better
    than zero); ``samples`` is how many accelerations entered the fit.
    """

    frequency_rad_s: float
    residual_ratio: float
    samples: int


def fit_pendulum_frequency(com_m, pivot_m, dt_s: float, mask=None) -> PendulumFit:
    """Least-squares w of x'' = w^2 (x - p) along one axis.

    ``com_m`` and ``pivot_m`` (shape (N,)) are sampled every ``dt_s``; ``mask`` (N,) selects the
    samples that may enter (e.g. single support); an acceleration is used only where the sample
    and both of its neighbours are selected.
    """
    x = np.asarray(com_m, dtype=float)
    p = np.asarray(pivot_m, dtype=float)
    if x.shape != p.shape or x.ndim != 1:
        raise ValueError("com_m and pivot_m must be 1-D arrays of the same length")
    if not dt_s > 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    keep = np.ones(len(x), dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    inner = keep[1:-1] & keep[:-2] & keep[2:]
    accel = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / dt_s**2
    offset = (x - p)[1:-1]
    inner &= np.isfinite(accel) & np.isfinite(offset)
    accel, offset = accel[inner], offset[inner]
    if len(accel) < 3 or not np.any(offset):
        raise ValueError("too few samples off the pivot to fit a pendulum frequency")
    slope = float(offset @ accel / (offset @ offset))
    if slope <= 0.0:
        raise ValueError(f"the samples do not diverge from the pivot (w^2 = {slope:.3g} <= 0)")
    residual = np.linalg.norm(accel - slope * offset) / np.linalg.norm(accel)
    return PendulumFit(float(np.sqrt(slope)), float(residual), int(len(accel)))
