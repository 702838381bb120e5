"""Footstep plans: the sequence of stance footprints, i.e. the CoP of each step (Sec. II).

Indexing follows the paper: footprint ``i`` is the stance foot, and the (constant) CoP u_i of
the LIPM, during step ``i``. During step ``i`` the other foot swings from footprint ``i - 1``
to footprint ``i + 1``; before step 0 it stands at :attr:`FootstepPlan.initial_swing_foot`.

A plan is immutable. :meth:`FootstepPlan.replaced` returns a new plan with one footprint moved
(the adjusted landing point of step adjustment, Eq. 8). A plan built with ``n_steps=None`` is
indefinite: footprints past the stored ones come from its :class:`GaitPattern`, so the walking
controller can keep asking "the next n + 1 footprints from step i on" (:meth:`window`).

A plan has a heading (yaw, from world x; left positive) that may turn by the same angle every
step: the centre line is then a chain of equal chords (one step length each) turning by that
angle, a regular polygon on a circle, and each footprint lies half the step width to its side of
the centre line, across the footprint's own heading. The DCM recursion (Eq. 3-8) is planar and
frame free, so nothing else changes. With no turn a plan goes straight along its first heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from dcm_stepping.controllers.lipm.pendulum import as_vector2
from dcm_stepping.robots.spec import SIDES

Side = Literal["left", "right"]


def other_side(side: str) -> str:
    """The opposite foot of ``side`` ("left" <-> "right")."""
    _check_side(side)
    return "right" if side == "left" else "left"


def _check_side(side: str) -> None:
    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}, got {side!r}")


def rotated_by_yaw(vector_xy, yaw_rad: float) -> np.ndarray:
    """R(yaw) v for a horizontal vector: a vector of the heading frame ``yaw_rad`` in world
    axes (written out so that yaw 0 returns v exactly)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    x, y = vector_xy
    return np.array([c * x - s * y, s * x + c * y])


@dataclass(frozen=True, eq=False)
class Footprint:
    """One footprint: where a foot stands (its ankle / nominal CoP) while it is the stance foot.

    ``step_index`` is the step during which it is the stance foot (-1: the initial swing foot);
    ``yaw_rad`` the heading of the foot (from world x, left positive).
    """

    position_world: np.ndarray
    side: Side
    step_index: int
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        pos = as_vector2(self.position_world, "position_world").copy()
        pos.flags.writeable = False
        object.__setattr__(self, "position_world", pos)
        _check_side(self.side)

    def moved_to(self, position_world) -> Footprint:
        """The same footprint (side, index) at another position."""
        return Footprint(position_world, self.side, self.step_index, self.yaw_rad)


