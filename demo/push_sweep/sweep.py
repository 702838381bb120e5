"""The push-recovery map and the random push protocol (`dcm-stepping push-sweep`).

1. The map: the walking robot is pushed on the pelvis for 0.3 s (the paper's duration) from
   evenly spaced horizontal directions at given moments of a step. For each (step adjustment
   mode, moment, direction) the largest push it survives is found by bisection on the force as
   a fraction of body weight, from the bracket [0, max_fraction] down to `bisection_tolerance`.
   Survived = no fall until `post_push_s` (3 s) after the push ends.
2. The random protocol: `random_pushes` seeded pushes (uniform direction, force uniform in
   [0, random_max_fraction] of body weight, uniform moment in the step), each run in every
   mode; the survival rate of each mode.

The modes are `SweepSettings.modes` (default all three: ``off``, ``location``, the paper's
Eq. 6-8, and ``timing``, landing point and step time); the summary and the JSON are keyed by
the mode's name.

Every simulation is `simulate_case(PushCase)`, a pure function of a frozen case. Each bracket
advances one bisection step as soon as its last simulation is back, so the executor is kept
full; a bracket's path depends only on its own results, so the numbers are the same for any
executor and any completion order.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Hashable, Mapping
from dataclasses import asdict, dataclass

from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode
from dcm_stepping.demo.experiments.scenarios import GRAVITY_MPS2, body_weight_n
from dcm_stepping.demo.push_sweep.cases import (
    Bracket,
    CaseResult,
    PushCase,
    RandomPush,
    random_pushes,
    velocity_change_mps,
)
from dcm_stepping.demo.push_sweep.executors import Runner
from dcm_stepping.demo.push_sweep.settings import SweepSettings

SCHEMA_VERSION = 2  # 2: keyed by step adjustment mode ("off", "location", "timing")


def _key(value: float) -> str:
    """A direction or phase as a JSON key: 30.0 -> '30', 0.45 -> '0.45'."""
    return f"{value:g}"


@dataclass(frozen=True)
class RandomOutcome:
    """One random push and its result in each mode of the sweep (in `SweepSettings.modes`
    order). `outcome[mode]` takes a mode or its name."""

    push: RandomPush
    results: Mapping[StepAdjustmentMode, CaseResult]

    def __getitem__(self, mode: StepAdjustmentMode | str | bool) -> CaseResult:
        return self.results[StepAdjustmentMode.parse(mode)]


@dataclass(frozen=True)
class SweepResult:
    settings: SweepSettings
    brackets: tuple[Bracket, ...]  # in mode x phase x direction order (settings' orders)
    random: tuple[RandomOutcome, ...]
    executor: str
    wall_time_s: float

    def max_push_fraction(self, mode: StepAdjustmentMode | str | bool) -> dict[float, float]:
        """Per direction, the largest push survived at every moment (the smallest over them)."""
        mode = StepAdjustmentMode.parse(mode)
        out: dict[float, float] = {}
        for b in self.brackets:
            if b.step_adjustment is mode:
                out[b.direction_deg] = min(out.get(b.direction_deg, math.inf), b.survived_fraction)
        return out

    def random_survival_rate(self, mode: StepAdjustmentMode | str | bool) -> float | None:
        if not self.random:
            return None
        return sum(r[mode].survived for r in self.random) / len(self.random)

    def summary(self) -> dict:
        """The sweep's numbers, each keyed by mode name ("off", "location", "timing")."""
        s = self.settings
        by_phase = {
            m.value: {
                _key(p): {
                    _key(b.direction_deg): b.survived_fraction
                    for b in self.brackets
                    if b.step_adjustment is m and b.phase == p
                }
                for p in s.phases
            }
            for m in s.modes
        }
        fractions = {m: self.max_push_fraction(m) for m in s.modes}
        return {
            "robot": s.robot,
            "seed": s.seed,
            "modes": [m.value for m in s.modes],
            "max_push_fraction": {
                m.value: {_key(d): f for d, f in fractions[m].items()} for m in s.modes
            },
            "max_push_velocity_mps": {
                m.value: {
                    _key(d): velocity_change_mps(f, s.push_duration_s)
                    for d, f in fractions[m].items()
                }
                for m in s.modes
            },
            "max_push_fraction_by_phase": by_phase,
            # brackets that never saw a fall: the robot survives at least max_push_fraction
            "at_bracket_top": {
                m.value: [
                    {"direction_deg": b.direction_deg, "phase": b.phase}
                    for b in self.brackets
                    if b.step_adjustment is m and not b.fall_seen
                ]
                for m in s.modes
            },
            "random_survival_rate": {m.value: self.random_survival_rate(m) for m in s.modes},
            "random_pushes": len(self.random),
            "random_max_fraction": s.random_max_fraction,
        }

    def to_json(self) -> dict:
        """Everything: settings, summary, every case with its result, and how it ran (the only
        part that depends on the executor)."""
        s = self.settings
        results = [t for b in self.brackets for t in b.trials]
        results += [r[m] for r in self.random for m in s.modes]
        simulated = sum(x.simulated_s for x in results)
        return {
            "schema_version": SCHEMA_VERSION,
            "robot": s.robot,
            "seed": s.seed,
            "modes": [m.value for m in s.modes],
            "settings": {
                **asdict(s),
                "phases": list(s.phases),
                "modes": [m.value for m in s.modes],
                "direction_degs": list(s.direction_degs),
                "bisection_steps": s.bisection_steps,
                "stance_foot_during_push": "left" if s.push_step % 2 == 0 else "right",
                "body_weight_n": body_weight_n(s.robot),
                "body_mass_kg": body_weight_n(s.robot) / GRAVITY_MPS2,
                "survived": f"no fall until {s.post_push_s:g} s after the push ends",
            },
            "summary": self.summary(),
            "map": [
                {
                    "direction_deg": b.direction_deg,
                    "phase": b.phase,
                    "step_adjustment": b.step_adjustment.value,
                    "max_push_fraction": b.survived_fraction,
                    "max_push_velocity_mps": velocity_change_mps(
                        b.survived_fraction, s.push_duration_s
                    ),
                    "min_fall_fraction": b.fell_fraction if b.fall_seen else None,
                    "trials": [t.to_json() for t in b.trials],
                }
                for b in self.brackets
            ],
            "random": [
                {
                    "index": k,
                    "direction_deg": r.push.direction_deg,
                    "phase": r.push.phase,
                    "force_fraction": r.push.force_fraction,
                    "velocity_change_mps": velocity_change_mps(
                        r.push.force_fraction, s.push_duration_s
                    ),
                    "results": {m.value: r[m].to_json() for m in s.modes},
                }
                for k, r in enumerate(self.random)
            ],
            "run": {
                "executor": self.executor,
                "simulations": len(results),
                "simulated_s": round(simulated, 3),
                "wall_time_s": round(self.wall_time_s, 3),
                "simulation_wall_s_mean": round(
                    sum(r.wall_time_s for r in results) / max(len(results), 1), 3
                ),
                "qp_failures": sum(r.qp_failures for r in results),
            },
        }


