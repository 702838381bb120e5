"""Where the swing foot can land: a region from the legs, in the robot's heading frame.

The paper clips the adjusted landing point (Eq. 8) to "a kinematically reachable region" without
saying which. Here it comes from three numbers of the robot: leg length l (hip to sole, knee
straight), the hip width w (between the hip joints) and the hip height h above the soles in the
nominal posture. At touch-down the pelvis is taken midway between the stance foot and the
landing point; each leg then spans half the feet's separation less half the hip width, so both
reach as long as

    || d - (0, w) || <= 2 sqrt((k l)^2 - h^2)

with d = (forward, outward) the landing point relative to the stance foot in the heading frame
(outward: towards the swing foot's side) and k <= 1 the share of the leg length the leg may
stretch to (a straight knee is a singular, unloadable posture). A no-crossing bound keeps the
feet apart: outward >= the spec's least separation (`[reach] min_separation_m`). The disc is
replaced by the inscribed regular polygon, so the region is a convex polygon A d <= b: linear
constraints for the step timing QP (:mod:`controllers.planning.step_timing`), a nearest-point
projection for Eq. 8's clipping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class ReachableRegion:
    """A convex polygon of landing points relative to the stance foot, heading frame (m).

    ``vertices_m`` (k, 2) in (forward, outward) coordinates, counter-clockwise; ``normals`` and
    ``offsets_m``: the same polygon as normals @ d <= offsets_m. Build with :meth:`from_leg`
    or :meth:`unlimited`.
    """

    vertices_m: np.ndarray
    normals: np.ndarray
    offsets_m: np.ndarray

    @classmethod
    def from_vertices(cls, vertices_m) -> ReachableRegion:
        v = np.array(vertices_m, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
            raise ValueError(f"a region needs >= 3 vertices (k, 2), got shape {v.shape}")
        edges = np.roll(v, -1, axis=0) - v
        following = np.roll(edges, -1, axis=0)
        turns = edges[:, 0] * following[:, 1] - edges[:, 1] * following[:, 0]
        if np.any(turns <= 0.0):
            raise ValueError("region vertices must form a convex polygon, counter-clockwise")
        normals = np.column_stack((edges[:, 1], -edges[:, 0]))
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        return cls(v, normals, np.einsum("ij,ij->i", normals, v))

    @classmethod
    def from_leg(
        cls,
        leg_length_m: float,
        hip_width_m: float,
        hip_height_m: float,
        min_separation_m: float,
        max_leg_extension: float = 0.97,
        n_sides: int = 16,
    ) -> ReachableRegion:
        """The disc that both legs reach (module notes), as an inscribed polygon, cut by the
        no-crossing bound outward >= ``min_separation_m``."""
        reach_m = max_leg_extension * leg_length_m
        if not (0.0 < max_leg_extension <= 1.0):
            raise ValueError(f"max_leg_extension must be in (0, 1], got {max_leg_extension}")
        if not (0.0 < hip_height_m < reach_m):
            raise ValueError(
                f"the hip height ({hip_height_m:.3f} m) must be below the usable leg length "
                f"({reach_m:.3f} m = {max_leg_extension} x {leg_length_m} m): bend the knees "
                "more in the spec's [posture], or raise its [reach] max_leg_extension "
                f"(at least {min(1.0, hip_height_m / leg_length_m + 0.01):.2f}, at most 1.0)"
            )
        if not min_separation_m < hip_width_m:
            raise ValueError(
                f"min_separation_m ({min_separation_m} m) must be below the hip width "
                f"({hip_width_m} m): the nominal stance must be reachable"
            )
        radius_m = 2.0 * math.sqrt(reach_m**2 - hip_height_m**2)
        angles = 2.0 * math.pi * np.arange(n_sides) / n_sides
        circle = np.column_stack((np.cos(angles), np.sin(angles))) * radius_m + [0.0, hip_width_m]
        return cls.from_vertices(_cut_below(circle, min_separation_m))

    @classmethod
    def unlimited(cls) -> ReachableRegion:
        """No bound: a square of 1 km around the stance foot (step adjustment never clips)."""
        big = 1e3
        return cls.from_vertices([[-big, -big], [big, -big], [big, big], [-big, big]])

    def contains(self, d_m, tolerance_m: float = 1e-9) -> bool:
        return bool(
            (self.normals @ np.asarray(d_m, dtype=float) <= self.offsets_m + tolerance_m).all()
        )

    def nearest(self, d_m) -> np.ndarray:
        """The point of the region nearest to ``d_m`` (itself when inside)."""
        d = np.asarray(d_m, dtype=float)
        if self.contains(d, 0.0):
            return d.copy()
        a, b = self.vertices_m, np.roll(self.vertices_m, -1, axis=0)
        edge = b - a
        s = np.clip(np.einsum("ij,ij->i", d - a, edge) / np.einsum("ij,ij->i", edge, edge), 0, 1)
        candidates = a + s[:, None] * edge
        return candidates[np.argmin(np.linalg.norm(candidates - d, axis=1))]

    def in_world(self, stance_xy_world, heading_rad: float, swing_side: str) -> WorldRegion:
        """The region placed at the stance foot: heading ``heading_rad`` (yaw), outward to the
        ``swing_side`` ('left': +y of the heading frame)."""
        side = {"left": 1.0, "right": -1.0}.get(swing_side)
        if side is None:
            raise ValueError(f"unknown side {swing_side!r}; valid sides: left, right")
        c, s = math.cos(heading_rad), math.sin(heading_rad)
        # world = stance + R_world_heading @ diag(1, side) @ d
        basis = np.array([[c, -s * side], [s, c * side]])
        stance = np.asarray(stance_xy_world, dtype=float)
        vertices = self.vertices_m @ basis.T + stance
        if side < 0:  # the mirror turns the order clockwise
            vertices = vertices[::-1]
        normals_world = self.normals @ basis.T
        return WorldRegion(
            region=self,
            basis=basis,
            stance_world=stance,
            vertices_world=vertices,
            normals_world=normals_world,
            offsets_world_m=self.offsets_m + normals_world @ stance,
        )


@dataclass(frozen=True, eq=False)
class WorldRegion:
    """A :class:`ReachableRegion` placed in the world: normals_world @ p <= offsets_world_m."""

    region: ReachableRegion
    basis: np.ndarray  # (2, 2): world offset = basis @ (forward, outward)
    stance_world: np.ndarray
    vertices_world: np.ndarray
    normals_world: np.ndarray
    offsets_world_m: np.ndarray

    def contains(self, p_world, tolerance_m: float = 1e-9) -> bool:
        return self.region.contains(
            self.basis.T @ (np.asarray(p_world) - self.stance_world), tolerance_m
        )

    def nearest(self, p_world) -> np.ndarray:
        """The reachable landing point nearest to ``p_world`` (the basis is orthonormal, so the
        nearest point in the heading frame is the nearest in the world)."""
        p = np.asarray(p_world, dtype=float)
        if (self.normals_world @ p <= self.offsets_world_m).all():  # inside: itself
            return p.copy()
        d = self.basis.T @ (p - self.stance_world)
        return self.basis @ self.region.nearest(d) + self.stance_world


def _cut_below(polygon: np.ndarray, y_min: float) -> np.ndarray:
    """The part of a convex counter-clockwise polygon with y >= y_min (Sutherland-Hodgman)."""
    out = []
    for p, q in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        p_in, q_in = p[1] >= y_min, q[1] >= y_min
        if p_in:
            out.append(p)
        if p_in != q_in:
            s = (y_min - p[1]) / (q[1] - p[1])
            out.append(p + s * (q - p))
    return np.array(out)
