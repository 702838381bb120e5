"""DCM tracking: the desired CoP of Eq. 13 and its projection onto the support polygon.

Sec. IV-B of Khadiv et al. 2016 (after Englsberger et al. 2015). Asking the DCM error to decay,

    Eq. 12   xi' - xi_d' = -K_xi (xi - xi_d)

and substituting xi' = w0 (xi - u) (Eq. 2) gives the CoP that realises it,

    Eq. 13   u_des = xi + (K_xi (xi - xi_d) - xi_d') / w0.

u_des may leave the support polygon; it is projected onto it (the closest feasible point).
The tracking error that projection leaves is what step adjustment repairs (Sec. III). Support
shapes: a foot rectangle (center, half sizes, yaw), a single point (a passive ankle: the CoP
cannot be moved), or any convex polygon (e.g. the hull of both feet in double support).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np

from dcm_stepping.controllers.lipm.pendulum import as_vector2, check_omega


class SupportRegion(Protocol):
    """A convex set of admissible CoPs on the ground (world frame)."""

    def project(self, point_world: np.ndarray) -> np.ndarray:
        """The closest point of the region to ``point_world``."""


@dataclass(frozen=True, eq=False)
class PointSupport:
    """The CoP is fixed at one point (the ankle of a passive-ankle or point foot)."""

    point_world: np.ndarray

    def project(self, point_world: np.ndarray) -> np.ndarray:
        return np.array(self.point_world, dtype=float)


@dataclass(frozen=True, eq=False)
class RectangleSupport:
    """A foot sole: rectangle of half sizes (along the foot, across it) rotated by ``yaw_rad``."""

    center_world: np.ndarray
    half_length_m: float
    half_width_m: float
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        if not (self.half_length_m >= 0.0 and self.half_width_m >= 0.0):
            raise ValueError(
                f"half sizes must be >= 0 m, got {self.half_length_m}, {self.half_width_m}"
            )

    @cached_property
    def _frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The sole's center, its yaw as a 2-D rotation R (foot axes: along the foot, across
        it) and its half sizes."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        center = np.asarray(self.center_world, dtype=float)
        return (
            center,
            np.array([[c, -s], [s, c]]),
            np.array([self.half_length_m, self.half_width_m]),
        )

    def project(self, point_world: np.ndarray) -> np.ndarray:
        """Clamp in the foot's axes: p_foot = R^T (p - c), each axis to [-half, half]."""
        center, rotation, half = self._frame
        p_foot = rotation.T @ (np.asarray(point_world, dtype=float) - center)
        return center + rotation @ np.minimum(np.maximum(p_foot, -half), half)

    def corners_world(self) -> np.ndarray:
        """The four corners, counter-clockwise, shape (4, 2)."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        local = np.array([[1, -1], [1, 1], [-1, 1], [-1, -1]]) * [
            self.half_length_m,
            self.half_width_m,
        ]
        return local @ np.array([[c, s], [-s, c]]) + np.asarray(self.center_world, dtype=float)


def convex_hull(points) -> np.ndarray:
    """Counter-clockwise convex hull of 2D points (Andrew's monotone chain), shape (k, 2)."""
    pts = sorted({(float(p[0]), float(p[1])) for p in np.asarray(points, dtype=float)})
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        chain: list[tuple[float, float]] = []
        for p in seq:
            while len(chain) >= 2:
                (ax, ay), (bx, by) = chain[-2], chain[-1]
                if (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax) > 0.0:
                    break
                chain.pop()
            chain.append(p)
        return chain[:-1]

    return np.array(half(pts) + half(reversed(pts)))


@dataclass(frozen=True, eq=False)
class PolygonSupport:
    """A convex polygon, vertices counter-clockwise (build with :meth:`hull_of`)."""

    vertices_world: np.ndarray

    @classmethod
    def hull_of(cls, *regions_or_points) -> PolygonSupport:
        """Convex hull of rectangles (their corners), point supports or raw (k, 2) points."""
        pts = []
        for r in regions_or_points:
            if isinstance(r, RectangleSupport):
                pts.append(r.corners_world())
            elif isinstance(r, PointSupport):
                pts.append(np.asarray(r.point_world, dtype=float)[None, :])
            else:
                pts.append(np.asarray(r, dtype=float).reshape(-1, 2))
        return cls(convex_hull(np.vstack(pts)))

    @cached_property
    def _edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Edge vectors e_k (vertex k to vertex k + 1, counter-clockwise, closing the
        polygon), their normals n_k rotated a quarter turn clockwise, 1 / |e_k|^2 (0 for a
        degenerate edge), and n_k . v_k (the edge's line is n_k . p = n_k . v_k)."""
        v = self.vertices_world
        edge = np.concatenate((v[1:], v[:1])) - v
        length2 = np.square(edge).sum(axis=1)
        inverse = np.divide(1.0, length2, out=np.zeros_like(length2), where=length2 > 0.0)
        outward_normal = np.stack((edge[:, 1], -edge[:, 0]), axis=1)
        return edge, outward_normal, inverse, np.einsum("ij,ij->i", v, outward_normal)

    def project(self, point_world: np.ndarray) -> np.ndarray:
        v = self.vertices_world
        p = np.asarray(point_world, dtype=float)
        if len(v) == 1:
            return v[0].copy()
        edge, outward_normal, inverse_length2, offsets = self._edges
        # inside: on the inner side of (or on) every counter-clockwise edge, n_k . p <= n_k . v_k
        if len(v) >= 3 and (outward_normal @ p <= offsets).all():
            return p.copy()
        rel = p - v
        # the closest point of each edge, then the closest of those
        t = np.minimum(np.maximum(np.einsum("ij,ij->i", rel, edge) * inverse_length2, 0.0), 1.0)
        closest = v + t[:, None] * edge
        gap = closest - p
        return closest[np.einsum("ij,ij->i", gap, gap).argmin()]


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
HULL_REUSE_M = 1e-5  # double support: the support hull is reused while the soles move less


def foot_support(center_xy, yaw_rad: float, half_sizes_m: tuple[float, float] | None):
    """Where a stance foot can put the CoP: its sole rectangle (half sizes along and across the
    foot) at heading ``yaw_rad``; a point for a foot without ankle torque (None)."""
    center = np.asarray(center_xy, dtype=float)
    if half_sizes_m is None:
        return PointSupport(center)
    return RectangleSupport(center, *half_sizes_m, yaw_rad=yaw_rad)


class DoubleSupportHull:
    """The hull of both soles, rebuilt only when a sole moved by more than HULL_REUSE_M or the
    heading changed since it was last built (standing feet barely move)."""

    def __init__(self, half_sizes_m: tuple[float, float] | None) -> None:
        self.half_sizes_m = half_sizes_m
        self._cached: tuple[np.ndarray, float, PolygonSupport] | None = None

    def of(self, p_feet_world: dict[str, np.ndarray], yaw_rad: float) -> PolygonSupport:
        feet = np.concatenate((p_feet_world["left"][:2], p_feet_world["right"][:2]))
        cached = self._cached
        if cached is not None and cached[1] == yaw_rad:
            if np.abs(cached[0] - feet).max() <= HULL_REUSE_M:
                return cached[2]
        left, right = (foot_support(xy, yaw_rad, self.half_sizes_m) for xy in (feet[:2], feet[2:]))
        hull = PolygonSupport.hull_of(left, right)
        self._cached = (feet, yaw_rad, hull)
        return hull


@dataclass(eq=False)
class CopCommand:
    """The CoP of Eq. 13 before and after projection onto the support (world frame, m)."""

    cop_desired_world: np.ndarray
    cop_world: np.ndarray
    projection_distance_m: float

    @property
    def projected(self) -> bool:
        """Whether the desired CoP was outside the support and had to be moved."""
        return self.projection_distance_m > 0.0


def desired_cop(dcm_world, dcm_desired_world, dcm_desired_velocity_world, omega, gain_per_s):
    """u_des = xi + (K_xi (xi - xi_d) - xi_d') / w0. Implements Eq. 13 (which realises Eq. 12).

    ``gain_per_s`` is K_xi in 1/s: a scalar or a per-axis 2-vector (diagonal gain).
    """
    omega = check_omega(omega)
    k_xi = np.asarray(gain_per_s, dtype=float)
    xi, xi_d = np.asarray(dcm_world, dtype=float), np.asarray(dcm_desired_world, dtype=float)
    xi_d_dot = np.asarray(dcm_desired_velocity_world, dtype=float)
    return xi + (k_xi * (xi - xi_d) - xi_d_dot) / omega


def project_cop(cop_desired_world, support: SupportRegion) -> CopCommand:
    """Project a desired CoP onto the support region (Sec. IV-C's CoP constraint)."""
    u_des = as_vector2(cop_desired_world, "cop_desired_world")
    u = support.project(u_des)
    return CopCommand(
        cop_desired_world=u_des, cop_world=u, projection_distance_m=math.dist(u_des, u)
    )


def dcm_control(
    dcm_world, dcm_desired_world, dcm_desired_velocity_world, omega, gain_per_s, support
) -> CopCommand:
    """Eq. 13's CoP projected onto ``support``. Implements Eq. 12-13 with the CoP constraint."""
    u_des = desired_cop(dcm_world, dcm_desired_world, dcm_desired_velocity_world, omega, gain_per_s)
    return project_cop(u_des, support)