def run_sweep(
    settings: SweepSettings, runner: Runner, progress: Callable[[], None] | None = None
) -> SweepResult:
    """Run the map and the random protocol on `runner` (entered already); `progress()` is
    called once per finished simulation."""
    start = time.perf_counter()
    tol = settings.bisection_tolerance
    brackets: dict[Hashable, Bracket] = {}
    for mode in settings.modes:
        for phase in settings.phases:
            for direction in settings.direction_degs:
                brackets[("map", mode.value, phase, direction)] = Bracket(
                    direction,
                    phase,
                    mode,
                    survived_fraction=0.0,
                    fell_fraction=settings.max_fraction,
                )
    pushes = random_pushes(settings.seed, settings.random_pushes, settings.random_max_fraction)
    in_flight: dict[Hashable, PushCase] = {}

    def submit(tag: Hashable, case: PushCase) -> None:
        in_flight[tag] = case
        runner.submit(tag, case)

    for tag, b in brackets.items():
        if not b.done(tol):
            submit(tag, settings.case(b.direction_deg, b.phase, b.step_adjustment, b.next_fraction))
    for k, push in enumerate(pushes):
        for mode in settings.modes:
            submit(
                ("random", k, mode.value),
                settings.case(push.direction_deg, push.phase, mode, push.force_fraction),
            )

    random_results: dict[tuple[int, str], CaseResult] = {}
    while in_flight:
        try:
            tag, result = runner.next_result()
        except Exception as error:
            raise RuntimeError(
                f"a push-sweep simulation failed ({runner.name}): {error}"
            ) from error
        case = in_flight.pop(tag)
        if result.case != case:
            raise RuntimeError(f"the executor returned the result of {result.case} for {case}")
        if progress is not None:
            progress()
        if tag[0] == "map":
            b = brackets[tag] = brackets[tag].update(result)
            if not b.done(tol):
                submit(
                    tag, settings.case(b.direction_deg, b.phase, b.step_adjustment, b.next_fraction)
                )
        else:
            random_results[(tag[1], tag[2])] = result
    outcomes = tuple(
        RandomOutcome(p, {m: random_results[(k, m.value)] for m in settings.modes})
        for k, p in enumerate(pushes)
    )
    return SweepResult(
        settings=settings,
        brackets=tuple(brackets.values()),
        random=outcomes,
        executor=runner.name,
        wall_time_s=time.perf_counter() - start,
    )
