"""Headless scenario runs that keep their frames: `record_scenario`, and `record_compare` for
the two sides of `dcm-stepping compare` (each in a process of its own, as `run_compare` does).

The run is `scenario`'s own (`run_scenario`, the same metrics); a frame is sampled every
1 / `FRAME_RATE_HZ` of simulated time. A recording ends where `scenario` declares a fall (pelvis
below 60 % of its height or torso tilted 45 degrees): the models collide with the floor only
at their soles, so what would follow is not worth simulating.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from dcm_stepping.demo.compare.headless import CompareResult, CompareSetup
from dcm_stepping.demo.experiments.metrics import scenario_metrics
from dcm_stepping.demo.experiments.scenarios import (
    ScenarioConfig,
    ScenarioResult,
    build_simulation,
    run_scenario,
)
from dcm_stepping.demo.recording.frames import (
    FRAME_RATE_HZ,
    SceneFrame,
    frame_from_simulation,
)
from dcm_stepping.demo.recording.writer import RecordingTrack
from dcm_stepping.demo.sim.simulation import Simulation, StepReport


@dataclass(frozen=True, eq=False)
class RecordedRun:
    """A scenario's result and the recording track of its robot."""

    result: ScenarioResult
    track: RecordingTrack


def run_label(config: ScenarioConfig) -> str:
    """What a recording writes above the robot: scenario, robot and the settings that differ."""
    words = [config.name, config.robot, f"step adjustment {config.step_adjustment.value}"]
    if config.hierarchy:
        words.append(f"hierarchy {config.hierarchy}")
    if config.step_duration_scale != 1.0:
        words.append(f"T x {config.step_duration_scale:g}")
    return ", ".join(words)


class _FrameSampler:
    """`on_step` of `run_scenario`: one frame every `period_s` of simulated time."""

    def __init__(self, scenario: str, rate_hz: float) -> None:
        self.scenario, self.period_s = scenario, 1.0 / rate_hz
        self.frames: list[SceneFrame] = []
        self.next_s = self.period_s  # the factory keeps the frame at t = 0
        self.last_report: StepReport | None = None

    def __call__(self, sim: Simulation, report: StepReport) -> None:
        self.last_report = report
        if sim.t_s + 1e-9 >= self.next_s:
            self.frames.append(frame_from_simulation(sim, report, self.scenario))
            self.next_s += self.period_s

    def finish(self, sim: Simulation) -> None:
        """Keep the run's last instant too (the duration need not be a multiple of a period)."""
        if self.frames[-1].t_s < sim.t_s - 1e-9:
            self.frames.append(frame_from_simulation(sim, self.last_report, self.scenario))


def record_scenario(
    config: ScenarioConfig, label: str | None = None, rate_hz: float = FRAME_RATE_HZ
) -> RecordedRun:
    """Run `config` as `scenario` does, keeping `rate_hz` frames per simulated second."""
    sims: list[Simulation] = []
    sampler = _FrameSampler(config.name, rate_hz)

    def factory(c: ScenarioConfig) -> Simulation:
        sims.append(build_simulation(c))
        sampler.frames.append(frame_from_simulation(sims[-1], None, c.name))  # the start
        return sims[-1]

    result = run_scenario(config, simulation_factory=factory, on_step=sampler)
    sim = sims[-1]
    sampler.finish(sim)
    models = sim.models
    foot = models.spec.feet[0]
    track = RecordingTrack(
        label=label or run_label(config),
        mj_model=models.mj_model,
        foot_size_m=(2 * foot.half_length_m, 2 * foot.half_width_m),
        base_height_m=models.spec.nominal_base_height_m,
        frames=tuple(sampler.frames),
    )
    return RecordedRun(result, track)


def record_compare(setup: CompareSetup) -> tuple[CompareResult, RecordedRun, RecordedRun]:
    """Both sides of `setup` recorded, in two processes at once; their results as `compare`
    gives them (the same metrics), and each side's recording track."""
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=context) as pool:
        future_a = pool.submit(record_scenario, setup.config_a, setup.label_a)
        future_b = pool.submit(record_scenario, setup.config_b, setup.label_b)
        run_a, run_b = future_a.result(), future_b.result()
    compared = CompareResult(
        setup,
        run_a.result,
        run_b.result,
        scenario_metrics(run_a.result),
        scenario_metrics(run_b.result),
    )
    return compared, run_a, run_b
