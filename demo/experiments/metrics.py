"""The numbers of a scenario run: the contract's metrics.json keys and a few more."""

from __future__ import annotations

import numpy as np

from dcm_stepping.demo.experiments.scenarios import ScenarioResult

SETTLING_STEPS = 2  # the DCM error bound of `walk` is checked after the first two steps
WALKED_KEYS = (
    "distance_walked_m",
    "max_base_yaw_deg",
    "max_heading_error_deg",
    "final_heading_error_deg",
    "final_base_yaw_deg",
    "final_plan_yaw_deg",
)
FAILURES_IN_METRICS = 10  # failed ticks described in metrics.json


def _after_push_window(result: ScenarioResult) -> dict:
    """DCM error and landing change around the push (NaN when there was none)."""
    s, push = result.series, result.push
    out = {"push_force_n": 0.0, "push_start_s": None, "push_duration_s": None}
    if push is None:
        return out
    out.update(
        push_force_n=push.force_n, push_start_s=push.start_s, push_duration_s=push.duration_s
    )
    t, err = s["t_s"], s.dcm_error_m()
    push_end = push.start_s + push.duration_s
    during = (t >= push.start_s) & (t < push_end + result.config.gait_parameters.step_duration_s)
    mod = np.hypot(s["modification_x"], s["modification_y"])
    out["max_modification_after_push_m"] = float(mod[during].max()) if during.any() else 0.0
    steps_at_end = s["step_index"][t >= push_end]
    if len(steps_at_end):
        recovered_from = steps_at_end[0] + 2  # two steps after the push ended
        late = (s["step_index"] >= recovered_from) & (s["single_support"] > 0)
        out["dcm_error_two_steps_after_push_m"] = float(err[late].max()) if late.any() else None
    out["max_dcm_error_during_push_m"] = float(err[during].max()) if during.any() else 0.0
    return out


def _step_durations(s) -> dict:
    """The shortest and longest step time executed (they differ from T only in the timing
    mode): each step's T as it stood at its last single-support tick."""
    single = s["single_support"] > 0
    if not single.any():
        return {"min_step_duration_s": None, "max_step_duration_s": None}
    last_of_step = single & np.append(np.diff(s["step_index"]) != 0, True)
    durations = s["step_duration"][last_of_step]
    durations = durations[np.isfinite(durations)]
    if not len(durations):
        return {"min_step_duration_s": None, "max_step_duration_s": None}
    return {
        "min_step_duration_s": float(durations.min()),
        "max_step_duration_s": float(durations.max()),
    }


def scenario_metrics(result: ScenarioResult) -> dict:
    """A flat dict with the keys of DESIGN.md's contract and a few more."""
    s, c = result.series, result.config
    err = s.dcm_error_m()
    settled = (s["step_index"] >= SETTLING_STEPS) | (not c.walking)
    mod = np.hypot(s["modification_x"], s["modification_y"])
    com_start = np.array([s["com_x"][0], s["com_y"][0]]) if len(s) else np.zeros(2)
    com_end = np.array([s["com_x"][-1], s["com_y"][-1]]) if len(s) else np.zeros(2)
    metrics = {
        "scenario": c.name,
        "robot": c.robot,
        "hierarchy": c.hierarchy or _default_hierarchy(c.robot),
        "step_adjustment": bool(c.step_adjustment),
        "step_adjustment_mode": str(c.step_adjustment),
        "duration_s": float(s["t_s"][-1] + 1e-3) if len(s) else 0.0,
        "fell": bool(result.fell),
        "fall_reason": result.fall_reason or None,
        "time_to_fall_s": result.time_to_fall_s,
        "steps_taken": int(result.steps_taken),
        "max_dcm_error_m": float(err[settled].max()) if settled.any() else None,
        "max_step_modification_m": float(mod.max()) if len(mod) else 0.0,
        "real_time_factor": float(result.real_time_factor),
        "qp_failures": int(result.qp_failures),
        "joint_limit_ticks_dropped": int(result.joint_limits_dropped),
        "step_duration_s": c.gait_parameters.step_duration_s,
        **_step_durations(s),
        "step_length_m": c.gait_parameters.step_length_m,
        "turn_rate_deg_per_s": c.gait_parameters.turn_rate_deg_per_s,
        "dcm_gain_per_s": c.gait_parameters.dcm_gain_per_s,
        "com_drift_m": float(np.linalg.norm(com_end - com_start)),
        "controller_tick_median_ms": float(1e3 * np.median(s["controller_s"])) if len(s) else None,
        "controller_tick_p99_ms": float(1e3 * np.percentile(s["controller_s"], 99))
        if len(s)
        else None,
    }
    metrics.update(_after_push_window(result))
    metrics.update(_walked(result))
    reports = result.qp_failure_reports
    metrics["first_qp_failure"] = reports[0].line() if reports else None
    metrics["qp_failure_reports"] = [r.to_json() for r in reports[:FAILURES_IN_METRICS]]
    return metrics


def _walked(result: ScenarioResult) -> dict:
    """The base's displacement along the plan's heading (scenarios.HeadingRecord), its largest
    yaw, and how well it followed the plan's heading."""
    heading = result.heading
    if heading is None:
        return dict.fromkeys(WALKED_KEYS)
    return {
        "distance_walked_m": heading.distance_walked_m,
        "max_base_yaw_deg": float(np.degrees(result.max_base_yaw_rad)),
        "max_heading_error_deg": float(np.degrees(heading.max_heading_error_rad)),
        "final_heading_error_deg": float(np.degrees(heading.final_heading_error_rad)),
        "final_base_yaw_deg": float(np.degrees(heading.final_base_yaw_rad)),
        "final_plan_yaw_deg": float(np.degrees(heading.final_plan_yaw_rad)),
    }


def _default_hierarchy(robot: str) -> str:
    from dcm_stepping.robots.spec import get_robot_spec

    return get_robot_spec(robot).default_hierarchy
