"""Step timing adaptation: where *and when* the swing foot lands, from the measured DCM.

Beyond the paper, which adapts only the landing point (Eq. 6-8): the formulation of its authors'
later work, Khadiv, Herzog, Moosavian, Righetti, "Walking control based on step timing
adaptation", IEEE T-RO 36(3), 2020 (Sec. IV, the QP of their Eq. 22). At time t in the step,
with sigma = e^(w0 T) and the stance footprint u_0 as the CoP, Eq. 3 run to the end of the step
gives the DCM there, linear in sigma:

    xi_T = (xi_mea - u_0) e^(-w0 t) sigma + u_0

Decision variables z = (u_T, sigma, b, psi): the landing point, sigma, the DCM offset b = xi_T - u_T
at touch-down and its slack psi. The definition of b is the QP's one equality,

    u_T + b - (xi_mea - u_0) e^(-w0 t) sigma = u_0

whose row is read from :func:`end_of_step_dcm` itself (xi_T is affine in sigma: its slope and its
value at sigma = 0), so that the function the step-timing exercise replaces is the one the
QP's equality comes from.

and the cost is

    alpha_u ||u_T - u_nom||^2 + alpha_sigma (sigma - sigma_nom)^2 + alpha_b ||b - b_nom(u_T)||^2
        + alpha_psi ||psi||^2

with hard bounds: u_T in the reachable region (:mod:`controllers.planning.reachable_region`),
e^(w0 T_min') <= sigma <= e^(w0 T_max), and soft ones on b, T-RO's viable offsets
(:mod:`controllers.planning.dcm_offset_bounds`): b_min <= R^T b + psi <= b_max in the stance
foot's heading frame R, so that b leaves them only by paying alpha_psi ||psi||^2. The step time:
T_min' = max(T_min, min(t + min_remaining_s, T_now)), T_now the step time decided so far: the
swing foot keeps time to come down, and a step already closer to its end than that is not
lengthened by the bound; where T_now <= t (a support switched on touch-down waits past its clock)
T_min' = t + min_remaining_s: the step is never timed to end before now.

The weights are the robot's (its spec's ``[step_timing]``); the defaults are those of the
authors' code for Bolt (reactive_planners: 1, 5, 1000 and 1e5 for the slack), so that with T
fixed the landing point is Eq. 7's to 0.1 % and what timing adds is the freedom in T.

The nominal offset. T-RO 2020 takes b_nom from a periodic gait of nominal length and width.
Here it is the offset the previewed plan needs for the next step, of nominal duration T_1, to
end on the plan's boundary value xi_{0,i+2} (Eq. 5 with the adapted landing point):

    b_nom(u_T) = (xi_{0,i+2} - u_T) e^(-w0 T_1)

With it the paper's step adjustment is this QP's solution whenever no bound is active and
alpha_u = 0: sigma = sigma_nom, and u_T is Eq. 7's footprint (tested). The step time would then move
only when a bound binds. alpha_u > 0 (as in T-RO 2020) makes a large step cost something, so
that a push is answered by a somewhat smaller step and a shorter (or longer) one together. With
``duration_frozen`` T stays as decided (the ``location-qp`` mode): the same landing cost with no
freedom in T, the baseline that tells what timing itself adds (docs/step-timing.md). With one
previewed step left there is no xi_{0,i+2}: b_nom = 0, the foot lands on the predicted DCM, as
in :func:`controllers.planning.step_adjustment.adjust_step`.

The QP has 7 variables and is solved by OSQP every tick, warm started, polished; the result is
put back exactly on its hard bounds (OSQP meets them to its tolerance only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from dcm_stepping.controllers.planning.dcm_offset_bounds import (
    DcmOffsetBounds,
    viable_dcm_offset_bounds,
)
from dcm_stepping.controllers.planning.reachable_region import WorldRegion

N_Z = 7  # u_T (2), sigma, b (2), psi (2)


@dataclass(frozen=True)
class StepTimingWeights:
    """The cost's weights: landing point (1/m^2), step time (on sigma = e^(w0 T),
    dimensionless), DCM offset and its slack (1/m^2).
    Defaults: reactive_planners' Bolt demos (module notes)."""

    landing_per_m2: float = 1.0
    step_time: float = 5.0
    dcm_offset_per_m2: float = 1000.0
    dcm_offset_slack_per_m2: float = 1e5

    def __post_init__(self) -> None:
        for name in ("landing_per_m2", "step_time", "dcm_offset_per_m2", "dcm_offset_slack_per_m2"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value}")
        if (
            self.step_time == 0.0
            or self.dcm_offset_per_m2 == 0.0
            or self.dcm_offset_slack_per_m2 == 0
        ):
            raise ValueError(
                "the step time, DCM offset and slack weights must be > 0 (the QP needs all three)"
            )


