"""One pushed walk as a pure function of a frozen case, and the bisection of the largest push.

Every simulation of the push sweep is `simulate_case(PushCase(...))`: the walking robot of the
`walk` scenario, pushed on the pelvis in one step of its gait, run until `post_push_s` after the
push ends or until it falls. The case is frozen and picklable and the simulation holds no other
input (no clock, no random numbers), so a process pool, a Dask cluster or a plain loop give the
same numbers for the same case.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode
from dcm_stepping.demo.experiments.scenarios import (
    GRAVITY_MPS2,
    ScenarioConfig,
    run_scenario,
    scenario_config,
)


def velocity_change_mps(force_fraction: float, duration_s: float) -> float:
    """The pelvis push as a velocity change of the whole robot: F * duration / mass, with F a
    fraction of the robot's own weight (so the same for every robot)."""
    return round(force_fraction * GRAVITY_MPS2 * duration_s, 6)


@dataclass(frozen=True)
class PushCase:
    """One pushed walk: `force_fraction` of body weight towards `direction_deg` (0 = +x forward,
    90 = +y, the robot's left) for `push_duration_s`, starting at `phase` (fraction of the step)
    of step `push_step` (counted from the first lift-off; even steps stand on the left foot),
    with the step adjustment mode `step_adjustment` (a mode, its name, ``on`` or a bool).
    Survived = no fall until `post_push_s` after the push ends."""

    robot: str
    direction_deg: float
    phase: float
    step_adjustment: StepAdjustmentMode
    force_fraction: float
    push_step: int = 2
    push_duration_s: float = 0.3
    post_push_s: float = 3.0
    two_step_capture: bool = False  # controllers.capture.two_step_capture

    def __post_init__(self) -> None:
        object.__setattr__(self, "step_adjustment", StepAdjustmentMode.parse(self.step_adjustment))
        if not 0 <= self.phase < 1:
            raise ValueError(
                f"push phase must be a fraction of the step in [0, 1), got {self.phase}"
            )
        if not (math.isfinite(self.force_fraction) and 0 <= self.force_fraction <= 5):
            raise ValueError(f"push force fraction must be in [0, 5], got {self.force_fraction}")
        if not 0 <= self.push_step <= 100:
            raise ValueError(f"push step must be in [0, 100], got {self.push_step}")
        if not (math.isfinite(self.post_push_s) and 0 < self.post_push_s <= 60):
            raise ValueError(f"post-push time must be in (0, 60] s, got {self.post_push_s}")

    @property
    def push_start_s(self) -> float:
        # the walk scenario's own formula (ScenarioConfig.push), probed with a unit force
        probe = replace(self._base_config(), push_force_fraction=1.0).push()
        assert probe is not None
        return probe.start_s

    @property
    def velocity_change_mps(self) -> float:
        return velocity_change_mps(self.force_fraction, self.push_duration_s)

    def _base_config(self) -> ScenarioConfig:
        return scenario_config(
            "walk",
            robot=self.robot,
            step_adjustment=self.step_adjustment,
            push_direction_deg=float(self.direction_deg),
            push_duration_s=self.push_duration_s,
            push_step=self.push_step,
            push_phase=float(self.phase),
            two_step_capture=self.two_step_capture,
        )

    def config(self) -> ScenarioConfig:
        """The `walk` scenario with this push, ending `post_push_s` after the push."""
        end_s = self.push_start_s + self.push_duration_s + self.post_push_s
        return replace(
            self._base_config(), push_force_fraction=float(self.force_fraction), duration_s=end_s
        )


@dataclass(frozen=True)
class CaseResult:
    """What one simulation says. `wall_time_s` depends on the machine and is left out of
    equality: two results are equal when the simulations agree."""

    case: PushCase
    survived: bool
    fall_reason: str
    time_to_fall_s: float | None
    steps_taken: int
    qp_failures: int
    simulated_s: float
    wall_time_s: float = field(default=0.0, compare=False)

    @property
    def fell_before_push(self) -> bool:
        t = self.time_to_fall_s
        return t is not None and t < self.case.push_start_s

    def to_json(self) -> dict:
        return {
            "force_fraction": self.case.force_fraction,
            "velocity_change_mps": self.case.velocity_change_mps,
            "survived": self.survived,
            "fall_reason": self.fall_reason or None,
            "time_to_fall_s": self.time_to_fall_s,
            "fell_before_push": self.fell_before_push,
            "steps_taken": self.steps_taken,
            "qp_failures": self.qp_failures,
            "simulated_s": self.simulated_s,
        }


def simulate_case(case: PushCase) -> CaseResult:
    """Run one pushed walk headless (a pure function of `case`)."""
    result = run_scenario(case.config())
    simulated = float(result.series["t_s"][-1]) + 1e-3 if len(result.series) else 0.0
    return CaseResult(
        case=case,
        survived=not result.fell,
        fall_reason=result.fall_reason,
        time_to_fall_s=None if result.time_to_fall_s is None else round(result.time_to_fall_s, 6),
        steps_taken=int(result.steps_taken),
        qp_failures=int(result.qp_failures),
        simulated_s=round(simulated, 6),
        wall_time_s=result.wall_time_s,
    )


@dataclass(frozen=True)
class Bracket:
    """The bisection of the largest survivable push for one (direction, phase, step adjustment
    mode, pushed step), or the one push of a survive/fall map.

    `survived_fraction` is the largest force fraction seen survived (0: no push, assumed),
    `fell_fraction` the smallest seen to fall (the bracket's top, assumed until a fall is seen).
    Assumes survival is monotone in the force; `trials` keeps every simulation so a
    non-monotone case can be spotted."""

    direction_deg: float
    phase: float
    step_adjustment: StepAdjustmentMode
    survived_fraction: float
    fell_fraction: float
    trials: tuple[CaseResult, ...] = ()
    push_step: int = 2

    def __post_init__(self) -> None:
        object.__setattr__(self, "step_adjustment", StepAdjustmentMode.parse(self.step_adjustment))

    @property
    def next_fraction(self) -> float:
        return round(0.5 * (self.survived_fraction + self.fell_fraction), 6)

    def done(self, tolerance: float) -> bool:
        return self.fell_fraction - self.survived_fraction <= tolerance * (1 + 1e-9)

    @property
    def fall_seen(self) -> bool:
        return any(not t.survived for t in self.trials)

    def update(self, result: CaseResult) -> Bracket:
        f = result.case.force_fraction
        if result.survived:
            return replace(self, survived_fraction=f, trials=(*self.trials, result))
        return replace(self, fell_fraction=f, trials=(*self.trials, result))


@dataclass(frozen=True)
class RandomPush:
    """One push of the random protocol (run in every step adjustment mode of the sweep)."""

    direction_deg: float
    phase: float
    force_fraction: float


def random_pushes(seed: int, count: int, max_fraction: float) -> tuple[RandomPush, ...]:
    """`count` pushes: direction uniform in [0, 360) deg, force uniform in [0, max_fraction] of
    body weight, moment uniform in [0, 1) of the step; the same seed gives the same pushes."""
    import numpy as np

    rng = np.random.default_rng(seed)
    directions = rng.uniform(0.0, 360.0, count)
    forces = rng.uniform(0.0, max_fraction, count)
    phases = rng.uniform(0.0, 1.0, count)
    return tuple(
        RandomPush(float(d), float(p), float(f))
        for d, f, p in zip(directions, forces, phases, strict=True)
    )
