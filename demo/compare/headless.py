"""`run_compare`: one scenario run twice, as A and B, each in a process of its own.

Both sides are built from the same scenario with their own overrides. The push (if any) starts
at A's instant on both sides, with the same force in newtons and the same direction, so a side
whose step time differs is still pushed at the same simulated time. Each run is deterministic,
so the two processes need no clock of their own: they simulate the same instants at 1 ms.
Each side's metrics are `scenario`'s (`scenario_metrics`) for that side's configuration.
"""

from __future__ import annotations

import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

from dcm_stepping.demo.compare.side_settings import describe_side
from dcm_stepping.demo.experiments.scenarios import (
    ScenarioConfig,
    ScenarioResult,
    run_scenario,
    scenario_config,
)

SIDES = ("a", "b")


@dataclass(frozen=True)
class CompareSetup:
    """The two sides' configurations and their labels ("location", "off")."""

    config_a: ScenarioConfig
    config_b: ScenarioConfig
    label_a: str
    label_b: str


@dataclass(frozen=True)
class CompareResult:
    """Both runs and their metrics (the `scenario` metrics of each side)."""

    setup: CompareSetup
    result_a: ScenarioResult
    result_b: ScenarioResult
    metrics_a: dict
    metrics_b: dict


def compare_setup(
    name: str, overrides_a: dict, overrides_b: dict, robot: str | None = None
) -> CompareSetup:
    """Both sides' configurations (a `ValueError` names a bad setting). The push is one: a
    push-force-fraction given on one side holds for both, and B is pushed at A's start time."""
    force_a = overrides_a.get("push_force_fraction")
    force_b = overrides_b.get("push_force_fraction")
    if force_a is not None and force_b is not None and force_a != force_b:
        raise ValueError(
            "both sides get the same push: give push-force-fraction once (in --a or --b)"
        )
    common = {"robot": robot, "push_force_fraction": force_a if force_b is None else force_b}
    config_a = scenario_config(name, **{**overrides_a, **common})
    config_b = scenario_config(name, **{**overrides_b, **common})
    push_a, push_b = config_a.push(), config_b.push()
    if push_a is not None and push_b is not None and push_b.start_s != push_a.start_s:
        config_b = replace(config_b, push_start_s=push_a.start_s)
    return CompareSetup(
        config_a, config_b, "A: " + describe_side(overrides_a), "B: " + describe_side(overrides_b)
    )


def _run_side(config: ScenarioConfig) -> tuple[ScenarioResult, dict]:
    from dcm_stepping.demo.experiments.metrics import scenario_metrics

    result = run_scenario(config)
    return result, scenario_metrics(result)


def _context():
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def run_compare(setup: CompareSetup, out_dir: Path | None = None) -> CompareResult:
    """Run A and B in two processes at once; with `out_dir`, write out_dir/a/metrics.json,
    out_dir/b/metrics.json and the overlaid figure (`write_compare_figure`)."""
    with ProcessPoolExecutor(max_workers=2, mp_context=_context()) as pool:
        future_a = pool.submit(_run_side, setup.config_a)
        future_b = pool.submit(_run_side, setup.config_b)
        result_a, metrics_a = future_a.result()
        result_b, metrics_b = future_b.result()
    compared = CompareResult(setup, result_a, result_b, metrics_a, metrics_b)
    if out_dir is not None:
        write_compare_outputs(compared, Path(out_dir))
    return compared


def write_compare_outputs(compared: CompareResult, out_dir: Path) -> list[Path]:
    """DIR/a/metrics.json, DIR/b/metrics.json (as `scenario` writes them) and the figure."""
    from dcm_stepping.demo.compare.figure import write_compare_figure

    paths = []
    for side, metrics in zip(SIDES, (compared.metrics_a, compared.metrics_b), strict=True):
        (out_dir / side).mkdir(parents=True, exist_ok=True)
        path = out_dir / side / "metrics.json"
        path.write_text(json.dumps(metrics, indent=2) + "\n")
        paths.append(path)
    paths.append(write_compare_figure(compared, out_dir))
    return paths


def side_line(label: str, result: ScenarioResult, metrics: dict) -> str:
    """One line per side: the verdict, the push instant and the numbers a student compares."""
    verdict = (
        f"FELL at {result.time_to_fall_s:.2f} s ({result.fall_reason})"
        if result.fell
        else "no fall"
    )
    pushed = (
        f"pushed {result.push.force_n:.1f} N at {result.push.start_s:.3f} s"
        if result.push is not None
        else "no push"
    )
    error = metrics["max_dcm_error_m"]
    error_text = "n/a" if error is None else f"{error:.3f} m"
    return (
        f"{label}: {verdict}; {pushed}; {metrics['steps_taken']} steps, max DCM error "
        f"{error_text}, max modification {metrics['max_step_modification_m']:.3f} m, "
        f"real-time factor {metrics['real_time_factor']:.2f}"
    )