@dataclass(frozen=True)
class StepTimingLimits:
    """Bounds of the step time (s): T_min <= T <= T_max, and no shortening to less than
    ``min_remaining_s`` after the time already spent in the step."""

    min_duration_s: float = 0.25
    max_duration_s: float = 1.2
    min_remaining_s: float = 0.1

    def __post_init__(self) -> None:
        if not (0.0 < self.min_duration_s <= self.max_duration_s < math.inf):
            raise ValueError(
                "step time bounds must satisfy 0 < min_duration_s <= max_duration_s < inf, got "
                f"[{self.min_duration_s}, {self.max_duration_s}] s"
            )
        if not (0.0 <= self.min_remaining_s < self.max_duration_s):
            raise ValueError(
                f"min_remaining_s must be in [0, max_duration_s), got {self.min_remaining_s}"
            )

    def duration_bounds_s(
        self, time_in_step_s: float, nominal_s: float, current_s: float | None = None
    ) -> tuple[float, float]:
        """[T_min', T_max] at ``time_in_step_s``, with ``current_s`` the step time decided so
        far (the nominal if None). The nominal T always lies inside the un-raised bounds (a
        slider may ask for a T outside the defaults). The step never ends before now: past
        ``current_s`` (a touch-down switch waiting) the least T is now + ``min_remaining_s``."""
        current_s = nominal_s if current_s is None else current_s
        low, high = self.nominal_bounds_s(nominal_s)
        ends_by_s = min(time_in_step_s + self.min_remaining_s, current_s)
        if ends_by_s <= time_in_step_s:
            ends_by_s = time_in_step_s + self.min_remaining_s
        low = max(low, ends_by_s)
        return low, max(low, high)

    def nominal_bounds_s(self, nominal_s: float) -> tuple[float, float]:
        """[T_min, T_max] widened to contain the nominal T: the step times of any step."""
        return min(self.min_duration_s, nominal_s), max(self.max_duration_s, nominal_s)


@dataclass(frozen=True)
class StepTimingProblem:
    """The data of one tick's QP (world frame, m, s)."""

    dcm_measured_world: np.ndarray  # xi_mea
    stance_world: np.ndarray  # u_0, the CoP of the rest of the step
    nominal_landing_world: np.ndarray  # u_nom = u_1 of the plan
    next_boundary_dcm_world: np.ndarray | None  # xi_{0,i+2}; None with one previewed step
    omega: float
    time_in_step_s: float  # t
    nominal_duration_s: float  # T of this step in the plan
    next_duration_s: float  # T_1 of the next step
    region: WorldRegion
    current_duration_s: float | None = None  # T decided so far in this step (None: nominal)
    duration_frozen: bool = False  # True: T stays as decided (the location-qp mode)


@dataclass(frozen=True, eq=False)
class StepTimingResult:
    """The QP's answer: landing point and step time, and what they predict (world frame)."""

    landing_world: np.ndarray
    step_duration_s: float
    sigma: float
    dcm_offset_world: np.ndarray  # b
    predicted_end_dcm_world: np.ndarray  # xi_T for the adapted T
    duration_bounds_s: tuple[float, float]
    solved: bool
    status: str
    dcm_offset_bounds: DcmOffsetBounds  # b's soft bounds, heading frame
    dcm_offset_slack_m: np.ndarray  # (forward, outward): how far b lies outside them


def end_of_step_dcm(problem: StepTimingProblem, sigma: float) -> np.ndarray:
    """xi_T = (xi_mea - u_0) e^(-w0 t) sigma + u_0: Eq. 3 at the step's end, sigma = e^(w0 T)."""
    decay = math.exp(-problem.omega * problem.time_in_step_s)
    return (
        problem.dcm_measured_world - problem.stance_world
    ) * decay * sigma + problem.stance_world


def end_of_step_dcm_affine_in_tau(problem: StepTimingProblem) -> tuple[np.ndarray, np.ndarray]:
    """(k, xi_c) of xi_T = k sigma + xi_c, read from :func:`end_of_step_dcm` at sigma = 1 and 2
    (world frame, m; sigma >= 1 is where it is defined): the coefficients of the QP's equality
    u_T + b - k sigma = xi_c. From Eq. 3, k = (xi_mea - u_0) e^(-w0 t) and xi_c = u_0."""
    at_one = end_of_step_dcm(problem, 1.0)
    k = end_of_step_dcm(problem, 2.0) - at_one
    return k, at_one - k