@dataclass(frozen=True)
class GaitPattern:
    """A regular gait, defined for every step index: footprint i of a walk that turns by
    ``yaw_per_step_rad`` every step (0: straight).

    Footprint i has the heading ``origin_yaw_rad + i * yaw_per_step_rad`` and stands half the
    step width to its side of the centre line's point i (:meth:`centre_world`), on side
    ``first_stance_side`` for even i. Without a turn and at heading 0 it stands at
    ``origin_world + (i * step_length_m, +-step_width_m / 2)``. ``step_length_m = 0`` is
    stepping in place (turning on the spot if the gait turns).
    """

    step_length_m: float
    step_width_m: float
    first_stance_side: Side = "left"
    origin_world: tuple[float, float] = (0.0, 0.0)
    origin_yaw_rad: float = 0.0
    yaw_per_step_rad: float = 0.0

    def __post_init__(self) -> None:
        if not self.step_width_m > 0.0:
            raise ValueError(f"step_width_m must be > 0 m, got {self.step_width_m}")
        _check_side(self.first_stance_side)
        as_vector2(self.origin_world, "origin_world")
        for name in ("origin_yaw_rad", "yaw_per_step_rad"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)}")
        if abs(self.yaw_per_step_rad) >= math.pi / 2:
            raise ValueError(
                f"yaw_per_step_rad must be within +-pi/2 rad, got {self.yaw_per_step_rad}"
            )

    def heading_rad(self, steps: int) -> float:
        """The heading of the centre line's point ``steps`` (and of its footprint)."""
        return self.origin_yaw_rad + steps * self.yaw_per_step_rad

    def centre_world(self, steps: int) -> np.ndarray:
        """Point ``steps`` of the centre line: ``steps`` chords of one step length, chord j
        along the heading half way between points j and j + 1 (their sum in closed form)."""
        half_turn = 0.5 * self.yaw_per_step_rad
        if half_turn == 0.0:
            ahead_origin = (steps * self.step_length_m, 0.0)
        else:
            chord_sum = self.step_length_m * math.sin(steps * half_turn) / math.sin(half_turn)
            turned = steps * half_turn
            ahead_origin = (chord_sum * math.cos(turned), chord_sum * math.sin(turned))
        return np.asarray(self.origin_world, dtype=float) + rotated_by_yaw(
            ahead_origin, self.origin_yaw_rad
        )

    def side(self, i: int) -> str:
        """The stance side during step ``i``."""
        return self.first_stance_side if i % 2 == 0 else other_side(self.first_stance_side)

    def footprint(self, i: int, x_index: int | None = None) -> Footprint:
        """Footprint ``i``; its forward position uses ``x_index`` steps (default ``i``)."""
        side = self.side(i)
        lateral = 0.5 * self.step_width_m * (1.0 if side == "left" else -1.0)
        steps = max(i if x_index is None else x_index, 0)
        yaw = self.heading_rad(steps)
        position = self.centre_world(steps) + rotated_by_yaw((0.0, lateral), yaw)
        return Footprint(position, side, i, yaw)

    def preview_world(self, stance_world, n: int, stopping: bool = False) -> np.ndarray:
        """u_0 .. u_n, shape (n + 1, 2): the stance foot where it stands, then footprints 1..n
        of this pattern (the footprints Eq. 4-5 preview). ``stopping``: footprint 1 beside
        footprint 0 (the feet side by side), and the DCM's end midway between them."""
        u_0 = as_vector2(stance_world, "stance_world")
        if not stopping:
            ahead = [self.footprint(k).position_world for k in range(1, n + 1)]
            return np.array([u_0, *ahead])
        u_1 = self.footprint(1, x_index=0).position_world
        return np.array([u_0, u_1, *[0.5 * (u_0 + u_1)] * (n - 1)])


@dataclass(frozen=True)
class CentreLinePoint:
    """Where a walk is on its plan: the centre-line point of the current stance footprint and
    the plan's heading there (the origin of the gait from that step on)."""

    point_world: tuple[float, float]
    yaw_rad: float = 0.0

    def pattern(
        self, step_length_m: float, step_width_m: float, stance_side: str, yaw_per_step_rad: float
    ) -> GaitPattern:
        """The regular gait from here, footprint 0 on ``stance_side``."""
        return GaitPattern(
            step_length_m,
            step_width_m,
            stance_side,
            self.point_world,
            self.yaw_rad,
            yaw_per_step_rad,
        )

    def beside(self, point_xy) -> CentreLinePoint:
        """The centre line's point level with ``point_xy`` along the heading (a new start)."""
        forward = rotated_by_yaw(point_xy, -self.yaw_rad)[0]
        lateral = rotated_by_yaw(self.point_world, -self.yaw_rad)[1]
        x, y = rotated_by_yaw((forward, lateral), self.yaw_rad)
        return CentreLinePoint((float(x), float(y)), self.yaw_rad)

    @staticmethod
    def after_one_step(pattern: GaitPattern) -> CentreLinePoint:
        """Point 1 of ``pattern``: where the plan is after its step 0."""
        x, y = pattern.centre_world(1)
        return CentreLinePoint((float(x), float(y)), pattern.heading_rad(1))


