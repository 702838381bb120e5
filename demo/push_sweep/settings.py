"""What a push sweep runs (`SweepSettings`), kept free of the simulation's imports (MuJoCo,
Pinocchio) so the command line can build it cheaply."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode

if TYPE_CHECKING:
    from dcm_stepping.demo.push_sweep.cases import PushCase

DEFAULT_PHASES = tuple(k / 20 for k in range(20))  # every 5 % of the step
DEFAULT_PUSH_STEPS = (2, 3)  # two consecutive steps: on the left foot, then on the right
# off, location (the paper), timing; location-qp (timing's QP, T frozen) on request (--modes)
DEFAULT_MODES = tuple(StepAdjustmentMode)[:3]
MODE_NAMES = ", ".join(m.value for m in StepAdjustmentMode) + " (on = location)"


def parse_modes(values) -> tuple[StepAdjustmentMode, ...]:
    """Step adjustment modes from names (``on`` = ``location``), bools or modes: at least one,
    no mode twice. Raises ValueError naming the valid modes."""
    if isinstance(values, (str, bool)):
        values = (values,)
    values = tuple(values)
    modes = []
    for value in values:
        try:
            mode = StepAdjustmentMode.parse(value)
        except ValueError:
            raise ValueError(
                f"unknown step adjustment mode {value!r}; valid modes: {MODE_NAMES}"
            ) from None
        if mode in modes:
            raise ValueError(
                f"step adjustment modes must be distinct (on = location), got "
                f"{', '.join(str(v) for v in values)}"
            )
        modes.append(mode)
    if not modes:
        raise ValueError(f"give at least one step adjustment mode: {MODE_NAMES}")
    return tuple(modes)


def bisection_steps(max_fraction: float, tolerance: float) -> int:
    """How many halvings bring the bracket [0, max_fraction] to at most `tolerance` wide."""
    steps, width = 0, max_fraction
    while width > tolerance * (1 + 1e-9):
        width /= 2
        steps += 1
    return steps


@dataclass(frozen=True)
class SweepSettings:
    """What a sweep runs. Forces are fractions of the robot's body weight (its model's mass
    times 9.81 m/s^2)."""

    robot: str = "active"
    seed: int = 0
    directions: int = 12  # evenly spaced from 0 deg (+x forward); 90 deg is the robot's left
    phases: tuple[float, ...] = DEFAULT_PHASES  # moments of the step, fractions in [0, 1)
    push_steps: tuple[int, ...] = DEFAULT_PUSH_STEPS  # the steps pushed (even: left stance)
    modes: tuple[StepAdjustmentMode, ...] = DEFAULT_MODES  # each push is run in every mode
    random_pushes: int = 100
    random_max_fraction: float = 0.3
    max_fraction: float = 0.6  # top of the bisection bracket
    bisection_tolerance: float = 0.01
    # None: bisect the largest push; a number: the map of survived / fell at this one push
    force_fraction: float | None = None
    push_duration_s: float = 0.3
    post_push_s: float = 3.0
    two_step_capture: bool = False  # the location and timing modes choose it (docs/push-map.md)

    def __post_init__(self) -> None:
        from dcm_stepping.robots.registry import spec_path

        spec_path(self.robot)  # an unknown robot lists the known ones
        object.__setattr__(self, "modes", parse_modes(self.modes))
        if not 1 <= self.directions <= 360:
            raise ValueError(f"directions must be in [1, 360], got {self.directions}")
        if not self.phases:
            raise ValueError("give at least one phase, fractions of the step in [0, 1)")
        for phase in self.phases:
            if not (math.isfinite(phase) and 0 <= phase < 1):
                raise ValueError(f"phase must be a fraction of the step in [0, 1), got {phase}")
        if len(set(self.phases)) != len(self.phases):
            raise ValueError(f"phases must be distinct, got {self.phases}")
        steps = tuple(self.push_steps)
        if not steps or len(set(steps)) != len(steps) or not all(0 <= k <= 100 for k in steps):
            raise ValueError(
                f"push steps must be one or more distinct steps in [0, 100], got {steps}"
            )
        object.__setattr__(self, "push_steps", steps)
        force = self.force_fraction
        if force is not None and not (math.isfinite(force) and 0 < force <= 5):
            raise ValueError(f"force fraction must be in (0, 5] or None, got {force}")
        if not 0 <= self.random_pushes <= 100_000:
            raise ValueError(f"random pushes must be in [0, 100000], got {self.random_pushes}")
        if not (math.isfinite(self.max_fraction) and 0 < self.max_fraction <= 5):
            raise ValueError(f"max fraction must be in (0, 5], got {self.max_fraction}")
        if not (math.isfinite(self.random_max_fraction) and 0 < self.random_max_fraction <= 5):
            raise ValueError(
                f"random max fraction must be in (0, 5], got {self.random_max_fraction}"
            )
        tol = self.bisection_tolerance
        if not (math.isfinite(tol) and 1e-4 <= tol <= self.max_fraction):
            raise ValueError(
                f"bisection tolerance must be in [0.0001, max fraction = {self.max_fraction}], "
                f"got {tol}"
            )
        if not (math.isfinite(self.push_duration_s) and 0 < self.push_duration_s <= 5):
            raise ValueError(f"push duration must be in (0, 5] s, got {self.push_duration_s}")

    @property
    def direction_degs(self) -> tuple[float, ...]:
        return tuple(round(360.0 * k / self.directions, 9) for k in range(self.directions))

    @property
    def bisection_steps(self) -> int:
        return bisection_steps(self.max_fraction, self.bisection_tolerance)

    @property
    def simulations(self) -> int:
        n_cells = self.directions * len(self.phases) * len(self.push_steps) * len(self.modes)
        per_cell = 1 if self.force_fraction is not None else self.bisection_steps
        return n_cells * per_cell + len(self.modes) * self.random_pushes

    def random_push_step(self, index: int) -> int:
        """The step random push `index` lands in: the push steps in turn (both feet)."""
        return self.push_steps[index % len(self.push_steps)]

    def case(
        self,
        direction_deg: float,
        phase: float,
        step_adjustment: StepAdjustmentMode | str | bool,
        force: float,
        push_step: int | None = None,
    ) -> PushCase:
        """The simulation of one push of this sweep, in `push_step` (the first push step if
        None)."""
        from dcm_stepping.demo.push_sweep.cases import PushCase

        return PushCase(
            robot=self.robot,
            direction_deg=direction_deg,
            phase=phase,
            step_adjustment=step_adjustment,
            force_fraction=force,
            push_step=self.push_steps[0] if push_step is None else push_step,
            push_duration_s=self.push_duration_s,
            post_push_s=self.post_push_s,
            two_step_capture=self.two_step_capture,
        )