def cost_residuals(
    problem: StepTimingProblem, weights: StepTimingWeights
) -> tuple[np.ndarray, np.ndarray]:
    """E and f of the cost ||E z - f||^2 (module notes), z = (u_T, sigma, b)."""
    w = problem.omega
    c = 0.0 if problem.next_boundary_dcm_world is None else math.exp(-w * problem.next_duration_s)
    xi_next = (
        np.zeros(2) if problem.next_boundary_dcm_world is None else problem.next_boundary_dcm_world
    )
    sigma_nom = math.exp(w * problem.nominal_duration_s)
    su, st, sb, ss = (
        math.sqrt(weights.landing_per_m2),
        math.sqrt(weights.step_time),
        math.sqrt(weights.dcm_offset_per_m2),
        math.sqrt(weights.dcm_offset_slack_per_m2),
    )
    E = np.zeros((7, N_Z))
    E[0:2, 0:2] = su * np.eye(2)  # alpha_u (u_T - u_nom)
    E[2, 2] = st  # alpha_sigma (sigma - sigma_nom)
    E[3:5, 0:2] = sb * c * np.eye(2)  # alpha_b (b + c u_T - c xi_{0,i+2})
    E[3:5, 3:5] = sb * np.eye(2)
    E[5:7, 5:7] = ss * np.eye(2)  # alpha_psi psi
    f = np.concatenate(
        (su * problem.nominal_landing_world, [st * sigma_nom], sb * c * xi_next, np.zeros(2))
    )
    return E, f


def duration_bounds_s(problem: StepTimingProblem, limits: StepTimingLimits) -> tuple[float, float]:
    """[T_min', T_max] of this tick; with ``duration_frozen`` both T as decided (never past)."""
    if problem.duration_frozen:
        now_s = problem.current_duration_s or problem.nominal_duration_s
        if now_s <= problem.time_in_step_s:
            now_s = problem.time_in_step_s + limits.min_remaining_s
        return now_s, now_s
    return limits.duration_bounds_s(
        problem.time_in_step_s, problem.nominal_duration_s, problem.current_duration_s
    )


def dcm_offset_bounds(problem: StepTimingProblem, limits: StepTimingLimits) -> DcmOffsetBounds:
    """T-RO's viable offsets over the region and T's bounds, containing the plan's own b."""
    w = problem.omega
    t_min, t_max = limits.nominal_bounds_s(problem.nominal_duration_s)
    b_nom = None
    if problem.next_boundary_dcm_world is not None:
        decay = math.exp(-w * problem.next_duration_s)
        b_nom = (problem.next_boundary_dcm_world - problem.nominal_landing_world) * decay
    return viable_dcm_offset_bounds(problem.region, math.exp(w * t_min), math.exp(w * t_max), b_nom)


def constraints(
    problem: StepTimingProblem,
    limits: StepTimingLimits,
    b_bounds: DcmOffsetBounds | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[float, float]]:
    """C, lower, upper of lower <= C z <= upper: the equality of b, sigma's bounds, b's soft
    bounds (``b_bounds``, computed if None), the region."""
    w = problem.omega
    k, xi_c = end_of_step_dcm_affine_in_tau(problem)
    t_low, t_high = duration_bounds_s(problem, limits)
    if b_bounds is None:
        b_bounds = dcm_offset_bounds(problem, limits)
    region = problem.region
    n_region = len(region.offsets_world_m)
    C = np.zeros((5 + n_region, N_Z))
    C[:2, :2] = np.eye(2)  # u_T + b - k sigma = xi_c (= u_0)
    C[:2, 2] = -k
    C[:2, 3:5] = np.eye(2)
    C[2, 2] = 1.0  # sigma_min <= sigma <= sigma_max
    C[3:5, 3:5] = b_bounds.basis.T  # b_min <= R^T b + psi <= b_max
    C[3:5, 5:7] = np.eye(2)
    C[5:, :2] = region.normals_world  # N u_T <= offsets
    lower = np.concatenate(
        (xi_c, [math.exp(w * t_low)], b_bounds.lower_m, np.full(n_region, -np.inf))
    )
    upper = np.concatenate((xi_c, [math.exp(w * t_high)], b_bounds.upper_m, region.offsets_world_m))
    return C, lower, upper, (t_low, t_high)


