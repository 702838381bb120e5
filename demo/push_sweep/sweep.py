"""The push-recovery map and the random push protocol (`dcm-stepping push-sweep`).

1. The map: the walking robot is pushed on the pelvis for 0.3 s (the paper's duration) from
   evenly spaced horizontal directions at every 5 % of two consecutive steps (one on each
   stance foot; `phases` and `push_steps`). For each (step adjustment mode, step, moment,
   direction) the largest push it survives is found by bisection on the force as a fraction of
   body weight, from the bracket [0, max_fraction] down to `bisection_tolerance`; with
   `force_fraction` set, each cell is instead one push of that force, survived or not (the
   paper's push over the whole cycle). The worst moment of a direction is the smallest over
   every step and phase. Survived = no fall until `post_push_s` (3 s) after the push ends.
2. The random protocol: `random_pushes` seeded pushes (uniform direction, force uniform in
   [0, random_max_fraction] of body weight, uniform moment in the step, the push steps in
   turn), each run in every mode; the survival rate of each mode.

The modes are `SweepSettings.modes` (default all three: ``off``, ``location``, the paper's
Eq. 6-8, and ``timing``, landing point and step time); the summary and the JSON are keyed by
the mode's name.

Every simulation is `simulate_case(PushCase)`, a pure function of a frozen case. Each bracket
advances one bisection step as soon as its last simulation is back, so the executor is kept
full; a bracket's path depends only on its own results, so the numbers are the same for any
executor and any completion order.
"""

from __future__ import annotations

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

SCHEMA_VERSION = 3  # 3: both stance feet (push_steps), worst moments, survive/fall maps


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
    brackets: tuple[Bracket, ...]  # in mode x step x phase x direction order (settings')
    random: tuple[RandomOutcome, ...]
    executor: str
    wall_time_s: float

    def max_push_fraction(self, mode: StepAdjustmentMode | str | bool) -> dict[float, float]:
        """Per direction, the largest push survived at every moment (the smallest over them)."""
        return {d: b.survived_fraction for d, b in self.worst_moments(mode).items()}

    def worst_moments(self, mode: StepAdjustmentMode | str | bool) -> dict[float, Bracket]:
        """Per direction, the cell of the smallest largest push (the first in step, phase
        order when several tie)."""
        mode = StepAdjustmentMode.parse(mode)
        out: dict[float, Bracket] = {}
        for b in self.brackets:
            worst = out.get(b.direction_deg)
            if b.step_adjustment is mode and (
                worst is None or b.survived_fraction < worst.survived_fraction
            ):
                out[b.direction_deg] = b
        return out

    def falls(self, mode: StepAdjustmentMode | str | bool) -> dict[float, list[Bracket]]:
        """Per direction, the cells that fell at the survive/fall map's push (step, phase
        order); empty lists when the sweep bisected."""
        mode = StepAdjustmentMode.parse(mode)
        out: dict[float, list[Bracket]] = {d: [] for d in self.settings.direction_degs}
        if self.settings.force_fraction is None:
            return out
        for b in self.brackets:
            if b.step_adjustment is mode and b.fall_seen:
                out[b.direction_deg].append(b)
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
        by_moment = {
            m.value: {
                str(k): {
                    _key(p): {
                        _key(b.direction_deg): b.survived_fraction
                        for b in self.brackets
                        if b.step_adjustment is m and b.phase == p and b.push_step == k
                    }
                    for p in s.phases
                }
                for k in s.push_steps
            }
            for m in s.modes
        }
        for m in s.modes:  # the smallest over the pushed steps
            for p in s.phases:
                for d in s.direction_degs:
                    by_phase[m.value][_key(p)][_key(d)] = min(
                        by_moment[m.value][str(k)][_key(p)][_key(d)] for k in s.push_steps
                    )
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
            "max_push_fraction_by_phase": by_phase,  # the smallest over the pushed steps
            "max_push_fraction_by_moment": by_moment,  # step -> phase -> direction
            "worst_moment": {
                m.value: {
                    _key(d): {"push_step": b.push_step, "phase": b.phase}
                    for d, b in self.worst_moments(m).items()
                }
                for m in s.modes
            },
            "force_fraction": s.force_fraction,
            # the survive/fall map (force_fraction set): the moments that fell, per direction
            "falls": {
                m.value: {
                    _key(d): [{"push_step": b.push_step, "phase": b.phase} for b in cells]
                    for d, cells in self.falls(m).items()
                }
                for m in s.modes
            },
            # brackets that never saw a fall: the robot survives at least max_push_fraction
            "at_bracket_top": {
                m.value: [
                    {"direction_deg": b.direction_deg, "push_step": b.push_step, "phase": b.phase}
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
                "push_steps": list(s.push_steps),
                "modes": [m.value for m in s.modes],
                "direction_degs": list(s.direction_degs),
                "bisection_steps": s.bisection_steps,
                "stance_foot_during_push": {
                    str(k): "left" if k % 2 == 0 else "right" for k in s.push_steps
                },
                "body_weight_n": body_weight_n(s.robot),
                "body_mass_kg": body_weight_n(s.robot) / GRAVITY_MPS2,
                "survived": f"no fall until {s.post_push_s:g} s after the push ends",
            },
            "summary": self.summary(),
            "map": [
                {
                    "direction_deg": b.direction_deg,
                    "push_step": b.push_step,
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
                    "push_step": s.random_push_step(k),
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
    brackets: dict[Hashable, Bracket] = {}
    for mode in settings.modes:
        for step in settings.push_steps:
            for phase in settings.phases:
                for direction in settings.direction_degs:
                    brackets[("map", mode.value, step, phase, direction)] = Bracket(
                        direction,
                        phase,
                        mode,
                        survived_fraction=0.0,
                        fell_fraction=settings.max_fraction,
                        push_step=step,
                    )
    pushes = random_pushes(settings.seed, settings.random_pushes, settings.random_max_fraction)
    in_flight: dict[Hashable, PushCase] = {}

    def submit(tag: Hashable, case: PushCase) -> None:
        in_flight[tag] = case
        runner.submit(tag, case)

    def submit_next(tag: Hashable, b: Bracket) -> None:
        force = _next_force(settings, b)
        if force is not None:
            case = settings.case(b.direction_deg, b.phase, b.step_adjustment, force, b.push_step)
            submit(tag, case)

    for tag, b in brackets.items():
        submit_next(tag, b)
    for k, push in enumerate(pushes):
        for mode in settings.modes:
            case = settings.case(
                push.direction_deg,
                push.phase,
                mode,
                push.force_fraction,
                settings.random_push_step(k),
            )
            submit(("random", k, mode.value), case)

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
            brackets[tag] = brackets[tag].update(result)
            submit_next(tag, brackets[tag])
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


def _next_force(settings: SweepSettings, bracket: Bracket) -> float | None:
    """The force of a cell's next simulation, None when the cell is done: the survive/fall
    map's one push, or the bisection's next midpoint."""
    if settings.force_fraction is not None:
        return None if bracket.trials else settings.force_fraction
    if bracket.done(settings.bisection_tolerance):
        return None
    return bracket.next_fraction
