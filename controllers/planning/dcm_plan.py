"""The DCM plan: boundary values over n previewed steps and the desired DCM inside a step.

Sec. II of Khadiv et al. 2016. With the CoP constant at footprint u_k during step k, the DCM
runs as Eq. 3, xi(t) = (xi_{0,k} - u_k) e^(w0 t) + u_k, t in [0, T] the time since step k
began. The plan previews n steps (footprints u_0 .. u_n, u_0 the current stance foot) and

    Eq. 4   xi_{0,n-1} = (u_n - u_{n-1}) e^(-w0 T) + u_{n-1}     (DCM ends on u_n)
    Eq. 5   xi_{0,k-1} = (xi_{0,k} - u_{k-1}) e^(-w0 T) + u_{k-1},  k = n-1 .. 1

so the boundary values are xi_{0,0} .. xi_{0,n} with xi_{0,n} = u_n, and the DCM at the end
of step k equals xi_{0,k+1}, the start of step k+1. The walking controller recomputes the plan
at every step start from the (possibly adjusted) footprints, and evaluates it at 1 kHz with
:meth:`DcmPlan.desired` (one exponential, no solve).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from dcm_stepping.controllers.lipm.pendulum import check_omega
from dcm_stepping.controllers.planning.footsteps import Footprint, FootstepPlan


def check_step_duration(step_duration_s: float) -> float:
    """Return the step duration T as a float, or raise unless it is a finite number > 0 s."""
    step_duration_s = float(step_duration_s)
    if not (math.isfinite(step_duration_s) and step_duration_s > 0.0):
        raise ValueError(f"step duration must be > 0 s, got {step_duration_s}")
    return step_duration_s


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass
class DcmReference:
    """Desired DCM and its time derivative at one instant (world frame, m and m/s)."""

    dcm_world: np.ndarray
    dcm_velocity_world: np.ndarray


@dataclass(frozen=True, eq=False)
class DcmPlan:
    """DCM boundary values of n previewed steps (Eq. 4-5) and the footprints they came from.

    ``footprints_world[k]`` is u_k (shape (n+1, 2)); ``boundary_dcm_world[k]`` is xi_{0,k}, the
    DCM at the start of step k (shape (n+1, 2)), the last one equal to u_n.
    """

    footprints_world: np.ndarray
    boundary_dcm_world: np.ndarray
    step_duration_s: float
    omega: float

    @property
    def n_steps(self) -> int:
        """Number of previewed steps n (the plan has n + 1 footprints)."""
        return len(self.footprints_world) - 1

    def start_dcm(self, step: int = 0) -> np.ndarray:
        """xi_{0,step}: the planned DCM at the start of ``step``."""
        return self.boundary_dcm_world[step]

    def end_dcm(self, step: int = 0) -> np.ndarray:
        """xi_{0,step+1}: the planned DCM at the end of ``step`` (= start of the next)."""
        if not 0 <= step < self.n_steps:
            raise IndexError(f"step must be in [0, {self.n_steps - 1}], got {step}")
        return self.boundary_dcm_world[step + 1]

    @cached_property
    def _boundary_from_footprint(self) -> np.ndarray:
        """xi_{0,k} - u_k of every step (the plan's arrays are read-only: computed once)."""
        return self.boundary_dcm_world - self.footprints_world

    def desired(self, t_s: float, step: int = 0) -> DcmReference:
        """Desired DCM and DCM velocity ``t_s`` seconds into ``step``. Implements Eq. 3.

        xi_d = (xi_{0,k} - u_k) e^(w0 t) + u_k and xi_d' = w0 (xi_{0,k} - u_k) e^(w0 t). Past T
        (a late support switch) the same solution is extrapolated, still on footprint u_k.
        """
        rel = self._boundary_from_footprint[step]
        grow = math.exp(self.omega * t_s)
        return DcmReference(
            dcm_world=rel * grow + self.footprints_world[step],
            dcm_velocity_world=rel * (self.omega * grow),
        )

    def sample(self, t_s) -> np.ndarray:
        """Desired DCM over the whole preview at times ``t_s`` (array) since step 0 began. Eq. 3.

        Returns shape (len(t_s), 2); times past the last previewed step stay on u_n.
        """
        t = np.asarray(t_s, dtype=float)
        step = np.clip(np.floor(t / self.step_duration_s).astype(int), 0, self.n_steps)
        t_in_step = np.where(step < self.n_steps, t - step * self.step_duration_s, 0.0)
        rel = self.boundary_dcm_world[step] - self.footprints_world[step]
        return rel * np.exp(self.omega * t_in_step)[:, None] + self.footprints_world[step]


def dcm_boundary_values(footprints_world: np.ndarray, step_duration_s: float, omega: float):
    """xi_{0,0..n} (shape (n+1, 2)) of footprints u_0 .. u_n (shape (n+1, 2), world frame, m),
    backwards from xi_{0,n} = u_n. Implements Eq. 4 and Eq. 5 (inputs already checked)."""
    u = footprints_world
    decay = math.exp(-omega * step_duration_s)
    xi = np.empty_like(u)
    xi[-1] = u[-1]  # the DCM ends on the last previewed footprint
    for k in range(len(u) - 1, 0, -1):  # Eq. 4 for k = n, Eq. 5 below
        xi[k - 1] = (xi[k] - u[k - 1]) * decay + u[k - 1]
    return xi


def plan_dcm(footprints, step_duration_s: float, omega: float) -> DcmPlan:
    """Boundary values xi_{0,0..n} for footprints u_0 .. u_n. Implements Eq. 4 and Eq. 5.

    ``footprints``: an array of shape (n+1, 2) or a sequence of :class:`Footprint`. With a
    single footprint (n = 0, standing) the plan is the DCM at rest on it.
    """
    step_duration_s = check_step_duration(step_duration_s)
    omega = check_omega(omega)
    if len(footprints) > 0 and isinstance(footprints[0], Footprint):
        footprints = [fp.position_world for fp in footprints]
    u = np.array(footprints, dtype=float)
    if u.ndim != 2 or u.shape[1] != 2 or u.shape[0] < 1:
        raise ValueError(f"footprints must have shape (n+1, 2) with n >= 0, got {u.shape}")
    if not np.all(np.isfinite(u)):
        raise ValueError("footprints must be finite")
    xi = dcm_boundary_values(u, step_duration_s, omega)
    u.flags.writeable = False
    xi.flags.writeable = False
    return DcmPlan(u, xi, step_duration_s, omega)


@dataclass(frozen=True)
class DcmPlanner:
    """Plans the DCM from a footstep plan at every step start, previewing ``n_preview_steps``."""

    step_duration_s: float
    omega: float
    n_preview_steps: int = 3

    def __post_init__(self) -> None:
        check_step_duration(self.step_duration_s)
        check_omega(self.omega)
        if self.n_preview_steps < 1:
            raise ValueError(f"n_preview_steps must be >= 1, got {self.n_preview_steps}")

    def plan(self, footsteps: FootstepPlan, step_index: int) -> DcmPlan:
        """The DCM plan of step ``step_index`` from its next n + 1 footprints. Eq. 4-5."""
        window = footsteps.window(step_index, self.n_preview_steps + 1)
        return plan_dcm(window, self.step_duration_s, self.omega)