class StepTimingQP:
    """OSQP set up once for one region size, updated and warm started every tick."""

    OSQP_SETTINGS = dict(
        verbose=False,
        eps_abs=1e-7,
        eps_rel=1e-7,
        polishing=True,
        max_iter=20000,
        warm_starting=True,
    )
    OSQP_INFINITY = 1e30

    def __init__(
        self, weights: StepTimingWeights | None = None, limits: StepTimingLimits | None = None
    ):
        self.weights = weights or StepTimingWeights()
        self.limits = limits or StepTimingLimits()
        self._solver = None
        self._n_rows = -1
        self._cost_key: tuple | None = None  # the cost is the same all through a step
        self._p_data = self._q = None
        self._upper_triangle = np.tril_indices(N_Z)  # row-major lower = CSC upper triangle
        self.failures = 0

    def solve(self, problem: StepTimingProblem) -> StepTimingResult:
        """Landing point and step time for ``problem`` (module notes)."""
        import osqp

        self._update_cost(problem)
        b_bounds = dcm_offset_bounds(problem, self.limits)
        C, lower, upper, t_bounds = constraints(problem, self.limits, b_bounds)
        np.maximum(lower, -self.OSQP_INFINITY, out=lower)
        np.minimum(upper, self.OSQP_INFINITY, out=upper)
        c_data = C.ravel(order="F")
        if self._solver is None or len(C) != self._n_rows:
            P = sp.csc_matrix(np.triu(np.ones((N_Z, N_Z))))
            A = sp.csc_matrix(np.ones(C.shape))  # every entry stored: a fixed pattern
            P.data[:], A.data[:] = self._p_data, c_data
            self._solver = osqp.OSQP()
            self._solver.setup(P, self._q, A, lower, upper, **self.OSQP_SETTINGS)
            self._n_rows = len(C)
        else:
            self._solver.update(q=self._q, l=lower, u=upper, Px=self._p_data, Ax=c_data)
        result = self._solver.solve(raise_error=False)
        solved = result.info.status_val == osqp.SolverStatus.OSQP_SOLVED and bool(
            np.isfinite(result.x).all()
        )
        if not solved:
            self.failures += 1
            self._solver = None  # never warm start from a failed iterate
            return self._fallback(problem, t_bounds, b_bounds, str(result.info.status))
        z = np.asarray(result.x, dtype=float)
        return self._on_bounds(problem, z, t_bounds, b_bounds, "solved")

    def _update_cost(self, problem: StepTimingProblem) -> None:
        """P = 2 E^T E and q = -2 E^T f of ||E z - f||^2, computed again only when the step's
        nominal values changed (they come from the plan, fixed for a step)."""
        boundary = problem.next_boundary_dcm_world
        key = (
            problem.nominal_landing_world.tobytes(),
            None if boundary is None else boundary.tobytes(),
            problem.nominal_duration_s,
            problem.next_duration_s,
            problem.omega,
            self.weights,
        )
        if key != self._cost_key:
            E, f = cost_residuals(problem, self.weights)
            self._p_data = (2.0 * E.T @ E)[self._upper_triangle]
            self._q = -2.0 * E.T @ f
            self._cost_key = key

    def _on_bounds(self, problem, z, t_bounds, b_bounds, status) -> StepTimingResult:
        """The QP's z put exactly on its hard bounds, b from the equality; its slack is how far
        b then lies outside its soft bounds."""
        w = problem.omega
        sigma = min(max(float(z[2]), math.exp(w * t_bounds[0])), math.exp(w * t_bounds[1]))
        landing = problem.region.nearest(z[:2])
        end_dcm = end_of_step_dcm(problem, sigma)
        return StepTimingResult(
            landing_world=landing,
            step_duration_s=math.log(sigma) / w,
            sigma=sigma,
            dcm_offset_world=end_dcm - landing,
            predicted_end_dcm_world=end_dcm,
            duration_bounds_s=t_bounds,
            solved=status == "solved",
            status=status,
            dcm_offset_bounds=b_bounds,
            dcm_offset_slack_m=b_bounds.violation_m(end_dcm - landing),
        )

    def _fallback(self, problem, t_bounds, b_bounds, status) -> StepTimingResult:
        """OSQP failed: the nominal T (inside its bounds) and the nominal landing point."""
        t = min(max(problem.nominal_duration_s, t_bounds[0]), t_bounds[1])
        z = np.concatenate(
            (problem.nominal_landing_world, [math.exp(problem.omega * t)], np.zeros(4))
        )
        return self._on_bounds(problem, z, t_bounds, b_bounds, status)
