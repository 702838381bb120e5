"""Swing foot trajectory with real-time re-targeting of the landing point (Sec. III).

Horizontal axes: a 5th-order polynomial per axis, position, velocity and acceleration given at
both ends (zero velocity and acceleration at lift-off and touch-down). Vertical: a 6th-order
polynomial, zero velocity and acceleration at both ends and ``apex_height_m`` above the mean of
the end heights at mid-swing. Time ``t_s`` is the time since the step began, in [0, T].

Step adjustment (Eq. 8) moves the landing point while the foot is in the air. Adding ``mod`` as
a raw offset would make the desired foot jump; instead :meth:`SwingTrajectory.retargeted`
re-plans the remaining horizontal quintic from the current desired position, velocity and
acceleration to the new target in the remaining time, so the desired state stays continuous.
Below ``freeze_fraction * T`` of remaining time the target is frozen (a quintic over a tiny
interval would ask for huge accelerations just before touch-down); the foot lands on the last
accepted target. The vertical polynomial is never changed, as in the paper.

The freeze is 5 % of T by default; the walking controller freezes 10 % for feet on active
ankles (`controllers.walking`, where the measurements are).

``landing_speed_m_s`` > 0 makes the sole arrive moving down at that speed instead of at rest. With
zero speed and acceleration at T the sextic creeps the last centimetre for a sixth of the step; a
foot that cannot be oriented (passive ankles) dangles a little and then touches down 40-100 ms
early, while the controller still treats it as swinging.

Coefficients are solved once (at step start and at each re-target); evaluation is one dot
product per part (coefficient arrays in numpy.polynomial's low-to-high order, derivatives
precomputed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from dcm_stepping.controllers.planning.dcm_plan import check_step_duration


@dataclass(frozen=True)
class SwingParameters:
    """Shape of the swing: apex height (m, > 0) and the re-planning freeze (fraction of T)."""

    apex_height_m: float = 0.05
    freeze_fraction: float = 0.05
    landing_speed_m_s: float = 0.0  # downward speed of the sole at touch-down

    def __post_init__(self) -> None:
        if not self.apex_height_m > 0.0:
            raise ValueError(f"apex_height_m must be > 0 m, got {self.apex_height_m}")
        if not 0.0 <= self.freeze_fraction < 1.0:
            raise ValueError(f"freeze_fraction must be in [0, 1), got {self.freeze_fraction}")
        if not (np.isfinite(self.landing_speed_m_s) and 0.0 <= self.landing_speed_m_s <= 1.0):
            raise ValueError(
                f"landing_speed_m_s must be in [0, 1] m/s, got {self.landing_speed_m_s}"
            )


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass
class SwingState:
    """Desired swing foot position, velocity, acceleration (world frame, shape (3,) each)."""

    position_world: np.ndarray
    velocity_world: np.ndarray
    acceleration_world: np.ndarray


def quintic_coefficients(p0, v0, a0, p1, v1, a1, duration_s: float) -> np.ndarray:
    """Coefficients (6, k) in normalised time s = t / D of the quintic with the given end states.

    Boundary conditions on position, velocity and acceleration at both ends, for k axes at once.
    """
    d = float(duration_s)
    p0, v0, a0, p1, v1, a1 = (np.asarray(x, dtype=float) for x in (p0, v0, a0, p1, v1, a1))
    v0, a0, v1, a1 = v0 * d, a0 * d * d, v1 * d, a1 * d * d
    dp = p1 - p0
    c3 = 10.0 * dp - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1
    c4 = -15.0 * dp + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1
    c5 = 6.0 * dp - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1
    return np.array([p0, v0, 0.5 * a0, c3, c4, c5])


def sextic_apex_coefficients(
    z0: float,
    z1: float,
    z_mid: float,
    dz1_ds: float = 0.0,
    dz0_ds: float = 0.0,
    d2z0_ds2: float = 0.0,
    s_mid: float = 0.5,
) -> np.ndarray:
    """Coefficients (7,) in s = t / D: z(0)=z0, z(1)=z1, z(s_mid)=z_mid, slope ``dz0_ds`` and
    curvature ``d2z0_ds2`` at the start (zero: at rest), zero acceleration and slope ``dz1_ds``
    (dz/ds) at the end."""
    rows = [
        [1, 0, 0, 0, 0, 0, 0],
        [0, 1, 0, 0, 0, 0, 0],
        [0, 0, 2, 0, 0, 0, 0],
        [1, 1, 1, 1, 1, 1, 1],
        [0, 1, 2, 3, 4, 5, 6],
        [0, 0, 2, 6, 12, 20, 30],
        [s_mid**k for k in range(7)],
    ]
    rhs = np.array([z0, dz0_ds, d2z0_ds2, z1, dz1_ds, 0, z_mid], dtype=float)
    return np.linalg.solve(np.array(rows, dtype=float), rhs)


POWERS = np.arange(7.0)


def derivative_matrix(coef: np.ndarray, duration_s: float) -> np.ndarray:
    """Coefficients of position, velocity and acceleration side by side, shape (m, 3 k).

    ``coef`` (m, k) in normalised time s = t / D; the derivative blocks are
    ``numpy.polynomial.polynomial.polyder(coef, order, scl=1 / D)`` (in 1/s) padded with zero
    rows, written out here because polyder costs more than the whole re-plan at 1 kHz.
    ``powers(s) @ matrix`` then evaluates all three for all axes in one product.
    """
    coef = coef.reshape(len(coef), -1)
    m, k = coef.shape
    n = POWERS[:m]
    out = np.zeros((m, 3 * k))
    out[:, :k] = coef
    out[:-1, k : 2 * k] = coef[1:] * (n[1:] / duration_s)[:, None]
    out[:-2, 2 * k :] = coef[2:] * (n[2:] * (n[2:] - 1.0) / duration_s**2)[:, None]
    return out


@dataclass(frozen=True, eq=False)
class SwingTrajectory:
    """Desired swing foot motion during one step (immutable; re-targeting returns a new one).

    The horizontal part is the quintic segment valid on [segment_start_s, T] (in time normalised
    over the segment), the vertical part the sextic over [vertical_start_s, T] (0 until the step
    time changes, :meth:`retimed`); each ``*_matrix`` holds the position, velocity and
    acceleration coefficients (see :func:`derivative_matrix`). Build with :meth:`plan`.
    """

    step_duration_s: float
    parameters: SwingParameters
    target_world: np.ndarray
    segment_start_s: float
    horizontal_matrix: np.ndarray
    vertical_matrix: np.ndarray
    vertical_start_s: float = 0.0
    apex_z_world_m: float = math.nan  # height of the sole at mid-swing

    @classmethod
    def plan(
        cls,
        start_world,
        target_world,
        step_duration_s: float,
        parameters: SwingParameters | None = None,
    ) -> SwingTrajectory:
        """Swing from ``start_world`` to ``target_world`` (3D points), at rest at both ends.

        Implements Sec. III-A (the swing trajectory; the paper gives it no equation number).
        """
        step_duration_s = check_step_duration(step_duration_s)
        parameters = parameters or SwingParameters()
        start = np.asarray(start_world, dtype=float)
        target = np.asarray(target_world, dtype=float)
        if start.shape != (3,) or target.shape != (3,):
            raise ValueError("start_world and target_world must be 3D points (x, y, z) in m")
        zero = np.zeros(2)
        horiz = quintic_coefficients(start[:2], zero, zero, target[:2], zero, zero, step_duration_s)
        z_mid = 0.5 * (start[2] + target[2]) + parameters.apex_height_m
        dz1_ds = -parameters.landing_speed_m_s * step_duration_s
        vert = sextic_apex_coefficients(start[2], target[2], z_mid, dz1_ds)
        return cls(
            step_duration_s,
            parameters,
            target,
            0.0,
            derivative_matrix(horiz, step_duration_s),
            derivative_matrix(vert, step_duration_s),
            apex_z_world_m=z_mid,
        )

    def evaluate(self, t_s: float) -> SwingState:
        """Desired position, velocity and acceleration ``t_s`` seconds into the step (Sec. III-A).

        Times are clamped to [0, T]: before lift-off and after touch-down the foot is at rest.
        """
        big_t = self.step_duration_s
        t = min(max(t_s, 0.0), big_t)
        s_h = (t - self.segment_start_s) / (big_t - self.segment_start_s)
        horiz = (s_h ** POWERS[:6]).dot(self.horizontal_matrix).reshape(3, 2)
        v0 = self.vertical_start_s
        vert = (((t - v0) / (big_t - v0)) ** POWERS).dot(self.vertical_matrix)
        state = np.concatenate((horiz, vert[:, None]), axis=1)
        if not 0.0 <= t_s <= big_t:
            state[1:] = 0.0
        return SwingState(
            position_world=state[0],
            velocity_world=state[1],
            acceleration_world=state[2],
        )

    def can_retarget(self, t_s: float) -> bool:
        """Whether the remaining time allows re-planning (more than freeze_fraction * T)."""
        remaining = self.step_duration_s - t_s
        return remaining > self.parameters.freeze_fraction * self.step_duration_s

    def retargeted(self, t_s: float, target_xy_world) -> SwingTrajectory:
        """Re-plan the horizontal motion at ``t_s`` towards a new landing point. Realises Eq. 8.

        ``target_xy_world`` is the adjusted landing point u_{i+1} + mod (x, y in m).

        The new quintic starts from the current desired position, velocity and acceleration, so
        these stay continuous, and reaches the new target at rest at T. Returns ``self``
        unchanged when the remaining time is below the freeze threshold (see the module notes).
        """
        target_xy = np.asarray(target_xy_world, dtype=float)
        if target_xy.shape != (2,):
            raise ValueError(f"target_xy_world must be a 2-vector, got shape {target_xy.shape}")
        if not self.can_retarget(t_s):
            return self
        t = max(t_s, self.segment_start_s)
        now = self.evaluate(t)
        remaining = self.step_duration_s - t
        zero = np.zeros(2)
        p, v, a = now.position_world[:2], now.velocity_world[:2], now.acceleration_world[:2]
        horiz = quintic_coefficients(p, v, a, target_xy, zero, zero, remaining)
        target = np.array([target_xy[0], target_xy[1], self.target_world[2]])
        return replace(
            self,
            target_world=target,
            segment_start_s=t,
            horizontal_matrix=derivative_matrix(horiz, remaining),
        )

    def retimed(self, t_s: float, target_xy_world, step_duration_s: float) -> SwingTrajectory:
        """Re-plan the rest of the swing at ``t_s`` to land on a new point at a new step time
        (step timing adaptation, :mod:`controllers.planning.step_timing`).

        Horizontal: the quintic of :meth:`retargeted` over the new remaining time. Vertical:
        from the current desired height, velocity and acceleration to the landing height (and
        speed) at the new T, through the apex at the new mid-swing when that is still ahead by a
        quarter of the remaining time (a sextic), else a quintic. Frozen like :meth:`retargeted`.
        """
        big_t = check_step_duration(step_duration_s)
        if big_t == self.step_duration_s:
            return self.retargeted(t_s, target_xy_world)
        target_xy = np.asarray(target_xy_world, dtype=float)
        if target_xy.shape != (2,):
            raise ValueError(f"target_xy_world must be a 2-vector, got shape {target_xy.shape}")
        if not big_t > t_s:
            raise ValueError(f"the new step time {big_t} s must lie after now ({t_s} s)")
        if not self.can_retarget(t_s):
            return self
        t = max(t_s, self.segment_start_s, self.vertical_start_s)
        now = self.evaluate(t)
        remaining = big_t - t
        zero = np.zeros(2)
        p, v, a = now.position_world, now.velocity_world, now.acceleration_world
        horiz = quintic_coefficients(p[:2], v[:2], a[:2], target_xy, zero, zero, remaining)
        z1 = float(self.target_world[2])
        landing_speed = self.parameters.landing_speed_m_s
        s_apex = (0.5 * big_t - t) / remaining
        if s_apex >= 0.25:
            vert = sextic_apex_coefficients(
                p[2],
                z1,
                self.apex_z_world_m,
                dz1_ds=-landing_speed * remaining,
                dz0_ds=v[2] * remaining,
                d2z0_ds2=a[2] * remaining**2,
                s_mid=s_apex,
            )
        else:
            quintic = quintic_coefficients(p[2], v[2], a[2], z1, -landing_speed, 0.0, remaining)
            vert = np.append(quintic, 0.0)
        return replace(
            self,
            step_duration_s=big_t,
            target_world=np.array([target_xy[0], target_xy[1], z1]),
            segment_start_s=t,
            horizontal_matrix=derivative_matrix(horiz, remaining),
            vertical_start_s=t,
            vertical_matrix=derivative_matrix(vert, remaining),
        )