@dataclass(frozen=True)
class FootstepPlan:
    """An immutable sequence of stance footprints, optionally continued by a gait pattern."""

    footprints: tuple[Footprint, ...]
    initial_swing_foot: Footprint
    continuation: GaitPattern | None = field(default=None)

    def __post_init__(self) -> None:
        if len(self.footprints) == 0:
            raise ValueError("a FootstepPlan needs at least one footprint")
        for i, fp in enumerate(self.footprints):
            if fp.step_index != i:
                raise ValueError(f"footprint {i} has step_index {fp.step_index}, expected {i}")

    @property
    def is_indefinite(self) -> bool:
        """Whether footprints exist for every step index (a continuation pattern is set)."""
        return self.continuation is not None

    def __len__(self) -> int:
        """Number of stored footprints (an indefinite plan has more, see :meth:`footprint`)."""
        return len(self.footprints)

    def footprint(self, i: int) -> Footprint:
        """Footprint ``i`` (the stance foot of step i); -1 gives the initial swing foot."""
        if i == -1:
            return self.initial_swing_foot
        if i < -1:
            raise IndexError(f"footprint index must be >= -1, got {i}")
        if i < len(self.footprints):
            return self.footprints[i]
        if self.continuation is None:
            raise IndexError(f"footprint {i} is past the plan's last one ({len(self) - 1})")
        return self.continuation.footprint(i)

    def window(self, first_index: int, count: int) -> tuple[Footprint, ...]:
        """Footprints ``first_index`` .. ``first_index + count - 1`` (fewer at a finite end).

        This is what the DCM planner previews (Eq. 4-5): ``window(i, n + 1)`` at step i.
        """
        if count < 1:
            raise ValueError(f"count must be >= 1, got {count}")
        if first_index < 0:
            raise IndexError(f"first_index must be >= 0, got {first_index}")
        last = first_index + count
        if self.continuation is None:
            last = min(last, len(self.footprints))
        if first_index >= last:
            raise IndexError(
                f"step {first_index} is past the plan's last footprint ({len(self) - 1})"
            )
        return tuple(self.footprint(i) for i in range(first_index, last))

    def positions_world(self, first_index: int, count: int) -> np.ndarray:
        """Positions of :meth:`window` as an array of shape (k, 2)."""
        return np.array([fp.position_world for fp in self.window(first_index, count)])

    def replaced(self, index: int, position_world) -> FootstepPlan:
        """A new plan with footprint ``index`` at ``position_world`` (e.g. Eq. 8's landing)."""
        if index < 0:
            raise IndexError(f"only footprints >= 0 can be replaced, got {index}")
        footprints = list(self.footprints)
        if index >= len(footprints):
            if self.continuation is None:
                raise IndexError(f"footprint {index} is past the plan's last one ({len(self) - 1})")
            footprints.extend(
                self.continuation.footprint(i) for i in range(len(footprints), index + 1)
            )
        footprints[index] = footprints[index].moved_to(position_world)
        return FootstepPlan(tuple(footprints), self.initial_swing_foot, self.continuation)


def walking_plan(
    step_length_m: float,
    step_width_m: float,
    n_steps: int | None,
    first_swing_side: Side = "right",
    start=(0.0, 0.0),
    closing_step: bool = True,
    yaw_per_step_rad: float = 0.0,
) -> FootstepPlan:
    """A walk from feet side by side around ``start``, heading along world x, turning by
    ``yaw_per_step_rad`` every step (0: straight along world x).

    Footprints 0 .. n_steps (n_steps + 1 stance footprints): footprint i is ``i`` step lengths
    ahead of footprint 0 along the centre line; with ``closing_step`` the last footprint is
    placed beside the previous one, so the robot ends with its feet side by side.
    ``n_steps=None``: walk indefinitely.
    """
    if n_steps is not None and n_steps < 1:
        raise ValueError(f"n_steps must be >= 1 (or None for an indefinite plan), got {n_steps}")
    _check_side(first_swing_side)
    pattern = GaitPattern(
        float(step_length_m),
        float(step_width_m),
        other_side(first_swing_side),
        tuple(start),
        yaw_per_step_rad=float(yaw_per_step_rad),
    )
    initial = pattern.footprint(-1, x_index=0)
    if n_steps is None:
        return FootstepPlan((pattern.footprint(0),), initial, pattern)
    last_x = n_steps - 1 if closing_step and n_steps > 1 else n_steps
    footprints = tuple(pattern.footprint(i, x_index=min(i, last_x)) for i in range(n_steps + 1))
    return FootstepPlan(footprints, initial)


def in_place_plan(
    step_width_m: float,
    n_steps: int | None,
    first_swing_side: Side = "right",
    start=(0.0, 0.0),
) -> FootstepPlan:
    """Stepping in place around ``start``: footprints alternate at +-step_width_m / 2 in y.

    ``n_steps=None``: step in place indefinitely.
    """
    return walking_plan(0.0, step_width_m, n_steps, first_swing_side, start, closing_step=False)
